# SPDX-License-Identifier: MIT
"""Ground-truth motion from composable, analytic pieces.

Every piece is a smooth function of time given in closed form together with its first and second
derivatives, so that the truth is exact at any instant (no numerical integration):

- orientation: a chain of rotations about fixed axes, q(t) = exp(n1 a1(t)/2) * ... * exp(nk ak(t)/2),
  the first three being yaw about z, pitch about y, roll about x (conventions.h: ZYX), each angle
  a sum of profiles. The body rate of such a chain is exact:
      omega_body = sum_i  (R_{i+1} ... R_k)^T n_i a_i'(t).
- linear acceleration (earth frame): the second derivative of position profiles per axis, plus a
  vehicle term a = v'(t) h(psi) + v(t) psi'(t) h_perp(psi) for a body that drives along its own
  x axis with speed v(t) and heading psi(t) (the yaw angle).
- magnetic field (earth frame): the earth field plus local disturbances (a passing dipole, a
  region near steel).

Quaternions are w x y z, Hamilton, sensor -> earth; the earth frame is ENU.
"""
from typing import Optional

import numpy as np

from qimu.hints import Array, ArrayLike
from qimu.quaternion import quat_conj, quat_from_unit_axis_angle, quat_mul, quat_rotate

GRAVITY_M_S2 = 9.80665
MU0_OVER_4PI = 1e-7  # T m / A


# ------------------------------------------------------------------------------------------
# Scalar profiles: each returns (value, first derivative, second derivative) at times t.
# ------------------------------------------------------------------------------------------
def _smooth(u):
    """Septic smooth step S(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7 on [0, 1] (0 before, 1 after)
    and its first two derivatives. The first three derivatives vanish at both ends, so a
    position following S has a continuous jerk (a rate following S a continuous second
    derivative)."""
    u = np.clip(u, 0.0, 1.0)
    v = 1.0 - u
    s = u ** 4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
    s1 = 140.0 * (u * v) ** 3
    s2 = 420.0 * (u * v) ** 2 * (1.0 - 2.0 * u)
    return s, s1, s2


def _smooth_integral(u):
    """J(u) = integral_0^u S = 7u^5 - 14u^6 + 10u^7 - 5u^8/2 on [0, 1], 0 before,
    1/2 + (u - 1) after."""
    v = np.clip(u, 0.0, 1.0)
    inside = v ** 5 * (7.0 + v * (-14.0 + v * (10.0 - 2.5 * v)))
    return np.where(u >= 1.0, 0.5 + (u - 1.0), inside)


# A scalar profile at times t: (value, first derivative, second derivative).
Profile3 = tuple[Array, Array, Array]


class Profile:
    def __add__(self, other):
        return Sum([self, other])

    def eval(self, t: ArrayLike) -> Profile3:  # pragma: no cover - abstract
        raise NotImplementedError


class Sum(Profile):
    def __init__(self, parts):
        self.parts = list(parts)

    def eval(self, t: ArrayLike) -> Profile3:
        t = np.asarray(t, float)
        out = [np.zeros_like(t) for _ in range(3)]
        for p in self.parts:
            for acc, v in zip(out, p.eval(t)):
                acc += v
        return out[0], out[1], out[2]


class Const(Profile):
    def __init__(self, value):
        self.value = float(value)

    def eval(self, t: ArrayLike) -> Profile3:
        z = np.zeros_like(np.asarray(t, float))
        return z + self.value, z, z.copy()


class Step(Profile):
    """Moves by `delta` from t0 to t0 + duration along the smooth step."""

    def __init__(self, t0, duration, delta):
        self.t0, self.T, self.delta = float(t0), float(duration), float(delta)

    def eval(self, t: ArrayLike) -> Profile3:
        s, s1, s2 = _smooth((np.asarray(t, float) - self.t0) / self.T)
        return self.delta * s, self.delta * s1 / self.T, self.delta * s2 / self.T ** 2


class Spin(Profile):
    """Rate ramps smoothly to `rate` over `ramp` s, holds for `hold` s, ramps down over `ramp`
    s: the angle turns by rate * (ramp + hold)."""

    def __init__(self, t0, ramp, hold, rate):
        self.t0, self.ramp, self.hold, self.rate = float(t0), float(ramp), float(hold), float(rate)

    @property
    def end(self) -> float:
        return self.t0 + 2 * self.ramp + self.hold

    def eval(self, t: ArrayLike) -> Profile3:
        t = np.asarray(t, float)
        u1 = (t - self.t0) / self.ramp
        u2 = (t - self.t0 - self.ramp - self.hold) / self.ramp
        a1, a1d, a1dd = _smooth(u1)
        a2, a2d, a2dd = _smooth(u2)
        angle = self.rate * self.ramp * (_smooth_integral(u1) - _smooth_integral(u2))
        return angle, self.rate * (a1 - a2), self.rate * (a1d - a2d) / self.ramp


class Sine(Profile):
    """amp * E(t) * sin(2 pi f (t - t0) + phase) on [t0, t1], E a smooth envelope rising over
    the first `ramp` s and falling over the last."""

    def __init__(self, t0, t1, amp, freq, ramp, phase=0.0):
        self.t0, self.t1, self.amp, self.f = float(t0), float(t1), float(amp), float(freq)
        self.ramp, self.phase = float(ramp), float(phase)

    def eval(self, t: ArrayLike) -> Profile3:
        t = np.asarray(t, float)
        e1, e1d, e1dd = _smooth((t - self.t0) / self.ramp)
        e2, e2d, e2dd = _smooth((t - self.t1 + self.ramp) / self.ramp)
        e, ed, edd = e1 - e2, (e1d - e2d) / self.ramp, (e1dd - e2dd) / self.ramp ** 2
        w = 2.0 * np.pi * self.f
        arg = w * (t - self.t0) + self.phase
        s, c = np.sin(arg), np.cos(arg)
        a = self.amp
        return a * e * s, a * (ed * s + e * w * c), a * (edd * s + 2 * ed * w * c - e * w * w * s)


class Bump(Profile):
    """A short there-and-back excursion amp * sin^6(pi u), u = (t - t0) / duration in [0, 1]:
    a tap. Zero net change in value and rate; the first five derivatives are continuous. The
    second derivative peaks in magnitude at the centre: 6 amp (pi / duration)^2."""

    def __init__(self, t0, duration, amp):
        self.t0, self.T, self.amp = float(t0), float(duration), float(amp)

    def eval(self, t: ArrayLike) -> Profile3:
        u = np.clip((np.asarray(t, float) - self.t0) / self.T, 0.0, 1.0)
        s, c = np.sin(np.pi * u), np.cos(np.pi * u)
        k = np.pi / self.T
        s4 = s ** 4
        return (self.amp * s4 * s * s, self.amp * 6 * k * s4 * s * c,
                self.amp * 6 * k * k * s4 * (5 * c * c - s * s))


# ------------------------------------------------------------------------------------------
# Magnetic disturbances (earth frame, uT)
# ------------------------------------------------------------------------------------------
class DipolePass:
    """A magnet (dipole moment `moment` A m^2, earth frame) moving in a straight line at `speed`
    m/s, passing the sensor at `closest` m (offset direction `offset_dir`) at time tc."""

    def __init__(self, tc, closest, speed, moment, direction=(1, 0, 0), offset_dir=(0, 0, 1)):
        self.tc, self.speed = float(tc), float(speed)
        self.moment = np.asarray(moment, float)
        self.dir = np.asarray(direction, float) / np.linalg.norm(direction)
        self.offset = float(closest) * np.asarray(offset_dir, float) / np.linalg.norm(offset_dir)

    def field(self, t: ArrayLike) -> Array:
        r = self.offset + np.outer(self.speed * (np.asarray(t, float) - self.tc), self.dir)
        d = np.linalg.norm(r, axis=1, keepdims=True)
        rhat = r / d
        mr = rhat @ self.moment
        b_tesla = MU0_OVER_4PI * (3 * rhat * mr[:, None] - self.moment) / d ** 3
        return b_tesla * 1e6


class SteelRegion:
    """A nearby steel structure: an extra field `offset_ut` (earth frame) that fades in over
    `ramp` s from t0 and out over `ramp` s before t1."""

    def __init__(self, t0, t1, offset_ut, ramp):
        self.env = Sine(t0, t1, 1.0, 0.0, ramp, phase=np.pi / 2)  # the bare envelope
        self.offset = np.asarray(offset_ut, float)

    def field(self, t: ArrayLike) -> Array:
        return np.outer(self.env.eval(t)[0], self.offset)


# ------------------------------------------------------------------------------------------
# The motion
# ------------------------------------------------------------------------------------------
EX, EY, EZ = np.eye(3)


class Motion:
    """The truth: orientation chain, linear acceleration and magnetic field.

    yaw, pitch, roll: Profiles [rad] (ZYX, conventions.h); extra: list of (axis, Profile) body
    rotations applied after roll; position: three Profiles [m] (earth x, y, z); speed: Profile
    [m/s] of a vehicle moving along body x with heading yaw; mag_disturbances: objects with
    field(t) [uT, earth frame].
    """

    def __init__(self, yaw=None, pitch=None, roll=None, extra=(), position=(None, None, None),
                 speed=None, mag_disturbances=(), earth_field_ut=(0.0, 25.0, -43.30127)):
        c = Const(0.0)
        self.chain = [(EZ, yaw or c), (EY, pitch or c), (EX, roll or c)]
        self.chain += [(np.asarray(a, float) / np.linalg.norm(a), p) for a, p in extra]
        self.position = [p or c for p in position]
        self.speed = speed
        self.mag_disturbances = list(mag_disturbances)
        self.earth_field = np.asarray(earth_field_ut, float)

    def orientation(self, t: ArrayLike) -> "tuple[Array, Array]":
        """q (n, 4) sensor -> earth, and body rate omega (n, 3) [rad/s], sensor frame."""
        t = np.asarray(t, float)
        n = len(t)
        q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        omega = np.zeros((n, 3))
        # Walk the chain from the last rotation: q_later = R_{i+1} ... R_k accumulates.
        for axis, prof in reversed(self.chain):
            a, a1, _ = prof.eval(t)
            omega += quat_rotate(quat_conj(q), np.outer(a1, axis))
            q = quat_mul(quat_from_unit_axis_angle(axis, a), q)
        return q, omega

    def heading(self, t: ArrayLike) -> Profile3:
        return self.chain[0][1].eval(t)

    def velocity(self, t: ArrayLike) -> Array:
        """Earth-frame velocity [m/s]."""
        v = np.stack([p.eval(t)[1] for p in self.position], axis=1)
        if self.speed is not None:
            psi = self.heading(t)[0]
            sp = self.speed.eval(t)[0]
            v += sp[:, None] * np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=1)
        return v

    def linear_acceleration(self, t: ArrayLike) -> Array:
        """Earth-frame acceleration [m/s^2] (gravity not included)."""
        a = np.stack([p.eval(t)[2] for p in self.position], axis=1)
        if self.speed is not None:
            psi, psi1, _ = self.heading(t)
            sp, sp1, _ = self.speed.eval(t)
            h = np.stack([np.cos(psi), np.sin(psi), np.zeros_like(psi)], axis=1)
            hp = np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=1)
            a += sp1[:, None] * h + (sp * psi1)[:, None] * hp
        return a

    def specific_force(self, t: ArrayLike, q: Optional[Array] = None) -> Array:
        """What an ideal accelerometer reads: R^T (a - g), g = (0, 0, -9.80665) in ENU."""
        if q is None:
            q = self.orientation(t)[0]
        f_earth = self.linear_acceleration(t) + np.array([0.0, 0.0, GRAVITY_M_S2])
        return quat_rotate(quat_conj(q), f_earth)

    def field(self, t: ArrayLike) -> Array:
        """Earth-frame magnetic field at the sensor [uT]."""
        b = np.tile(self.earth_field, (len(np.asarray(t)), 1))
        for d in self.mag_disturbances:
            b = b + d.field(t)
        return b
