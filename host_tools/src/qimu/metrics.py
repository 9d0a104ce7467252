# SPDX-License-Identifier: MIT
"""Orientation error metrics, as defined for the BROAD benchmark.

Reference: D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD - A Benchmark for Robust Inertial
Orientation Estimation", Data 6(7):72, 2021, section 3 (error metrics). Quaternions are w x y z,
Hamilton product, and map the sensor frame to the earth frame (v_earth = q v_sensor q*), the
vertical being the third earth axis (z up in ENU and NWU; for NED the same formulas hold with z
down, which changes neither the heading nor the inclination angle).

Per sample the error, expressed in the earth frame, is q_e = q_est * conj(q_ref). It splits into a
rotation about the vertical (heading) applied after a rotation about a horizontal axis
(inclination): q_e = q_z(psi) * q_incl with q_incl = (a, b, c, 0). Then z_e / w_e = tan(psi / 2)
and w_e^2 + z_e^2 = a^2, giving

    total       = 2 acos(|w_e|)
    heading     = 2 atan(|z_e / w_e|)
    inclination = 2 acos(sqrt(w_e^2 + z_e^2))

For 6D estimates the heading is unobservable: the constant heading offset (the circular mean of
the signed heading error over the evaluated samples) is removed by q_e' = q_z(-mean) * q_e, which
leaves the inclination unchanged.
"""
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from qimu.hints import Array, ArrayLike
from qimu.quaternion import quat_conj, quat_from_axis_angle, quat_mul, quat_normalize

# Default threshold and hold time of the convergence time metric.
CONVERGE_DEG = 5.0
CONVERGE_HOLD_S = 1.0
# Shortest rest [s] whose end is a bias check point (rest_bias_errors). Rests of the simulated
# traces last 2 s or more (flagged from t of the first to t of the last rest sample: 2 s at
# 25 Hz is 1.96 s); shorter pauses, such as between taps, do not count.
REST_MIN_S = 1.9


def error_quat(q_est: ArrayLike, q_ref: ArrayLike) -> Array:
    """Earth-frame error q_e = q_est * conj(q_ref), normalized inputs, canonical sign w >= 0."""
    qe = quat_mul(quat_normalize(q_est), quat_conj(quat_normalize(q_ref)))
    return np.where(qe[..., :1] < 0, -qe, qe)


def heading_signed(qe: Array) -> Array:
    """Signed heading part psi of error quaternions (w >= 0) in rad, in (-pi, pi]."""
    return 2.0 * np.arctan2(qe[..., 3], qe[..., 0])


def remove_heading(qe: Array, offset_rad: ArrayLike) -> Array:
    """q_z(-offset) * q_e, canonical sign restored."""
    qz = quat_from_axis_angle([0.0, 0.0, 1.0], -np.asarray(offset_rad, dtype=float))
    out = quat_mul(qz, qe)
    return np.where(out[..., :1] < 0, -out, out)


def circular_mean(angles_rad: ArrayLike) -> float:
    """Circular mean of angles [rad]; NaN for an empty input."""
    a = np.asarray(angles_rad, dtype=float)
    if a.size == 0:
        return float("nan")
    return float(np.arctan2(np.mean(np.sin(a)), np.mean(np.cos(a))))


def error_angles(qe: Array) -> "tuple[Array, Array, Array]":
    """Total, heading and inclination error angles [rad] of error quaternions (N x 4, w >= 0)."""
    w = np.abs(qe[..., 0])
    z = np.abs(qe[..., 3])
    total = 2.0 * np.arccos(np.clip(w, 0.0, 1.0))
    heading = 2.0 * np.arctan2(z, w)
    inclination = 2.0 * np.arccos(np.clip(np.sqrt(w * w + z * z), 0.0, 1.0))
    return total, heading, inclination


def rms(x: ArrayLike) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


@dataclass
class ErrorResult:
    """Errors of one estimate against the truth.

    Per-sample angles are in degrees over all samples (NaN where the truth is invalid); the
    scalar figures use only the evaluated samples.
    """

    total_deg: float
    heading_deg: float
    inclination_deg: float
    max_total_deg: float
    heading_offset_deg: float  # removed offset (6D); 0 for 9D
    converge_s: Optional[float]  # None when the error never settles below the threshold
    n_eval: int
    # The same figures over the evaluated samples from the convergence time on (all evaluated
    # samples when the error never settles): the error once the start-up is over.
    total_after_deg: float
    max_total_after_deg: float
    inclination_after_deg: float
    max_inclination_after_deg: float
    n_after: int
    series_total_deg: np.ndarray = field(repr=False)
    series_heading_deg: np.ndarray = field(repr=False)
    series_inclination_deg: np.ndarray = field(repr=False)


def convergence_time(t: ArrayLike, err_deg: ArrayLike, valid: ArrayLike,
                     threshold_deg: float = CONVERGE_DEG,
                     hold_s: float = CONVERGE_HOLD_S) -> Optional[float]:
    """First time [s, from t[0]] at which the error is <= threshold_deg and stays so on every
    valid sample of the following hold_s seconds (or up to the end). None if that never happens.
    Samples where valid is false (no truth) neither break nor start a settled stretch."""
    t = np.asarray(t, dtype=float)
    err = np.asarray(err_deg, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    bad = valid & ~(err <= threshold_deg)
    n = len(t)
    # next_bad[i]: index of the first bad sample at or after i (n if none)
    idx = np.where(bad, np.arange(n), n)
    next_bad = np.minimum.accumulate(idx[::-1])[::-1]
    t_next_bad = np.where(next_bad < n, t[np.minimum(next_bad, n - 1)], np.inf)
    settled = valid & ~bad & (t_next_bad > t + hold_s)
    first = np.flatnonzero(settled)
    return float(t[first[0]] - t[0]) if first.size else None


def evaluate(q_est: ArrayLike, q_ref: ArrayLike, evaluate_mask: ArrayLike, six_d: bool,
             t: Optional[ArrayLike] = None, converge_deg: float = CONVERGE_DEG) -> "ErrorResult":
    """Errors of q_est (N x 4) against q_ref (N x 4) over the samples in evaluate_mask where the
    truth is finite. six_d removes the constant heading offset first."""
    q_est = np.asarray(q_est, dtype=float)
    q_ref = np.asarray(q_ref, dtype=float)
    if q_est.shape != q_ref.shape or q_est.ndim != 2 or q_est.shape[1] != 4:
        raise ValueError(f"quaternion arrays must be N x 4 and equal: {q_est.shape} {q_ref.shape}")
    qe = error_quat(q_est, q_ref)
    valid = np.all(np.isfinite(qe), axis=1)
    mask = np.asarray(evaluate_mask, dtype=bool) & valid
    offset = 0.0
    if six_d:
        offset = circular_mean(heading_signed(qe[mask]))
        if not np.isfinite(offset):
            offset = 0.0
        qe = remove_heading(qe, offset)
    total, heading, incl = (np.degrees(a) for a in error_angles(qe))
    if t is None:
        t = np.arange(len(q_est), dtype=float)
    conv = convergence_time(t, total, valid, converge_deg) if valid.any() else None
    after = mask & (np.asarray(t) - np.asarray(t)[0] >= conv) if conv is not None else mask
    return ErrorResult(
        total_deg=rms(total[mask]),
        heading_deg=rms(heading[mask]),
        inclination_deg=rms(incl[mask]),
        max_total_deg=float(np.max(total[mask])) if mask.any() else float("nan"),
        heading_offset_deg=float(np.degrees(offset)),
        converge_s=conv,
        n_eval=int(mask.sum()),
        total_after_deg=rms(total[after]),
        max_total_after_deg=float(np.max(total[after])) if after.any() else float("nan"),
        inclination_after_deg=rms(incl[after]),
        max_inclination_after_deg=float(np.max(incl[after])) if after.any() else float("nan"),
        n_after=int(after.sum()),
        series_total_deg=total,
        series_heading_deg=heading,
        series_inclination_deg=incl,
    )


def bias_error(bias_est: ArrayLike, bias_true: ArrayLike, mask: ArrayLike) -> float:
    """RMS [deg/s] of the norm of the gyro bias estimation error over mask, NaN when empty."""
    d = np.asarray(bias_est, dtype=float) - np.asarray(bias_true, dtype=float)
    m = np.asarray(mask, dtype=bool) & np.all(np.isfinite(d), axis=1)
    return rms(np.degrees(np.linalg.norm(d[m], axis=1)))


def rest_segments(t: ArrayLike, at_rest: ArrayLike,
                  min_s: float = REST_MIN_S) -> "list[tuple[int, int]]":
    """(first, last) sample indices of each run of at_rest samples spanning at least min_s."""
    r = np.asarray(at_rest, dtype=bool).astype(np.int8)
    d = np.diff(np.concatenate([[0], r, [0]]))
    starts, stops = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    t = np.asarray(t, dtype=float)
    return [(int(a), int(b)) for a, b in zip(starts, stops) if t[b] - t[a] >= min_s]


def rest_bias_errors(bias_est: ArrayLike, gyr: ArrayLike, t: ArrayLike, at_rest: ArrayLike,
                     min_s: float = REST_MIN_S) -> "list[float]":
    """Gyro bias error [deg/s] at the end of each rest (rest_segments), one value per rest.

    The true angular rate is zero at rest, so the mean gyroscope reading over the rest is the
    sensor's bias there (to its noise over the rest: about 0.004 deg/s for the simulated parts
    over 2 s, far below the errors measured); the error is the norm of the estimator's bias at
    the last rest sample minus that mean. Needs no bias truth, so it works for recordings too."""
    bias_est = np.asarray(bias_est, dtype=float)
    gyr = np.asarray(gyr, dtype=float)
    out = []
    for a, b in rest_segments(t, at_rest, min_s):
        ref = np.mean(gyr[a:b + 1], axis=0)
        out.append(float(np.degrees(np.linalg.norm(bias_est[b] - ref))))
    return out
