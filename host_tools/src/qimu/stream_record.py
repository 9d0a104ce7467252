# SPDX-License-Identifier: MIT
"""`qimu record PORT -o FILE`: record the orientation stream as a trace (docs/trace-format.md).

Each raw sample frame becomes a row (sensor LSB times the scales sent with it, in SI units; the
magnetometer only on samples that flag a new one). The device's orientation frame with the same
timestamp goes into the row's quaternion columns with truth = 0: a recording of a device has no
truth, and the header line `quat: device estimate` says what the columns hold. Timestamps are
unwrapped (they wrap after 2^32 us) and start at 0. With --wire FILE the exact bytes received are
kept as well, which keeps every frame (flags, status, unknown types) for `qimu plot`.

A device that restarts starts its sensor time again; the rows of its runs are never mixed:
each run is a trace of its own (run_path: FILE, then NAME.2.csv.gz, ...), with a warning.
"""
import argparse
import sys
import time
from typing import Any, Iterable, Optional, cast

import numpy as np

from qimu import stream, trace, wire
from qimu.errors import CliError
from qimu.hints import SubParsers
from qimu.outputs import check_output_file


def add_parser(subparsers: SubParsers) -> None:
    p = subparsers.add_parser(
        "record", help="record the orientation stream to a trace file",
        description="Record the qimu stream from a serial device or pyserial URL into a trace\n"
                    "(docs/trace-format.md): one row per raw sample frame, the device's "
                    "orientation\nestimate in the quaternion columns (truth 0). Stops on "
                    "Ctrl-C, --count or\n--duration, and writes the file then.\n\n"
                    "A device that restarts while recording starts its sensor time again: each "
                    "run of it\nbecomes its own trace (a warning says so), FILE for the first "
                    "and NAME.2.csv.gz,\nNAME.3.csv.gz, ... beside it for the next ones (.csv "
                    "for a plain FILE).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu record /dev/ttyACM0 -o walk.csv.gz --wire walk.qwire\n"
               "  qimu record socket://localhost:7777 --duration 60 -o still.csv")
    stream.add_port_arguments(p)
    group = p.add_argument_group("output")
    group.add_argument("-o", "--output", required=True, metavar="FILE",
                       help="trace file to write: .csv, or .csv.gz compressed (later runs of a "
                            "restarted device: NAME.2.csv.gz, ...)")
    group.add_argument("--wire", metavar="FILE", default=None,
                       help="also keep the bytes received, unchanged (default: no)")
    group.add_argument("--earth-frame", choices=wire.EARTH_FRAMES, default=None,
                       help="earth frame when the device sends no device info "
                            "(default: from device info, else ENU)")
    group = stream.add_run_arguments(p)
    group.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run)


# A step back in sensor time of more than 2^31 us is the 2^32 us wrap (docs/wire-protocol.md)
# only when the time across the wrap is also short: a device that restarted after a run of more
# than 35.8 min steps back that far too, but then lands far from where a wrap would.
WRAP_GAP_MAX_US = 60_000_000


class Run:
    """The frames of one run of the device (from its start, or from when recording began, to
    the next restart): rows, orientation estimates and device info. Its sensor time is
    unwrapped and only rises."""

    def __init__(self):
        self.t_us = []
        self.imu = []      # gx gy gz ax ay az mx my mz
        self.quat = {}     # unwrapped t_us -> unit quaternion
        self.device = None
        self.orientations = 0
        self.frames = 0
        self.last_us = None  # unwrapped sensor time of the last frame
        self._wraps = 0

    def step(self, t: int) -> Optional[int]:
        """The unwrapped time of t in this run, or None when t cannot follow the last frame (the
        time went back: the device restarted)."""
        if self.last_us is None:
            return t
        last = self.last_us - (self._wraps << 32)
        if t >= last:
            return t + (self._wraps << 32)
        if last - t > 1 << 31 and t + (1 << 32) - last <= WRAP_GAP_MAX_US:
            return t + ((self._wraps + 1) << 32)
        return None

    def add(self, f: wire.Frame, m: Any, t_us: Optional[int]) -> None:
        """Adds a frame at unwrapped time t_us (device info: None, its time is not used)."""
        self.frames += 1
        if f.type == wire.TYPE_DEVICE_INFO:
            self.device = m
            return
        assert t_us is not None  # every other frame has its time
        self._wraps = t_us >> 32
        self.last_us = t_us
        if f.type == wire.TYPE_RAW:
            mag = [v * m.mag_scale_ut for v in m.mag] if m.flags & wire.RFLAG_MAG_VALID \
                else [np.nan] * 3
            self.t_us.append(t_us)
            self.imu.append([v * m.gyro_scale_rad_s for v in m.gyro]
                            + [v * m.accel_scale_m_s2 for v in m.accel] + mag)
        elif f.type == wire.TYPE_ORIENTATION:
            self.orientations += 1
            q = np.array(m.q)
            n = np.linalg.norm(q)
            if n > 0.5:
                self.quat[t_us] = q / n


class StreamRecorder:
    """Collects rows from frames as they arrive, one Run per run of the device.

    A device that restarts begins its sensor time again, so rows of two runs would share
    timestamps: the recording starts a new run when the time of a data frame goes back (other
    than the 2^32 us wrap) or when the device info changes, and never mixes two runs in a
    row."""

    def __init__(self):
        self.runs = [Run()]
        self.frames = 0
        self.restarts = []  # why each new run began, in order

    @property
    def run(self) -> Run:
        """The run frames go to now."""
        return self.runs[-1]

    @property
    def rows(self) -> int:
        return sum(len(r.t_us) for r in self.runs)

    @property
    def orientations(self) -> int:
        return sum(r.orientations for r in self.runs)

    def add(self, frames: "Iterable[wire.Frame]") -> "list[str]":
        """Adds frames; returns the reasons of the restarts they contained (usually none)."""
        new = []
        for f in frames:
            self.frames += 1
            m = wire.parse(f)
            if m is None:
                continue  # an unknown type: its timestamp means nothing to this version
            run = self.run
            why = t_us = None
            if f.type == wire.TYPE_DEVICE_INFO:
                # Its timestamp is not data time (senders stamp it 0 at start): only a change
                # of its content says the device is another one, or configured anew.
                if run.device is not None and m != run.device:
                    why = "the device info changed"
            else:
                t_us = run.step(f.timestamp_us)
                if t_us is None:
                    why = (f"the sensor time went back from {run.last_us % (1 << 32) / 1e6:.6f} "
                           f"s to {f.timestamp_us / 1e6:.6f} s")
                    t_us = f.timestamp_us
            if why is not None:
                why = f"the device restarted at frame {self.frames}: {why}"
                self.runs.append(Run())
                # The device info a restarted device sends first arrived before the time went
                # back; when it changed, this frame is the new one.
                self.run.device = run.device
                self.restarts.append(why)
                new.append(why)
            self.run.add(f, m, t_us)
        return new

    def to_traces(self, port: str, earth_frame: Optional[str]) -> "list[trace.Trace]":
        """The runs with rows, as traces (an empty list when no run has raw frames)."""
        out = [cast(trace.Trace, to_trace(r, port, earth_frame)) for r in self.runs if r.t_us]
        if len(out) > 1:
            for k, tr in enumerate(out, 1):
                tr.meta["run"] = f"{k} of {len(out)} (the device restarted between runs)"
        return out


def to_trace(run: Run, port: str, earth_frame: Optional[str]) -> Optional[trace.Trace]:
    """The trace of one Run (None without rows)."""
    if not run.t_us:
        return None
    t_us = np.array(run.t_us, dtype=np.int64)
    order = np.argsort(t_us, kind="stable")
    keep = np.concatenate([[True], np.diff(t_us[order]) > 0])  # the format wants t rising
    idx = order[keep]
    t_us = t_us[idx]
    imu = np.array(run.imu, dtype=float)[idx]
    quat = np.full((len(t_us), 4), np.nan)
    for i, t in enumerate(t_us):
        q = run.quat.get(int(t))
        if q is not None:
            quat[i] = q
    d = run.device
    if earth_frame is None:
        earth_frame = wire.EARTH_FRAMES[d.earth_frame] if d and d.earth_frame < 3 else "ENU"
    if d is not None and d.sample_rate_mhz > 0:
        rate = d.sample_rate_mhz / 1000
    elif len(t_us) > 1:
        rate = round(1e6 * (len(t_us) - 1) / (t_us[-1] - t_us[0]), 3)
    else:
        rate = 1.0
    meta = {"earth_frame": earth_frame, "rate_hz": f"{rate:g}", "source": "recorded",
            "device": "qimu stream " + " ".join(port.split()),
            "quat": "device estimate (streamed orientation), not truth",
            "date": time.strftime("%Y-%m-%d")}
    if d is not None and d.sensor:
        meta["sensor"] = "".join(ch for ch in d.sensor if ch.isprintable()).strip() or "?"
    n = len(t_us)
    return trace.Trace(t=(t_us - t_us[0]) * 1e-6, gyr=imu[:, 0:3], acc=imu[:, 3:6],
                       mag=imu[:, 6:9], quat=quat, truth_valid=np.zeros(n, bool),
                       evaluate=np.zeros(n, bool), at_rest=np.zeros(n, bool), meta=meta)


def run_path(path: str, k: int) -> str:
    """Where run k (1, 2, ...) of a recording to path goes: path itself for the first, then
    NAME.k.csv.gz beside it (NAME.k.csv for a .csv)."""
    if k == 1:
        return path
    for suffix in trace.SUFFIXES[::-1]:
        if path.endswith(suffix):
            return f"{path[:-len(suffix)]}.{k}{suffix}"
    raise ValueError(f"{path}: not a trace file name")


def run(args: argparse.Namespace) -> int:
    limit = stream.RunLimit(args)
    settings = stream.port_settings(args)
    if args.line:
        raise CliError("--line: line mode has no raw samples and no timestamps, so nothing to "
                       "record as a trace (record the binary frames; qimu monitor --line shows "
                       "line mode)")
    check_output_file(args.output, trace.SUFFIXES)
    if args.wire:
        check_output_file(args.wire, (), "--wire")
    try:
        wire_out = open(args.wire, "wb") if args.wire else None
    except OSError as e:
        raise CliError(f"cannot write {args.wire}: {e.strerror}") from None
    reader = stream.Reader(args.port, settings, line=args.line, reopen=not args.no_reopen,
                           tap=None if wire_out is None else wire_out.write)
    rec = StreamRecorder()
    next_line = time.monotonic() + 1.0
    progress = False
    try:
        while True:
            for why in rec.add(reader.poll()):
                if progress:
                    print(file=sys.stderr)
                    progress = False
                print(f"qimu record: warning: {why}: its frames start run {len(rec.runs)}, "
                      f"which goes to its own file", file=sys.stderr, flush=True)
            now = time.monotonic()
            if limit.reached(rec.frames, now):
                break
            if not args.quiet and now >= next_line:
                c = reader.decoder.counters
                print(f"\r{reader.state}: frames {c.frames} rows {rec.rows} lost {c.lost} "
                      f"crc errors {c.crc_errors}", end="", file=sys.stderr, flush=True)
                progress = True
                next_line = now + 1.0
    except KeyboardInterrupt:
        pass
    except EOFError as e:
        print(f"qimu record: the port went away: {e}", file=sys.stderr)
    finally:
        reader.close()
        if wire_out is not None:
            wire_out.close()
    if progress:
        print(file=sys.stderr)
    c = reader.decoder.counters
    print(f"frames {c.frames} (orientation {rec.orientations}, raw {rec.rows}), lost "
          f"{c.lost}, crc errors {c.crc_errors}, rejected {c.rejected}, reopened "
          f"{reader.reopens}", flush=True)
    traces = rec.to_traces(args.port, args.earth_frame)
    if not traces:
        raise CliError("no raw sample frames received: a trace needs them (the device must send "
                       "raw frames; --wire keeps the stream as it is)")
    for k, tr in enumerate(traces, 1):
        path = run_path(args.output, k)
        try:
            trace.write(tr, path)
        except OSError as e:
            raise CliError(f"cannot write {path}: {e.strerror}") from None
        which = f" (run {k} of {len(traces)})" if len(traces) > 1 else ""
        print(f"wrote {len(tr)} rows to {path}{which}", flush=True)
    if len(traces) > 1:
        print(f"qimu record: warning: {len(traces)} runs of the device (it restarted), each "
              "in a file of its own", file=sys.stderr)
    return 0
