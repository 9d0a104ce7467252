# SPDX-License-Identifier: MIT
"""`qimu monitor PORT`: a live view of the orientation stream.

Shows the quaternion, yaw/pitch/roll, flags, frames per second, lost frames (from the sequence
numbers), CRC and framing errors, device info and status. Survives the device vanishing (it
reopens the port), stops cleanly on Ctrl-C, and prints a summary at the end. With --count,
--duration or --plain it runs without a live view, for scripts and tests.
"""
import argparse
import collections
import sys
import time
from typing import TYPE_CHECKING, Iterable

from qimu import stream, wire
from qimu.hints import SubParsers

if TYPE_CHECKING:
    from rich.table import Table

SUMMARY_FIELDS = ("frames", "lost", "crc_errors", "framing_errors", "oversize", "too_short",
                  "bad_version", "malformed", "unknown_type", "truncated")


def add_parser(subparsers: SubParsers) -> None:
    p = subparsers.add_parser(
        "monitor", help="live view of the orientation stream on a serial port",
        description="Live view of the qimu orientation stream (docs/wire-protocol.md) on a serial "
                    "device or pyserial URL. Ctrl-C stops it and prints a summary.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu monitor /dev/ttyACM0\n  qimu monitor socket://localhost:7777"
               "\n  qimu monitor --count 1000 --plain /dev/pts/5")
    stream.add_port_arguments(p)
    group = stream.add_run_arguments(p)
    group.add_argument("--plain", action="store_true",
                       help="no live view: one status line per second, then the summary "
                            "(default when stdout is not a terminal)")
    group.add_argument("--refresh", type=float, default=10.0,
                       help="live view refreshes per second (default: %(default)s)")
    p.set_defaults(func=run)


class Stats:
    """What the view shows: the latest messages, rates, counters."""

    def __init__(self):
        self.by_type = collections.Counter()
        self.unknown_types = collections.Counter()
        self.orientation = None
        self.orientation_t_us = None
        self.device = None
        self.status = None
        self.raw = None
        self.arrivals = collections.deque()
        self.started = time.monotonic()

    def add(self, frames: "Iterable[wire.Frame]", now: float) -> None:
        for f in frames:
            self.by_type[f.type] += 1
            self.arrivals.append(now)
            m = wire.parse(f)
            if m is None:
                self.unknown_types[f.type] += 1
            elif f.type == wire.TYPE_ORIENTATION:
                self.orientation, self.orientation_t_us = m, f.timestamp_us
            elif f.type == wire.TYPE_DEVICE_INFO:
                self.device = m
            elif f.type == wire.TYPE_STATUS:
                self.status = m
            elif f.type == wire.TYPE_RAW:
                self.raw = m
        while self.arrivals and self.arrivals[0] < now - 1.0:
            self.arrivals.popleft()

    def fps(self, now: float) -> float:
        span = min(1.0, now - self.started)
        return len(self.arrivals) / span if span > 0.05 else 0.0


def summary(reader: stream.Reader, stats: "Stats") -> str:
    c = reader.decoder.counters.as_dict()
    types = ", ".join(f"{wire.TYPE_NAMES.get(t, f'type 0x{t:02x}')} {n}"
                      for t, n in sorted(stats.by_type.items()))
    head = f"frames {c['frames']}" + (f" ({types})" if types else "")
    rest = ", ".join(f"{k.replace('_', ' ')} {c[k]}" for k in SUMMARY_FIELDS[1:])
    return f"{head}, {rest}, reopened {reader.reopens}, bytes {reader.bytes}"


def status_line(reader: stream.Reader, stats: "Stats", now: float) -> str:
    c = reader.decoder.counters
    o = stats.orientation
    if o is None:
        where = "no orientation yet"
    else:
        yaw, pitch, roll = wire.euler_zyx_deg(o.q)
        where = (f"q {o.q[0]:+.4f} {o.q[1]:+.4f} {o.q[2]:+.4f} {o.q[3]:+.4f} "
                 f"ypr {yaw:+7.2f} {pitch:+6.2f} {roll:+7.2f} flags {wire.flag_names(o.flags)}")
    return (f"{reader.state} {stats.fps(now):6.0f} fps frames {c.frames} lost {c.lost} "
            f"crc {c.crc_errors} framing {c.framing_errors} | {where}")


def render(reader: stream.Reader, stats: "Stats", now: float) -> "Table":
    """The live view as a rich renderable."""
    from rich import box
    from rich.table import Table

    c = reader.decoder.counters
    t = Table(box=box.ROUNDED, show_header=False, title=f"qimu monitor  {reader.port}",
              title_justify="left", min_width=64, caption="Ctrl-C to stop",
              caption_justify="left")
    t.add_column(style="bold cyan", no_wrap=True)
    t.add_column()
    state = "[green]open[/]" if reader.state == "open" else \
        f"[yellow]waiting for the port to return[/] ({reader.error})"
    t.add_row("port", f"{state}   reopened {reader.reopens}")
    if stats.device is not None:
        t.add_row("device", device_text(stats.device))
    o = stats.orientation
    if o is not None:
        yaw, pitch, roll = wire.euler_zyx_deg(o.q)
        t.add_row("quaternion", "w {:+.5f}  x {:+.5f}  y {:+.5f}  z {:+.5f}".format(*o.q))
        t.add_row("yaw pitch roll", f"{yaw:+8.2f}  {pitch:+7.2f}  {roll:+8.2f}  deg")
        t.add_row("flags", f"0x{o.flags:04x}  {wire.flag_names(o.flags)}")
        t.add_row("time", f"{stats.orientation_t_us / 1e6:.3f} s (sensor)")
    else:
        t.add_row("quaternion", "[dim]no orientation frame yet[/]")
    t.add_row("rate", f"{stats.fps(now):.0f} frames/s")
    lost = f"[red]{c.lost}[/]" if c.lost else "0"
    crc = f"[red]{c.crc_errors}[/]" if c.crc_errors else "0"
    t.add_row("frames", f"{c.frames}   lost {lost}   CRC errors {crc}   framing "
                        f"{c.framing_errors + c.oversize + c.too_short + c.truncated}")
    if c.bad_version or c.unknown_type or c.malformed:
        unknown = " ".join(f"0x{k:02x}:{n}" for k, n in sorted(stats.unknown_types.items()))
        t.add_row("skipped", f"unknown types {c.unknown_type} ({unknown})  other version "
                             f"{c.bad_version}  malformed {c.malformed}")
    if stats.status is not None:
        t.add_row("status", status_text(stats.status))
    return t


def device_text(d: wire.DeviceInfo) -> str:
    """The device info frame in one line: sensor, library version, rate, earth frame, core."""
    frame = wire.EARTH_FRAMES[d.earth_frame] if d.earth_frame < 3 else f"#{d.earth_frame}"
    return (f"{d.sensor or '?'}  qimu {d.version_string}  {d.sample_rate_mhz / 1000:g} Hz  "
            f"earth {frame}  core {wire.CORES.get(d.core, d.core)}")


def status_text(s: wire.Status) -> str:
    """The status frame in one line: rate, gyro bias, rejections and error counts."""
    b = s.gyro_bias_urad_s
    return (f"{s.sample_rate_mhz / 1000:.1f} Hz  bias {b[0]} {b[1]} {b[2]} urad/s  rejected "
            f"acc {s.accel_rejected} mag {s.mag_rejected}  invalid {s.invalid_samples}  "
            f"bus errors {s.bus_errors}  dropped {s.dropped_frames}")


def run(args: argparse.Namespace) -> int:
    limit = stream.RunLimit(args)
    settings = stream.port_settings(args)
    reader = stream.Reader(args.port, settings, line=args.line, reopen=not args.no_reopen)
    stats = Stats()
    plain = args.plain or args.count is not None or args.duration is not None \
        or not sys.stdout.isatty()
    try:
        if plain:
            loop_plain(reader, stats, limit)
        else:
            loop_live(reader, stats, limit, args.refresh)
    except KeyboardInterrupt:
        pass
    except EOFError as e:
        print(f"qimu monitor: the port went away: {e}", file=sys.stderr)
    finally:
        reader.close()
    print(summary(reader, stats), flush=True)
    return 0


def loop_plain(reader: stream.Reader, stats: "Stats", limit: stream.RunLimit) -> None:
    next_line = time.monotonic() + 1.0
    while True:
        frames = reader.poll()
        now = time.monotonic()
        stats.add(frames, now)
        if limit.reached(reader.decoder.counters.frames, now):
            return
        if now >= next_line:
            print(status_line(reader, stats, now), flush=True)
            next_line = now + 1.0


def loop_live(reader: stream.Reader, stats: "Stats", limit: stream.RunLimit,
              refresh: float) -> None:
    from rich.live import Live

    period = 1.0 / max(refresh, 0.5)
    with Live(render(reader, stats, time.monotonic()), auto_refresh=False,
              transient=False) as live:
        next_draw = 0.0
        while True:
            frames = reader.poll()
            now = time.monotonic()
            stats.add(frames, now)
            if limit.reached(reader.decoder.counters.frames, now):
                live.update(render(reader, stats, now), refresh=True)
                return
            if now >= next_draw:
                live.update(render(reader, stats, now), refresh=True)
                next_draw = now + period
