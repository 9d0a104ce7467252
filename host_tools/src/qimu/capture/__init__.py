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

The modules: bus (i2c-dev transfers, retries and counters), session (probe, configure, data
ready, the sampling loop), output (the samples, the progress line, the trace written at the
end); this one is the command line.
"""
import argparse
import math
import sys
from typing import Callable

from qimu import outputs, sensors, trace
from qimu.capture.bus import Bus, Counters, SensorLost, Stopped
from qimu.capture.output import Samples, Status, describe, finish, magnetometer, sensitivity
from qimu.capture.session import GpioWaiter, Poller, StopFlag, capture_loop, configure, probe
from qimu.errors import CliError
from qimu.hints import SubParsers

MAX_RATE_HZ = 1000.0       # polled from Python, one sample per data-ready keeps up to about this
DEFAULT_BUS = 1            # a Raspberry Pi's pins 3 and 5


def _address(text):
    try:
        v = int(text, 0)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a 7-bit address such as 0x68, got {text!r}") \
            from None
    if not 0x03 <= v <= 0x77:
        raise argparse.ArgumentTypeError(f"7-bit I2C addresses are 0x03..0x77, not {text}")
    return v


def _positive(kind: "type[float] | type[int]") -> Callable[[str], float]:
    def parse(text: str) -> float:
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


def add_parser(subparsers: SubParsers) -> None:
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


def run(args: argparse.Namespace) -> int:
    if args.rate > MAX_RATE_HZ * (1 + sensors.RATE_TOLERANCE):
        raise CliError(f"--rate {args.rate:g}: capture keeps up to {MAX_RATE_HZ:g} Hz "
                       "(one transfer per sample from Python)")
    outputs.check_output_file(args.output, trace.SUFFIXES)
    if args.gpio_line is not None:
        GpioWaiter.load()
    stop = StopFlag()
    counters = Counters()
    bus = Bus(args.bus, args.lost_after, counters, stop)
    waiter: "Poller | GpioWaiter | None" = None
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
