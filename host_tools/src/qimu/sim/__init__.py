# SPDX-License-Identifier: MIT
"""`qimu sim`: simulated IMU traces with exact ground truth (docs/trace-format.md).

    tr = simulate("slow-rotations", preset="lsm6dsox+lis3mdl", seed=1)

Deterministic: everything random is drawn from numpy.random.Generator(PCG64(seed)).
"""
import argparse
import sys
from typing import Any, Optional

import numpy as np

from qimu import trace
from qimu.errors import CliError
from qimu.hints import SubParsers
from qimu.outputs import check_output_file
from qimu.quaternion import quat_conj, quat_rotate
from qimu.sim import bank, scenarios, sensors
from qimu.trace import Trace

REST_TOL = 1e-12  # |omega| [rad/s] and |a| [m/s^2] below which the truth is at rest


def sample_times(duration_s: float, rate_hz: float, jitter: float, drop: float,
                 rng: np.random.Generator) -> "tuple[np.ndarray, np.ndarray]":
    """Nominal grid k / rate with Gaussian jitter (sigma = jitter periods, clipped at 0.4) and
    rows dropped with probability `drop` (never the first). Returns (t, kept mask)."""
    n = int(round(duration_s * rate_hz)) + 1
    k = np.arange(n, dtype=float)
    t = k / rate_hz
    if jitter > 0:
        j = np.clip(rng.normal(0.0, jitter, n), -0.4, 0.4)
        j[0] = 0.0
        t = (k + j) / rate_hz
    keep = np.ones(n, dtype=bool)
    if drop > 0:
        keep = rng.random(n) >= drop
        keep[0] = True
    return t, keep


def mag_rows(t: np.ndarray, mag_rate_hz: float) -> np.ndarray:
    """Rows on which a new magnetometer sample is reported: the first row at or after each
    magnetometer sample instant j / mag_rate."""
    n_mag = int(np.floor(t[-1] * mag_rate_hz)) + 1
    instants = np.arange(n_mag) / mag_rate_hz
    idx = np.unique(np.searchsorted(t, instants - 1e-12))
    return idx[idx < len(t)]


DEFAULT_JITTER = 0.01   # sample periods (sigma)
DEFAULT_DROP = 0.001    # probability of a dropped row


def gap_mask(t: np.ndarray, gaps: "tuple[tuple[float, float], ...]") -> np.ndarray:
    """False on the rows inside one of the (start, length) gaps [s] (never the first row)."""
    keep = np.ones(len(t), dtype=bool)
    for start, length in gaps:
        keep &= ~((t >= start) & (t < start + length))
    keep[0] = True
    return keep


def simulate(name: str, preset: Optional[str] = None, seed: int = 0,
             duration_s: Optional[float] = None, rate_hz: Optional[float] = None,
             mag_rate_hz: Optional[float] = None, jitter: Optional[float] = None,
             drop: Optional[float] = None, raw_mag: bool = False,
             quantize: bool = True) -> "tuple[Trace, dict[str, Any]]":
    """Returns (Trace, info dict). name: a scenario (scenarios.SCENARIOS) or a family of the
    scenario bank (bank.FAMILIES, its parameters drawn from the seed); preset: sensor preset
    (sensors.preset_names(); default: the scenario's); jitter in sample periods (sigma); drop:
    probability of a dropped row (both default to the scenario's, else DEFAULT_JITTER and
    DEFAULT_DROP). Raises KeyError for an unknown scenario or preset."""
    rng = np.random.Generator(np.random.PCG64(seed))
    sc = bank.get(name, rng) if name in bank.FAMILIES else scenarios.get(name, rng)
    preset_name = preset or sc.preset
    pre = sensors.get_preset(preset_name)
    duration_s = sc.duration_s if duration_s is None else duration_s
    rate_hz = sc.rate_hz if rate_hz is None else rate_hz
    mag_rate_hz = sc.mag_rate_hz if mag_rate_hz is None else mag_rate_hz
    jitter = _pick(jitter, sc.jitter, DEFAULT_JITTER)
    drop = _pick(drop, sc.drop, DEFAULT_DROP)
    faults = pre.quantize  # the ideal presets: the exact truth, no sensor or timing faults
    if not faults:
        jitter = drop = 0.0

    t, keep = sample_times(duration_s, rate_hz, jitter, drop, rng)
    if faults:
        keep &= gap_mask(t, sc.gaps)
    m = sc.motion
    q, omega = m.orientation(t)
    acc_true = m.specific_force(t, q)
    lin = m.linear_acceleration(t)

    gyr_spec = pre.gyr
    if sc.gyr_bias_rw_factor != 1.0:
        gyr_spec = sensors.replace(gyr_spec, bias_rw=gyr_spec.bias_rw * sc.gyr_bias_rw_factor)
    if sc.gyr_range_rad_s is not None:  # the part configured to a smaller full scale
        gyr_spec = sensors.replace(gyr_spec, full_scale=sc.gyr_range_rad_s)
    quantize = quantize and pre.quantize
    gyro = sensors.Triad(gyr_spec, rng, quantize)
    accel = sensors.Triad(pre.acc, rng, quantize)
    # An added bias enters before the scale and cross-axis errors: those act on the whole
    # sensed rate, and at 1 % they change a bias of 1 deg/s by 0.01 deg/s.
    extra = sc.gyr_bias_extra(t) if faults and sc.gyr_bias_extra is not None else 0.0
    gyr, sat_g = gyro.measure(omega + extra, t, rate_hz, rng)
    acc, sat_a = accel.measure(acc_true, t, rate_hz, rng)

    mag = np.full((len(t), 3), np.nan)
    sat_m = 0
    if pre.mag is not None:
        rows = mag_rows(t, mag_rate_hz)
        kw = {}
        if raw_mag:
            kw = {"bias_tol": sensors.MAG_RAW_BIAS_TOL, "soft_tol": sensors.MAG_RAW_SOFT_TOL}
        elif pre.quantize:
            kw = {"soft_tol": pre.mag.scale_tol}
        magnetometer = sensors.Triad(pre.mag, rng, quantize, **kw)
        b_body = quat_rotate(quat_conj(q[rows]), m.field(t[rows]))
        mag[rows], sat_m = magnetometer.measure(b_body, t[rows], mag_rate_hz, rng)

    rest = (np.linalg.norm(omega, axis=1) < REST_TOL) & (np.linalg.norm(lin, axis=1) < REST_TOL)
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)  # canonical sign, w >= 0
    truth = np.ones(len(t), dtype=bool)
    meta = {
        "earth_frame": "ENU",
        "sensor_frame": "right-handed x y z of the simulated IMU (the magnetometer aligned)",
        "rate_hz": f"{rate_hz:g}",
        "source": "sim",
        "scenario": name,
        "seed": str(seed),
        "preset": preset_name,
        "gyr_range_rad_s": f"{gyr_spec.full_scale:.6f}",
        "acc_range_m_s2": f"{pre.acc.full_scale:.6f}",
        "description": sc.description,
        "evaluate_from_s": f"{sc.settle_s:g}",
        "jitter_periods": f"{jitter:g}",
        "drop_probability": f"{drop:g}",
    }
    if pre.mag is not None:
        meta["mag_rate_hz"] = f"{mag_rate_hz:g}"
        meta["mag_range_ut"] = f"{pre.mag.full_scale:g}"
        meta["mag_calibration"] = "raw" if raw_mag else "residual after calibration"
    if pre.sources:
        meta["datasheets"] = "; ".join(pre.sources)
    tr = Trace(t=t[keep], gyr=gyr[keep], acc=acc[keep], mag=mag[keep], quat=q[keep],
               truth_valid=truth[keep], evaluate=(t >= sc.settle_s)[keep], at_rest=rest[keep],
               meta=meta)
    info = {"saturated": {"gyr": sat_g, "acc": sat_a, "mag": sat_m}, "omega": omega[keep],
            "dropped": int(np.count_nonzero(~keep)), "rows": int(np.count_nonzero(keep)),
            "gyro": gyro, "accel": accel}
    return tr, info


def _pick(given, scenario_value, default):
    """The caller's value if given, else the scenario's, else the default."""
    if given is not None:
        return given
    return default if scenario_value is None else scenario_value


# ------------------------------------------------------------------------------------------
# Command line
# ------------------------------------------------------------------------------------------
def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "sim", help="simulate an IMU trace with exact ground truth",
        description="Simulate an IMU trace (docs/trace-format.md) with exact ground truth and "
                    "a datasheet-based MEMS sensor model. Deterministic from --seed.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu sim --list\n  qimu sim vehicle -o vehicle.csv.gz\n"
               "  qimu sim slow-rotations --preset lsm6dsox+lis3mdl --seed 3 --duration 60 "
               "-o slow.csv")
    p.add_argument("scenario", nargs="?", help="scenario name (see --list)")
    g = p.add_argument_group("sensor")
    g.add_argument("--preset", metavar="P", help="sensor preset, e.g. lsm6dsox+lis3mdl "
                   "(default: the scenario's own; see --list)")
    g.add_argument("--raw-mag", action="store_true",
                   help="raw magnetometer: datasheet zero-gauss offset and strong soft iron "
                        "(default: residual after a hard/soft-iron calibration)")
    g = p.add_argument_group("sampling")
    g.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    g.add_argument("--duration", type=float, metavar="S",
                   help="duration [s] (default: the scenario's)")
    g.add_argument("--rate", type=float, metavar="HZ",
                   help="gyro/accel rate [Hz] (default: the scenario's)")
    g.add_argument("--mag-rate", type=float, metavar="HZ",
                   help="magnetometer rate [Hz] (default: the scenario's)")
    g.add_argument("--jitter", type=float, metavar="PERIODS",
                   help="sample-time jitter sigma in sample periods (default: the scenario's, "
                        f"else {DEFAULT_JITTER:g})")
    g.add_argument("--drop", type=float, metavar="P",
                   help="probability of a dropped sample (default: the scenario's, else "
                        f"{DEFAULT_DROP:g})")
    g = p.add_argument_group("output")
    g.add_argument("-o", "--output", metavar="FILE",
                   help="trace file to write (.csv or .csv.gz); required unless --list")
    g.add_argument("--list", action="store_true", help="list scenarios and presets, then exit")
    p.set_defaults(func=run)


def _check_args(a):
    if a.scenario is None:
        raise CliError("give a SCENARIO (see qimu sim --list)")
    if a.scenario not in scenarios.SCENARIOS and a.scenario not in bank.FAMILIES:
        raise CliError(f"unknown scenario '{a.scenario}' (known: "
                       f"{', '.join(list(scenarios.SCENARIOS) + list(bank.FAMILIES))})")
    if a.preset is not None:
        try:
            sensors.get_preset(a.preset)
        except KeyError:
            raise CliError(f"unknown preset '{a.preset}' (known: "
                           f"{', '.join(sensors.preset_names())})") from None
    if a.output is None:
        raise CliError("give an output file with -o FILE")
    check_output_file(a.output, trace.SUFFIXES)
    for name, v, lo, hi in (("--duration", a.duration, 0.0, 1e6), ("--rate", a.rate, 0.0, 1e5),
                            ("--mag-rate", a.mag_rate, 0.0, 1e5)):
        if v is not None and not lo < v <= hi:
            raise CliError(f"{name} must be in ({lo:g}, {hi:g}], got {v:g}")
    if a.jitter is not None and not 0.0 <= a.jitter <= 0.3:
        raise CliError(f"--jitter must be in [0, 0.3] sample periods, got {a.jitter:g}")
    if a.drop is not None and not 0.0 <= a.drop < 0.5:
        raise CliError(f"--drop must be in [0, 0.5), got {a.drop:g}")
    if a.seed < 0:
        raise CliError(f"--seed must be >= 0, got {a.seed}")


def run(a: argparse.Namespace) -> int:
    if a.list:
        print("scenarios:")
        for name, (description, _) in scenarios.SCENARIOS.items():
            print(f"  {name:22s} {description}")
        print("scenario bank (failure classes; the parameters drawn from --seed):")
        for name, fam in bank.FAMILIES.items():
            print(f"  {name:22s} {fam.description}")
        print("presets:")
        for name in sensors.preset_names():
            print(f"  {name}")
        return 0
    _check_args(a)
    tr, info = simulate(a.scenario, a.preset, a.seed, a.duration, a.rate, a.mag_rate,
                        a.jitter, a.drop, a.raw_mag)
    try:
        trace.write(tr, a.output)
    except OSError as e:
        raise CliError(f"cannot write {a.output}: {e.strerror}") from None
    sat = info["saturated"]
    print(f"{a.output}: {info['rows']} rows ({info['dropped']} dropped), saturated "
          f"gyr {sat['gyr']} acc {sat['acc']} mag {sat['mag']}", file=sys.stderr)
    return 0
