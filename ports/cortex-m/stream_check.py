#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The streaming example firmware (ports/cortex-m/examples/uart_stream.c) in qemu, its UART on a
pseudo-terminal, `qimu record` (or, with --interactive, `qimu monitor`) on the other end.

qemu starts stopped (-S); once the reader has opened the pty, the monitor's `cont` starts the
CPU, so that no byte goes out before anyone reads (qemu drops what a pty without a reader is
sent). "Opened" means that pyserial's open() has returned, since it discards what the port has
received so far: `qimu record` says so with its first progress line ("open: ..."); for
`qimu monitor`, which draws on the terminal, the check is its file descriptor on the pty and
a second's grace. The firmware ends through semihosting, which qemu needs (-semihosting-config
enable=on,target=native): without it the semihosting call is an undefined instruction and qemu
stops with "qemu: fatal: Lockup".

The check (per target): `qimu record` ends after every frame the firmware sends (the count is
known from the trace slice) and keeps the bytes (--wire); then
  - no frame lost (sequence numbers), none damaged; device info, then per sample one raw and one
    orientation frame, a status frame every second of samples;
  - every orientation frame equals the host build's cf_q30 9D step (bench/check's host program
    on the same samples, the filter as qimu-replay runs it) bit for bit, and its flags are that
    step's flags as the wire names them;
  - every raw sample is the trace row within half a count (the quantisation) and the status
    counters are the host's rejections counted up to that sample;
  - `qimu record`'s trace has one row per sample, its quaternion the orientation frame's.

usage: stream_check.py --qimu QIMU --host HOST_CHECK --trace TRACE --start ROW --samples N
                       --target BOARD=ELF ... [--interactive]
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from qimu import trace, wire

MACHINES = ("mps2-an386", "microbit")
QEMU_TIMEOUT_S = 120
OPEN_TIMEOUT_S = 20
# qimu record writes quaternions with 8 decimals (qimu.trace.DECIMALS): within one unit of the
# last, as the project compares written traces.
RECORD_QUAT_TOL = 1e-8
# cf flags (cf_config.h) -> wire orientation flags (wire.h), as the firmware maps them.
CF_TO_WIRE = ((0x0001, 1 << 0), (0x0004, 1 << 1), (0x0008, 1 << 2), (0x0002, 1 << 4),
              (0x0100 | 0x0200 | 0x0400, 1 << 5), (0x0020, 1 << 6))
CF_MAG_REJECTED, CF_BAD_MAG, CF_ACCEL_REJECTED = 0x0008, 0x0400, 0x0004
WIRE_MAG_USED = 1 << 3


class CheckError(Exception):
    pass


def qemu_cmd(board, elf):
    return ["qemu-system-arm", "-M", board, "-display", "none", "-monitor", "stdio",
            "-S", "-serial", "pty", "-semihosting-config", "enable=on,target=native",
            "-kernel", elf]


def start_qemu(board, elf):
    """qemu stopped, and the pty its UART went to."""
    q = subprocess.Popen(qemu_cmd(board, elf), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    end = time.monotonic() + OPEN_TIMEOUT_S
    seen = []
    while time.monotonic() < end:
        line = q.stdout.readline()
        if not line:
            break
        seen.append(line.strip())
        m = re.search(r"char device redirected to (/dev/pts/\d+)", line)
        if m:
            return q, m.group(1)
    q.kill()
    raise CheckError(f"{board}: qemu gave no pty: {' | '.join(seen)[-300:]}")


def wait_open(proc, pty):
    """Until proc has pty open."""
    end = time.monotonic() + OPEN_TIMEOUT_S
    while time.monotonic() < end:
        if proc.poll() is not None:
            raise CheckError(f"the reader exited ({proc.returncode}) before opening {pty}")
        try:
            fds = os.listdir(f"/proc/{proc.pid}/fd")
            if any(os.readlink(f"/proc/{proc.pid}/fd/{fd}") == pty for fd in fds):
                return
        except OSError:
            pass
        time.sleep(0.05)
    raise CheckError(f"the reader did not open {pty} within {OPEN_TIMEOUT_S} s")


def watch_output(proc):
    """The reader's output, collected by a thread; an event set once it reports 'open:' (or
    ends)."""
    out, opened = [], threading.Event()

    def pump():
        for chunk in iter(lambda: os.read(proc.stdout.fileno(), 4096), b""):
            out.append(chunk)
            if b"open:" in b"".join(out):
                opened.set()
        opened.set()

    t = threading.Thread(target=pump, daemon=True)
    t.start()
    return out, opened, t


def record_board(board, elf, args):
    """`qimu record` (args, given the pty) on the board's UART: its output lines (progress lines
    left out) and the time the stream took."""
    q, pty = start_qemu(board, elf)
    r = subprocess.Popen(args(pty), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        chunks, opened, pump = watch_output(r)
        wait_open(r, pty)
        if not opened.wait(OPEN_TIMEOUT_S) or r.poll() is not None:
            raise CheckError(f"{board}: qimu record did not report the port open: "
                             f"{b''.join(chunks).decode(errors='replace')[-300:]}")
        q.stdin.write("cont\n")
        q.stdin.flush()
        t0 = time.monotonic()
        try:
            r.wait(timeout=QEMU_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise CheckError(f"{board}: qimu record did not finish in {QEMU_TIMEOUT_S} s") from None
        took = time.monotonic() - t0
        pump.join(OPEN_TIMEOUT_S)
        text = b"".join(chunks).decode(errors="replace").replace("\r", "\n")
        lines = [ln for ln in text.splitlines() if ln and not ln.startswith(("open:", "waiting:"))]
        if r.returncode != 0:
            raise CheckError(f"{board}: qimu record failed: {' | '.join(lines)[-400:]}")
        return lines, took
    finally:
        if r.poll() is None:
            r.kill()
            r.wait()
        stop_qemu(q)


def monitor_board(board, elf, qimu):
    """`qimu monitor` on the board's UART, on this terminal, until Ctrl-C."""
    q, pty = start_qemu(board, elf)
    r = subprocess.Popen([qimu, "monitor", pty])
    try:
        wait_open(r, pty)
        time.sleep(1.0)
        q.stdin.write("cont\n")
        q.stdin.flush()
        r.wait()
    except KeyboardInterrupt:
        r.wait()
    finally:
        if r.poll() is None:
            r.kill()
            r.wait()
        stop_qemu(q)


def stop_qemu(q):
    try:
        q.communicate(input="quit\n", timeout=QEMU_TIMEOUT_S)
    except (subprocess.TimeoutExpired, ValueError, OSError):
        q.kill()
        q.wait()


def host_steps(host):
    """The host build's cf_q30 9D steps: [(q words as int32, cf flags)]."""
    out = subprocess.run([host], capture_output=True, text=True, check=True).stdout
    steps = []
    for line in out.splitlines():
        f = line.split()
        if f[:3] == ["q", "qimu-q30", "9d"]:
            w = [int(v, 16) for v in f[5:9]]
            steps.append((tuple(v - (1 << 32) if v >= 1 << 31 else v for v in w), int(f[9])))
    return steps


def wire_flags(cf, mag_given, mag_used):
    w = 0
    for c, bit in CF_TO_WIRE:
        w |= bit if cf & c else 0
    if mag_given:
        mag_used = not cf & (CF_MAG_REJECTED | CF_BAD_MAG)
    return w | (WIRE_MAG_USED if mag_used else 0), mag_used


def check_stream(board, data, rows, steps, rate_hz):
    frames, c = wire.decode_all(data)
    if c.lost or c.rejected or c.unknown_type:
        raise CheckError(f"{board}: lost {c.lost}, rejected {c.rejected}, unknown {c.unknown_type}")
    msgs = [(f.timestamp_us, wire.parse(f)) for f in frames]
    if not msgs or not isinstance(msgs[0][1], wire.DeviceInfo):
        raise CheckError(f"{board}: the stream does not start with device info")
    info = msgs[0][1]
    if info.core != 2 or info.sample_rate_mhz != round(rate_hz * 1000):
        raise CheckError(f"{board}: device info {info}")
    raws = [m for _, m in msgs if isinstance(m, wire.Raw)]
    oris = [m for _, m in msgs if isinstance(m, wire.Orientation)]
    stats = [m for _, m in msgs if isinstance(m, wire.Status)]
    n = len(steps)
    per_status = round(rate_hz)
    if len(raws) != n or len(oris) != n or len(stats) != (n + per_status - 1) // per_status:
        raise CheckError(f"{board}: {len(raws)} raw, {len(oris)} orientation, {len(stats)} status "
                         f"frames for {n} samples")
    mag_used, acc_rej, bad = False, 0, []
    k = 0
    for i, ((q, cf), o, r) in enumerate(zip(steps, oris, raws)):
        has_mag = bool(r.flags & 1)
        want, mag_used = wire_flags(cf, has_mag, mag_used)
        if tuple(o.q_raw) != q or o.flags != want:
            bad.append(f"step {i}: orientation {o.q_raw} flags {o.flags:#x}, host {q} {want:#x}")
        row = np.concatenate([rows.gyr[i], rows.acc[i]])
        got = np.concatenate([np.array(r.gyro) * r.gyro_scale_rad_s,
                              np.array(r.accel) * r.accel_scale_m_s2])
        half = np.repeat([r.gyro_scale_rad_s, r.accel_scale_m_s2], 3) * (0.5 + 1e-4)
        if has_mag != bool(np.isfinite(rows.mag[i]).all()) or np.any(np.abs(got - row) > half):
            bad.append(f"step {i}: raw sample {got} vs trace {row}")
        acc_rej += bool(cf & CF_ACCEL_REJECTED)
        if i % per_status == 0:
            if stats[k].accel_rejected != acc_rej:
                bad.append(f"status {k}: accel rejected {stats[k].accel_rejected}, host {acc_rej}")
            k += 1
    if bad:
        raise CheckError(f"{board}: {len(bad)} mismatches, first: {bad[0]}")
    return len(frames)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--qimu", required=True)
    ap.add_argument("--host", required=True)
    ap.add_argument("--trace", required=True)
    ap.add_argument("--start", type=int, required=True)
    ap.add_argument("--samples", type=int, required=True)
    ap.add_argument("--target", action="append", required=True, metavar="BOARD=ELF")
    ap.add_argument("--interactive", action="store_true")
    a = ap.parse_args()
    try:
        targets = [t.split("=", 1) for t in a.target]
        for t in targets:
            if len(t) != 2 or t[0] not in MACHINES:
                raise CheckError(f"--target {'='.join(t)}: BOARD=ELF, BOARD one of {MACHINES}")
        if a.interactive:
            board, elf = targets[0]
            print(f"qemu-system-arm -M {board} ... -serial pty -semihosting-config "
                  f"enable=on,target=native -kernel {elf}\n(Ctrl-C ends the monitor)", flush=True)
            monitor_board(board, elf, a.qimu)
            return 0
        tr = trace.read(a.trace)
        sl = slice(a.start, a.start + a.samples)
        rows = trace.Trace(t=tr.t[sl], gyr=tr.gyr[sl], acc=tr.acc[sl], mag=tr.mag[sl],
                           quat=tr.quat[sl], truth_valid=tr.truth_valid[sl],
                           evaluate=tr.evaluate[sl], at_rest=tr.at_rest[sl], meta=tr.meta)
        steps = host_steps(a.host)
        if len(steps) != a.samples:
            raise CheckError(f"the host build gave {len(steps)} steps, not {a.samples}")
        per_status = round(tr.rate_hz)
        total = 1 + 2 * a.samples + (a.samples + per_status - 1) // per_status
        with tempfile.TemporaryDirectory() as tmp:
            for board, elf in targets:
                rec, qw = os.path.join(tmp, f"{board}.csv.gz"), os.path.join(tmp, f"{board}.qwire")
                lines, took = record_board(board, elf, lambda pty: [
                    a.qimu, "record", pty, "-o", rec, "--wire", qw, "--count", str(total),
                    "--no-reopen"])
                with open(qw, "rb") as fh:
                    n = check_stream(board, fh.read(), rows, steps, tr.rate_hz)
                got = trace.read(rec)
                want = np.array([q for q, _ in steps], dtype=float) / (1 << 30)
                err = np.max(np.abs(got.quat - want)) if len(got) == a.samples else np.inf
                if not err <= RECORD_QUAT_TOL:
                    raise CheckError(f"{board}: qimu record wrote {len(got)} rows, quaternions "
                                     f"{err:.2g} from the frames' (tolerance {RECORD_QUAT_TOL:g})")
                print(f"{board}: {n} frames over the pty in {took:.1f} s ({a.samples / tr.rate_hz:.1f} s "
                      f"of samples), none lost; {a.samples} orientations equal to the host "
                      f"build's cf_q30 bit for bit; qimu record: {lines[0] if lines else ''}")
    except (CheckError, OSError, trace.TraceError, subprocess.CalledProcessError) as e:
        print(f"stream_check.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
