# SPDX-License-Identifier: MIT
"""`qimu demo`: the whole chain on a recorded trace, with nothing but this machine.

--source daemon (the default): the Linux daemon qimud reads an emulated MPU-6050 on /dev/i2c-N
(the LD_PRELOAD i2c-dev emulator, its registers fed from the trace's rows, each rounded to the
part's counts), runs the filter and streams the estimate as wire frames into a new
pseudo-terminal. The MPU-6050 runs at exactly the trace's 100 Hz, so with --fixed-dt every
sample steps the filter by the trace's own period; the emulator serves one row per sample in
lockstep with qimud's own pacing at the data rate (real time). It has no magnetometer: the
filter is 6D, heading is not observable, and the honest comparison is the tilt.

--source replay: qimu-replay runs the filter over the trace itself and streams the estimate,
paced like a device (--pace).

Either way this command reads the pty as a serial port, decodes and records the stream as
`qimu record` does, plots it as `qimu plot` does, and compares the orientation that crossed the
wire with the trace's truth.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from qimu import plot, stream, stream_record, trace, wire
from qimu.errors import CliError, run_command
from qimu.hints import Array, SubParsers
from qimu.outputs import check_output_folder

DEFAULT_TRACE = "tests/data/rotations-rests.csv.gz"
DEFAULT_REPLAY = "build/host/bin/qimu-replay"
DEFAULT_QIMUD = "build/host/bin/qimud"
DEFAULT_EMU = "build/host/lib/libqimu_i2cemu.so"
EMU_BUS = "7"  # the emulated /dev/i2c-7: a number no real adapter is likely to have here
# The MPU-6050's full scales (register map RM-MPU-6000A, GYRO_CONFIG / ACCEL_CONFIG).
MPU6050_GYRO_DPS = (250, 500, 1000, 2000)
MPU6050_ACCEL_G = (2, 4, 8, 16)
RANGE_MARGIN = 1.5  # the smallest full scale that holds 1.5 x the trace's peak
STANDARD_G = 9.80665


def add_parser(subparsers: SubParsers) -> None:
    p = subparsers.add_parser(
        "demo", help="run a trace through qimud on an emulated IMU over a pty and check what "
                     "arrives",
        description="Feed a recorded trace to an emulated MPU-6050 on /dev/i2c-N (the i2c-dev "
                    "preload emulator), read it with the daemon qimud, stream the estimate as "
                    "wire frames over a real pseudo-terminal, record and plot what arrives, and "
                    "compare it with the trace's truth (6D: the tilt). --source replay runs "
                    "qimu-replay on the trace instead (any rate, 6D or 9D, paced).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu demo --samples 3000\n"
               "  qimu demo tests/data/vehicle.csv.gz --source replay --pace 20 --out build/demo")
    p.add_argument("trace", nargs="?", default=DEFAULT_TRACE, metavar="TRACE",
                   help="trace to run (default: %(default)s)")
    group = p.add_argument_group("demo")
    group.add_argument("--source", choices=["daemon", "replay"], default="daemon",
                       help="daemon: qimud on the emulated MPU-6050; replay: qimu-replay on the "
                            "trace (default: %(default)s)")
    group.add_argument("--out", default="build/demo", metavar="DIR",
                       help="where the recording and the plot go; made if its parent exists "
                            "(default: %(default)s)")
    group = p.add_argument_group("daemon source")
    group.add_argument("--qimud", default=DEFAULT_QIMUD, metavar="PATH",
                       help="the qimud program (default: %(default)s)")
    group.add_argument("--emulator", default=DEFAULT_EMU, metavar="PATH",
                       help="the i2c-dev emulator library (default: %(default)s)")
    group.add_argument("--samples", type=int, default=0, metavar="N",
                       help="stop after the first N rows; 0: the whole trace, in real time "
                            "(default: %(default)s)")
    group = p.add_argument_group("replay source")
    group.add_argument("--replay", default=DEFAULT_REPLAY, metavar="PATH",
                       help="the qimu-replay program (default: %(default)s)")
    group.add_argument("--pace", type=float, default=10.0,
                       help="times real time; 0: as fast as possible (default: %(default)s)")
    group.add_argument("--mode", choices=["6d", "9d"], default="9d",
                       help="filter mode (default: %(default)s)")
    p.set_defaults(func=run)


def total_error_deg(q_est: Array, q_ref: Array) -> Array:
    """Angle of q_est * conj(q_ref) [deg], per row (both w x y z, normalized here)."""
    a = q_est / np.linalg.norm(q_est, axis=1, keepdims=True)
    b = q_ref / np.linalg.norm(q_ref, axis=1, keepdims=True)
    w = np.abs(np.sum(a * b, axis=1))  # the scalar part of a * conj(b)
    return np.degrees(2 * np.arccos(np.clip(w, 0.0, 1.0)))


def tilt_error_deg(q_est: Array, q_ref: Array) -> Array:
    """Angle between the earth's up axis seen in the sensor frame by q_est and by q_ref [deg],
    per row (w x y z, sensor -> earth): the error a 6D filter can be held to."""
    def up_in_sensor(q: Array) -> Array:
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        w, x, y, z = q.T
        # The third row of the rotation matrix R(q) (sensor -> earth) is earth z in the sensor
        # frame (Kuipers, Quaternions and Rotation Sequences, eq. 5.11).
        return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1)
    c = np.sum(up_in_sensor(q_est) * up_in_sensor(q_ref), axis=1)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _missing(path, default, make, option):
    """The message for a program or library that is not there: how to build it and, for the
    default path (relative to the repository), where to run."""
    if str(path) == default:
        return (f"{path} not found in {os.getcwd()}: run qimu demo in the top folder of the "
                f"qimu repository after {make}, or pass {option} PATH")
    return f"{path} not found: build it with {make} (or pass {option})"


def _full_scale(peak, choices):
    for fs in choices:
        if fs >= RANGE_MARGIN * peak:
            return fs
    return choices[-1]


def run(args: argparse.Namespace) -> int:
    try:
        truth = trace.read(args.trace)
    except trace.TraceError as e:
        raise CliError(str(e)) from None
    except OSError as e:
        if args.trace == DEFAULT_TRACE and not os.path.exists(args.trace):
            raise CliError(f"the default trace {DEFAULT_TRACE} is not in {os.getcwd()}: run "
                           "qimu demo in the top folder of the qimu repository, or give a "
                           "TRACE") from None
        raise CliError(f"cannot read {args.trace}: {e.strerror or e}") from None
    if args.source == "replay":
        prog = Path(args.replay)
        if not os.access(prog, os.X_OK):
            raise CliError(_missing(prog, DEFAULT_REPLAY, "`make`", "--replay"))
        if not 0 <= args.pace <= 1000:
            raise CliError(f"--pace must be between 0 and 1000, not {args.pace:g}")
    else:
        prog = Path(args.qimud)
        if not os.access(prog, os.X_OK):
            raise CliError(_missing(prog, DEFAULT_QIMUD, "`make qimud`", "--qimud"))
        if not os.path.isfile(args.emulator):
            raise CliError(_missing(args.emulator, DEFAULT_EMU, "`make i2cemu`", "--emulator"))
        if not 0 <= args.samples:
            raise CliError(f"--samples must be 0 or more, not {args.samples}")
        rate = float(truth.meta.get("rate_hz", "nan"))
        if rate != 100:
            raise CliError(f"the daemon source runs the MPU-6050 at 100 Hz: {args.trace} is "
                           f"at {truth.meta.get('rate_hz')} Hz (use --source replay)")
    check_output_folder(args.out, "--out")
    out = Path(args.out)
    try:
        out.mkdir(exist_ok=True)
    except OSError as e:
        raise CliError(f"cannot make --out {out}: {e.strerror or e}") from None

    with tempfile.TemporaryDirectory() as tmp:
        link = os.path.join(tmp, "ttyQIMU")
        if args.source == "replay":
            cmd = [str(prog), "--stream", f"pty:{link}", "--pace", f"{args.pace:g}", "--mode",
                   args.mode, "--wait-stdin", args.trace]
            env = None
            how = f"qimu-replay --stream pty -> decoder, {args.pace:g}x real time"
        else:
            n = len(truth) if args.samples == 0 else min(args.samples, len(truth))
            gyro_range_dps = _full_scale(np.degrees(np.nanmax(np.abs(truth.gyr[:n]))),
                                  MPU6050_GYRO_DPS)
            accel_range_g = _full_scale(np.nanmax(np.abs(truth.acc[:n])) / STANDARD_G,
                                   MPU6050_ACCEL_G)
            served = os.path.join(tmp, "served.csv")
            # Lockstep: the emulated part has the next row ready as soon as the previous one
            # was read, and qimud polls it at its data rate, so the run takes the trace's
            # duration and no row is skipped or repeated whatever the scheduler does.
            env = dict(os.environ, LD_PRELOAD=str(Path(args.emulator).resolve()),
                       QIMU_I2CEMU_BUS=EMU_BUS, QIMU_I2CEMU_PART="mpu6050",
                       QIMU_I2CEMU_TIME="lockstep", QIMU_I2CEMU_TRACE=args.trace,
                       QIMU_I2CEMU_SERVED=served,
                       QIMU_I2CEMU_COUNTERS=os.path.join(tmp, "emu-counters.txt"))
            cmd = [str(prog), "--bus", EMU_BUS, "--sensor", "mpu6050", "--rate", "100",
                   "--gyro-range", str(gyro_range_dps), "--accel-range", str(accel_range_g),
                   "--fixed-dt", "--samples", str(n), "--status-interval", "10",
                   "-o", f"pty:{link}", "--wait-stdin"]
            how = (f"emulated MPU-6050 ({gyro_range_dps} deg/s, {accel_range_g} g) on "
                   f"/dev/i2c-{EMU_BUS} -> qimud -> pty -> decoder, {n} samples in real time")
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                env=env)
        try:
            return _receive(args, proc, link, truth, out, how,
                            served if args.source == "daemon" else None)
        finally:
            if proc.poll() is None:
                proc.kill()
            proc.wait()


def _receive(args, proc, link, truth, out, how, served):
    name = Path(args.qimud if served else args.replay).name
    deadline = time.monotonic() + 10
    while not os.path.exists(link):
        if proc.poll() is not None or time.monotonic() > deadline:
            raise CliError(f"{name} did not start: {_last_line(proc.stderr.read())}")
        time.sleep(0.02)
    settings = {"baudrate": 921600, "bytesize": 8, "parity": "N", "stopbits": 1,
                "rtscts": False, "xonxoff": False}
    capture = open(out / "stream.qwire", "wb")  # the bytes as received: flags and status too
    reader = stream.Reader(link, settings, reopen=False, tap=capture.write)
    rec = stream_record.StreamRecorder()
    print(f"qimu demo: {args.trace} ({len(truth)} samples at {truth.meta.get('rate_hz')} Hz) "
          f"-> {how}", flush=True)
    proc.stdin.write("go\n")
    proc.stdin.flush()
    next_line = time.monotonic() + 0.5
    try:
        while True:
            rec.add(reader.poll())
            now = time.monotonic()
            run = rec.run
            if now >= next_line and run.quat and run.t_us:
                c = reader.decoder.counters
                q = run.quat[max(run.quat)]
                yaw, pitch, roll = wire.euler_zyx_deg(q)
                print(f"  t {(max(run.quat) - run.t_us[0]) * 1e-6:7.2f} s  yaw {yaw:7.1f}  "
                      f"pitch {pitch:6.1f}  roll {roll:7.1f} deg   frames {c.frames}  lost "
                      f"{c.lost}  crc errors {c.crc_errors}", flush=True)
                next_line = now + 0.5
    except EOFError:
        pass  # the sender closed the pty: the "device" is gone, everything sent has arrived
    finally:
        reader.close()
        capture.close()
    err_text = proc.stderr.read()
    if proc.wait() != 0:
        raise CliError(f"{name} failed: {_last_line(err_text)}")

    c = reader.decoder.counters
    traces = rec.to_traces(link, None)
    if not traces:
        raise CliError("no frames arrived")
    if rec.restarts:
        raise CliError(f"{name} streamed more than one run: {rec.restarts[0]}")
    tr = traces[0]
    recording = out / "recording.csv.gz"
    trace.write(tr, recording)
    png = out / "orientation.png"
    _plot([str(out / "stream.qwire"), "-o", str(png), "--title", f"qimu demo: {args.trace}"])

    if served is None:
        return _compare_replay(args, c, tr, truth, recording, out, png)
    return _compare_daemon(c, tr, truth, recording, out, png, served, err_text)


def _plot(argv):
    """`qimu plot ARGV`, its errors reported as the command line reports them."""
    sub = argparse.ArgumentParser(prog="qimu").add_subparsers(dest="command")
    plot.add_parser(sub)
    plot_args = sub.choices["plot"].parse_args(argv)
    run_command("plot", plot_args.func, plot_args)


def _last_line(text):
    lines = text.strip().splitlines()
    return lines[-1] if lines else "no message"


def _rms(x):
    return float(np.sqrt(np.mean(x ** 2)))


def _compare_replay(args, c, tr, truth, recording, out, png):
    # The recording holds every sample that was streamed, in order: compare row by row.
    n = min(len(tr), len(truth))
    est = tr.quat[:n]
    ok = truth.truth_valid[:n] & truth.evaluate[:n] & np.all(np.isfinite(est), axis=1)
    err = total_error_deg(est[ok], truth.quat[:n][ok])
    print(f"received {c.frames} frames ({len(tr)} samples of {len(truth)}): lost {c.lost}, "
          f"crc errors {c.crc_errors}, rejected {c.rejected}")
    if err.size:
        print(f"orientation that crossed the wire vs truth ({args.mode}, evaluated samples): "
              f"RMS {_rms(err):.2f} deg, max {err.max():.2f} deg")
    print(f"wrote {recording}, {out / 'stream.qwire'} and {png}")
    complete = len(tr) == len(truth) and c.lost == 0 and c.crc_errors == 0 and c.rejected == 0
    if not complete:
        print("qimu demo: the stream was not complete", file=sys.stderr)
        return 1
    return 0


def _compare_daemon(c, tr, truth, recording, out, png, served_path, err_text):
    """Row k of the recording is the k-th sample qimud read; the emulator's served trace says
    which trace row that was (its time is the row's time), so truth is matched by row, not by
    the clocks of the run."""
    served = trace.read(served_path)
    rows = np.searchsorted(truth.t, served.t)
    rows = np.clip(rows, 0, len(truth) - 1)
    if not np.allclose(truth.t[rows], served.t, atol=1e-6):
        raise CliError("the emulator served rows that are not in the trace")
    status = [line for line in err_text.splitlines() if line.startswith("qimud: status:")]
    print(status[-1] if status else "qimud: no status line")
    emu = dict(line.split("=", 1) for line in
               Path(served_path).with_name("emu-counters.txt").read_text().split())
    print(f"(qimud's own \"lost\" counts gaps in its read times; the emulated part overwrote "
          f"{emu.get('samples_overwritten', '?')} unread samples)")
    n = min(len(tr), len(rows))
    print(f"received {c.frames} frames ({len(tr)} samples; the emulator served {len(rows)} "
          f"of the trace's {len(truth)} rows): lost {c.lost}, crc errors {c.crc_errors}, "
          f"rejected {c.rejected}")
    # What the part's counts did to the samples: the raw frames vs the trace rows.
    q_gyr = np.degrees(np.nanmax(np.abs(tr.gyr[:n] - truth.gyr[rows[:n]])))
    q_acc = np.nanmax(np.abs(tr.acc[:n] - truth.acc[rows[:n]])) / STANDARD_G * 1000
    print(f"samples that crossed the wire vs the trace rows (the part's counts): max "
          f"{q_gyr:.4f} deg/s gyro, {q_acc:.4f} mg accel")
    est = tr.quat[:n]
    ref = truth.quat[rows[:n]]
    ok = (truth.truth_valid[rows[:n]] & truth.evaluate[rows[:n]]
          & np.all(np.isfinite(est), axis=1))
    tilt = tilt_error_deg(est[ok], ref[ok])
    total = total_error_deg(est[ok], ref[ok])
    if tilt.size:
        print(f"orientation that crossed the wire vs truth (6d, {tilt.size} evaluated samples): "
              f"tilt RMS {_rms(tilt):.2f} deg, max {tilt.max():.2f} deg; total angle (heading "
              f"included, not observable without a magnetometer) RMS {_rms(total):.2f} deg")
    print(f"wrote {recording}, {out / 'stream.qwire'} and {png}")
    complete = (len(tr) == len(rows) and c.lost == 0 and c.crc_errors == 0 and c.rejected == 0
                and tilt.size > 0)
    if not complete:
        print("qimu demo: the stream was not complete", file=sys.stderr)
        return 1
    return 0
