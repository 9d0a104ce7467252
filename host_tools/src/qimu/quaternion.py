# SPDX-License-Identifier: MIT
"""Quaternions as numpy arrays: w x y z in the last axis, Hamilton product, broadcast over the
leading axes. A unit quaternion q maps the sensor frame to the earth frame: v_earth = q v q*.

The one set of helpers the evaluation (metrics, estimators, inputs) and the simulator use."""
import math

import numpy as np

from qimu.hints import Array, ArrayLike


def quat_normalize(q: ArrayLike) -> Array:
    """Unit quaternions (N x 4); rows of zero norm or NaN become NaN."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, q / n, np.nan)


def quat_mul(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product p * q of broadcastable arrays of w x y z quaternions."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_conj(q: ArrayLike) -> Array:
    """Conjugate (the inverse of a unit quaternion)."""
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def quat_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> Array:
    """Unit quaternion(s) rotating by angle_rad about axis (normalized here; broadcast over
    angle_rad)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    return quat_from_unit_axis_angle(axis, angle_rad)


def quat_from_unit_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> Array:
    """exp(axis angle / 2) for an axis of unit length, taken as it is (not normalized again:
    the simulator's traces depend on its exact values)."""
    half = 0.5 * np.asarray(angle_rad, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * np.asarray(axis, dtype=float)], axis=-1)


def quat_rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """v' = q v q* for unit quaternions q (N x 4 or 4) and vectors v (N x 3 or 3), as
    v + 2 w (u x v) + u x (2 u x v) with u the vector part of q."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_matrix(r: ArrayLike) -> Array:
    """Unit quaternion (w >= 0) of a rotation matrix (Shepperd's method, largest pivot)."""
    r = np.asarray(r, dtype=float)
    tr = np.trace(r)
    cand = [tr, r[0, 0], r[1, 1], r[2, 2]]
    k = int(np.argmax(cand))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    return out if out[0] >= 0 else -out
