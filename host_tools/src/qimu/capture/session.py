# SPDX-License-Identifier: MIT
"""The sensor session of `qimu capture`: the part probed and configured, data ready waited for
(the status register polled, or a GPIO line's edges), and the loop that reads one sample per
data-ready until a limit, a stop request or the loss of the sensor."""
import argparse
import math
import signal
import time
from typing import TYPE_CHECKING, Any, Optional

from qimu import sensors
from qimu.capture.bus import Bus, Counters, SensorLost
from qimu.errors import CliError

if TYPE_CHECKING:
    from qimu.capture.output import Samples, Status

SILENT_PERIODS = 20        # no sample for this many periods: check the part's configuration
SILENT_MIN_S = 0.2
POLL_EARLY = 0.5           # start polling this fraction of a period before a sample is due
POLL_STEP = 0.0625         # then poll every this fraction of a period


# ---------------------------------------------------------------------------------------------
# The part: probe, configure, check.
# ---------------------------------------------------------------------------------------------
def probe(bus: Bus, address: Optional[int], wanted: str) -> sensors.Part:
    """The part at address, or at the first address where a supported part answers (another
    device, such as a real-time clock at 0x68, is passed over)."""
    names = ", ".join(f"{p.name} 0x{p.who_am_i:02x}" for p in sensors.PARTS.values())
    found = []
    silent = []
    for addr, reg in sensors.probe_plan(address):
        if addr in silent:
            continue
        bus.address = addr
        before = dict(bus.counters.errors), bus.counters.retries
        try:
            # A few tries only: an empty address should not cost --lost-after seconds.
            who = bus.read(reg, 1, attempts=3)[0]
        except SensorLost:
            # Nothing there: its NACKs are no errors of the sensor this run reads.
            bus.counters.errors, bus.counters.retries = before
            bus.in_error = False
            silent.append(addr)
            continue
        part = sensors.identify(who, reg)
        if wanted != "auto":
            w = sensors.NAMES[wanted]
            if part is not None and (w.who_am_i_reg, w.who_am_i) == (reg, who):
                part = w  # the part with the magnetometer named beside it
        if part is None:
            found.append(f"0x{who:02x} in register 0x{reg:02x} at 0x{addr:02x}")
            continue
        if wanted != "auto" and part is not sensors.NAMES[wanted]:
            raise CliError(f"the device at 0x{addr:02x} on {bus.path} is an {part.title} "
                           f"(WHO_AM_I 0x{who:02x}), not {sensors.NAMES[wanted].title}")
        return part
    if not found:
        raise CliError(f"no device answers on {bus.path} at "
                       + " or ".join(f"0x{a:02x}" for a in silent))
    raise CliError(f"no supported part on {bus.path}: {', '.join(found)} (supported: {names})")


def configure(bus: Bus, cfg: sensors.Config) -> None:
    """Writes the setup (reset first), then reads every register back."""
    write_setup(bus, cfg)
    bad = mismatches(bus, cfg)
    if bad:
        raise CliError(f"{cfg.part.title} does not keep its configuration: " + bad)


def write_setup(bus: Bus, cfg: sensors.Config) -> None:
    for step in cfg.setup:
        bus.write(step.reg, step.value, address=step.addr)
        if step.delay_us:
            time.sleep(step.delay_us * 1e-6)


def mismatches(bus: Bus, cfg: sensors.Config) -> str:
    """'' when the part's registers hold cfg, else what differs."""
    out = []
    for step in cfg.setup:
        if step.verify:
            got = bus.read(step.reg, 1, address=step.addr)[0]
            if got != step.value:
                out.append(f"register 0x{step.reg:02x} reads 0x{got:02x}, wrote 0x{step.value:02x}")
    return "; ".join(out)


def recheck(bus: Bus, cfg: sensors.Config, counters: Counters) -> bool:
    """After the device stopped answering, or stopped delivering samples: is it still the part,
    and does it still hold the configuration? Configures it again when it does not (True)."""
    counters.reprobes += 1
    who = bus.read(cfg.part.who_am_i_reg, 1)[0]
    if who != cfg.part.who_am_i:
        raise SensorLost(f"the device now has WHO_AM_I 0x{who:02x}, not the "
                         f"{cfg.part.title}'s 0x{cfg.part.who_am_i:02x}")
    if not mismatches(bus, cfg):
        return False
    counters.reconfigures += 1
    write_setup(bus, cfg)
    return True


# ---------------------------------------------------------------------------------------------
# Data ready: polling the status register, or a GPIO line's edges.
# ---------------------------------------------------------------------------------------------
class Poller:
    """Reads the status register until it flags a new sample. Returns the time (monotonic ns)
    just before the read that saw it, or None when timeout_s passed without one.

    It sleeps until half a period before the next sample is due (POLL_EARLY: a late wake-up
    on a busy machine, or a part whose clock runs fast, still finds the sample waiting), then
    reads the status every POLL_STEP of a period: a timestamp is late by at most one step plus
    a transfer, and the bus carries a few status reads per sample instead of a dozen (measured
    at 1 kHz on a loaded machine: 1.5 to 2 per sample instead of 4, as many samples caught)."""

    def __init__(self, bus: Bus, cfg: sensors.Config) -> None:
        self.bus, self.cfg = bus, cfg
        self.period_ns = 1e9 / cfg.rate_hz
        # time.sleep does not go much below 0.1 ms.
        self.step_s = min(max(POLL_STEP / cfg.rate_hz, 1e-4), 0.005)
        self.last_ns: Optional[int] = None

    def wait(self, timeout_s: float) -> Optional[int]:
        end = time.monotonic() + timeout_s
        part = self.cfg.part
        if self.last_ns is not None:
            early_ns = self.last_ns + (1 - POLL_EARLY) * self.period_ns - time.monotonic_ns()
            if early_ns > 0:
                time.sleep(min(early_ns * 1e-9, timeout_s))
        while True:
            t = time.monotonic_ns()
            if part.data_ready(self.bus.read(part.status_reg, 1)[0]):
                self.last_ns = t
                return t
            if self.bus.nacked or time.monotonic() >= end:
                return None
            time.sleep(self.step_s)

    def close(self) -> None:
        pass


class GpioWaiter:
    """Rising edges of the part's INT pin on a GPIO line (gpiod 2.x); the kernel's edge
    timestamp (CLOCK_MONOTONIC, the clock of time.monotonic_ns) is the sample time."""

    @staticmethod
    def load() -> Any:
        """The gpiod module (2.x), or a CliError saying what is missing."""
        try:
            import gpiod
        except ImportError:
            raise CliError("--gpio-line needs the Python package gpiod 2.x "
                           "(pip install gpiod), or leave it out to poll") from None
        if not hasattr(gpiod, "request_lines"):
            raise CliError(f"--gpio-line needs gpiod 2.x; this is gpiod "
                           f"{getattr(gpiod, '__version__', '1.x')}")
        return gpiod

    def __init__(self, chip: str, line: int, poller: Poller) -> None:
        gpiod = self.load()
        from gpiod.line import Edge
        path = chip if chip.startswith("/") else f"/dev/{chip}"
        try:
            self.request = gpiod.request_lines(
                path, consumer="qimu capture",
                config={line: gpiod.LineSettings(edge_detection=Edge.RISING)})
        except (OSError, ValueError) as e:
            raise CliError(f"cannot request line {line} of {path}: {e}") from None
        self.poller = poller

    def wait(self, timeout_s: float) -> Optional[int]:
        if self.request.wait_edge_events(timeout_s):
            events = self.request.read_edge_events()
            if events:
                # Reading the status register also clears the part's flag for the next one.
                self.poller.bus.read(self.poller.cfg.part.status_reg, 1)
                return events[-1].timestamp_ns
        # No edge: the line may be miswired or stuck; the status register still tells.
        t = self.poller.wait(0)
        if t is not None:
            self.poller.bus.counters.gpio_misses += 1
        return t

    def close(self) -> None:
        self.request.release()


# ---------------------------------------------------------------------------------------------
# The loop
# ---------------------------------------------------------------------------------------------
class StopFlag:
    """Set by SIGINT / SIGTERM: the loop finishes the file instead of dying mid-write."""

    def __init__(self):
        self.requested = False
        self.signal = None

    def __call__(self, signum, frame):
        self.requested = True
        self.signal = signum

    def install(self) -> None:
        self._old = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def missed(t_before: Optional[int], t: int, period_ns: float) -> int:
    """Samples missing between two timestamps, by the nominal period."""
    return 0 if t_before is None else max(round((t - t_before) / period_ns) - 1, 0)


def capture_loop(args: argparse.Namespace, bus: Bus, cfg: sensors.Config,
                 waiter: "Poller | GpioWaiter", samples: "Samples", counters: Counters,
                 status: "Status", stop: "StopFlag") -> Optional[str]:
    """Samples until a limit, a stop request or the loss of the sensor (returned as text)."""
    period_ns = 1e9 / cfg.rate_hz
    silent_s = max(SILENT_MIN_S, SILENT_PERIODS / cfg.rate_hz)
    start = time.monotonic()
    last_sample = start
    prev_data = None
    temp_c = math.nan
    rate = 0.0
    while not stop.requested:
        now = time.monotonic()
        if args.duration is not None and now - start >= args.duration:
            break
        if args.samples is not None and len(samples) >= args.samples:
            break
        t = waiter.wait(min(silent_s, args.lost_after))
        data = None if t is None or bus.nacked else bus.read(cfg.part.data_reg, cfg.part.data_len)
        if bus.nacked:
            # It stopped answering and is back: perhaps reset. The sample counts only if the
            # part still holds the configuration it was read with.
            bus.nacked = False
            if recheck(bus, cfg, counters) or data is None:
                continue
        if t is None:
            if time.monotonic() - last_sample >= args.lost_after:
                return (f"no new sample for {time.monotonic() - last_sample:.2f} s "
                        "(data ready stopped)")
            recheck(bus, cfg, counters)  # silent: still the part, still configured?
            continue
        assert data is not None  # read above: a sample is ready and the part answered
        raw = cfg.part.decode(data)
        if cfg.part.invalid(raw):
            counters.invalid += 1
            continue
        mag = None
        if cfg.mag is not None:
            mag = cfg.mag.decode(bus.read(cfg.mag.read_reg, cfg.mag.read_len,
                                          address=cfg.mag.address))
        last_sample = time.monotonic()
        n = len(samples)
        if n and data == prev_data:
            # The same bytes flagged again: the previous read already got this newer sample
            # (it came between that status read and that data read), so its time is this one
            # and the sample before it was missed. (Two real samples with all 14 bytes equal
            # become one, at the later time: the same values over the same time.)
            before = samples.t_ns[-2] if n > 1 else None
            counters.gaps += missed(before, t, period_ns) - missed(before, samples.t_ns[-1],
                                                                    period_ns)
            samples.t_ns[-1] = t
            counters.repeats += 1
            continue
        counters.gaps += missed(samples.t_ns[-1] if n else None, t, period_ns)
        if n:
            rate = 1e9 * n / (t - samples.t_ns[0])  # mean over the run
        samples.add(t, raw, mag)
        prev_data = data
        temp_c = cfg.part.temperature_c(raw[2])
        status.update(samples, counters, last_sample - start, rate, temp_c)
    status.update(samples, counters, time.monotonic() - start, rate, temp_c, force=True)
    return None
