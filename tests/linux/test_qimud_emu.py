# SPDX-License-Identifier: MIT
"""The real qimud binary against the emulated IMU of tests/emu: the preloaded library makes
/dev/i2c-7 appear, so every transfer goes through qimud's own open() and ioctl() calls.

The emulator runs in lockstep (a new sample as soon as the previous one was read) unless a test
needs real time, so that what a test injects is deterministic: faults are placed by transfer
number, and qimud's counters must equal what the emulator says it injected.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from qimu import trace, wire
from qimud_util import REPLAY, REPO, need, status_lines

sys.path.insert(0, str(REPO / "tests" / "python"))
from test_wire_pty import has_open, wait_for  # noqa: E402  (the pty helpers of the stream tests)

EMU = REPO / "build" / "host" / "lib" / "libqimu_i2cemu.so"
TRACE = REPO / "tests" / "data" / "rotations-rests.csv.gz"
BUS = "7"
FAST_RATE_HZ = "200"  # the fault tests: 1 kHz / (1 + SMPLRT_DIV 4) on the MPU-6050
# qimud vs qimu-replay on the samples qimud read: the same float filter on the same floats and
# the same dt, so the difference is the Q2.30 rounding of the stream (4.7e-10) and the 7
# decimals of qimu-replay's CSV (5e-8), with margin for float dt rounding of t.
QUAT_TOL = 1e-6
# Samples qimud read vs the trace rows the emulator was fed: the part's rounding to counts
# (half an LSB) and the float32 of the driver's SI value (2^-24 relative).
FLOAT_REL = 2.0 ** -24


def emu_env(tmp_path, faults=None, time_mode="lockstep", **extra):
    env = dict(os.environ, LD_PRELOAD=need(EMU), QIMU_I2CEMU_BUS=BUS,
               QIMU_I2CEMU_TIME=time_mode, QIMU_I2CEMU_TRACE=str(TRACE),
               QIMU_I2CEMU_COUNTERS=str(tmp_path / "emu-counters.txt"))
    if faults:
        env["QIMU_I2CEMU_FAULTS"] = faults
    env.update(extra)
    return env


def emu_counters(tmp_path):
    lines = (tmp_path / "emu-counters.txt").read_text().split()
    return {k: int(v) for k, v in (line.split("=", 1) for line in lines)}


def run_qimud(daemon, tmp_path, *args, samples=300, faults=None, timeout=60, **extra):
    """qimud for SAMPLES samples against the emulator; returns (result, last status, emulator
    counters)."""
    env = emu_env(tmp_path, faults, **extra)
    r = subprocess.run([daemon, "--bus", BUS, "--samples", str(samples), "--status-interval",
                        "0.25", "-o", str(tmp_path / "out.qwire"), *map(str, args)],
                       env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr
    statuses = status_lines(r.stderr)
    assert statuses, r.stderr
    return r, statuses[-1], emu_counters(tmp_path)


def decode(path):
    dec = wire.Decoder()
    frames = dec.feed(Path(path).read_bytes())
    return frames, dec.counters


# --- faults: survived, counted, reported --------------------------------------------------

# (fault spec, qimud counter that must equal the emulator's injected count of that kind)
FAULTS = [
    ("eio@40x2/50", "i2c.eio", "eio"),
    ("nack@33/45", "i2c.nack", "nack"),
    ("timeout@30/41", "i2c.timeout", "timeout"),
    ("short@25/29", "i2c.short", "short"),
    ("again@35x2/47", "i2c.again", "again"),
]


@pytest.mark.parametrize("spec,counter,kind", FAULTS, ids=[f[2] for f in FAULTS])
def test_bus_fault_is_retried_and_counted(daemon, tmp_path, spec, counter, kind):
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ, faults=spec)
    injected = emu[f"injected_{kind}"]
    assert injected >= 5, emu  # the fault was really exercised
    assert st[counter] == injected
    # Every failed attempt was retried and the retry succeeded: no transfer failed for good,
    # and every sample arrived (lockstep: each read gets the next trace row).
    assert st["i2c.retries"] == injected
    assert st["i2c.failed"] == 0
    assert st["samples"] == 300 and emu["samples_consumed"] == 300
    others = {"i2c.eio", "i2c.nack", "i2c.timeout", "i2c.short", "i2c.again", "i2c.other"}
    assert all(st[k] == 0 for k in others - {counter})
    assert st["i2c.ok"] == emu["transfers"] - injected
    # The status frames carry the same count as bus_errors.
    frames, _ = decode(tmp_path / "out.qwire")
    last = [wire.parse(f) for f in frames if f.type == wire.TYPE_STATUS][-1]
    assert last.bus_errors == injected


def test_every_fault_kind_at_once(daemon, tmp_path):
    spec = "eio@20/50,nack@35/70,short@45/90,timeout@60/110,again@75/130"
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ, faults=spec)
    kinds = [("i2c.eio", "eio"), ("i2c.nack", "nack"), ("i2c.short", "short"),
             ("i2c.timeout", "timeout"), ("i2c.again", "again")]
    for counter, kind in kinds:
        assert emu[f"injected_{kind}"] > 0 and st[counter] == emu[f"injected_{kind}"], kind
    assert st["i2c.retries"] == sum(emu[f"injected_{kind}"] for _, kind in kinds)
    assert st["i2c.failed"] == 0 and st["samples"] == 300


@pytest.mark.parametrize("kind", ["eio", "again"])
def test_persistent_errors_fail_the_transfer_after_the_retries(daemon, tmp_path, kind):
    """Five errors in a row beat three retries: that read fails (counted), the next one
    works."""
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ, faults=f"{kind}@100x5")
    assert emu[f"injected_{kind}"] == 5 and st[f"i2c.{kind}"] == 5
    assert st["i2c.failed"] == 1 and st["i2c.retries"] == 4
    assert st["sensor.lost"] == 0 and st["samples"] == 300


def test_stuck_data_ready_is_detected_and_reported(daemon, tmp_path):
    # 400 status reads at 1/8 period each: 50 sample periods without data ready.
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ,
                           faults="drdy_low@100x400")
    # The emulator counts the status reads the fault cleared (a transfer of the window may be a
    # data read instead); lockstep: every other status read finds data ready.
    injected = emu["injected_drdy_low"]
    assert 395 <= injected <= 400
    assert st["drdy.not-ready"] == injected == emu["status_reads"] - emu["drdy_seen"]
    assert st["drdy.stuck"] == 1
    assert "data-ready status is stuck" in r.stderr and "data ready again" in r.stderr
    assert st["drdy"] == "polled" and st["samples"] == 300


def test_sensor_vanishes_and_is_reconfigured(daemon, tmp_path):
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ, faults="vanish@300x60")
    assert emu["vanish_episodes"] == 1 and emu["returns"] == 1
    # It came back asleep in its power-on state: samples flow again only because qimud
    # configured it again.
    assert st["i2c.nack"] == emu["injected_vanish"] == 60
    assert st["sensor.lost"] == 1 and st["sensor.reconfigured"] == 1 and st["sensor"] == "ok"
    assert "sensor lost at 0x68" in r.stderr and "back at 0x68: re-configured" in r.stderr
    assert st["samples"] == 300 and emu["samples_consumed"] == 300


def test_smbus_only_adapter(daemon, tmp_path):
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ, faults="eio@50/60",
                           QIMU_I2CEMU_FUNCS="smbus")
    assert "(smbus-block)" in r.stderr
    assert emu["ioctl_rdwr"] == 0 and emu["ioctl_smbus"] == emu["transfers"]
    assert st["i2c.eio"] == emu["injected_eio"] > 0 and st["i2c.failed"] == 0
    assert st["samples"] == 300 and emu["samples_consumed"] == 300


@pytest.mark.parametrize("args,at", [([], "0x68, 0x69, 0x6a, 0x6b"), (["-a", "0x69"], "0x69")],
                         ids=["every-address", "one-address"])
def test_no_sensor_is_a_one_line_error(daemon, tmp_path, args, at):
    env = emu_env(tmp_path, QIMU_I2CEMU_ADDR="0x50")
    r = subprocess.run([daemon, "--bus", BUS, *args], env=env, capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        f"qimud: error: no supported sensor at {at} on /dev/i2c-7: bus: no ACK from the device"]


@pytest.mark.parametrize("args,message", [
    (["--gyro-range", "300"], "cannot configure the mpu6050 at 0x68 on /dev/i2c-7 for 100 Hz, "
                              "300 deg/s, 16 g: sensor: rate or full scale not supported"),
    (["--sensor", "icm42688"], "no icm42688 sensor at 0x68 on /dev/i2c-7: sensor: WHO_AM_I "
                               "does not match"),
], ids=["range", "wrong-part"])
def test_unusable_sensor_is_a_one_line_error(daemon, tmp_path, args, message):
    r = subprocess.run([daemon, "--bus", BUS, *args], env=emu_env(tmp_path),
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and r.stderr.splitlines() == [f"qimud: error: {message}"]


@pytest.mark.parametrize("part,name,addr", [("mpu6050", "InvenSense MPU-6050", 0x68),
                                            ("mpu6500", "InvenSense MPU-6500", 0x68),
                                            ("icm42688", "TDK InvenSense ICM-42688-P", 0x68),
                                            ("lsm6dsox", "ST LSM6DSOX", 0x6A)])
def test_every_part_is_detected_and_streams(daemon, tmp_path, part, name, addr):
    """--sensor auto without --address: each part is found by WHO_AM_I at its address."""
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", FAST_RATE_HZ, samples=100,
                           QIMU_I2CEMU_PART=part)
    first = r.stderr.splitlines()[0]
    assert name in first and f"at 0x{addr:02x} on /dev/i2c-7" in first
    # Each address tried before the part's own fails once, after its retries (4 NACKs).
    tried_before = {0x68: 0, 0x6A: 2}[addr]
    assert st["i2c.failed"] == tried_before and st["i2c.nack"] == 4 * tried_before
    assert st["samples"] == 100 == emu["samples_consumed"]
    frames, counters = decode(tmp_path / "out.qwire")
    info = wire.parse(frames[0])
    # The part's nearest rate (LSM6DSOX: 208 Hz), within the drivers' 5 %.
    assert info.sensor == part and abs(info.sample_rate_mhz - 200_000) <= 10_000


# The LSM6DSOX at 104 Hz with the LIS3MDL at the rate its driver configures (DO = 7: 80 Hz,
# LIS3MDL datasheet, CTRL_REG1).
LSM_RATE_HZ = 104.0
LIS3MDL_RATE_HZ = 80.0


def slow_mag_source(tmp_path, n, imu_rate_hz, mag_rate_hz, name="mag-source"):
    """The first n rows of TRACE as the samples of a part at imu_rate_hz with a magnetometer at
    mag_rate_hz: a new field on the samples k at which a magnetometer reading j (at
    j / mag_rate_hz) is the newest, each the trace's latest field (held between the trace's own
    magnetometer rows). The emulated magnetometer serves the field of the rows that have one, so
    this is what the real part delivers. Returns the path and the rows with a reading."""
    src = trace.read(TRACE)
    k = np.arange(n)
    new_reading = np.floor(k * mag_rate_hz / imu_rate_hz)
    has = np.r_[True, np.diff(new_reading) > 0]
    held = np.maximum.accumulate(np.where(~np.isnan(src.mag[:n, 0]), k, 0))
    mag = np.where(has[:, None], src.mag[held], np.nan)
    tr = trace.Trace(t=k / imu_rate_hz, gyr=src.gyr[:n], acc=src.acc[:n], mag=mag,
                     quat=src.quat[:n], truth_valid=src.truth_valid[:n],
                     evaluate=src.evaluate[:n], at_rest=src.at_rest[:n],
                     meta=dict(src.meta, rate_hz=f"{imu_rate_hz:g}",
                               mag_rate_hz=f"{mag_rate_hz:g}"))
    path = tmp_path / f"{name}.csv"
    trace.write(tr, path)
    return path, has


def lis3mdl_source(tmp_path, n):
    """slow_mag_source() for the LSM6DSOX at LSM_RATE_HZ with the LIS3MDL at LIS3MDL_RATE_HZ."""
    return slow_mag_source(tmp_path, n, LSM_RATE_HZ, LIS3MDL_RATE_HZ, "lis3mdl-source")


def heading_deg(q):
    """Heading of the sensor x axis in the earth frame (ENU: from east, counterclockwise)."""
    w, x, y, z = q.T
    return np.degrees(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))


def test_9d_part_streams_the_magnetometer_and_matches_qimu_replay(daemon, tmp_path):
    """LSM6DSOX with a LIS3MDL: the magnetometer samples reach the filter (9D) and the raw
    frames; --fixed-dt quaternions equal qimu-replay --mode 9d on the samples qimud read
    (--raw-trace: the magnetometer on the rows where the driver reported a new one)."""
    raw_trace = tmp_path / "raw.csv"
    source, _ = lis3mdl_source(tmp_path, N_E2E)
    r, st, emu = run_qimud(daemon, tmp_path, "--sensor", "lsm6dsox+lis3mdl", "--rate", "104",
                           "--fixed-dt", "--raw-trace", raw_trace, samples=N_E2E,
                           QIMU_I2CEMU_PART="lsm6dsox+lis3mdl", QIMU_I2CEMU_TRACE=str(source))
    frames, counters = decode(tmp_path / "out.qwire")
    raws = [wire.parse(f) for f in frames if f.type == wire.TYPE_RAW]
    mine = trace.read(raw_trace)
    has_mag = ~np.isnan(mine.mag[:, 0])
    assert [bool(m.flags & wire.RFLAG_MAG_VALID) for m in raws] == list(has_mag)
    assert has_mag.sum() > N_E2E // 10  # the LIS3MDL runs slower than the IMU
    mag_sent = np.array([np.array(m.mag) * m.mag_scale_ut for m in raws if m.flags & 1])
    assert np.abs(mag_sent - mine.mag[has_mag]).max() < 1e-3  # 0.015 uT LSB, float rounding
    q_stream = np.array([wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION])
    _, q_replay = replay_quats(raw_trace, tmp_path, "--rate", "104", "--mode", "9d")
    _, q_6d = replay_quats(raw_trace, tmp_path, "--rate", "104", "--mode", "6d")
    diff = np.abs(q_stream - q_replay).max()
    print(f"{Path(daemon).name} 9d --fixed-dt: max |q_qimud - q_replay| = {diff:.3g}, "
          f"vs 6d {np.abs(q_stream - q_6d).max():.3g}")
    assert diff <= QUAT_TOL
    assert np.abs(q_stream - q_6d).max() > 100 * QUAT_TOL  # the heading did use the mag


def test_9d_heading_gain_spans_the_magnetometer_interval(daemon, tmp_path):
    """The LIS3MDL is slower than the LSM6DSOX: qimud gives the filter its rate (mag_rate_hz,
    from the driver), writes it into the --raw-trace header, passes each reading once (NULL
    on the samples without a new one), and so equals qimu-replay with the trace's mag_rate_hz.
    Without it (--set mag_rate_hz=0, the old behaviour) each reading gets one gyro sample's
    heading gain; that run equals qimu-replay with mag_rate_hz 0 and differs from the first."""
    source, has = lis3mdl_source(tmp_path, N_E2E)
    runs = {}
    for name, extra in [("rate", []), ("per-sample", ["--set", "mag_rate_hz=0"])]:
        raw_trace = tmp_path / f"raw-{name}.csv"
        r, _, _ = run_qimud(daemon, tmp_path, "--sensor", "lsm6dsox+lis3mdl", "--rate", "104",
                            "--fixed-dt", "--raw-trace", raw_trace, *extra, samples=N_E2E,
                            QIMU_I2CEMU_PART="lsm6dsox+lis3mdl", QIMU_I2CEMU_TRACE=str(source))
        assert ("mag_rate_hz 80" in r.stderr.splitlines()[0]) == (name == "rate")
        frames, _ = decode(tmp_path / "out.qwire")
        q = np.array([wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION])
        runs[name] = (trace.read(raw_trace), q)
    mine, q_rate = runs["rate"]
    assert mine.meta["mag_rate_hz"] == f"{LIS3MDL_RATE_HZ:g}"
    assert "mag_rate_hz" not in runs["per-sample"][0].meta
    # Each LIS3MDL reading reached the filter once, on the sample it came with (the first
    # sample came before the LIS3MDL was configured).
    got = ~np.isnan(mine.mag[:, 0])
    assert np.array_equal(got[1:], has[1:]) and len(got) == N_E2E
    print(f"magnetometer on {got.sum()} of {N_E2E} samples "
          f"({got.sum() / N_E2E * LSM_RATE_HZ:.1f} Hz)")
    _, q_replay = replay_quats(tmp_path / "raw-rate.csv", tmp_path, "--rate", "104", "--mode",
                               "9d")
    _, q_replay0 = replay_quats(tmp_path / "raw-per-sample.csv", tmp_path, "--rate", "104",
                                "--mode", "9d")
    q_old = runs["per-sample"][1]
    d_new = np.abs(q_rate - q_replay).max()
    d_old = np.abs(q_old - q_replay0).max()
    dq = np.abs(q_rate - q_old).max()
    dh = np.abs((heading_deg(q_rate) - heading_deg(q_old) + 180) % 360 - 180).max()
    print(f"{Path(daemon).name}: max |q - q_replay| {d_new:.3g} (mag_rate_hz 80), {d_old:.3g} "
          f"(0); mag_rate_hz 80 vs 0: max |dq| {dq:.3g}, max heading difference {dh:.3g} deg")
    assert d_new <= QUAT_TOL and d_old <= QUAT_TOL
    assert dq > 100 * QUAT_TOL


def test_missing_gpio_chip_is_a_one_line_error(daemon, tmp_path):
    r = subprocess.run([daemon, "--bus", BUS, "--gpio-chip", "/dev/no-such-gpiochip",
                        "--gpio-line", "17"], env=emu_env(tmp_path), capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        "qimud: error: cannot open /dev/no-such-gpiochip line 17: No such file or directory"]


def test_lost_samples_are_counted(daemon, tmp_path):
    """Real time: qimud is stopped (SIGSTOP) for 0.3 s, 30 sample periods at 100 Hz; the part
    overwrites the samples it was not read. qimud counts them from the gaps between sample
    times: each gap is rounded to whole periods, so the count may be off by one per interval
    longer than a period."""
    raw = tmp_path / "raw.csv"
    p = subprocess.Popen([daemon, "--bus", BUS, "--rate", "100", "--samples", "200",
                          "--raw-trace", str(raw), "-o", str(tmp_path / "out.qwire")],
                         env=emu_env(tmp_path, time_mode="real"), stderr=subprocess.PIPE,
                         text=True)
    time.sleep(0.6)
    p.send_signal(signal.SIGSTOP)
    time.sleep(0.3)
    p.send_signal(signal.SIGCONT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    st = status_lines(err)[-1]
    emu = emu_counters(tmp_path)
    t = trace.read(raw).t
    # Intervals between reads longer than a period may hide an overwritten sample.
    gaps = int(np.sum(np.diff(t) > 1.05 / 100))
    print(f"{Path(daemon).name}: lost {st['lost']}, overwritten by the part "
          f"{emu['samples_overwritten']}, gaps {gaps}")
    assert st["lost"] >= 25
    assert abs(st["lost"] - emu["samples_overwritten"]) <= gaps + 1
    assert st["samples"] == emu["samples_consumed"] == 200


# --- clean shutdown -----------------------------------------------------------------------

@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_signal_stops_cleanly(daemon, tmp_path, sig):
    out = tmp_path / "out.qwire"
    p = subprocess.Popen([daemon, "--bus", BUS, "--rate", "100", "--status-interval", "0.2",
                          "-o", str(out)], env=emu_env(tmp_path, time_mode="real"),
                         stderr=subprocess.PIPE, text=True)
    lines = []
    deadline = time.monotonic() + 20
    while len(status_lines("".join(lines))) < 2 and time.monotonic() < deadline:
        lines.append(p.stderr.readline())
    p.send_signal(sig)
    _, rest = p.communicate(timeout=10)
    assert p.returncode == 0
    name = "SIGTERM" if sig == signal.SIGTERM else "SIGINT"
    stderr = "".join(lines) + rest
    assert f"stopped by {name} after" in stderr
    st = status_lines(stderr)[-1]
    frames, counters = decode(out)
    assert counters.crc_errors == 0 and counters.framing_errors == 0 and counters.lost == 0
    types = [f.type for f in frames]
    assert types[0] == wire.TYPE_DEVICE_INFO and types[-1] == wire.TYPE_STATUS
    assert types.count(wire.TYPE_ORIENTATION) == st["samples"] > 0
    emu = emu_counters(tmp_path)
    assert emu["opens"] == emu["closes"] == 1


# --- end to end: the daemon vs qimu-replay on the same samples -----------------------------

def replay_quats(raw_trace, tmp_path, *args):
    out = tmp_path / "replay.csv"
    subprocess.run([need(REPLAY), *args, str(raw_trace), "-o", str(out)], check=True,
                   timeout=60)
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1:5]


N_E2E = 600


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_stream_over_a_pty_matches_qimu_replay(daemon, tmp_path, filt):
    """qimud -> pty -> `qimu record` (the Python decoder) vs qimu-replay on the samples qimud
    read (--raw-trace), and those samples vs the trace the emulator was fed."""
    link = tmp_path / "ttyQIMUD"
    raw_trace = tmp_path / "raw.csv"
    rec = tmp_path / "rec.csv.gz"
    p = subprocess.Popen([daemon, "--bus", BUS, "--rate", "100", "--samples", str(N_E2E),
                          "--filter", filt, "--raw-trace", str(raw_trace), "-o", f"pty:{link}",
                          "--wait-stdin", "--status-interval", "0.5"],
                         env=emu_env(tmp_path), stdin=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for(lambda: link.is_symlink(), 20, "the pty link")
    slave = os.readlink(link)
    recorder = subprocess.Popen([sys.executable, "-m", "qimu", "record", str(link), "-o",
                                 str(rec), "--no-reopen", "-q"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    wait_for(lambda: has_open(recorder.pid, slave), 20, "qimu record to open the pty")
    p.stdin.write(b"go\n")
    p.stdin.flush()
    _, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    out, rec_err = recorder.communicate(timeout=30)
    assert recorder.returncode == 0, rec_err
    assert "lost 0, crc errors 0" in out

    # What crossed the pty: every sample, each with the orientation qimud computed.
    got = trace.read(rec)
    assert len(got) == N_E2E
    # The samples qimud read are the trace rows, in order, each rounded to the part's counts.
    src = trace.read(TRACE)
    mine = trace.read(raw_trace)
    assert len(mine) == N_E2E
    gyro_lsb = 2000 * np.pi / 180 / 32768
    accel_lsb = 16 * 9.80665 / 32768
    for got_v, want, lsb in [(mine.gyr, src.gyr[:N_E2E], gyro_lsb),
                             (mine.acc, src.acc[:N_E2E], accel_lsb)]:
        assert np.all(np.abs(got_v - want) <= 0.5 * lsb + 2 * FLOAT_REL * np.abs(want))
    # The raw frames hold the same counts.
    assert np.max(np.abs(got.gyr - mine.gyr)) < 1e-6 * gyro_lsb * 32768
    # The orientation: qimu-replay on the identical samples and times.
    t, q_replay = replay_quats(raw_trace, tmp_path, "--filter", filt)
    q_stream = got.quat
    assert np.allclose(t, mine.t, atol=1e-6)
    # q and -q are the same rotation; the filter keeps w >= 0 but compare sign-free anyway.
    diff = np.minimum(np.abs(q_stream - q_replay).max(axis=1),
                      np.abs(q_stream + q_replay).max(axis=1))
    print(f"{Path(daemon).name} {filt}: max |q_qimud - q_replay| = {diff.max():.3g} "
          f"over {N_E2E} samples")
    assert diff.max() <= QUAT_TOL
    # And it moved: the first 6 s of rotations-rests turn the sensor well away from its start.
    assert np.degrees(2 * np.arccos(min(1.0, abs(q_stream[0] @ q_stream[-1])))) > 10


@pytest.mark.parametrize("filt", ["f32", "q30"])
def test_fixed_dt_matches_qimu_replay_on_what_the_part_served(daemon, tmp_path, filt):
    """With --fixed-dt the daemon's filter steps by the part's rate, like qimu-replay --rate on
    the trace: qimu-replay on the samples the emulated part served (QIMU_I2CEMU_SERVED: the
    trace rows, each as the part's counts times the scale) gives the quaternions qimud
    streamed. This holds whatever qimud's own clock did."""
    served = tmp_path / "served.csv"
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", "100", "--fixed-dt", "--filter", filt,
                           samples=N_E2E, QIMU_I2CEMU_SERVED=str(served))
    frames, counters = decode(tmp_path / "out.qwire")
    assert counters.crc_errors == 0 and counters.lost == 0
    q_stream = np.array([wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION])
    assert len(q_stream) == N_E2E == emu["samples_consumed"]
    # The MPU-6050 has no magnetometer, so qimud (9D by default) runs 6D; the served trace keeps
    # the source trace's magnetometer columns, which qimu-replay must not use.
    _, q_replay = replay_quats(served, tmp_path, "--rate", "100", "--filter", filt, "--mode",
                               "6d")
    assert len(q_replay) == N_E2E
    diff = np.abs(q_stream - q_replay).max()
    print(f"{Path(daemon).name} {filt} --fixed-dt: max |q_qimud - q_replay(served)| = "
          f"{diff:.3g}")
    assert diff <= QUAT_TOL


def test_the_filter_starts_at_the_rate_the_part_runs_at(daemon, tmp_path):
    """--rate 105 runs the MPU-6050 at 1 kHz / (1 + 9) = 100 Hz (within its 5 %): the filter is
    started once the part is configured, so with --fixed-dt it steps by 1/100 s, not by the
    1/105 s asked for, and the raw trace, the device info frame and the start line say 100."""
    served = tmp_path / "served.csv"
    raw_trace = tmp_path / "raw.csv"
    r, st, emu = run_qimud(daemon, tmp_path, "--rate", "105", "--fixed-dt", "--raw-trace",
                           raw_trace, samples=N_E2E, QIMU_I2CEMU_SERVED=str(served))
    assert "MPU-6050" in r.stderr and ", 100 Hz, gyro 2000 deg/s, accel 16 g," in r.stderr
    assert trace.read(raw_trace).meta["rate_hz"] == "100"
    frames, _ = decode(tmp_path / "out.qwire")
    info = wire.parse(frames[0])
    assert frames[0].type == wire.TYPE_DEVICE_INFO and info.sample_rate_mhz == 100000
    q_stream = np.array([wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION])
    assert len(q_stream) == N_E2E
    diffs = {}
    for rate in ("100", "105"):
        _, q_replay = replay_quats(served, tmp_path, "--rate", rate, "--mode", "6d")
        diffs[rate] = np.abs(q_stream - q_replay).max()
    assert diffs["100"] <= QUAT_TOL
    assert diffs["105"] > 1000 * QUAT_TOL  # the two rates are told apart
