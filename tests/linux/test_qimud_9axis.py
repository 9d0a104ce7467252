# SPDX-License-Identifier: MIT
"""qimud on the emulated 9-axis parts (tests/emu): the MPU-9250 with its AK8963 and the
ICM-20948 with its AK09916, each magnetometer behind the part's auxiliary I2C master, in 9D
from a trace: the magnetometer reaches the filter and the raw frames with the right axes and
sensitivity adjustment (the heading against the trace's truth), qimud equals qimu-replay on
what it read, a slower magnetometer's rate reaches the filter, bus faults are retried and
counted, and --sensor auto finds both parts."""
import numpy as np
import pytest

from qimu import trace, wire
from test_qimud_emu import (QUAT_TOL, decode, emu_counters, replay_quats, run_qimud,
                            slow_mag_source)

# (driver, emulated part, the start line's description, a rate above the magnetometer's
# 100 Hz that the part has: MPU-9250 1 kHz / 5, ICM-20948 1.1 kHz / 5)
PARTS = [("mpu9250", "InvenSense MPU-9250", 200.0), ("icm20948", "TDK InvenSense ICM-20948", 220.0)]
IDS = [p[0] for p in PARTS]
# The magnetometer's reading vs the trace's field: half an LSB of 0.15 uT times the largest
# sensitivity adjustment of the emulated AK8963 (ASA 177: 1.1914), and the float of the value.
MAG_TOL_UT = 0.5 * 0.15 * 1.1915 + 1e-4
N_REST_AND_TURNS = 2000  # 20 s of the trace at 100 Hz: a 3 s rest, turns, rests
# 9D angle error vs truth (heading included) of qimud over the evaluated samples, and how much
# it may exceed qimu-replay on the source itself (the part's rounding of the samples).
MAX_RMS_DEG = 5.0
MAX_RMS_EXCESS_DEG = 0.1


def angle_deg(q1, q2):
    dot = np.clip(np.abs(np.sum(q1 * q2, axis=1)), 0.0, 1.0)
    return np.degrees(2 * np.arccos(dot))


@pytest.mark.parametrize("part,name,_", PARTS, ids=IDS)
def test_9d_from_a_trace_heading_against_truth(daemon, tmp_path, part, name, _):
    """At 100 Hz, the part's and its magnetometer's rate: a field on every sample (the trace's
    latest), read through the part's I2C master in one burst with the accel and gyro."""
    source, _ = slow_mag_source(tmp_path, N_REST_AND_TURNS, 100.0, 100.0)
    raw_trace = tmp_path / "raw.csv"
    r, st, emu = run_qimud(daemon, tmp_path, "--sensor", part, "--rate", "100", "--fixed-dt",
                           "--raw-trace", raw_trace, samples=N_REST_AND_TURNS,
                           QIMU_I2CEMU_PART=part, QIMU_I2CEMU_TRACE=str(source))
    assert name in r.stderr.splitlines()[0]
    assert st["samples"] == N_REST_AND_TURNS == emu["samples_consumed"]
    src, mine = trace.read(source), trace.read(raw_trace)
    got = ~np.isnan(mine.mag[:, 0])
    # The first sample came while the magnetometer was being set up; then one per sample.
    assert not got[0] and got[1:].all()
    err = np.abs(mine.mag[got] - src.mag[got]).max()
    print(f"{part}: magnetometer vs the trace, max {err:.4f} uT (tolerance {MAG_TOL_UT:.4f})")
    assert err <= MAG_TOL_UT
    frames, counters = decode(tmp_path / "out.qwire")
    assert counters.crc_errors == 0 and counters.lost == 0
    raws = [wire.parse(f) for f in frames if f.type == wire.TYPE_RAW]
    assert [bool(m.flags & wire.RFLAG_MAG_VALID) for m in raws] == list(got)
    q = np.array([wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION])
    _, q_replay = replay_quats(raw_trace, tmp_path, "--rate", "100", "--mode", "9d")
    assert np.abs(q - q_replay).max() <= QUAT_TOL
    # Against the truth: a wrong axis or sign of the magnetometer turns the heading by tens of
    # degrees; the part's rounding changes it by hundredths.
    _, q_source = replay_quats(source, tmp_path, "--rate", "100", "--mode", "9d")
    ev = src.evaluate.astype(bool) & src.truth_valid.astype(bool)
    rms = np.sqrt(np.mean(angle_deg(q[ev], src.quat[ev]) ** 2))
    rms_source = np.sqrt(np.mean(angle_deg(q_source[ev], src.quat[ev]) ** 2))
    print(f"{part}: 9D angle error vs truth over {ev.sum()} samples: RMS {rms:.3f} deg "
          f"(qimu-replay on the source {rms_source:.3f} deg)")
    assert rms <= MAX_RMS_DEG and rms - rms_source <= MAX_RMS_EXCESS_DEG


@pytest.mark.parametrize("part,name,rate", PARTS, ids=IDS)
def test_slower_magnetometer_rate_reaches_the_filter(daemon, tmp_path, part, name, rate):
    """Above 100 Hz the magnetometer has a new reading on some samples only: the driver's
    mag_rate_hz (100) reaches the filter and the --raw-trace header, each reading arrives once,
    and qimud equals qimu-replay on what it read."""
    n = 400
    source, has = slow_mag_source(tmp_path, n, rate, 100.0)
    raw_trace = tmp_path / "raw.csv"
    r, st, emu = run_qimud(daemon, tmp_path, "--sensor", part, "--rate", f"{rate:g}",
                           "--fixed-dt", "--raw-trace", raw_trace, samples=n,
                           QIMU_I2CEMU_PART=part, QIMU_I2CEMU_TRACE=str(source))
    assert "mag_rate_hz 100" in r.stderr.splitlines()[0]
    mine = trace.read(raw_trace)
    assert mine.meta["mag_rate_hz"] == "100"
    got = ~np.isnan(mine.mag[:, 0])
    assert np.array_equal(got[1:], has[1:]) and 0.4 * n < got.sum() < 0.6 * n
    frames, _ = decode(tmp_path / "out.qwire")
    q = np.array([wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION])
    _, q_replay = replay_quats(raw_trace, tmp_path, "--rate", f"{rate:g}", "--mode", "9d")
    _, q_6d = replay_quats(raw_trace, tmp_path, "--rate", f"{rate:g}", "--mode", "6d")
    assert np.abs(q - q_replay).max() <= QUAT_TOL
    assert np.abs(q - q_6d).max() > 100 * QUAT_TOL  # the heading did use the magnetometer


# Faults placed after the configuration (about 40 transfers for these parts), so that they hit
# the sample reads: each failed attempt is retried, counted by kind, and no sample is lost.
FAULTS = [("eio@60x2/50", "eio"), ("nack@63/45", "nack"), ("short@65/29", "short"),
          ("timeout@70/41", "timeout")]


@pytest.mark.parametrize("part,name,_", PARTS, ids=IDS)
@pytest.mark.parametrize("spec,kind", FAULTS, ids=[f[1] for f in FAULTS])
def test_bus_fault_is_retried_and_counted(daemon, tmp_path, part, name, _, spec, kind):
    # More rows than samples: the emulator moves on to the next row when a short read took
    # the status but not the data (it takes that for a poll), as the MPU-6050's test has it.
    source, _ = slow_mag_source(tmp_path, 400, 100.0, 100.0)
    r, st, emu = run_qimud(daemon, tmp_path, "--sensor", part, "--rate", "100", faults=spec,
                           QIMU_I2CEMU_PART=part, QIMU_I2CEMU_TRACE=str(source))
    injected = emu[f"injected_{kind}"]
    assert injected >= 5, emu
    assert st[f"i2c.{kind}"] == injected and st["i2c.retries"] == injected
    assert st["i2c.failed"] == 0
    assert st["samples"] == 300 == emu["samples_consumed"]
    frames, _ = decode(tmp_path / "out.qwire")
    raws = [wire.parse(f) for f in frames if f.type == wire.TYPE_RAW]
    assert sum(bool(m.flags & wire.RFLAG_MAG_VALID) for m in raws) == 299


@pytest.mark.parametrize("part,name,rate", PARTS, ids=IDS)
def test_detected_by_who_am_i(daemon, tmp_path, part, name, rate):
    """--sensor auto: the MPU-9250 by WHO_AM_I 0x71 at 0x75, the ICM-20948 by 0xEA at 0x00
    (last: that register holds other data on the other parts)."""
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", f"{rate:g}", samples=100,
                           QIMU_I2CEMU_PART=part)
    first = r.stderr.splitlines()[0]
    assert name in first and "at 0x68 on /dev/i2c-7" in first
    assert st["samples"] == 100 == emu["samples_consumed"]
    frames, _ = decode(tmp_path / "out.qwire")
    assert wire.parse(frames[0]).sensor == part
