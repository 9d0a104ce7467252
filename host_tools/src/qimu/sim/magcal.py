# SPDX-License-Identifier: MIT
"""Hard and soft iron for the simulated magnetometer, and the scenarios of a calibration.

A magnetometer on a board reads  m_raw = A m + h  (docs/magcal.md): h the hard-iron offset
(the part's own zero-field offset plus the board's magnetised parts), A the soft-iron
distortion (the part's scale and cross-axis errors times the board's soft iron). The
calibration that undoes it is  m_cal = S (m_raw - h)  with S = A^-1.

`qimu sim --mag-iron LEVEL` draws A and h once per seed, from a generator of their own (so the
rest of the trace, noise included, is the same draw at every level, and `--mag-iron none` is the
perfectly calibrated twin of the same run):
- none: A = I, h = 0;
- datasheet: the preset part's own errors: zero-field offset, scale-factor and cross-axis
  tolerance (LIS3MDL DocID024204 table 2: +-1 gauss, so offsets of tens of uT), read as 3 sigma;
- board: the part's errors, then a board's: an offset of 10 to 60 uT in a random direction and
  soft iron with axis scales 0.8 to 1.2 and symmetric cross terms up to +-0.1 (the range the
  calibrations of hobby boards report; assumed, no datasheet gives it).
"""
from typing import Any

import numpy as np

from qimu.sim import sensors
from qimu.sim.motion import Const, Motion, Sine, Spin, Step, Sum
from qimu.sim.scenarios import Scenario, scenario

DEG = np.pi / 180.0
IRON_LEVELS = ("none", "datasheet", "board")
IRON_STREAM = 14  # the generator of the iron draw: PCG64([seed, IRON_STREAM])
BOARD_OFFSET_UT = (10.0, 60.0)
BOARD_SCALE = (0.8, 1.2)
BOARD_CROSS = 0.1


def draw_iron(level: str, spec: "sensors.TriadSpec", seed: int) -> "tuple[np.ndarray, np.ndarray]":
    """(A, h) of `level` for magnetometer `spec`, drawn from PCG64([seed, IRON_STREAM])."""
    if level not in IRON_LEVELS:
        raise KeyError(level)
    rng = np.random.Generator(np.random.PCG64([seed, IRON_STREAM]))
    a = np.eye(3)
    h = np.zeros(3)
    if level == "none":
        return a, h
    h = rng.normal(0.0, sensors.MAG_RAW_BIAS_TOL / 3.0, 3)
    scale = np.diag(1.0 + rng.normal(0.0, spec.scale_tol / 3.0, 3))
    cross = np.eye(3) + (1.0 - np.eye(3)) * rng.normal(0.0, spec.cross_tol / 3.0, (3, 3))
    a = scale @ cross
    if level == "board":
        d = rng.normal(size=3)
        h = h + rng.uniform(*BOARD_OFFSET_UT) * d / np.linalg.norm(d)
        c = rng.uniform(-BOARD_CROSS, BOARD_CROSS, 3)
        soft = np.diag(rng.uniform(*BOARD_SCALE, 3))
        soft[0, 1] = soft[1, 0] = c[0]
        soft[0, 2] = soft[2, 0] = c[1]
        soft[1, 2] = soft[2, 1] = c[2]
        a = soft @ a
    return a, h


def apply_iron(m: np.ndarray, a: np.ndarray, h: np.ndarray) -> np.ndarray:
    """m_raw = A m + h for rows m (n, 3)."""
    return m @ a.T + h


def iron_meta(a: np.ndarray, h: np.ndarray, level: str) -> "dict[str, str]":
    """Trace header keys of the true calibration: m_cal = S (m_raw - h), S = A^-1."""
    s = np.linalg.inv(a)
    return {"mag_calibration": f"raw: {level} hard and soft iron (docs/magcal.md)",
            "mag_hard_iron_ut": " ".join(f"{v:.6f}" for v in h),
            "mag_soft_iron": " ".join(f"{v:.8f}" for v in s.ravel())}


def quantize(y: np.ndarray, spec: "sensors.TriadSpec") -> "tuple[np.ndarray, int]":
    """The part's 16-bit output at its full scale: rounded to the LSB and saturated."""
    lsb = spec.full_scale / 2 ** (spec.bits - 1)
    top = 2 ** (spec.bits - 1)
    counts = np.rint(y / lsb)
    saturated = int(np.count_nonzero((counts > top - 1) | (counts < -top)))
    return np.clip(counts, -top, top - 1) * lsb, saturated


def measure(spec: "sensors.TriadSpec", level: str, seed: int, b_body: np.ndarray,
            t: np.ndarray, rate_hz: float, rng: np.random.Generator,
            quantized: bool) -> "tuple[np.ndarray, int, dict[str, Any]]":
    """The magnetometer with `level` iron: noise from `rng` (as many draws at every level),
    then the iron, then the part's quantization. Returns (samples, saturated, header keys)."""
    exact = sensors.replace(spec, bias_tol=0.0, scale_tol=0.0, cross_tol=0.0, bias_rw=0.0)
    triad = sensors.Triad(exact, rng, quantize=False)
    y, _ = triad.measure(b_body, t, rate_hz, rng)
    a, h = draw_iron(level, spec, seed)
    y = apply_iron(y, a, h)
    sat = 0
    if quantized:
        y, sat = quantize(y, spec)
    return y, sat, iron_meta(a, h, level)


# ------------------------------------------------------------------------------------------
# Scenarios: a calibration dance then normal use, and normal use only.
# ------------------------------------------------------------------------------------------
DANCE_END_S = 48.0


def _normal_use(rng, t0, t1, yaw0=0.0):
    """Walking about with the device held roughly level: turns of up to 180 deg, tilts of up
    to about 15 deg."""
    yaw = [Const(yaw0)]
    pitch = [Const(rng.uniform(-0.05, 0.05))]
    roll = [Const(rng.uniform(-0.05, 0.05))]
    t = t0
    while t < t1 - 8.0:
        yaw.append(Step(t, rng.uniform(2.0, 4.0), rng.uniform(-np.pi, np.pi)))
        pitch.append(Sine(t, t + 7.0, rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.3), 1.5))
        roll.append(Sine(t + 1.0, t + 7.0, rng.uniform(0.05, 0.2), rng.uniform(0.1, 0.3), 1.5))
        t += rng.uniform(6.0, 9.0)
    return yaw, pitch, roll


@scenario("mag-dance", "a 45 s magnetometer calibration dance (every orientation), then 60 s of "
          "normal use; evaluated after the dance")
def _mag_dance(rng):
    # The dance: the device turned slowly about its vertical twice while it is rolled through
    # full turns and pitched up and down to +-80 deg (a figure-eight done by hand covers the
    # same directions).
    t0, t1 = 3.0, 3.0 + 45.0
    yaw = Spin(t0, 2.0, 41.0, 2 * 360 * DEG / 43.0)
    pitch = Sine(t0, t1, 80 * DEG, 1 / 11.0, 2.0)
    roll = Sine(t0, t1, 180 * DEG, 1 / 17.0, 2.0, np.pi / 2)
    y2, p2, r2 = _normal_use(rng, t1 + 2.0, t1 + 60.0)
    m = Motion(Sum([yaw] + y2), Sum([pitch] + p2), Sum([roll] + r2))
    return Scenario("mag-dance", "", m, t1 + 60.0, 50.0, 25.0, "lsm6dsox+lis3mdl",
                    settle_s=DANCE_END_S + 10.0)


@scenario("mag-no-dance", "100 s of normal use only (turns, tilts up to about 15 deg): a "
          "magnetometer never calibrated by a dance")
def _mag_no_dance(rng):
    yaw, pitch, roll = _normal_use(rng, 3.0, 103.0, rng.uniform(-np.pi, np.pi))
    m = Motion(Sum(yaw), Sum(pitch), Sum(roll))
    return Scenario("mag-no-dance", "", m, 103.0, 50.0, 25.0, "lsm6dsox+lis3mdl")
