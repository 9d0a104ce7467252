# SPDX-License-Identifier: MIT
"""The main job: qimud on the emulated MPU-6050 (and qimu-replay --stream) over a real pty into
`qimu demo`, end to end."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from qimu import trace

REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
QIMUD = REPO / "build" / "host" / "bin" / "qimud"
EMU = REPO / "build" / "host" / "lib" / "libqimu_i2cemu.so"
TRACE = REPO / "tests" / "data" / "rotations-rests.csv.gz"
# The daemon test runs the first 30 s of the trace (in real time: qimud paces itself at 100 Hz):
# the rest at start and the first turns with their rests. The run is deterministic (lockstep,
# --fixed-dt). Bounds: measured on this run (tilt RMS 0.43 deg, max 0.99 deg over the 2700
# evaluated samples; gyro rounding 0.0038 deg/s) with a 10 % margin.
DAEMON_SAMPLES = 3000
TILT_RMS_MAX_DEG = 0.47
TILT_MAX_DEG = 1.09
# The MPU-6050 at 250 deg/s: half an LSB of 250/32768 deg/s, and float32 on the way.
GYRO_ROUNDING_MAX_DPS = 0.5 * 250 / 32768 * 1.01


def demo(*args, cwd=REPO):
    return subprocess.run([sys.executable, "-m", "qimu", "demo", "--replay", str(REPLAY),
                           "--qimud", str(QIMUD), "--emulator", str(EMU), *args],
                          capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def replay():
    if not REPLAY.exists():
        pytest.skip("build/host/bin/qimu-replay is missing: run make")
    return REPLAY


def test_demo_through_the_daemon_tracks_the_tilt(tmp_path):
    if not QIMUD.exists() or not EMU.exists():
        pytest.skip("qimud or the i2c-dev emulator is missing: run make qimud i2cemu")
    r = demo(str(TRACE), "--samples", str(DAEMON_SAMPLES), "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    print(r.stdout[-1500:])
    assert "lost 0, crc errors 0, rejected 0" in r.stdout
    assert f"the emulator served {DAEMON_SAMPLES} of" in r.stdout
    assert "part overwrote 0 unread samples" in r.stdout
    rec = trace.read(tmp_path / "recording.csv.gz")
    truth = trace.read(TRACE)
    assert len(rec) == DAEMON_SAMPLES
    # The samples that crossed the wire are the trace rows in order, rounded to the part's counts.
    gyro_err = np.degrees(np.abs(rec.gyr - truth.gyr[:DAEMON_SAMPLES]).max())
    assert gyro_err <= GYRO_ROUNDING_MAX_DPS
    assert np.abs(rec.acc - truth.acc[:DAEMON_SAMPLES]).max() <= 0.5 * 2 * 9.80665 / 32768 * 1.01
    # The numbers the demo prints, recomputed here from what was recorded.
    ok = truth.truth_valid[:DAEMON_SAMPLES] & truth.evaluate[:DAEMON_SAMPLES]
    from qimu.demo import tilt_error_deg
    tilt = tilt_error_deg(rec.quat[ok], truth.quat[:DAEMON_SAMPLES][ok])
    rms = np.sqrt(np.mean(tilt ** 2))
    assert f"tilt RMS {rms:.2f} deg, max {tilt.max():.2f} deg" in r.stdout
    assert rms <= TILT_RMS_MAX_DEG and tilt.max() <= TILT_MAX_DEG
    # It did turn: the tilt error is small against how far the sensor tilted.
    assert tilt_error_deg(truth.quat[:1], truth.quat[DAEMON_SAMPLES - 1:DAEMON_SAMPLES])[0] > 45
    assert (tmp_path / "orientation.png").stat().st_size > 10000


def test_tilt_error_is_the_angle_between_the_up_axes():
    q0 = np.array([[1.0, 0, 0, 0]])
    yaw30 = np.array([[np.cos(np.radians(15)), 0, 0, np.sin(np.radians(15))]])
    roll10 = np.array([[np.cos(np.radians(5)), np.sin(np.radians(5)), 0, 0]])
    from qimu.demo import tilt_error_deg
    assert tilt_error_deg(q0, yaw30)[0] < 1e-6  # heading is not tilt
    assert abs(tilt_error_deg(q0, roll10)[0] - 10) < 1e-6


def test_demo_daemon_missing_is_one_line_error(tmp_path):
    r = subprocess.run([sys.executable, "-m", "qimu", "demo", "--qimud",
                        str(tmp_path / "no-qimud"), "--out", str(tmp_path)],
                       capture_output=True, text=True, cwd=REPO, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        f"qimu demo: error: {tmp_path / 'no-qimud'} not found: build it with `make qimud` "
        "(or pass --qimud)"]


def test_demo_streams_every_sample_and_tracks_the_truth(replay, tmp_path):
    r = demo(str(TRACE), "--source", "replay", "--pace", "0", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "lost 0, crc errors 0, rejected 0" in r.stdout
    rec = trace.read(tmp_path / "recording.csv.gz")
    truth = trace.read(TRACE)
    assert len(rec) == len(truth)
    # What crossed the wire is what qimu-replay computes (Q2.30 on the wire: 1e-9 resolution).
    subprocess.run([str(replay), str(TRACE), "-o", str(tmp_path / "est.csv")], check=True)
    est = trace.read(tmp_path / "est.csv").estimate.quat
    assert np.max(np.abs(rec.quat - est)) < 1e-6
    assert (tmp_path / "orientation.png").stat().st_size > 10000


def test_demo_bad_trace_is_one_line_error(replay, tmp_path):
    r = demo(str(tmp_path / "missing.csv"), "--out", str(tmp_path))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "qimu demo: error:" in r.stderr


def test_replay_rejects_bad_pace():
    if not REPLAY.exists():
        pytest.skip("build/host/bin/qimu-replay is missing: run make")
    r = subprocess.run([str(REPLAY), "--pace", "-1", str(TRACE)], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "--pace" in r.stderr
