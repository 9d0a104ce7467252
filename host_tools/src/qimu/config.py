# SPDX-License-Identifier: MIT
"""`qimu config [--q30] [OPTIONS]`: a filter configuration as a C initializer.

Every field of qimu_cf_config_f32 (lib/include/qimu/cf_config.h) is an option, with the C
defaults (qimu_cf_config_default_f32). Without --q30 the output is a qimu_cf_config_f32
initializer; with --q30 it is the qimu_cf_config_q30 that qimu_cf_config_to_q30() computes from
that configuration, field by field, so that a Cortex-M0+ firmware can start the fixed-point
filter with no floating point at all (ports/cortex-m/examples).

The conversion is lib/src/cf_q30_config.c's, and the check is qimu_cf_config_check()'s
(lib/src/cf_config.c) followed by the fixed-point filter's own limits (cf_q30.h), all of it
evaluated here in IEEE single precision, operation by operation as the C code does (numpy
float32 scalars), so that the integers come out the same; make test-config-q30 compiles the
output with a C program that compares it with the library's conversion. A configuration the
library would refuse is a one-line error naming the option and the limit.
"""
import argparse
import math
import struct
import sys
from typing import Any, Dict, List, NamedTuple, Optional, Tuple

import numpy as np

from qimu.errors import CliError
from qimu.hints import SubParsers
from qimu.outputs import check_output_file

f32 = np.float32
FLT_MAX = f32(np.finfo(np.float32).max)
EARTH_FRAMES = {"enu": 0, "ned": 1, "nwu": 2}  # qimu_earth_frame (conventions.h)
EARTH_NAMES = {0: "QIMU_EARTH_ENU", 1: "QIMU_EARTH_NED", 2: "QIMU_EARTH_NWU"}
# cf_config.h bounds and cf_private.h constants, as the C float literals
RATE_LIMIT_HZ, GYRO_LIMIT, ACCEL_LIMIT, MAX_GAP_LIMIT = f32(1e5), f32(128.0), f32(256.0), f32(10.0)
STARTUP_TAUS, REST_LP_RATIO, OVERRANGE_FRACTION, GAIN_MAX = f32(5.0), f32(4.0), f32(0.98), f32(0.5)
TIME_MAX_S = f32(255.0)
GAIN_NAMES = ("accel", "fast", "rest", "bias", "mag")  # QIMU_CF_Q30_GAIN_* order (cf_q30.h)


class Field(NamedTuple):
    name: str      # the C field of qimu_cf_config_f32, in the struct's order
    default: str   # the C default, as qimu_cf_config_default_f32 writes it
    bound: np.float32  # qimu_cf_config_check's upper bound (ranges_ok), inclusive
    positive: bool  # > 0 (else >= 0)
    help: str


DEG = "0.017453293"  # the float `deg` of qimu_cf_config_default_f32
FIELDS = [
    Field("sample_rate_hz", "100", RATE_LIMIT_HZ, True, "sample rate of the updates [Hz]"),
    Field("tau_accel_s", "3", FLT_MAX, True, "time constant of the tilt correction [s]"),
    Field("tau_mag_s", "9", FLT_MAX, True, "time constant of the heading correction [s]"),
    Field("startup_s", "1", FLT_MAX, True, "length of the fast start-up phase [s]"),
    Field("bias_tau_motion_s", "100", FLT_MAX, False,
          "time constant of the gyro bias estimation in motion [s] (0 disables it)"),
    Field("rest_tau_s", "2", FLT_MAX, True, "rest detector's time constant [s]"),
    Field("bias_limit_rad_s", f"20*{DEG}", GYRO_LIMIT, False,
          "bias estimate limit per axis [rad/s]"),
    Field("rest_gyro_rad_s", f"2*{DEG}", GYRO_LIMIT, True,
          "rest: largest gyro deviation from its low-pass [rad/s]"),
    Field("rest_accel_m_s2", "0.5", ACCEL_LIMIT, True,
          "rest: largest accelerometer deviation from its low-pass [m/s^2]"),
    Field("rest_time_s", "1.5", FLT_MAX, False, "rest: how long both must hold [s]"),
    Field("accel_reject_rad", f"10*{DEG}", FLT_MAX, True,
          "acceleration rejection threshold [rad] (>= pi/2 disables)"),
    Field("accel_recovery_s", "5", FLT_MAX, False, "acceleration rejection lasts at most [s]"),
    Field("mag_tol", "0.1", f32(1e3), True, "magnetic rejection tolerance (fraction of the norm)"),
    Field("mag_reject_max_s", "60", FLT_MAX, False, "magnetic rejection lasts at most [s]"),
    Field("gyro_range_rad_s", "0", GYRO_LIMIT, False, "gyro full scale [rad/s] (0: unknown)"),
    Field("max_gap_s", "0.5", MAX_GAP_LIMIT, True, "longest time step accepted [s]"),
    Field("mag_rate_hz", "0", FLT_MAX, False,
          "magnetometer rate when slower than the gyro [Hz] (0: one with every sample)"),
]


def option(name: str) -> str:
    return "--" + name.replace("_", "-")


def value_of(text: str) -> np.float32:
    """A default as C evaluates it in float (a literal, or a product of two literals)."""
    a, _, b = text.partition("*")
    return f32(float(a)) * f32(float(b)) if b else f32(float(a))


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "config", help="a filter configuration as a C initializer (--q30: the fixed-point one)",
        description=__doc__.split("\n\n")[1].replace("\n", " "),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu config --q30 --sample-rate-hz 100 -o cf_config_q30.h\n"
               "  qimu config --sample-rate-hz 200 --tau-accel-s 2")
    out = p.add_argument_group("output")
    out.add_argument("--q30", action="store_true",
                     help="emit the qimu_cf_config_q30 for qimu_cf_init_q30() (default: the float "
                          "qimu_cf_config_f32)")
    out.add_argument("--name", default=None, metavar="IDENT",
                     help="name of the constant (default: cf_config_q30, or cf_config_f32 "
                          "without --q30)")
    out.add_argument("-o", "--output", default="-", metavar="FILE",
                     help="C header to write, .h (default: standard output)")
    cfg = p.add_argument_group("configuration (every field of qimu_cf_config_f32, cf_config.h)")
    cfg.add_argument("--earth-frame", choices=sorted(EARTH_FRAMES), default="enu",
                     help="earth frame of the outputs (default: %(default)s)")
    cfg.add_argument("--alignment", nargs=4, type=_float, default=[1.0, 0.0, 0.0, 0.0],
                     metavar=("W", "X", "Y", "Z"),
                     help="sensor-to-body alignment q_sb, unit (default: 1 0 0 0)")
    for f in FIELDS:
        cfg.add_argument(option(f.name), type=_float, default=None, metavar="V",
                         help=f"{f.help} (default: {f.default.replace('*' + DEG, ' deg')})")
    p.set_defaults(func=run)


class Config(NamedTuple):
    """A qimu_cf_config_f32: the float fields by name, the earth frame, the alignment."""
    fields: Dict[str, np.float32]
    earth_frame: int
    alignment: List[np.float32]


def float_config(args: argparse.Namespace) -> Config:
    fields = {}
    for f in FIELDS:
        v = getattr(args, f.name)
        fields[f.name] = value_of(f.default) if v is None else f32(v)
    return Config(fields, EARTH_FRAMES[args.earth_frame], [f32(x) for x in args.alignment])


# ------------------------------------------------------------------------------------------
# qimu_cf_config_check() (lib/src/cf_config.c: ranges_ok, qimu_cf_gains_at_rate_f32)
# ------------------------------------------------------------------------------------------

def check(cfg: Config) -> None:
    """Raise CliError naming the first limit qimu_cf_config_check() finds broken."""
    c = cfg.fields
    for f in FIELDS:
        v = c[f.name]
        ok = (v > 0 if f.positive else v >= 0) and v <= f.bound
        if not ok:
            low = "above 0" if f.positive else "at least 0"
            raise CliError(f"{option(f.name)} {float(v):g}: must be {low} and at most "
                           f"{float(f.bound):g}")
    w, x, y, z = cfg.alignment
    n2 = w * w + x * x + y * y + z * z
    if not abs(n2 - f32(1.0)) < f32(1e-3):
        raise CliError(f"--alignment: norm^2 {float(n2):.6g}, must be 1 within 1e-3")
    rate = c["sample_rate_hz"]
    dt = f32(1.0) / rate
    accel = (f32(1.0) / c["tau_accel_s"]) * dt
    mag_dt = f32(0.0)
    mag = (f32(0.5) / c["tau_mag_s"]) * dt
    if c["mag_rate_hz"] > 0 and c["mag_rate_hz"] < rate:
        mag_dt = f32(1.0) / c["mag_rate_hz"]
        mag = (f32(0.5) / c["tau_mag_s"]) * mag_dt
    fast = (STARTUP_TAUS / c["startup_s"]) * dt
    bias = f32(2.0) / c["bias_tau_motion_s"] if c["bias_tau_motion_s"] > 0 else f32(0.0)
    rest = (REST_LP_RATIO / c["rest_tau_s"]) * dt
    gains = [
        (accel <= GAIN_MAX,
         "--tau-accel-s: the tilt gain per sample, dt / tau_accel_s, exceeds 1/2"),
        (mag <= f32(0.5) * GAIN_MAX,
         "--tau-mag-s: the heading gain per magnetometer interval, dt / tau_mag_s, exceeds 1/2"),
        (fast <= GAIN_MAX, "--startup-s: the start-up gain, 5 dt / startup_s, exceeds 1/2"),
        (rest <= f32(1.0), "--rest-tau-s: the rest low-pass gain, 4 dt / rest_tau_s, exceeds 1"),
        ((STARTUP_TAUS / c["startup_s"]) * mag_dt <= GAIN_MAX,
         "--startup-s: the start-up gain per magnetometer interval exceeds 1/2"),
        (f32(0.5) * bias * accel <= GAIN_MAX,
         "--bias-tau-motion-s: the motion bias gain per sample exceeds 1/2"),
        (bias * c["tau_accel_s"] <= f32(2.000001),
         "--bias-tau-motion-s: must be 0 or at least --tau-accel-s (the tilt loop's damping)"),
    ]
    for ok, message in gains:
        if not ok:
            raise CliError(f"{message} at {float(rate):g} Hz")


def check_q30(cfg: Config) -> None:
    """The fixed-point filter's limits beyond qimu_cf_config_check() (cf_q30_config.c)."""
    c = cfg.fields
    limits: List[Tuple[Any, str]] = [  # (numpy bool, message)
        (c["max_gap_s"] < 1, "--max-gap-s: must be below 1 s for the fixed-point filter"),
        (c["sample_rate_hz"] > 1 and c["sample_rate_hz"] < 65536,
         "--sample-rate-hz: must be above 1 and below 65536 Hz for the fixed-point filter"),
        (c["bias_limit_rad_s"] < 2,
         "--bias-limit-rad-s: must be below 2 for the fixed-point filter"),
        (c["mag_tol"] < 2, "--mag-tol: must be below 2 for the fixed-point filter"),
        (c["startup_s"] > STARTUP_TAUS / f32(127.0), "--startup-s: must be above 5/127 s"),
        (c["tau_accel_s"] > f32(1.0) / f32(127.0), "--tau-accel-s: must be above 1/127 s"),
        (c["tau_mag_s"] > f32(1.0) / f32(127.0), "--tau-mag-s: must be above 1/127 s"),
        (c["rest_tau_s"] > f32(1.0) / f32(127.0), "--rest-tau-s: must be above 1/127 s"),
    ]
    for name in ("startup_s", "accel_recovery_s", "mag_reject_max_s", "rest_time_s", "rest_tau_s"):
        limits.append((c[name] < TIME_MAX_S, f"{option(name)}: must be below 255 s for the "
                                             "fixed-point filter"))
    limits += [
        (c["rest_gyro_rad_s"] < 1,
         "--rest-gyro-rad-s: must be below 1 for the fixed-point filter"),
        (c["rest_accel_m_s2"] < 2,
         "--rest-accel-m-s2: must be below 2 for the fixed-point filter"),
        (c["gyro_range_rad_s"] * OVERRANGE_FRACTION < 64,
         "--gyro-range-rad-s: 98 % of it must be below 64 rad/s for the fixed-point filter"),
    ]
    if c["mag_rate_hz"] > 0 and c["mag_rate_hz"] < c["sample_rate_hz"]:
        limits.append((c["mag_rate_hz"] > 1, "--mag-rate-hz: must be above 1 Hz for the "
                                             "fixed-point filter"))
    for ok, message in limits:
        if not ok:
            raise CliError(message)


# ------------------------------------------------------------------------------------------
# qimu_cf_config_to_q30() (lib/src/cf_q30_config.c, quat_q30_float.h, quat_f32.c)
# ------------------------------------------------------------------------------------------

def trunc(x: np.float32) -> int:
    """A C cast of a float to an integer type (toward zero)."""
    return int(math.trunc(float(x)))


def ldexp(x: np.float32, e: int) -> np.float32:
    return x * f32(2.0 ** e)  # exact in float for the exponents used


def time_q8(t: np.float32) -> int:
    return trunc(t * f32(256.0) + f32(0.5))


def round_b16(x: np.float32) -> np.float32:
    """cf_q30_config.c round_b16: the float to its upper 16 bits, rounded to nearest even."""
    u = int.from_bytes(struct.pack("<f", x), "little")
    u = (u + 0x7FFF + ((u >> 16) & 1)) & 0xFFFF0000
    return f32(struct.unpack("<f", u.to_bytes(4, "little"))[0])


def u16_q(v: np.float32, frac: int) -> int:
    r = ldexp(v, frac) + f32(0.5)
    return trunc(r if r < f32(65535.0) else f32(65535.0))


def fix_from_f32(x: np.float32, frac: int) -> int:
    s = ldexp(x, frac)
    if s >= f32(2147483648.0):
        return 2**31 - 1
    if s <= f32(-2147483648.0):
        return -2**31
    return trunc(s + (f32(0.5) if s >= 0 else f32(-0.5)))


def gain_split(g: np.float32) -> Tuple[int, int]:
    if not g > 0:
        return 0, 16
    g = min(g, f32(0.5))
    e = 16
    while e < 62 and ldexp(g, e + 1) <= f32(32768.0):
        e += 1
    r = f32(math.floor(float(ldexp(g, e) + f32(0.5))))
    return trunc(min(r, f32(32768.0))), e


def normalize(q: List[np.float32]) -> List[np.float32]:
    w, x, y, z = q
    n2 = w * w + x * x + y * y + z * z  # within 1e-3 of 1: the common branch of the C code
    s = f32(1.0) / np.sqrt(n2)
    return [c * s for c in q]


def to_q30(cfg: Config) -> Dict[str, Any]:
    """qimu_cf_config_to_q30(): the fields of qimu_cf_config_q30, in its order."""
    c = cfg.fields
    pi = f32(3.14159265)
    mag_dt = f32(0.0)
    if c["mag_rate_hz"] > 0 and c["mag_rate_hz"] < c["sample_rate_hz"]:
        mag_dt = f32(1.0) / c["mag_rate_hz"]
    dt = f32(1.0) / c["sample_rate_hz"]
    k_accel = f32(1.0) / c["tau_accel_s"]
    rates = [k_accel, STARTUP_TAUS / c["startup_s"], REST_LP_RATIO / c["rest_tau_s"],
             k_accel / c["bias_tau_motion_s"] if c["bias_tau_motion_s"] > 0 else f32(0.0),
             f32(1.0) / c["tau_mag_s"]]
    gains = [gain_split(r * dt) for r in rates]
    if mag_dt > 0:
        gains[4] = gain_split(rates[4] * mag_dt)
    dt_scaled = dt * f32(4294967296.0)
    ar = c["accel_reject_rad"]
    q = {
        "align": [fix_from_f32(v, 30) for v in normalize(cfg.alignment)],
        "dt": 0xFFFFFFFF if dt_scaled >= f32(4294967296.0) else trunc(dt_scaled + f32(0.5)),
        "bias_limit": fix_from_f32(c["bias_limit_rad_s"], 30),
        "max_gap": u16_q(c["max_gap_s"], 16),
        "gyro_range": u16_q(OVERRANGE_FRACTION * c["gyro_range_rad_s"], 9),
        "rest_gyro": u16_q(c["rest_gyro_rad_s"], 15),
        "rest_accel2": u16_q(round_b16(c["rest_accel_m_s2"] * c["rest_accel_m_s2"]), 14),
        "mag_dt": u16_q(round_b16(mag_dt), 16),
        # sinf, as the correctly rounded float of the double sine
        "accel_sin": u16_q(f32(math.sin(float(ar))), 14) if ar < f32(0.5) * pi else 0xFFFF,
        "mag_tol2": u16_q(c["mag_tol"] * c["mag_tol"], 14),
        "startup": time_q8(c["startup_s"]),
        "rest_time": time_q8(round_b16(c["rest_time_s"])),
        "rest_tau": time_q8(c["rest_tau_s"]),
        "accel_recovery": time_q8(round_b16(c["accel_recovery_s"])),
        "mag_reject_max": time_q8(round_b16(c["mag_reject_max_s"])),
        "gain_m": [m for m, _ in gains],
        "gain_s": [s for _, s in gains],
        "earth_frame": cfg.earth_frame,
    }
    ok_q30(q)
    return q


def ok_q30(q: Dict[str, Any]) -> None:
    """qimu_cf_config_ok_q30() (cf_q30.c): a limit or gain that rounds to zero is refused."""
    zero = [("max_gap", "--max-gap-s"), ("rest_gyro", "--rest-gyro-rad-s"),
            ("rest_accel2", "--rest-accel-m-s2"), ("mag_tol2", "--mag-tol")]
    if q["dt"] < 4:
        raise CliError("--sample-rate-hz: the time step rounds below 4 in Q0.32")
    for key, opt in zero:
        if q[key] == 0:
            raise CliError(f"{opt}: rounds to 0 in the fixed-point format")
    if q["gyro_range"] > 0x7FFF:
        raise CliError("--gyro-range-rad-s: too large for the fixed-point format")
    for i, name in enumerate(GAIN_NAMES):
        m, s = q["gain_m"][i], q["gain_s"][i]
        if m > 0x8000 or s < 16 or s > 46 or (name != "bias" and m == 0):
            raise CliError(f"the {name} gain per sample ({m} / 2^{s}) is outside what the "
                           "fixed-point filter keeps (above 2^-46, at most 1/2)")


# ------------------------------------------------------------------------------------------
# Output
# ------------------------------------------------------------------------------------------

def c_float(v: np.float32) -> str:
    """A C float literal that reads back as v exactly (the shortest such decimal)."""
    return np.format_float_positional(v, unique=True, trim="0") + "f"


def _row(q: Dict[str, Any], keys: Tuple[str, ...], note: str) -> str:
    """Unsigned fields of the initializer on one line, named in its comment."""
    return f"    /* {', '.join(keys)}{note} */\n    {', '.join(f'{q[k]}u' for k in keys)},"


def render(name: Optional[str], cfg: Config, q: Optional[Dict[str, Any]]) -> str:
    c = cfg.fields
    typ = "qimu_cf_config_q30" if q is not None else "qimu_cf_config_f32"
    frame = EARTH_NAMES[cfg.earth_frame]
    align = ", ".join(c_float(v) for v in cfg.alignment)
    lines = ["/* Generated by qimu config (host_tools/src/qimu/config.py): do not edit. */",
             f"#include \"{'qimu/cf_q30.h' if q is not None else 'qimu/cf_config.h'}\"", ""]
    if q is None:
        body = [f"    {c_float(c['sample_rate_hz'])}, /* sample_rate_hz */",
                f"    {frame}, /* earth_frame */", f"    {{{align}}}, /* alignment */"]
        body += [f"    {c_float(c[f.name])}, /* {f.name} */" for f in FIELDS[1:]]
        body[-1] = body[-1].replace(",", "", 1)
    else:
        lines += ["/* What qimu_cf_config_to_q30() computes from the qimu_cf_config_f32"] + \
                 [f" *   {f.name} {c_float(c[f.name])}" for f in FIELDS] + \
                 [f" *   earth_frame {frame}, alignment {{{align}}}", " */"]
        body = ["    /* align Q2.30, dt Q0.32 s, bias_limit Q2.30 rad/s */",
                f"    {{{', '.join(str(v) for v in q['align'])}}}, {q['dt']}u, {q['bias_limit']},",
                _row(q, ("max_gap", "gyro_range", "rest_gyro", "rest_accel2", "mag_dt"), ""),
                _row(q, ("accel_sin", "mag_tol2"), ", Q2.14"),
                _row(q, ("startup", "rest_time", "rest_tau", "accel_recovery", "mag_reject_max"),
                     ", Q8.8 s"),
                f"    /* gain_m, gain_s ({', '.join(GAIN_NAMES)}), earth_frame */",
                f"    {{{', '.join(f'{m}u' for m in q['gain_m'])}}}, "
                f"{{{', '.join(f'{s}u' for s in q['gain_s'])}}}, {q['earth_frame']}u"]
    default = "cf_config_q30" if q is not None else "cf_config_f32"
    return "\n".join(lines + [f"static const {typ} {name or default} = {{"] + body + ["};", ""])


def run(args: argparse.Namespace) -> int:
    if args.name is not None and not (args.name.isidentifier() and args.name.isascii()):
        raise CliError(f"--name {args.name!r}: not a C identifier")
    if args.output != "-":
        check_output_file(args.output, (".h",))
    cfg = float_config(args)
    check(cfg)
    q = None
    if args.q30:
        check_q30(cfg)
        q = to_q30(cfg)
    text = render(args.name, cfg, q)
    if args.output == "-":
        sys.stdout.write(text)
    else:
        with open(args.output, "w", encoding="ascii") as f:
            f.write(text)
    return 0
