# SPDX-License-Identifier: MIT
"""The output of `qimu capture`: the samples kept compactly while the run goes, the progress
line, and at the end the summary, the trace (in SI units, with the header describing the part)
and the exit status."""
import argparse
import os
import sys
import time
from array import array
from typing import Optional, cast

import numpy as np

from qimu import sensors, trace
from qimu.capture.bus import Bus, Counters
from qimu.errors import CliError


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

    def add(self, t_ns: int, raw: sensors.RawSample, mag: Optional[sensors.Triple] = None) -> None:
        g, a, temp = raw
        self.t_ns.append(t_ns)
        self.raw.extend(g)
        self.raw.extend(a)
        self.temp.append(temp)
        self.mag.extend(mag or (0, 0, 0))
        self.has_mag.append(mag is not None)

    def times_s(self) -> np.ndarray:
        """Seconds from the first sample, rounded to the writer's microseconds and kept strictly
        increasing there (two samples within a microsecond would otherwise print alike)."""
        t_us = (np.frombuffer(self.t_ns, np.int64) - self.t_ns[0] + 500) // 1000
        k = np.arange(len(t_us))
        return (np.maximum.accumulate(t_us - k) + k) * 1e-6


def to_trace(samples: Samples, cfg: sensors.Config, meta: "dict[str, str]") -> trace.Trace:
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


def describe(cfg: sensors.Config, bus: Bus) -> str:
    """The header line naming the part, its ranges and rate (short: the C trace reader keeps
    header values of up to 159 characters)."""
    return (f"{cfg.part.title} at 0x{bus.address:02x} on {bus.path}, gyro +-{cfg.gyro.full_scale:g} "
            f"deg/s, accel +-{cfg.accel.full_scale:g} g, {cfg.rate_hz:g} Hz")


def sensitivity(cfg: sensors.Config) -> str:
    return f"gyro {cfg.gyro.sensitivity('deg/s')}, accel {cfg.accel.sensitivity('g')}"


def magnetometer(cfg: sensors.Config) -> str:
    m = cast(sensors.MagChip, cfg.mag)  # a configuration with a magnetometer
    return f"{m.title} at 0x{m.address:02x}, +-{m.range_ut:g} uT, {m.rate_hz:g} Hz"


def trace_meta(cfg: sensors.Config, bus: Bus, data_ready: str, samples: Samples,
               counters: Counters, earth_frame: str = "ENU") -> "dict[str, str]":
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

    def __init__(self, args: argparse.Namespace, cfg: sensors.Config, quiet: bool) -> None:
        self.progress = None
        self.total = args.samples if args.samples is not None else None
        if args.duration is not None and self.total is None:
            self.total = args.duration
        self.by_time = args.samples is None and args.duration is not None
        if quiet or not sys.stderr.isatty():
            return
        from rich.console import Console
        from rich.progress import (BarColumn, Progress, ProgressColumn, TextColumn,
                                   TimeElapsedColumn)
        columns: "list[ProgressColumn]" = [TextColumn(f"{cfg.part.title} {cfg.rate_hz:g} Hz")]
        if self.total is not None:
            columns.append(BarColumn())
        columns += [TimeElapsedColumn(), TextColumn("{task.fields[line]}")]
        self.progress = Progress(*columns, console=Console(stderr=True), transient=False)
        self.task = self.progress.add_task("capture", total=self.total, line="starting")
        self.progress.start()
        self.next = 0.0

    def update(self, samples: Samples, counters: Counters, elapsed_s: float, rate_hz: float,
               temp_c: float, force: bool = False) -> None:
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

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()


def finish(args: argparse.Namespace, bus: Bus, cfg: Optional[sensors.Config], samples: Samples,
           counters: Counters, lost: Optional[str], data_ready: str) -> int:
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
    assert cfg is not None  # samples come only from a configured part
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
