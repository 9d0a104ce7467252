# SPDX-License-Identifier: MIT
"""One run of the real-kernel test: boot the guest, record its stream, check it against the trace.

Boots Debian's kernel under qemu-system-x86_64 (TCG) with the initramfs built by kernel.mk. The
guest's first serial port is its console (written to OUT/console.log); the second carries the
daemon's wire stream to a qemu socket chardev on the loopback interface, which `qimu record`
reads as the pyserial URL socket://127.0.0.1:PORT (the socket buffers hold the whole stream, so
a busy host cannot make the guest's UART drop bytes, as a full pty would). The guest starts
paused and is let go (QMP `cont`) once the recorder is connected, so no byte is sent before
anyone listens; it is stopped (QMP `quit`) once the recorder has read the rest. With --icount the
guest's clock counts executed instructions and skips idle time, so the timing the guest sees
(the feeder's schedule, the data-ready timestamps) does not depend on how busy the host is.
Then the recording is checked:

- the stream is whole: no frame lost (sequence gaps) or damaged (CRC, framing, truncation);
- every sample the feeder played arrived, in order, once: the raw frames' gyro and accel counts
  equal the trace's rows converted to MPU-6050 counts exactly as the feeder does (so the I2C
  read path, byte order and scaling are right), and the emulator saw no sample overwritten
  before it was read;
- the streamed orientation against the trace's truth: RMS total error (6D: the constant heading
  offset removed, as in docs/accuracy.md) within --max-rms-deg;
- the sample intervals of the stream's timestamps equal the trace's within --max-dt-dev-ms
  (the daemon times samples by the data-ready edges' kernel timestamps);
- qimu-replay run over the recording (its samples and timestamps) reproduces the daemon's
  quaternions within --replay-tol-deg: the daemon runs the same filter as the host tools.
On failure the guest console log is printed.
"""
import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import numpy as np

from qimu import metrics, trace, wire

# Sensitivities of the MPU-6050 as the feeder uses them (tests/kernel/feeder.c, datasheet 6.1/6.2).
GYRO_LSB_PER_DPS = (131.0, 65.5, 32.8, 16.4)
GYRO_RANGE_DPS = (250.0, 500.0, 1000.0, 2000.0)
ACCEL_LSB_PER_G = (16384.0, 8192.0, 4096.0, 2048.0)
STANDARD_GRAVITY_M_S2 = 9.80665
MAX_ALIGN_ROWS = 50  # a recorded sample is searched for among this many trace rows
SETTLE_AFTER_GAP = 5  # sample intervals not compared after the chip came back


class TestFailure(Exception):
    pass


def log(msg):
    print(f"test-kernel: {msg}", flush=True)


def qmp_command(sock_path, *commands, timeout=10.0):
    """Runs QMP commands in order; returns the 'return' value of each."""
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(timeout)
    deadline = time.monotonic() + timeout
    while True:
        try:
            s.connect(sock_path)
            break
        except (FileNotFoundError, ConnectionRefusedError):
            if time.monotonic() > deadline:
                raise TestFailure(f"no QMP socket at {sock_path}") from None
            time.sleep(0.05)
    f = s.makefile("rwb")
    json.loads(f.readline())  # greeting
    results = []
    for cmd in ("qmp_capabilities",) + commands:
        f.write(json.dumps({"execute": cmd}).encode() + b"\n")
        f.flush()
        while True:
            msg = json.loads(f.readline())
            if "return" in msg:
                results.append(msg["return"])
                break
            if "error" in msg:
                raise TestFailure(f"QMP {cmd}: {msg['error']}")
    s.close()
    return results[1:]


def free_port():
    """A TCP port on the loopback interface that nothing listens on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_connected(qmp_path, label, recorder, timeout):
    """Waits until the socket chardev `label` has a client (qemu shows 'server <-> client')."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and recorder.poll() is None:
        (chardevs,) = qmp_command(qmp_path, "query-chardev")
        if any(c["label"] == label and "<->" in c["filename"] for c in chardevs):
            return True
        time.sleep(0.1)
    return False


def round_half_away(x):
    """C's round(): halves away from zero (numpy's round goes to even)."""
    return np.sign(x) * np.floor(np.abs(x) + 0.5)


def expected_counts(tr, gyro_fs, accel_fs):
    """The trace's rows as the feeder loads them: int16 counts, same operations as feeder.c."""
    accel_lsb = ACCEL_LSB_PER_G[accel_fs] / STANDARD_GRAVITY_M_S2
    gyro_lsb = GYRO_LSB_PER_DPS[gyro_fs] * 180.0 / np.pi
    acc = np.clip(round_half_away(tr.acc * accel_lsb), -32768, 32767).astype(np.int64)
    gyr = np.clip(round_half_away(tr.gyr * gyro_lsb), -32768, 32767).astype(np.int64)
    return gyr, acc


def full_scale_index(scale_si, table, unit_si):
    """Which row of a sensitivity table a streamed scale [SI/LSB] belongs to (1% match)."""
    for i, lsb in enumerate(table):
        if abs(scale_si * lsb / unit_si - 1.0) < 0.01:
            return i
    raise TestFailure(f"streamed scale {scale_si:g} per LSB is no MPU-6050 full scale")


def decode_stream(path):
    dec = wire.Decoder()
    with open(path, "rb") as f:
        frames = dec.feed(f.read())
    dec.flush()
    return frames, dec.counters


def check(args, out, console):
    m = re.search(r"mpu6050-feeder: played (\d+) samples \((\d+) while asleep or unconfigured, "
                  r"(\d+) while off the bus\).*overwritten-unread (\d+)", console)
    if not m:
        raise TestFailure("the feeder printed no summary")
    played, not_taken, overwritten = int(m.group(1)), int(m.group(2)) + int(m.group(3)), int(m.group(4))
    if args.expect_vanish:
        # The chip went away and came back: the daemon noticed, re-probed and re-configured it.
        lost = re.search(r"daemon: qimud: sensor lost at 0x68", console)
        reconf = re.findall(r"reconfigured (\d+)", console)
        if not not_taken or not lost or not reconf or int(reconf[-1]) < 1:
            raise TestFailure(f"the chip went off the bus ({not_taken} rows not taken), but the "
                              f"daemon reported no loss and re-configuration")
        log(f"vanish: the chip missed {not_taken} rows; the daemon lost it and re-configured it "
            f"{reconf[-1]} time(s)")
    elif not_taken:
        raise TestFailure(f"the chip took no sample for {not_taken} rows (asleep or absent)")
    m = re.search(r"kernel-test: feeder exit (\d+), daemon exit (\d+)", console)
    if not m or m.group(1) != "0" or m.group(2) != "0":
        raise TestFailure("feeder or daemon did not exit 0")
    m = re.search(r"kernel-test: daemon: .* at 0x68 on /dev/i2c-\d+ \(([a-z0-9-]+)\)", console)
    if not m or m.group(1) != args.expect_bus:
        raise TestFailure(f"the daemon used the bus mode {m.group(1) if m else '?'}, not "
                          f"{args.expect_bus}")
    log(f"bus: the daemon read the sensor with {m.group(1)} transfers")

    frames, counters = decode_stream(os.path.join(out, "stream.qwire"))
    c = counters.as_dict()
    log(f"stream: {c['frames']} good frames; lost {c['lost']}, rejected {counters.rejected} "
        f"({', '.join(f'{k} {v}' for k, v in c.items() if k not in ('frames', 'lost') and v)})")
    if counters.lost or counters.rejected or counters.bad_version or counters.unknown_type:
        raise TestFailure(f"the stream lost or damaged frames: {c}")

    raws = [(f.timestamp_us, wire.parse(f)) for f in frames if f.type == wire.TYPE_RAW]
    quats = {f.timestamp_us: wire.parse(f).q for f in frames if f.type == wire.TYPE_ORIENTATION}
    if not raws:
        raise TestFailure("no raw sample frames in the stream")
    r0 = raws[0][1]
    gyro_fs = full_scale_index(r0.gyro_scale_rad_s, GYRO_LSB_PER_DPS, np.pi / 180.0)
    accel_fs = full_scale_index(r0.accel_scale_m_s2, ACCEL_LSB_PER_G, STANDARD_GRAVITY_M_S2)
    tr = trace.read(args.trace)
    exp_gyr, exp_acc = expected_counts(tr, gyro_fs, accel_fs)
    got_gyr = np.array([r.gyro for _, r in raws], dtype=np.int64)
    got_acc = np.array([r.accel for _, r in raws], dtype=np.int64)
    n = len(raws)
    log(f"full scales streamed: {GYRO_LSB_PER_DPS[gyro_fs]} LSB/(deg/s), "
        f"{ACCEL_LSB_PER_G[accel_fs]} LSB/g")

    # Each recorded sample is found among the trace rows after the previous one's: equal counts
    # on all six axes. Rows skipped are samples the daemon never streamed.
    idx = []
    for i in range(n):
        j0 = idx[-1] + 1 if idx else 0
        window = MAX_ALIGN_ROWS + not_taken
        j = next((k for k in range(j0, min(j0 + window, len(tr)))
                  if np.array_equal(got_gyr[i], exp_gyr[k]) and
                  np.array_equal(got_acc[i], exp_acc[k])), None)
        if j is None and i > 0 and np.array_equal(got_gyr[i], got_gyr[i - 1]) and \
                np.array_equal(got_acc[i], got_acc[i - 1]):
            raise TestFailure(f"raw frame {i} repeats the sample of frame {i - 1} (trace row "
                              f"{idx[-1]}): the daemon read one sample twice (a stale "
                              f"DATA_RDY_INT in INT_STATUS?)")
        if j is None:
            raise TestFailure(f"raw frame {i} (gyro {got_gyr[i]} accel {got_acc[i]}) matches no "
                              f"trace row in {j0}..{j0 + window - 1}: the I2C path "
                              f"changed the data")
        idx.append(j)
    idx = np.array(idx)
    skipped = int(idx[-1] + 1 - n)
    total = played + not_taken
    log(f"samples: the {n} raw frames are trace rows {idx[0]}..{idx[-1]} converted exactly; "
        f"{skipped} rows skipped; feeder played {played}, the emulator saw {overwritten} replaced "
        f"unread")
    # Rows the chip did not take (asleep, off the bus) are the only ones allowed to be missing.
    if idx[0] != 0 or skipped != not_taken or idx[-1] != total - 1 or n != played or overwritten:
        raise TestFailure(f"samples went missing: the feeder played {played} of {total} rows, "
                          f"the stream has {n} of rows {idx[0]}..{idx[-1]}, {overwritten} "
                          f"replaced unread")
    rows = idx

    t_us = np.array([t for t, _ in raws], dtype=np.int64)
    # Intervals between consecutive rows; the first ones after rows the chip did not take are
    # paced by the daemon's re-configuration (the feeder holds a sample until the previous one
    # has been read), so they are left out.
    dev = np.abs(np.diff(t_us) * 1e-6 - np.diff(tr.t[rows]))
    after_gap = np.zeros(n - 1, bool)
    for g in np.flatnonzero(np.diff(rows) > 1):
        after_gap[g:g + SETTLE_AFTER_GAP] = True
    dev = dev[~after_gap]
    dev_ms = 1e3 * np.max(dev)
    log(f"timestamps: sample interval vs the trace's: median deviation "
        f"{1e6 * np.median(dev):.0f} us, max {dev_ms:.2f} ms over {dev.size} intervals; bound "
        f"{args.max_dt_dev_ms} ms")
    if not dev_ms <= args.max_dt_dev_ms:
        raise TestFailure(f"a sample interval differs from the trace's by {dev_ms:.2f} ms: the "
                          f"stream's timestamps are not the data-ready edges' times")

    q_est = np.array([quats.get(int(t), (np.nan,) * 4) for t in t_us])
    missing = int(np.sum(~np.isfinite(q_est[:, 0])))
    if missing:
        raise TestFailure(f"{missing} raw frames have no orientation frame with their timestamp")
    res = metrics.evaluate(q_est, tr.quat[rows], tr.truth_valid[rows] & tr.evaluate[rows],
                           six_d=True, t=tr.t[rows])
    log(f"orientation vs truth over {res.n_eval} samples: RMS {res.total_deg:.3f} deg "
        f"(inclination {res.inclination_deg:.3f}, heading {res.heading_deg:.3f}), max "
        f"{res.max_total_deg:.3f} deg, heading offset {res.heading_offset_deg:.1f} deg; bound "
        f"{args.max_rms_deg} deg")
    if not res.total_deg <= args.max_rms_deg:
        raise TestFailure(f"orientation RMS error {res.total_deg:.3f} deg exceeds "
                          f"{args.max_rms_deg} deg")

    # The recording through qimu-replay: the same filter (6D, the daemon's gyro range) on the
    # same samples and timestamps gives the same quaternions.
    gyro_range = np.radians(GYRO_RANGE_DPS[gyro_fs])
    rep_out = os.path.join(out, "replay.csv")
    rep = subprocess.run([args.replay, "--mode", "6d", "--set", f"gyro_range_rad_s={gyro_range:.9g}",
                          os.path.join(out, "record.csv.gz"), "-o", rep_out],
                         capture_output=True, text=True)
    if rep.returncode != 0:
        raise TestFailure(f"qimu-replay failed: {rep.stderr.strip()}")
    q_rep = trace.read(rep_out).estimate.quat
    if len(q_rep) != n:
        raise TestFailure(f"qimu-replay gave {len(q_rep)} rows for {n} samples")
    diff = np.degrees(metrics.error_angles(metrics.error_quat(q_rep, q_est))[0])
    log(f"qimu-replay over the recording vs the daemon: max {np.max(diff):.5f} deg; tolerance "
        f"{args.replay_tol_deg} deg")
    if not np.max(diff) <= args.replay_tol_deg:
        raise TestFailure(f"qimu-replay differs from the daemon by up to {np.max(diff):.5f} deg")


def run(args):
    out = args.out
    os.makedirs(out, exist_ok=True)
    console_path = os.path.join(out, "console.log")
    qmp_path = os.path.join(out, "qmp.sock")
    for p in (console_path, qmp_path, os.path.join(out, "stream.qwire")):
        if os.path.exists(p):
            os.unlink(p)
    port = free_port()
    qemu = [args.qemu, "-accel", "tcg", "-m", "256M", "-smp", "1", "-nodefaults",
            *(["-icount", args.icount] if args.icount else []),
            "-display", "none", "-no-reboot", "-S",
            "-kernel", args.kernel, "-initrd", args.initrd,
            # cryptomgr.notests: the crypto self-tests would take half of the boot under TCG.
            "-append", "console=ttyS0 panic=-1 quiet cryptomgr.notests",
            "-chardev", f"file,id=console,path={console_path}", "-serial", "chardev:console",
            "-chardev", f"socket,id=stream,host=127.0.0.1,port={port},server=on,wait=off",
            "-serial", "chardev:stream",
            "-qmp", f"unix:{qmp_path},server=on,wait=off"]
    t_start = time.monotonic()

    vm = subprocess.Popen(qemu, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT)
    recorder = None
    console = ""
    try:
        qmp_command(qmp_path)  # qemu is up
        url = f"socket://127.0.0.1:{port}"
        recorder = subprocess.Popen(
            [args.qimu, "record", url, "--no-reopen", "-q", "-o", os.path.join(out, "record.csv.gz"),
             "--wire", os.path.join(out, "stream.qwire")],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        if not wait_connected(qmp_path, "stream", recorder, 30.0):
            raise TestFailure(f"qimu record did not connect to {url}")
        qmp_command(qmp_path, "cont")
        log(f"guest started {time.monotonic() - t_start:.1f} s after qemu (stream on {url})")

        deadline = time.monotonic() + args.timeout
        shown = 0
        done = False
        while time.monotonic() < deadline and vm.poll() is None and not done:
            time.sleep(0.2)
            try:
                with open(console_path, errors="replace") as f:
                    console = f.read()
            except FileNotFoundError:
                continue
            lines = console.splitlines(keepends=True)
            for line in lines[shown:]:
                if not line.endswith("\n"):
                    break
                shown += 1
                if line.startswith(("kernel-test:", "mpu6050-feeder:")):
                    print(f"  {time.monotonic() - t_start:6.1f} s  {line.rstrip()}", flush=True)
                if line.startswith("kernel-test: done") or line.startswith("kernel-test: FAIL"):
                    done = True
        if not done:
            raise TestFailure("the guest " + ("stopped" if vm.poll() is not None else
                                              f"did not finish within {args.timeout} s"))
        # The recorder may still be working through what the socket holds: wait until the bytes
        # it keeps (--wire, written as they arrive) stop growing.
        wire_path = os.path.join(out, "stream.qwire")
        size, still_since, give_up = -1, time.monotonic(), time.monotonic() + 60.0
        while time.monotonic() < give_up and time.monotonic() - still_since < 1.5:
            time.sleep(0.25)
            now_size = os.path.getsize(wire_path) if os.path.exists(wire_path) else 0
            if now_size != size:
                size, still_since = now_size, time.monotonic()
        recorder.send_signal(signal.SIGINT)
        rec_out = recorder.communicate(timeout=60)[0].decode(errors="replace")
        for line in rec_out.splitlines():
            log(f"qimu record: {line}")
        if recorder.returncode != 0:
            raise TestFailure(f"qimu record exited {recorder.returncode}")
        if vm.poll() is None:
            qmp_command(qmp_path, "quit")
        vm.wait(timeout=30)
        with open(console_path, errors="replace") as f:
            console = f.read()
        if "kernel-test: FAIL" in console:
            raise TestFailure(re.search(r"kernel-test: FAIL.*", console).group(0))
        log(f"guest and recording finished in {time.monotonic() - t_start:.1f} s")
        check(args, out, console)
    except (TestFailure, subprocess.TimeoutExpired, StopIteration) as e:
        print(f"test-kernel: FAIL ({args.name}): {e}", file=sys.stderr)
        if os.path.exists(console_path):
            with open(console_path, errors="replace") as f:
                print(f"---- guest console ({console_path}) ----\n{f.read()}---- end ----",
                      file=sys.stderr)
        return 1
    finally:
        for p in (recorder, vm):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        if vm.stdout is not None:
            qemu_out = vm.stdout.read().decode(errors="replace").strip()
            if qemu_out:
                log(f"qemu: {qemu_out}")
    log(f"PASS ({args.name}) in {time.monotonic() - t_start:.1f} s")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--name", required=True, help="name of the run in messages")
    p.add_argument("--kernel", required=True, help="vmlinuz")
    p.add_argument("--initrd", required=True, help="initramfs (kernel.mk)")
    p.add_argument("--trace", required=True, help="the trace the guest's feeder plays")
    p.add_argument("--out", required=True, help="directory for the logs and the recording")
    p.add_argument("--qimu", required=True, help="the qimu command (host_tools)")
    p.add_argument("--replay", required=True, help="qimu-replay")
    p.add_argument("--replay-tol-deg", type=float, default=0.01,
                   help="qimu-replay vs daemon tolerance [deg] (default: %(default)s)")
    p.add_argument("--max-dt-dev-ms", type=float, default=1.0,
                   help="bound of |streamed - trace| sample interval [ms] (default: %(default)s)")
    p.add_argument("--expect-bus", default="i2c-rdwr",
                   help="transfer mode the daemon must report (default: %(default)s)")
    p.add_argument("--expect-vanish", action="store_true",
                   help="the feeder takes the chip off the bus once: expect the daemon to "
                        "re-probe it, and rows missing while it was away")
    p.add_argument("--qemu", default="qemu-system-x86_64", help="default: %(default)s")
    p.add_argument("--icount", default=None,
                   help="qemu -icount setting: guest time from the instruction count")
    p.add_argument("--max-rms-deg", type=float, required=True,
                   help="bound of the RMS orientation error [deg]")
    p.add_argument("--timeout", type=float, default=240.0,
                   help="seconds the guest may take (default: %(default)s)")
    sys.exit(run(p.parse_args()))


if __name__ == "__main__":
    main()
