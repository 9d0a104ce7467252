# SPDX-License-Identifier: MIT
"""`qimu replay`: the qimu filter over a trace, through the bindings (qimu.filter), written as a
trace with the estimate beside the truth (docs/trace-format.md, version 2).

run() is qimu-replay's filter run (ports/host/replay.c) in Python, with its conventions, so that
both give the same floats, bit for bit:
- the configuration: the defaults, then the trace header's earth_frame, gyr_range_rad_s,
  mag_rate_hz and rate_hz (as sample_rate_hz) where the caller did not give them, the header
  values read with strtof as C reads them (one rounding);
- time: the first sample steps by 1 / sample_rate_hz; every later one by the difference of its
  t and the previous row's t, in double, then rounded to float; with rate_hz given, every
  sample steps by 1 / rate_hz;
- 9d uses the magnetometer on the rows that have a sample, 6d never.
"""
import argparse
import math
from dataclasses import replace
from typing import Any, Mapping, Optional

import numpy as np

from qimu import trace
from qimu.errors import CliError
from qimu.hints import PathLike, SubParsers
from qimu.outputs import check_output_file

MODES = ("6d", "9d")


def config_for(tr: trace.Trace, earth_frame: Optional[str] = None,
               rate_hz: Optional[float] = None,
               overrides: Optional[Mapping[str, Any]] = None) -> "dict[str, Any]":
    """Filter keywords for a trace, as qimu-replay derives them (module docstring)."""
    from qimu.filter import parse_f32

    over = dict(overrides or {})
    cfg: "dict[str, Any]" = {}
    cfg["earth_frame"] = (earth_frame or tr.meta.get("earth_frame", "ENU")).upper()
    for key, field in (("gyr_range_rad_s", "gyro_range_rad_s"), ("mag_rate_hz", "mag_rate_hz")):
        if key in tr.meta:
            cfg[field] = parse_f32(tr.meta[key])
    if rate_hz is not None:
        cfg["sample_rate_hz"] = rate_hz
    elif "rate_hz" in tr.meta:
        cfg["sample_rate_hz"] = parse_f32(tr.meta["rate_hz"])
    cfg.update(over)
    return cfg


def run(tr: trace.Trace, arithmetic: str = "f32", mode: str = "9d",
        earth_frame: Optional[str] = None, rate_hz: Optional[float] = None,
        overrides: Optional[Mapping[str, Any]] = None) -> Any:
    """The filter over every row of tr: a qimu.filter.Batch (quat in earth_frame, by default
    the trace's)."""
    if mode not in MODES:
        raise ValueError(f"mode must be 6d or 9d, got {mode!r}")
    mag = tr.mag if mode == "9d" and tr.has_mag else None
    return filter_samples(tr.t, tr.gyr, tr.acc, mag, arithmetic,
                          config_for(tr, earth_frame, rate_hz, overrides), rate_hz is not None)


def filter_samples(t: Any, gyr: Any, acc: Any, mag: Any, arithmetic: str,
                   config: Mapping[str, Any], fixed_rate: bool = False) -> Any:
    """A new qimu.filter.Filter(arithmetic, **config) over samples at times t, with
    qimu-replay's time steps (module docstring): a Batch."""
    from qimu.filter import Batch, Filter

    f = Filter(arithmetic=arithmetic, **config)
    if fixed_rate:
        return f.update_batch(gyr, acc, mag)
    first = f.update_batch(gyr[:1], acc[:1], None if mag is None else mag[:1])
    rest = f.update_batch(gyr[1:], acc[1:], None if mag is None else mag[1:], dt=np.diff(t))
    return Batch(*(np.concatenate([a, b]) for a, b in zip(first, rest)))


def estimate_trace(tr: trace.Trace, out: Any, estimator: str, mode: str,
                   earth_frame: Optional[str] = None) -> trace.Trace:
    """tr with the estimate of out (a Batch) in its estimate columns and header keys."""
    meta = {k: v for k, v in tr.meta.items() if k not in trace.ESTIMATE_KEYS}
    meta["estimator"] = estimator
    meta["estimate_earth_frame"] = (earth_frame or tr.meta.get("earth_frame", "ENU")).upper()
    meta["estimate_mode"] = mode
    est = trace.Estimate(quat=out.quat, flags=np.asarray(out.flags, dtype=np.int64),
                         bias_rad_s=out.bias_rad_s)
    return replace(tr, meta=meta, estimate=est)


def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "replay", help="run the qimu filter over a trace; write the estimate as a trace",
        description="Run the qimu complementary filter (the C library, through its Python "
                    "bindings) over a trace and write a trace with the estimate in its "
                    "estimate columns beside the truth (docs/trace-format.md, version 2): "
                    "`qimu plot` and `qimu eval` take it. The same floats as qimu-replay.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu replay tests/data/vehicle.csv.gz -o vehicle-est.csv.gz\n"
               "  qimu replay --mode 6d --filter q30 trace.csv -o est.csv && "
               "qimu plot est.csv -o est.png")
    p.add_argument("trace", metavar="TRACE", help="trace file (.csv or .csv.gz)")
    p.add_argument("-o", "--output", required=True, metavar="FILE",
                   help="the estimate trace (.csv, or .csv.gz: compressed)")
    p.add_argument("--filter", choices=("f32", "q30"), default="f32",
                   help="float or fixed-point filter (default: %(default)s)")
    p.add_argument("--mode", choices=MODES, default="9d",
                   help="without or with the magnetometer, where the trace has one "
                        "(default: %(default)s)")
    p.add_argument("--frame", choices=("enu", "ned", "nwu"),
                   help="earth frame of the estimate (default: the trace's)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="fixed sample rate (default: per-sample dt from column t)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a float field of qimu_cf_config_f32 (repeatable), e.g. "
                        "--set tau_accel_s=3")
    p.set_defaults(func=_main)


def _overrides(items: "list[str]") -> "dict[str, float]":
    from qimu.filter import default_config, parse_f32

    fields = {k for k, v in default_config().items() if isinstance(v, float)}
    out = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq:
            raise CliError(f"--set needs NAME=VALUE, got {item!r}")
        if name not in fields:
            raise CliError(f"unknown config field in --set {item!r} (see qimu/cf_f32.h)")
        try:
            out[name] = parse_f32(value)
        except ValueError:
            raise CliError(f"bad number in --set {item!r}") from None
    return out


def _main(args: argparse.Namespace) -> int:
    check_output_file(args.output, trace.SUFFIXES, "-o")
    if args.rate is not None and not (args.rate > 0 and math.isfinite(args.rate)):
        raise CliError(f"--rate must be positive, got {args.rate:g}")
    over = _overrides(args.set)
    tr = read_trace(args.trace)
    frame = args.frame.upper() if args.frame else None
    try:
        out = run(tr, args.filter, args.mode, frame, args.rate, over)
    except ValueError as e:
        raise CliError(str(e)) from None
    mode = args.mode if tr.has_mag else "6d"
    words = [f"qimu replay --filter {args.filter} --mode {mode}"]
    words += [f"--rate {args.rate:g}"] if args.rate else []
    words += [f"--set {s}" for s in args.set]
    est = estimate_trace(tr, out, " ".join(words), mode, frame)
    try:
        trace.write(est, args.output)
    except OSError as e:
        raise CliError(f"{args.output}: {e.strerror or e}") from None
    print(f"wrote {args.output} ({len(tr)} samples, qimu-{args.filter} {mode})")
    return 0


def read_trace(path: PathLike) -> trace.Trace:
    """A trace for a command: its problems as one-line CliErrors."""
    try:
        return trace.read(path)
    except trace.TraceError as e:
        raise CliError(str(e)) from None
    except OSError as e:
        raise CliError(f"{path}: {e.strerror or e}") from None
