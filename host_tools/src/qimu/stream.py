# SPDX-License-Identifier: MIT
"""Reading the orientation stream from a serial port or any pyserial URL, surviving unplugging.

Shared by `qimu monitor` and `qimu record`: the port options (as pyserial's miniterm has them)
and a reader that reopens the port when the device vanishes and comes back.
"""
import argparse
import time
from typing import Any, Callable, Optional

import serial

from qimu import wire
from qimu.errors import CliError

PARITIES = {"N": serial.PARITY_NONE, "E": serial.PARITY_EVEN, "O": serial.PARITY_ODD,
            "M": serial.PARITY_MARK, "S": serial.PARITY_SPACE}
STOPBITS = {"1": serial.STOPBITS_ONE, "1.5": serial.STOPBITS_ONE_POINT_FIVE,
            "2": serial.STOPBITS_TWO}


PORT_HELP = ("serial device (/dev/ttyUSB0) or pyserial URL (loop://, socket://HOST:PORT, "
             "rfc2217://HOST:PORT)")


def add_port_arguments(parser: argparse.ArgumentParser,
                       positional: bool = True) -> argparse.ArgumentParser:
    """PORT (unless positional is False: the command names the port its own way) and the
    serial line options, in their own argument group."""
    if positional:
        parser.add_argument("port", metavar="PORT", help=PORT_HELP)
    group = parser.add_argument_group("serial port")
    group.add_argument("-b", "--baud", type=int, default=921600,
                       help="baud rate (default: %(default)s)")
    group.add_argument("--bytesize", type=int, choices=(5, 6, 7, 8), default=8,
                       help="data bits (default: %(default)s)")
    group.add_argument("--parity", choices=sorted(PARITIES), default="N",
                       help="parity (default: %(default)s)")
    group.add_argument("--stopbits", choices=sorted(STOPBITS), default="1",
                       help="stop bits (default: %(default)s)")
    group.add_argument("--rtscts", action="store_true", help="RTS/CTS flow control")
    group.add_argument("--xonxoff", action="store_true",
                       help="software flow control (never with binary frames)")
    group = parser.add_argument_group("stream")
    group.add_argument("--line", action="store_true",
                       help="read the secondary text line mode instead of binary frames")
    group.add_argument("--no-reopen", action="store_true",
                       help="stop when the port vanishes instead of waiting for it to return")
    return parser


def add_run_arguments(parser: argparse.ArgumentParser) -> "argparse._ArgumentGroup":
    """--count and --duration, in a 'run' group (returned for more options)."""
    group = parser.add_argument_group("run")
    group.add_argument("-n", "--count", type=int, default=None,
                       help="stop after this many good frames (default: run until Ctrl-C)")
    group.add_argument("--duration", type=float, default=None,
                       help="stop after this many seconds (default: run until Ctrl-C)")
    return group


class RunLimit:
    """When to stop: after --count good frames or --duration seconds (checked as given)."""

    def __init__(self, args: argparse.Namespace) -> None:
        if args.count is not None and args.count <= 0:
            raise CliError("--count must be positive")
        if args.duration is not None and not args.duration > 0:
            raise CliError("--duration must be positive")
        self.count = args.count
        self.end = None if args.duration is None else time.monotonic() + args.duration

    def reached(self, frames: int, now: float) -> bool:
        return (self.count is not None and frames >= self.count) or \
            (self.end is not None and now >= self.end)


def port_settings(args: argparse.Namespace) -> "dict[str, Any]":
    if args.baud <= 0:
        raise CliError(f"baud rate must be positive, not {args.baud}")
    if args.xonxoff and not args.line:
        raise CliError("--xonxoff would eat bytes 0x11 and 0x13 of binary frames; use --rtscts")
    return {"baudrate": args.baud, "bytesize": args.bytesize, "parity": PARITIES[args.parity],
            "stopbits": STOPBITS[args.stopbits], "rtscts": args.rtscts, "xonxoff": args.xonxoff}


class LineDecoder:
    """Line mode: one Orientation per text line; no sequence numbers, so nothing is 'lost'."""

    def __init__(self):
        self.counters = wire.Counters()
        self._partial = b""

    pending = property(lambda self: len(self._partial))

    def reset_sequence(self) -> None:
        pass

    def feed(self, data: bytes) -> "list[wire.Frame]":
        lines = (self._partial + data).split(b"\n")
        self._partial = lines.pop()
        if len(self._partial) > 4 * wire.LINE_MAX:
            self._partial = b""
            self.counters.oversize += 1
        frames = []
        for line in lines:
            m = wire.parse_line(line)
            if m is None:
                if line.strip():
                    self.counters.framing_errors += 1
                continue
            self.counters.frames += 1
            frames.append(wire.Frame(wire.VERSION, wire.TYPE_ORIENTATION, 0, 0, m.pack()))
        return frames

    def flush(self) -> None:
        if self._partial:
            self.counters.truncated += 1
        self._partial = b""


class Reader:
    """Reads frames from PORT; reopens it when it vanishes (unless reopen is False).

    poll() returns the frames that arrived (maybe none) within about `timeout` seconds. The
    state is 'open' or 'waiting' (the port is gone, retrying every `retry_s`).
    """

    def __init__(self, port: str, settings: "dict[str, Any]", line: bool = False,
                 reopen: bool = True, timeout: float = 0.05, retry_s: float = 0.2,
                 tap: Optional[Callable[[bytes], Any]] = None) -> None:
        self.port = port
        self.tap = tap  # called with every chunk of bytes received
        self.settings = settings
        self.reopen = reopen
        self.timeout = timeout
        self.retry_s = retry_s
        self.decoder = LineDecoder() if line else wire.Decoder()
        self.reopens = 0
        self.bytes = 0
        self.error = None
        self._ser: Any = None  # a serial.Serial while open
        self._next_try = 0.0
        self._open(first=True)

    @property
    def state(self) -> str:
        return "open" if self._ser is not None else "waiting"

    def _open(self, first=False):
        try:
            self._ser = serial.serial_for_url(self.port, timeout=self.timeout, **self.settings)
        except (serial.SerialException, ValueError, OSError) as e:
            if first:
                raise CliError(f"cannot open {self.port}: {one_line(e)}") from None
            self._ser = None
            self._next_try = time.monotonic() + self.retry_s
            return False
        if not first:
            self.reopens += 1
        return True

    def _lost_port(self, e):
        self.error = one_line(e)
        try:
            self._ser.close()
        except (serial.SerialException, OSError):
            pass
        self._ser = None
        # The partial frame is gone with the device; the sequence restarts from what comes back.
        self.decoder.flush()
        self.decoder.reset_sequence()
        if not self.reopen:
            raise EOFError(self.error)
        self._next_try = time.monotonic() + self.retry_s

    def poll(self) -> "list[wire.Frame]":
        if self._ser is None:
            delay = self._next_try - time.monotonic()
            if delay > 0:
                time.sleep(min(delay, self.timeout))
                return []
            if not self._open():
                return []
        try:
            data = self._ser.read(max(1, self._ser.in_waiting))
        except (serial.SerialException, OSError) as e:
            self._lost_port(e)
            return []
        self.bytes += len(data)
        if self.tap is not None and data:
            self.tap(data)
        return self.decoder.feed(data)

    def close(self) -> None:
        if self._ser is not None:
            self._ser.close()
            self._ser = None


def one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__
