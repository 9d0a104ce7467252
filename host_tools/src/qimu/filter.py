# SPDX-License-Identifier: MIT
"""The qimu complementary filter (lib/, float cf_f32 or fixed point cf_q30) for Python.

    import qimu
    f = qimu.Filter(sample_rate_hz=200, arithmetic="q30")
    out = f.update_batch(gyr_rad_s, acc_m_s2, mag_ut)   # numpy N x 3 arrays
    out.quat, out.flags, out.bias_rad_s                 # N x 4 (w x y z), N, N x 3

Units and frames as in the C headers (lib/include/qimu/cf_f32.h, conventions.h): gyro rad/s,
accelerometer m/s^2, magnetometer uT, all in the sensor frame; the quaternion maps the sensor
frame to the earth frame (`earth_frame`). Every keyword of Filter is a field of
qimu_cf_config_f32 with its C default (cf_config.h documents each). The samples are rounded to
float (and for arithmetic="q30" converted to the fixed-point input formats, cf_q30.h) exactly as
qimu-replay does: the same samples and time steps give the same floats, bit for bit.

Time steps: dt=None steps by 1 / sample_rate_hz (qimu_cf_update_f32); a number or an array of
N steps [s] uses qimu_cf_update_dt_f32 per sample.
"""
import math
from typing import NamedTuple, Optional, Sequence, Union

import numpy as np

from qimu.hints import Array, ArrayLike

try:
    from qimu import _core
except ImportError as e:  # pragma: no cover - an install without the compiled module
    raise ImportError("qimu: the C extension qimu._core is not built; reinstall the package "
                      "with a C compiler present (pip install ./host_tools)") from e

ARITHMETICS = ("f32", "q30")
EARTH_FRAMES = ("ENU", "NED", "NWU")  # qimu_earth_frame values 0, 1, 2 (conventions.h)

# QIMU_CF_FLAG_* of cf_config.h, by name.
FLAGS = {
    "initializing": 0x0001, "at_rest": 0x0002, "accel_rejected": 0x0004,
    "mag_rejected": 0x0008, "bias_valid": 0x0010, "gyro_overrange": 0x0020,
    "dt_invalid": 0x0040, "gap": 0x0080, "bad_gyro": 0x0100, "bad_accel": 0x0200,
    "bad_mag": 0x0400, "mag_relearned": 0x0800,
}


class Sample(NamedTuple):
    """What one update gives: the state after it."""

    quat: Array        # (4,) w x y z, sensor -> earth
    flags: int         # QIMU_CF_FLAG_* bits (FLAGS)
    bias_rad_s: Array  # (3,) gyro bias estimate, sensor frame [rad/s]


class Batch(NamedTuple):
    """What update_batch gives, one row per sample (float64 arrays holding the filter's
    float32 values exactly)."""

    quat: Array        # (N, 4) w x y z, sensor -> earth
    flags: Array       # (N,) uint32, QIMU_CF_FLAG_* bits
    bias_rad_s: Array  # (N, 3) [rad/s]


Vector = Union[Sequence[float], Array]


def default_config() -> "dict[str, object]":
    """qimu_cf_config_default_f32() as keywords of Filter (earth_frame a name)."""
    d: "dict[str, object]" = dict(_core.config_defaults())
    d["earth_frame"] = EARTH_FRAMES[int(d["earth_frame"])]  # type: ignore[call-overload]
    return d


class Filter:
    """One filter (caller-owned state, as in C). Keywords: the fields of qimu_cf_config_f32,
    defaults those of qimu_cf_config_default_f32(); arithmetic "f32" (cf_f32) or "q30"
    (cf_q30, the float config converted once by qimu_cf_config_to_q30). Raises ValueError for a
    configuration out of range (the ranges of cf_config.h, for q30 also cf_q30.h)."""

    def __init__(self, *, arithmetic: str = "f32",
                 sample_rate_hz: float = 100.0,
                 earth_frame: str = "ENU",
                 alignment: Vector = (1.0, 0.0, 0.0, 0.0),
                 tau_accel_s: float = 3.0,
                 tau_mag_s: float = 9.0,
                 startup_s: float = 1.0,
                 bias_tau_motion_s: float = 100.0,
                 rest_tau_s: float = 2.0,
                 bias_limit_rad_s: float = math.radians(20.0),
                 rest_gyro_rad_s: float = math.radians(2.0),
                 rest_accel_m_s2: float = 0.5,
                 rest_time_s: float = 1.5,
                 accel_reject_rad: float = math.radians(10.0),
                 accel_recovery_s: float = 5.0,
                 mag_tol: float = 0.1,
                 mag_reject_max_s: float = 60.0,
                 gyro_range_rad_s: float = 0.0,
                 max_gap_s: float = 0.5,
                 mag_rate_hz: float = 0.0) -> None:
        if arithmetic not in ARITHMETICS:
            raise ValueError(f"arithmetic must be one of {', '.join(ARITHMETICS)}, "
                             f"got {arithmetic!r}")
        frame = str(earth_frame).upper()
        if frame not in EARTH_FRAMES:
            raise ValueError(f"earth_frame must be one of {', '.join(EARTH_FRAMES)}, "
                             f"got {earth_frame!r}")
        align = tuple(float(v) for v in np.asarray(alignment, dtype=float).reshape(-1))
        if len(align) != 4:
            raise ValueError("alignment must be a quaternion w x y z")
        self.arithmetic = arithmetic
        self.config: "dict[str, object]" = {
            "sample_rate_hz": sample_rate_hz, "earth_frame": frame, "alignment": align,
            "tau_accel_s": tau_accel_s, "tau_mag_s": tau_mag_s, "startup_s": startup_s,
            "bias_tau_motion_s": bias_tau_motion_s, "rest_tau_s": rest_tau_s,
            "bias_limit_rad_s": bias_limit_rad_s, "rest_gyro_rad_s": rest_gyro_rad_s,
            "rest_accel_m_s2": rest_accel_m_s2, "rest_time_s": rest_time_s,
            "accel_reject_rad": accel_reject_rad, "accel_recovery_s": accel_recovery_s,
            "mag_tol": mag_tol, "mag_reject_max_s": mag_reject_max_s,
            "gyro_range_rad_s": gyro_range_rad_s, "max_gap_s": max_gap_s,
            "mag_rate_hz": mag_rate_hz,
        }
        c_config = dict(self.config, earth_frame=EARTH_FRAMES.index(frame))
        self._f = _core.Filter(c_config, arithmetic == "q30")

    def __repr__(self) -> str:
        changed = {k: v for k, v in self.config.items() if default_config().get(k) != v}
        args = "".join(f", {k}={v!r}" for k, v in changed.items())
        return f"Filter(arithmetic={self.arithmetic!r}{args})"

    def update(self, gyr: Vector, acc: Vector, mag: Optional[Vector] = None,
               dt: Optional[float] = None) -> Sample:
        """One sample: gyro [rad/s], accelerometer [m/s^2], magnetometer [uT] or None (6D, or
        no new magnetometer sample), dt [s] or None (1 / sample_rate_hz)."""
        q, flags, bias = self._f.update(gyr, acc, mag, None if dt is None else float(dt))
        return Sample(np.array(q), int(flags), np.array(bias))

    def update_batch(self, gyr: ArrayLike, acc: ArrayLike, mag: Optional[ArrayLike] = None,
                     dt: Union[None, float, ArrayLike] = None) -> Batch:
        """N samples in order (N x 3 arrays, float32 or float64; a magnetometer row of NaN is
        no sample there); dt None, one step [s] for all, or N steps. The state carries on
        from the previous call."""
        g = _samples(gyr, "gyr")
        n = len(g)
        a = _samples(acc, "acc", n)
        m = _samples(mag, "mag", n) if mag is not None else None
        d = None
        if dt is not None:
            d = np.ascontiguousarray(np.broadcast_to(np.asarray(dt, dtype=np.float64), (n,)))
        quat = np.empty((n, 4))
        flags = np.empty(n, dtype=np.uint32)
        bias = np.empty((n, 3))
        self._f.update_batch(n, g, a, m, d, quat, flags, bias)
        return Batch(quat, flags, bias)

    @property
    def quat(self) -> Array:
        """Orientation w x y z, sensor -> earth (the config's earth frame)."""
        return np.array(self._f.state()[0])

    @property
    def flags(self) -> int:
        """QIMU_CF_FLAG_* bits of the last update."""
        return int(self._f.state()[1])

    @property
    def bias_rad_s(self) -> Array:
        """Gyro bias estimate, sensor frame [rad/s]."""
        return np.array(self._f.state()[2])

    @property
    def skipped(self) -> "tuple[int, int, int]":
        """Skipped-sample counters: (whole samples, tilt corrections, heading corrections)."""
        s = self._f.state()[3]
        return (int(s[0]), int(s[1]), int(s[2]))

    def reset(self) -> None:
        """Forget the orientation and restart from the next valid sample, keeping the
        configuration and the bias estimate (qimu_cf_reset_*: flags and counters cleared
        except BIAS_VALID)."""
        self._f.reset()

    def set_quat(self, q: Vector) -> None:
        """Set the orientation w x y z, sensor -> earth (qimu_cf_set_quat_*)."""
        self._f.set_quat(tuple(float(v) for v in q))

    def set_bias(self, bias_rad_s: Vector) -> None:
        """Set the gyro bias [rad/s] (qimu_cf_set_bias_*); flags BIAS_VALID."""
        self._f.set_bias(tuple(float(v) for v in bias_rad_s))


def _samples(x: ArrayLike, what: str, n: Optional[int] = None) -> Array:
    a = np.asarray(x)
    if a.dtype not in (np.float32, np.float64):
        a = a.astype(np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        want = f"({n}, 3)" if n is not None else "(N, 3)"
        raise ValueError(f"{what} has shape {a.shape}, expected {want}")
    return np.ascontiguousarray(a, dtype=np.float64)


def flag_names(flags: int) -> "list[str]":
    """The names (FLAGS) of the bits set in flags."""
    return [name for name, bit in FLAGS.items() if flags & bit]


def parse_f32(text: str) -> float:
    """A decimal string rounded once to float, as the C tools read header and option values
    (strtof); float(text) then float32 would round twice."""
    v: float = _core.parse_f32(text)
    if not math.isfinite(v):
        raise ValueError(f"'{text}' is not a finite number")
    return v
