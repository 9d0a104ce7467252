# SPDX-License-Identifier: MIT
"""`qimu capture` in a subprocess against the emulated /dev/i2c-N (libqimu_i2cemu.so preloaded:
real smbus2, real open/ioctl), fed from the committed traces: the samples captured are the
trace's within the quantization of the configured full scale, injected faults are retried and
counted as injected, a lost sensor gives exit status 1 with the samples so far, and the capture
replays through qimu-replay and qimu eval."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from qimu import trace
from wire_model import REPO

PRELOAD = REPO / "build" / "host" / "lib" / "libqimu_i2cemu.so"
REPLAY = REPO / "build" / "host" / "bin" / "qimu-replay"
DATA = REPO / "tests" / "data"
G = 9.80665
PRINT_TOL = 0.5e-6   # the writer's 6 decimals (rad/s, m/s^2, s)
ALIGN_LSB = 0.5      # a captured value is the source value to the nearest LSB
# qimu eval (imufusion, which integrates over each row's dt) on a capture vs on the same source
# rows: the values are the same, the times differ by the polling delay (median 0.1 ms, 99th
# percentile 0.9 ms measured on a loaded machine). A time off by 1 ms at the trace's peak rate
# of 5.2 rad/s turns the estimate by 0.3 deg, and such errors do not add up (each row's error
# cancels in the next dt): 0.5 deg.
EVAL_AGREE_DEG = 0.5


def need(path, make_target):
    if not path.exists():
        pytest.skip(f"{path.relative_to(REPO)} is not built: run `make {make_target}`")
    return path


def capture(tmp_path, args, part="mpu6050", addr="0x68", source="fast-rotations",
            time_mode="lockstep", faults=None, funcs="i2c", end="hold", timeout=120):
    """Runs qimu capture under the preload. Returns (process, emulator counters, out path);
    tmp_path / "served.csv" is what the emulated part reported (QIMU_I2CEMU_SERVED)."""
    need(PRELOAD, "i2cemu")
    out = tmp_path / "capture.csv.gz"
    counters = tmp_path / "emu-counters.txt"
    env = dict(os.environ, LD_PRELOAD=str(PRELOAD), QIMU_I2CEMU_BUS="1",
               QIMU_I2CEMU_PART=part, QIMU_I2CEMU_ADDR=addr,
               QIMU_I2CEMU_TRACE=str(source if os.path.isabs(str(source))
                                     else DATA / f"{source}.csv.gz"),
               QIMU_I2CEMU_TIME=time_mode, QIMU_I2CEMU_FUNCS=funcs, QIMU_I2CEMU_END=end,
               QIMU_I2CEMU_COUNTERS=str(counters), QIMU_I2CEMU_SERVED=str(tmp_path / "served.csv"))
    if faults:
        env["QIMU_I2CEMU_FAULTS"] = faults
    r = subprocess.run([sys.executable, "-m", "qimu", "capture", "-o", str(out), *args],
                       env=env, capture_output=True, text=True, timeout=timeout)
    emu = {}
    if counters.exists():
        for line in counters.read_text().splitlines():
            k, _, v = line.partition("=")
            emu[k] = int(v)
    return r, emu, out


def summary(r):
    """The summary line's counters: 'samples 10, gaps 0, i2c errors io 2, timeout 1, ...'."""
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("samples "))
    out = {}
    for item in line.replace("i2c errors ", "").split(", "):
        *name, value = item.split(" ")
        if value.isdigit():
            out[" ".join(name)] = int(value)
    return out


def same_values(tr, served):
    """The capture holds exactly the values the part reported (the same scale factors)."""
    assert len(tr) == len(served)
    assert np.array_equal(tr.gyr, served.gyr) and np.array_equal(tr.acc, served.acc)


def lsb(tr):
    """Gyro and accel LSB of a capture [rad/s], [m/s^2], from its header."""
    return float(tr.meta["gyr_lsb_rad_s"]), float(tr.meta["acc_lsb_m_s2"])


def expected(src, tr, part):
    """The source values as the part reports them: saturated at the part's limits."""
    lg, la = lsb(tr)
    low = -32767 if part == "icm42688" else -32768  # the ICM keeps -32768 for invalid data
    return (np.clip(src.gyr, low * lg, 32767 * lg), np.clip(src.acc, low * la, 32767 * la))


def align(src, tr, part):
    """Index of the source row of each captured row: rows come in order, some may be missing
    (overwritten before being read, or lost in a reset). Every captured value must be within
    half an LSB of its source row's."""
    lg, la = lsb(tr)
    eg, ea = expected(src, tr, part)
    tol_g, tol_a = ALIGN_LSB * lg + PRINT_TOL, ALIGN_LSB * la + PRINT_TOL
    idx = np.empty(len(tr), int)
    j = 0
    for i in range(len(tr)):
        while j < len(src) and not (np.all(np.abs(eg[j] - tr.gyr[i]) <= tol_g) and
                                    np.all(np.abs(ea[j] - tr.acc[i]) <= tol_a)):
            j += 1
        assert j < len(src), f"captured row {i} matches no later source row"
        idx[i] = j
        j += 1
    return idx


# --- Values: every part, several full scales, both adapter kinds ---------------------------------
CASES = [
    # part, address, --sensor, rate, gyro range, accel range, adapter
    ("mpu6050", "0x68", "auto", 500, 2000, 16, "i2c"),
    ("mpu6500", "0x69", "mpu6500", 200, 250, 2, "i2c"),      # the gyro saturates
    ("icm42688", "0x68", "icm42688p", 1000, 1000, 4, "smbus"),
    ("icm42688", "0x69", "auto", 100, 15.625, 16, "i2c"),    # saturates at +-32767 LSB
    ("lsm6dsox", "0x6b", "auto", 104, 125, 8, "i2c"),        # saturates
    ("lsm6dsox", "0x6a", "lsm6dsox", 416, 1000, 2, "smbus"),
]
N_SAMPLES = 1500


@pytest.mark.parametrize("part,addr,sensor,rate,gyro,accel,funcs", CASES,
                         ids=[f"{c[0]}-{c[4]:g}dps-{c[5]}g-{c[6]}" for c in CASES])
def test_samples_match_the_source_within_half_an_lsb(tmp_path, part, addr, sensor, rate, gyro,
                                                     accel, funcs):
    r, emu, out = capture(tmp_path, ["--sensor", sensor, "--rate", str(rate), "--gyro-range",
                                     str(gyro), "--accel-range", str(accel), "--samples",
                                     str(N_SAMPLES), "-q"],
                          part=part, addr=addr, funcs=funcs)
    assert r.returncode == 0, r.stderr
    tr = trace.read(out)
    src = trace.read(DATA / "fast-rotations.csv.gz")
    assert len(tr) == N_SAMPLES == emu["samples_consumed"]
    same_values(tr, trace.read(tmp_path / "served.csv"))
    # Lockstep: each sample read is the next row of the source, none lost.
    eg, ea = expected(src, tr, part)
    lg, la = lsb(tr)
    assert np.abs(tr.gyr - eg[:N_SAMPLES]).max() <= ALIGN_LSB * lg + PRINT_TOL
    assert np.abs(tr.acc - ea[:N_SAMPLES]).max() <= ALIGN_LSB * la + PRINT_TOL
    saturated = np.abs(src.gyr[:N_SAMPLES]).max() > 32767 * lg
    assert saturated == (gyro < 500)   # the source turns at up to 499 deg/s in these rows
    # The header names the part, ranges and rate; the numeric keys agree with it.
    assert tr.meta["source"] == "recorded"
    assert f"gyro +-{gyro:g} deg/s" in tr.meta["capture"]
    assert f"accel +-{accel:g} g" in tr.meta["capture"]
    assert f"{rate:g} Hz" in tr.meta["capture"] and tr.meta["rate_hz"] == f"{rate:g}"
    assert float(tr.meta["gyr_range_rad_s"]) == pytest.approx(gyro * np.pi / 180, abs=1e-6)
    assert float(tr.meta["acc_range_m_s2"]) == pytest.approx(accel * G, abs=1e-6)
    assert f"at {addr} on /dev/i2c-1" in tr.meta["capture"]
    assert summary(r)["samples"] == N_SAMPLES and "i2c errors none" in r.stdout


def test_magnetometer_beside_the_lsm6dsox(tmp_path):
    r, emu, out = capture(tmp_path, ["--sensor", "lsm6dsox+lis3mdl", "--rate", "416",
                                     "--samples", str(N_SAMPLES), "-q"],
                          part="lsm6dsox+lis3mdl", addr="0x6a")
    assert r.returncode == 0, r.stderr
    tr = trace.read(out)
    served = trace.read(tmp_path / "served.csv")
    same_values(tr, served)
    # A field on the rows where the source has one, to half an LSB (6842 LSB/gauss) and the
    # 4 decimals of the format.
    has = ~np.isnan(tr.mag[:, 0])
    assert np.array_equal(has, ~np.isnan(served.mag[:, 0])) and has.sum() > 100
    half = 0.5 * float(tr.meta["mag_lsb_ut"]) + 1e-4
    assert np.abs(tr.mag[has] - served.mag[has]).max() <= half
    assert tr.meta["mag_rate_hz"] == "80" and tr.meta["mag_range_ut"] == "400"
    assert tr.meta["magnetometer"] == "LIS3MDL at 0x1c, +-400 uT, 80 Hz"
    need(REPLAY, "lib")
    rep = subprocess.run([str(REPLAY), "--mode", "9d", str(out)], capture_output=True, text=True,
                         timeout=60)
    assert rep.returncode == 0, rep.stderr
    assert sum(1 for ln in rep.stdout.splitlines() if ln[:1].isdigit()) == len(tr)


# --- Faults ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("funcs", ["i2c", "smbus"])
def test_faults_are_retried_and_counted_as_injected(tmp_path, funcs):
    faults = "eio@100x2,timeout@300,nack@500,short@701/400,eio@1200/700,vanish@1500x5"
    r, emu, out = capture(tmp_path, ["--sensor", "icm42688", "--rate", "500", "--samples",
                                     "2000", "-q"],
                          part="icm42688", faults=faults, funcs=funcs)
    assert r.returncode == 0, r.stderr
    s = summary(r)
    assert emu["injected_eio"] >= 4 and emu["injected_short"] >= 2 and emu["injected_vanish"] == 5
    assert s["io"] == emu["injected_eio"]
    assert s["timeout"] == emu["injected_timeout"] == 1
    assert s["short"] == emu["injected_short"]
    assert s["nack"] == emu["injected_nack"] + emu["injected_vanish"]
    # Every failed or cut-short transfer was repeated once.
    assert s["retries"] == emu["failed"] + emu["shorted"] == sum(
        s.get(k, 0) for k in ("io", "timeout", "short", "nack"))
    # The device came back in its power-on state once: probed again and configured again.
    assert emu["returns"] == 1 and s["reconfigured"] == 1 and s["reprobed"] >= 1
    tr = trace.read(out)
    assert len(tr) == 2000 == emu["samples_consumed"]
    same_values(tr, trace.read(tmp_path / "served.csv"))
    idx = align(trace.read(DATA / "fast-rotations.csv.gz"), tr, "icm42688")
    # Only the sample pending when the part was reset is missing.
    assert np.sum(np.diff(idx) - 1) == emu["samples_produced"] - emu["samples_consumed"] <= 1
    assert "io " in tr.meta["i2c_errors"] and "reconfigured 1" in tr.meta["i2c_errors"]


def test_stuck_data_ready_loses_the_sensor_and_keeps_the_samples(tmp_path):
    r, emu, out = capture(tmp_path, ["--rate", "200", "--lost-after", "0.5", "-q"],
                          faults="drdy_low@800x1000000")
    assert r.returncode == 1
    assert "sensor lost: no new sample" in r.stderr and "data ready stopped" in r.stderr
    tr = trace.read(out)
    # Up to transfer 800 every sample took a status read and a data read (configuration
    # and probe first): about 390 samples, and every one of them is the source's.
    assert 350 <= len(tr) == emu["samples_consumed"] < 400
    idx = align(trace.read(DATA / "fast-rotations.csv.gz"), tr, "mpu6050")
    assert np.array_equal(idx, np.arange(len(tr)))
    assert summary(r)["reprobed"] >= 1   # silent: checked before giving up


def test_device_gone_at_the_end_of_the_trace_is_a_lost_sensor(tmp_path):
    src = trace.read(DATA / "pitch-90.csv.gz")
    keep = slice(0, 300)
    short = trace.Trace(t=src.t[keep], gyr=src.gyr[keep], acc=src.acc[keep], mag=src.mag[keep],
                        quat=src.quat[keep], truth_valid=src.truth_valid[keep],
                        evaluate=src.evaluate[keep], at_rest=src.at_rest[keep], meta=src.meta)
    path = tmp_path / "short.csv"
    trace.write(short, path)
    r, emu, out = capture(tmp_path, ["--sensor", "mpu6500", "--lost-after", "0.3", "-q",
                                     "--earth-frame", "NED"],
                          part="mpu6500", source=str(path), end="nack")
    assert r.returncode == 1
    assert "sensor lost: no good transfer" in r.stderr
    tr = trace.read(out)
    assert len(tr) == 300 and tr.meta["earth_frame"] == "NED"
    assert np.array_equal(align(short, tr, "mpu6500"), np.arange(300))


def test_no_device_at_the_address_is_a_one_line_error(tmp_path):
    r, _, out = capture(tmp_path, ["--address", "0x69", "-q"], addr="0x68")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["qimu capture: error: no device answers on /dev/i2c-1 "
                                             "at 0x69"]
    assert not out.exists()


@pytest.mark.parametrize("args,words", [
    (["--sensor", "icm42688"], "is an MPU-6050 (WHO_AM_I 0x68), not ICM-42688-P"),
    (["--gyro-range", "125"], "MPU-6050 has no gyro range of 125 deg/s"),
    (["--rate", "300"], "the nearest to 300 Hz is 333.333 Hz"),
    (["--bus", "0"], "/dev/i2c-0 does not exist"),
])
def test_wrong_part_or_setting_is_a_one_line_error(tmp_path, args, words):
    r, _, out = capture(tmp_path, [*args, "-q"])
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], r.stderr
    assert not out.exists()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_finishes_the_file(tmp_path, sig):
    need(PRELOAD, "i2cemu")
    out = tmp_path / "c.csv"
    counters = tmp_path / "emu-counters.txt"
    env = dict(os.environ, LD_PRELOAD=str(PRELOAD), QIMU_I2CEMU_PART="mpu6050",
               QIMU_I2CEMU_TRACE=str(DATA / "slow-rotations.csv.gz"), QIMU_I2CEMU_TIME="real",
               QIMU_I2CEMU_COUNTERS=str(counters))
    p = subprocess.Popen([sys.executable, "-m", "qimu", "capture", "-o", str(out), "--rate",
                          "100"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    first = p.stderr.readline()   # the part is configured, samples come
    assert first.startswith("capturing: MPU-6050 at 0x68 on /dev/i2c-1"), first
    time.sleep(0.5)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=30)
    assert p.returncode == 0, stderr
    assert "wrote" in stdout and "sensor lost" not in stderr
    assert not list(tmp_path.glob(".*part*"))   # written beside and renamed over
    tr = trace.read(out)
    assert len(tr) >= 1
    emu = dict(line.split("=") for line in counters.read_text().split())
    assert len(tr) == int(emu["samples_consumed"])
    align(trace.read(DATA / "slow-rotations.csv.gz"), tr, "mpu6050")


# --- Real time: timestamps, replay, eval ----------------------------------------------------------
def test_real_time_capture_replays_and_evaluates_like_its_source(tmp_path):
    """The emulator produces one high-rate.csv.gz row per millisecond; capture timestamps them
    as they come. Rows overwritten before capture read them are missing. The capture replays
    through qimu-replay, and with the truth of the rows it read put beside them (a recording
    has none), qimu eval finds the same error as on those source rows with their own times."""
    src = trace.read(DATA / "high-rate.csv.gz")
    r, emu, out = capture(tmp_path, ["--sensor", "icm42688", "--rate", "1000", "--duration",
                                     "6", "-q"], part="icm42688", source="high-rate",
                          time_mode="real")
    assert r.returncode == 0, r.stderr
    tr = trace.read(out)
    served = trace.read(tmp_path / "served.csv")   # the source rows read, with their own t
    # Each sample the part delivered is one row (a sample read twice is one), with its values.
    same_values(tr, served)
    assert len(tr) == emu["samples_consumed"]
    idx = np.searchsorted(src.t, served.t)
    assert np.array_equal(src.t[idx], served.t)
    missing = int(np.sum(np.diff(idx) - 1))
    assert missing <= emu["samples_overwritten"]
    # Timestamps: the source's time between the captured rows, each row in its own period.
    dt_err = np.diff(tr.t) - np.diff(served.t)
    print(f"captured {len(tr)} of {idx[-1] - idx[0] + 1} rows, missing {missing}, "
          f"gaps counted {summary(r)['gaps']}, read twice {summary(r).get('read twice', 0)}, "
          f"|dt error| median {np.median(np.abs(dt_err)):.2e} s, 99th percentile "
          f"{np.percentile(np.abs(dt_err), 99):.2e} s")
    assert np.median(np.abs(dt_err)) < 0.5e-3       # half the period
    # Replay: one output row per captured row, a unit quaternion on each.
    need(REPLAY, "lib")
    est = tmp_path / "est.csv"
    rep = subprocess.run([str(REPLAY), "--mode", "6d", str(out), "-o", str(est)],
                         capture_output=True, text=True, timeout=60)
    assert rep.returncode == 0, rep.stderr
    q = trace.read(est).estimate.quat
    assert len(q) == len(tr)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
    # Eval: the capture with the truth of its source rows, against those rows themselves.
    with_truth = trace.Trace(t=tr.t, gyr=tr.gyr, acc=tr.acc, mag=tr.mag, quat=served.quat,
                             truth_valid=served.truth_valid, evaluate=served.evaluate,
                             at_rest=served.at_rest, meta=tr.meta)
    same_rows = trace.Trace(t=served.t, gyr=served.gyr, acc=served.acc,
                            mag=np.full((len(tr), 3), np.nan), quat=served.quat,
                            truth_valid=served.truth_valid, evaluate=served.evaluate,
                            at_rest=served.at_rest, meta=served.meta)
    results = {}
    for name, t in (("capture", with_truth), ("source", same_rows)):
        path = tmp_path / f"{name}.csv.gz"
        trace.write(t, path)
        js = tmp_path / f"{name}.json"
        e = subprocess.run([sys.executable, "-m", "qimu", "eval", "-e", "fusion", "--mode", "6d",
                            "-q", "--json", str(js), str(path)], capture_output=True, text=True,
                           timeout=300)
        assert e.returncode == 0, e.stderr
        results[name] = json.loads(js.read_text())["runs"][0]
    cap, ref = results["capture"], results["source"]
    print(f"eval fusion 6d: capture {cap['total_deg']:.4f} deg, source rows {ref['total_deg']:.4f} "
          f"deg, inclination {cap['inclination_deg']:.4f} / {ref['inclination_deg']:.4f} deg")
    assert cap["n_eval"] == ref["n_eval"] == int(np.sum(served.evaluate)) > 0
    for key in ("total_deg", "inclination_deg"):
        assert abs(cap[key] - ref[key]) <= EVAL_AGREE_DEG, key
