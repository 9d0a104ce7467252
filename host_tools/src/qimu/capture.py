# SPDX-License-Identifier: MIT
"""`qimu capture -o FILE`: record a supported IMU straight from Linux i2c-dev into a trace.

The part is probed by WHO_AM_I (qimu.sensors holds the register maps, the same as the C
drivers'), reset and configured, then read one sample per data-ready: by polling its status
register, or by waiting on a GPIO line through the `gpiod` package (2.x) when one is given. Each
sample is timestamped with time.monotonic_ns (the kernel's edge timestamp on a GPIO line) and
written in SI units to the trace format (docs/trace-format.md) when the run ends: on --samples,
--duration, Ctrl-C, SIGTERM, or when the sensor is lost.

Bus errors (EIO, NACK, timeouts, short transfers) are retried with exponential back-off and
counted. A device that stops answering and comes back is probed again and, when its registers no
longer hold the configuration (it was reset or power cycled), configured again. A sensor that
stays silent for --lost-after seconds is lost: the samples so far are written and the exit
status is 1.
"""
import argparse
import errno
import fcntl
import math
import os
import signal
import sys
import time
from array import array
from dataclasses import dataclass, field

import numpy as np

from qimu import outputs, sensors, trace
from qimu.errors import CliError

MAX_RATE_HZ = 1000.0       # polled from Python, one sample per data-ready keeps up to about this
DEFAULT_BUS = 1            # a Raspberry Pi's pins 3 and 5
BACKOFF_FIRST_S = 0.001    # the first retry waits this long, each further one twice as long
BACKOFF_MAX_S = 0.064
SILENT_PERIODS = 20        # no sample for this many periods: check the part's configuration
SILENT_MIN_S = 0.2
POLL_EARLY = 0.5           # start polling this fraction of a period before a sample is due
POLL_STEP = 0.0625         # then poll every this fraction of a period

# errno -> counter name. ENXIO and EREMOTEIO are what i2c adapters return for a missing ACK.
ERROR_KINDS = {errno.EIO: "io", errno.ENXIO: "nack", errno.EREMOTEIO: "nack",
               errno.ETIMEDOUT: "timeout", errno.EAGAIN: "arbitration"}
COUNTER_ORDER = ("nack", "io", "timeout", "short", "arbitration")


def _address(text):
    try:
        v = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a 7-bit address such as 0x68, got {text!r}") \
            from None
    if not 0x03 <= v <= 0x77:
        raise argparse.ArgumentTypeError(f"7-bit I2C addresses are 0x03..0x77, not {text}")
    return v


def _positive(kind):
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            v = -1
        if not v > 0 or not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
        return v
    return parse


def _bus_number(text):
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected the N of /dev/i2c-N, got {text!r}")
    return v


def add_parser(subparsers):
    p = subparsers.add_parser(
        "capture", help="record a supported IMU over Linux I2C into a trace file",
        description="Read a supported IMU directly over Linux i2c-dev (/dev/i2c-N, smbus2) and\n"
                    "write its raw samples with timestamps as a trace (docs/trace-format.md)\n"
                    "that qimu-replay and qimu eval read. Stops on Ctrl-C, --samples or\n"
                    "--duration and writes the file then; exit status 1 if the sensor is lost.\n\n"
                    "parts (--sensor, WHO_AM_I):\n"
                    + "".join(f"  {p.name:10s} {p.title}, 0x{p.who_am_i:02x}\n"
                              for p in sensors.PARTS.values()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
               "  qimu capture -o still.csv.gz --duration 60\n"
               "  qimu capture --bus 1 --address 0x69 --sensor icm42688p --rate 200 \\\n"
               "      --gyro-range 1000 --accel-range 4 -o walk.csv.gz\n"
               "  qimu capture --gpio-chip gpiochip0 --gpio-line 17 -o walk.csv  "
               "(data-ready on GPIO 17)")
    group = p.add_argument_group("sensor")
    group.add_argument("--bus", type=_bus_number, default=DEFAULT_BUS, metavar="N",
                       help="I2C bus: /dev/i2c-N (default: %(default)s)")
    group.add_argument("--address", type=_address, default=None, metavar="ADDR",
                       help="7-bit address (default: probe "
                            + ", ".join(dict.fromkeys(f"0x{a:02x}" for a, _ in
                                                      sensors.probe_plan())) + ")")
    group.add_argument("--sensor", choices=["auto", *sensors.NAMES], default="auto",
                       help="part to expect; auto takes whichever WHO_AM_I answers "
                            "(default: %(default)s)")
    group.add_argument("--mag-address", type=_address, default=None, metavar="ADDR",
                       help="address of the magnetometer of lsm6dsox+lis3mdl (default: 0x1c)")
    group = p.add_argument_group("configuration")
    group.add_argument("--rate", type=_positive(float), default=100.0, metavar="HZ",
                       help=f"output data rate: the part's nearest, if within "
                            f"{sensors.RATE_TOLERANCE * 100:g}%%, at most {MAX_RATE_HZ:g} "
                            "(default: %(default)g)")
    group.add_argument("--gyro-range", type=_positive(float), default=2000.0, metavar="DPS",
                       help="gyro full scale, +-deg/s (default: %(default)g)")
    group.add_argument("--accel-range", type=_positive(float), default=16.0, metavar="G",
                       help="accelerometer full scale, +-g (default: %(default)g)")
    group = p.add_argument_group("data ready")
    group.add_argument("--gpio-chip", default="gpiochip0", metavar="CHIP",
                       help="GPIO chip of --gpio-line, a name or /dev path (default: %(default)s)")
    group.add_argument("--gpio-line", type=int, default=None, metavar="OFFSET",
                       help="wait for the part's INT pin on this GPIO line (needs the Python "
                            "package gpiod 2.x; default: poll the status register)")
    group = p.add_argument_group("run")
    group.add_argument("-n", "--samples", type=_positive(int), default=None, metavar="N",
                       help="stop after this many samples (default: run until Ctrl-C)")
    group.add_argument("--duration", type=_positive(float), default=None, metavar="S",
                       help="stop after this many seconds (default: run until Ctrl-C)")
    group.add_argument("--lost-after", type=_positive(float), default=1.0, metavar="S",
                       help="the sensor is lost after this long without a good transfer or a "
                            "new sample (default: %(default)g)")
    group = p.add_argument_group("output")
    group.add_argument("-o", "--output", required=True, metavar="FILE",
                       help="trace file to write: .csv, or .csv.gz compressed")
    group.add_argument("--earth-frame", choices=trace.EARTH_FRAMES, default="ENU",
                       help="earth frame the trace names, for qimu-replay's output (a capture "
                            "has no truth; default: %(default)s)")
    group.add_argument("-q", "--quiet", action="store_true",
                       help="no start and progress lines")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------------------------------
# The bus: smbus2 on /dev/i2c-N, with retries, back-off and counters.
# ---------------------------------------------------------------------------------------------
class SensorLost(Exception):
    """No good transfer (or no new sample) for --lost-after seconds."""


@dataclass
class Counters:
    errors: dict = field(default_factory=lambda: {k: 0 for k in COUNTER_ORDER})
    retries: int = 0        # transfers repeated after an error
    recoveries: int = 0     # error runs that ended in a good transfer
    reprobes: int = 0       # WHO_AM_I read again after the device stopped answering
    reconfigures: int = 0   # setup written again because the registers had lost it
    gaps: int = 0           # samples missing by their timestamps (late reads)
    gpio_misses: int = 0    # data-ready seen in the status register without a GPIO edge
    invalid: int = 0        # samples the part marked invalid (a sensor not running)
    repeats: int = 0        # a sample read twice (a new one came between status and data)

    def total_errors(self):
        return sum(self.errors.values())

    def error_text(self):
        parts = [f"{k} {v}" for k, v in self.errors.items() if v]
        return ", ".join(parts) if parts else "none"


class Bus:
    """One device on /dev/i2c-N. read()/write() retry failed transfers with back-off and raise
    SensorLost when nothing good has come back for lost_after seconds."""

    def __init__(self, number, lost_after_s, counters, stop):
        import smbus2
        self.smbus2 = smbus2
        self.path = f"/dev/i2c-{number}"
        try:
            self.smbus = smbus2.SMBus(number)
        except FileNotFoundError:
            raise CliError(f"{self.path} does not exist (is i2c-dev loaded and the bus "
                           "enabled?)") from None
        except PermissionError:
            raise CliError(f"{self.path}: permission denied (join the group that owns it, "
                           "often i2c)") from None
        except OSError as e:
            raise CliError(f"cannot open {self.path}: {e.strerror}") from None
        try:
            funcs = self.smbus.funcs
        except OSError as e:
            self.smbus.close()
            raise CliError(f"{self.path}: I2C_FUNCS failed: {e.strerror}") from None
        # A combined write-register + read transfer where the adapter can do plain I2C, else
        # the SMBus I2C-block read (at most 32 bytes: every burst here is 14).
        self.plain_i2c = bool(funcs & smbus2.I2cFunc.I2C)
        if not self.plain_i2c and not funcs & smbus2.I2cFunc.SMBUS_READ_I2C_BLOCK:
            self.smbus.close()
            raise CliError(f"{self.path}: the adapter has neither plain I2C nor SMBus "
                           "I2C-block reads")
        self.address = None
        self.lost_after_s = lost_after_s
        self.counters = counters
        self.stop = stop
        self.last_error = None
        self.in_error = False
        self.nacked = False   # the current error run had a missing ACK: the part may be new

    def close(self):
        self.smbus.close()

    def _read_once(self, reg, n, address):
        s2 = self.smbus2.smbus2
        if self.plain_i2c:
            # Register pointer write and read in one combined transfer (repeated start).
            msg_w = self.smbus2.i2c_msg.write(address, [reg])
            msg_r = self.smbus2.i2c_msg.read(address, n)
            done = fcntl.ioctl(self.smbus.fd, s2.I2C_RDWR,
                               s2.i2c_rdwr_ioctl_data.create(msg_w, msg_r))
            if done != 2:
                raise _Short(f"{done} of 2 messages")
            return bytes(msg_r)
        # smbus2's read_i2c_block_data hides how many bytes came back (block[0]): the same
        # ioctl with its structures, looking at that count.
        self.smbus._set_address(address)
        msg = s2.i2c_smbus_ioctl_data.create(read_write=s2.I2C_SMBUS_READ, command=reg,
                                             size=s2.I2C_SMBUS_I2C_BLOCK_DATA)
        msg.data.contents.byte = n
        fcntl.ioctl(self.smbus.fd, s2.I2C_SMBUS, msg)
        got = msg.data.contents.block[0]
        if got != n:
            raise _Short(f"{got} of {n} bytes")
        return bytes(msg.data.contents.block[1:n + 1])

    def _write_once(self, reg, value, address):
        self.smbus.write_byte_data(address, reg, value)

    def _transfer(self, fn, *args, attempts=None):
        """fn(*args) with retries; attempts=None retries until lost_after_s has passed."""
        start = None
        delay = BACKOFF_FIRST_S
        tries = 0
        while True:
            try:
                result = fn(*args)
            except (OSError, _Short) as e:
                kind = "short" if isinstance(e, _Short) else ERROR_KINDS.get(e.errno)
                if kind is None and e.errno == errno.EBUSY:
                    raise CliError(f"{self.path} address 0x{self.address:02x} is in use by a "
                                   "kernel driver (unbind it first)") from None
                if kind is None:
                    raise CliError(f"{self.path} address 0x{self.address:02x}: "
                                   f"{os.strerror(e.errno)}") from None
                self.counters.errors[kind] += 1
                self.last_error = f"{kind}: {e}"
                self.in_error = True
                self.nacked |= kind == "nack"
                tries += 1
                now = time.monotonic()
                start = now if start is None else start
                if self.stop.requested:
                    raise Stopped() from None
                if (attempts is not None and tries >= attempts) or \
                        now - start >= self.lost_after_s:
                    raise SensorLost(f"no good transfer for {now - start:.2f} s "
                                     f"(last error {self.last_error})") from None
                self.counters.retries += 1
                time.sleep(delay)
                delay = min(2 * delay, BACKOFF_MAX_S)
                continue
            if self.in_error:
                self.counters.recoveries += 1
                self.in_error = False
            return result

    def read(self, reg, n, attempts=None, address=None):
        """n bytes from reg of the part (or of the chip at address)."""
        return self._transfer(self._read_once, reg, n, address or self.address,
                              attempts=attempts)

    def write(self, reg, value, address=None):
        return self._transfer(self._write_once, reg, value, address or self.address)


class Stopped(Exception):
    """Ctrl-C or SIGTERM while a transfer was being retried."""


class _Short(Exception):
    """A transfer that moved fewer bytes or messages than asked."""


# ---------------------------------------------------------------------------------------------
# The part: probe, configure, check.
# ---------------------------------------------------------------------------------------------
def probe(bus, address, wanted):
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


def configure(bus, cfg):
    """Writes the setup (reset first), then reads every register back."""
    write_setup(bus, cfg)
    bad = mismatches(bus, cfg)
    if bad:
        raise CliError(f"{cfg.part.title} does not keep its configuration: " + bad)


def write_setup(bus, cfg):
    for step in cfg.setup:
        bus.write(step.reg, step.value, address=step.addr)
        if step.delay_us:
            time.sleep(step.delay_us * 1e-6)


def mismatches(bus, cfg):
    """'' when the part's registers hold cfg, else what differs."""
    out = []
    for step in cfg.setup:
        if step.verify:
            got = bus.read(step.reg, 1, address=step.addr)[0]
            if got != step.value:
                out.append(f"register 0x{step.reg:02x} reads 0x{got:02x}, wrote 0x{step.value:02x}")
    return "; ".join(out)


def recheck(bus, cfg, counters):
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

    def __init__(self, bus, cfg):
        self.bus, self.cfg = bus, cfg
        self.period_ns = 1e9 / cfg.rate_hz
        # time.sleep does not go much below 0.1 ms.
        self.step_s = min(max(POLL_STEP / cfg.rate_hz, 1e-4), 0.005)
        self.last_ns = None

    def wait(self, timeout_s):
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

    def close(self):
        pass


class GpioWaiter:
    """Rising edges of the part's INT pin on a GPIO line (gpiod 2.x); the kernel's edge
    timestamp (CLOCK_MONOTONIC, the clock of time.monotonic_ns) is the sample time."""

    @staticmethod
    def load():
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

    def __init__(self, chip, line, poller):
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

    def wait(self, timeout_s):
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

    def close(self):
        self.request.release()


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
class StopFlag:
    """Set by SIGINT / SIGTERM: the loop finishes the file instead of dying mid-write."""

    def __init__(self):
        self.requested = False
        self.signal = None

    def __call__(self, signum, frame):
        self.requested = True
        self.signal = signum

    def install(self):
        self._old = {s: signal.signal(s, self) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore(self):
        for s, h in self._old.items():
            signal.signal(s, h)


class Samples:
    """Compact storage: 8 bytes of time and 14 of raw values per sample."""

    def __init__(self):
        self.t_ns = array("q")
        self.raw = array("h")    # gx gy gz ax ay az per sample
        self.temp = array("h")
        self.mag = array("h")    # mx my mz per sample (0 without a new field)
        self.has_mag = array("b")

    def __len__(self):
        return len(self.t_ns)

    def add(self, t_ns, raw, mag=None):
        g, a, temp = raw
        self.t_ns.append(t_ns)
        self.raw.extend(g)
        self.raw.extend(a)
        self.temp.append(temp)
        self.mag.extend(mag or (0, 0, 0))
        self.has_mag.append(mag is not None)

    def times_s(self):
        """Seconds from the first sample, rounded to the writer's microseconds and kept strictly
        increasing there (two samples within a microsecond would otherwise print alike)."""
        t_us = (np.frombuffer(self.t_ns, np.int64) - self.t_ns[0] + 500) // 1000
        k = np.arange(len(t_us))
        return (np.maximum.accumulate(t_us - k) + k) * 1e-6


def to_trace(samples, cfg, meta):
    n = len(samples)
    raw = np.frombuffer(samples.raw, np.int16).reshape(n, 6).astype(float)
    mag = np.full((n, 3), np.nan)
    if cfg.mag is not None:
        has = np.frombuffer(samples.has_mag, np.int8).astype(bool)
        mag[has] = np.frombuffer(samples.mag, np.int16).reshape(n, 3)[has] * cfg.mag.ut_per_lsb
    return trace.Trace(
        t=samples.times_s(), gyr=raw[:, 0:3] * cfg.gyro_rad_s_per_lsb,
        acc=raw[:, 3:6] * cfg.accel_m_s2_per_lsb, mag=mag,
        quat=np.full((n, 4), np.nan), truth_valid=np.zeros(n, bool),
        evaluate=np.zeros(n, bool), at_rest=np.zeros(n, bool), meta=meta)


def describe(cfg, bus):
    """The header line naming the part, its ranges and rate (short: the C trace reader keeps
    header values of up to 159 characters)."""
    return (f"{cfg.part.title} at 0x{bus.address:02x} on {bus.path}, gyro +-{cfg.gyro.full_scale:g} "
            f"deg/s, accel +-{cfg.accel.full_scale:g} g, {cfg.rate_hz:g} Hz")


def sensitivity(cfg):
    return f"gyro {cfg.gyro.sensitivity('deg/s')}, accel {cfg.accel.sensitivity('g')}"


def magnetometer(cfg):
    m = cfg.mag
    return f"{m.title} at 0x{m.address:02x}, +-{m.range_ut:g} uT, {m.rate_hz:g} Hz"


def trace_meta(cfg, bus, data_ready, samples, counters, earth_frame="ENU"):
    temps = np.frombuffer(samples.temp, np.int16)
    meta = {
        "earth_frame": earth_frame,
        "rate_hz": f"{cfg.rate_hz:g}",
        "source": "recorded",
        "capture": describe(cfg, bus),
        "sensitivity": sensitivity(cfg),
        "data_ready": data_ready,
        "sensor": cfg.part.title,
        "device": f"{bus.path} address 0x{bus.address:02x}",
        "sensor_frame": f"x y z as marked on the {cfg.part.title} package",
        "gyr_range_rad_s": f"{cfg.gyro_range_rad_s:.6f}",
        "acc_range_m_s2": f"{cfg.accel_range_m_s2:.6f}",
        "gyr_lsb_rad_s": f"{cfg.gyro_rad_s_per_lsb:.9g}",
        "acc_lsb_m_s2": f"{cfg.accel_m_s2_per_lsb:.9g}",
        "date": time.strftime("%Y-%m-%d"),
        "i2c_errors": f"{counters.error_text()}; retries {counters.retries}, "
                      f"reconfigured {counters.reconfigures}",
    }
    if cfg.mag is not None:
        meta.update({"magnetometer": magnetometer(cfg), "mag_rate_hz": f"{cfg.mag.rate_hz:g}",
                     "mag_range_ut": f"{cfg.mag.range_ut:g}",
                     "mag_lsb_ut": f"{cfg.mag.ut_per_lsb:.9g}"})
    if len(temps):
        meta["temperature_c"] = f"{cfg.part.temperature_c(float(np.mean(temps))):.1f} (mean)"
    return meta


class Status:
    """The progress line on stderr (rich), refreshed a few times a second."""

    def __init__(self, args, cfg, quiet):
        self.progress = None
        self.total = args.samples if args.samples is not None else None
        if args.duration is not None and self.total is None:
            self.total = args.duration
        self.by_time = args.samples is None and args.duration is not None
        if quiet or not sys.stderr.isatty():
            return
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
        columns = [TextColumn(f"{cfg.part.title} {cfg.rate_hz:g} Hz")]
        if self.total is not None:
            columns.append(BarColumn())
        columns += [TimeElapsedColumn(), TextColumn("{task.fields[line]}")]
        self.progress = Progress(*columns, console=Console(stderr=True), transient=False)
        self.task = self.progress.add_task("capture", total=self.total, line="starting")
        self.progress.start()
        self.next = 0.0

    def update(self, samples, counters, elapsed_s, rate_hz, temp_c, force=False):
        if self.progress is None:
            return
        now = time.monotonic()
        if now < self.next and not force:
            return
        self.next = now + 0.25
        line = (f"samples {len(samples)}  rate {rate_hz:.1f} Hz  gaps {counters.gaps}  "
                f"i2c errors {counters.total_errors()}  temp {temp_c:.1f} degC")
        done = elapsed_s if self.by_time else len(samples)
        self.progress.update(self.task, completed=done, line=line)

    def close(self):
        if self.progress is not None:
            self.progress.stop()


def run(args):
    if args.rate > MAX_RATE_HZ * (1 + sensors.RATE_TOLERANCE):
        raise CliError(f"--rate {args.rate:g}: capture keeps up to {MAX_RATE_HZ:g} Hz "
                       "(one transfer per sample from Python)")
    outputs.check_output_file(args.output, trace.SUFFIXES)
    if args.gpio_line is not None:
        GpioWaiter.load()
    stop = StopFlag()
    counters = Counters()
    bus = Bus(args.bus, args.lost_after, counters, stop)
    waiter = None
    status = None
    samples = Samples()
    cfg = None
    lost = None
    data_ready = ""
    stop.install()
    try:
        part = probe(bus, args.address, args.sensor)
        try:
            cfg = part.config(args.rate, args.gyro_range, args.accel_range, args.mag_address)
        except sensors.ConfigError as e:
            raise CliError(str(e)) from None
        configure(bus, cfg)
        bus.nacked = False
        poller = Poller(bus, cfg)
        if args.gpio_line is not None:
            waiter = GpioWaiter(args.gpio_chip, args.gpio_line, poller)
            data_ready = f"GPIO line {args.gpio_line} of {args.gpio_chip}"
        else:
            waiter = poller
            data_ready = f"polling register 0x{part.status_reg:02x}"
        if not args.quiet:
            mag = f"; magnetometer {magnetometer(cfg)}" if cfg.mag is not None else ""
            print(f"capturing: {describe(cfg, bus)} ({sensitivity(cfg)}){mag}; data ready by "
                  f"{data_ready}", file=sys.stderr, flush=True)
        status = Status(args, cfg, args.quiet)
        lost = capture_loop(args, bus, cfg, waiter, samples, counters, status, stop)
    except SensorLost as e:
        lost = str(e)
    except Stopped:
        pass
    finally:
        if status is not None:
            status.close()
        if waiter is not None:
            waiter.close()
        bus.close()
    try:
        # A second Ctrl-C while the file is written does not cut it short.
        return finish(args, bus, cfg, samples, counters, lost, data_ready)
    finally:
        stop.restore()


def missed(t_before, t, period_ns):
    """Samples missing between two timestamps, by the nominal period."""
    return 0 if t_before is None else max(round((t - t_before) / period_ns) - 1, 0)


def capture_loop(args, bus, cfg, waiter, samples, counters, status, stop):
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


def finish(args, bus, cfg, samples, counters, lost, data_ready):
    """The summary line, the file, the exit status."""
    summary = (f"samples {len(samples)}, gaps {counters.gaps}, i2c errors "
               f"{counters.error_text()}, retries {counters.retries}, recovered "
               f"{counters.recoveries}, reprobed {counters.reprobes}, reconfigured "
               f"{counters.reconfigures}")
    if counters.repeats:
        summary += f", read twice {counters.repeats}"
    if counters.invalid:
        summary += f", invalid samples {counters.invalid}"
    if counters.gpio_misses:
        summary += f", data ready without a GPIO edge {counters.gpio_misses}"
    print(summary, flush=True)
    if lost is not None:
        print(f"qimu capture: sensor lost: {lost}", file=sys.stderr, flush=True)
    if len(samples) == 0:
        if lost is not None and cfg is None:
            raise CliError(f"the sensor was lost while setting it up: {lost}")
        print("qimu capture: no sample captured, no file written", file=sys.stderr)
        return 1
    tr = to_trace(samples, cfg, trace_meta(cfg, bus, data_ready, samples, counters,
                                           args.earth_frame))
    # Written beside the target and renamed over it: FILE is whole or untouched.
    folder, name = os.path.split(args.output)
    part_path = os.path.join(folder, f".{name}.{os.getpid()}.part{os.path.splitext(name)[1]}")
    try:
        trace.write(tr, part_path)
        os.replace(part_path, args.output)
    except OSError as e:
        if os.path.exists(part_path):
            os.unlink(part_path)
        raise CliError(f"cannot write {args.output}: {e.strerror}") from None
    print(f"wrote {len(tr)} rows to {args.output}", flush=True)
    return 1 if lost is not None else 0
