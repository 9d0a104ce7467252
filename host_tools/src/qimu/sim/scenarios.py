# SPDX-License-Identifier: MIT
"""The scenarios: each builds a Motion from pieces and says how to sample it.

A scenario function takes a numpy Generator (for its random choices) and returns a Scenario.
Every scenario starts at rest for `settle_s` seconds (rows not evaluated: filters initialise).
"""
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from qimu.sim.motion import Bump, Const, DipolePass, Motion, Sine, Spin, SteelRegion, Step, Sum

DEG = np.pi / 180.0


@dataclass
class Scenario:
    name: str
    description: str
    motion: Motion
    duration_s: float
    rate_hz: float
    mag_rate_hz: float
    preset: str            # default sensor preset
    settle_s: float = 3.0
    gyr_bias_rw_factor: float = 1.0
    # The failure-class families of the scenario bank (qimu.sim.bank) set these as well; the
    # scenarios above leave them at their defaults.
    gyr_range_rad_s: Optional[float] = None   # gyro full scale configured (default: the part's)
    # an added gyro bias [rad/s] (n, 3) at times t (n,): a temperature drift, for instance
    gyr_bias_extra: Optional[Callable[[np.ndarray], np.ndarray]] = None
    jitter: Optional[float] = None            # sample-time jitter [periods] (default: the caller's)
    drop: Optional[float] = None              # probability of a dropped row (default: the caller's)
    gaps: "tuple[tuple[float, float], ...]" = ()  # (start [s], length [s]): no rows at all


ScenarioBuilder = Callable[[np.random.Generator], "Scenario"]
SCENARIOS: "dict[str, tuple[str, ScenarioBuilder]]" = {}


def scenario(name: str, description: str) -> Callable[[ScenarioBuilder], ScenarioBuilder]:
    def register(fn: ScenarioBuilder) -> ScenarioBuilder:
        SCENARIOS[name] = (description, fn)
        return fn
    return register


def _random_pose(rng):
    return Const(rng.uniform(-np.pi, np.pi)), Const(rng.uniform(-0.3, 0.3)), \
        Const(rng.uniform(-0.3, 0.3))


@scenario("static-long", "5 minutes at rest in a tilted pose (bias estimation)")
def _static_long(rng):
    yaw, pitch, roll = _random_pose(rng)
    return Scenario("static-long", "", Motion(yaw, pitch, roll), 300.0, 100.0, 25.0,
                    "lsm6dsox+lis3mdl")


@scenario("slow-rotations", "smooth rotations about all axes, up to about 60 deg/s")
def _slow(rng):
    parts = {k: [Const(rng.uniform(-0.2, 0.2))] for k in ("yaw", "pitch", "roll")}
    t = 3.0
    while t < 110.0:
        for k, amp in (("yaw", 1.2), ("pitch", 0.6), ("roll", 0.8)):
            f = rng.uniform(0.05, 0.15)
            parts[k].append(Sine(t, t + 20.0, rng.uniform(0.5, 1.0) * amp, f, 4.0,
                                 rng.uniform(0, 2 * np.pi)))
        t += 22.0
    m = Motion(Sum(parts["yaw"]), Sum(parts["pitch"]), Sum(parts["roll"]))
    return Scenario("slow-rotations", "", m, 120.0, 100.0, 25.0, "lsm6dsox+lis3mdl")


@scenario("fast-rotations", "spins about each axis and a skew axis up to 1000 deg/s")
def _fast(rng):
    spins = []
    t = 3.0
    for axis, rate in (((1, 0, 0), 500), ((0, 1, 0), -800), ((0, 0, 1), 1000),
                       ((1, 1, 1), 1000), ((1, -2, 0.5), -700)):
        spins.append((axis, Spin(t, 0.25, 1.0, rate * DEG)))
        t += 3.5
    m = Motion(Const(0.3), Const(0.1), Const(-0.2), extra=spins)
    return Scenario("fast-rotations", "", m, 24.0, 400.0, 50.0, "icm42688p+lis3mdl")


@scenario("rotations-rests", "90 deg turns about each axis, each followed by a 5 s rest")
def _turns_rests(rng):
    steps = []
    t = 3.0
    for axis in ((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 0), (1, 0, 0)) * 2:
        sign = rng.choice([-1.0, 1.0])
        steps.append((axis, Step(t, 1.5, sign * 90 * DEG)))
        t += 6.5
    m = Motion(extra=steps)
    return Scenario("rotations-rests", "", m, t + 2.0, 100.0, 25.0, "lsm6dsox+lis3mdl")


@scenario("translations", "linear moves of 0.3-1 m along each axis, orientation fixed then slowly turning")
def _translations(rng):
    pos = [[], [], []]
    t = 3.0
    for k in range(12):
        axis = k % 3
        pos[axis].append(Step(t, rng.uniform(0.6, 1.5), rng.choice([-1, 1]) * rng.uniform(0.3, 1.0)))
        t += 2.5
    yaw = Const(0.4) + Sine(t, t + 25.0, 0.8, 0.08, 3.0)
    for k in range(8):
        pos[k % 3].append(Step(t + 1 + 3 * k, 1.0, rng.choice([-1, 1]) * 0.5))
    m = Motion(yaw=yaw, position=[Sum(p) for p in pos])
    return Scenario("translations", "", m, t + 27.0, 100.0, 25.0, "lsm6dsox+lis3mdl")


@scenario("vehicle", "a car: accelerating, cruising, long turns, braking; suspension pitch and roll")
def _vehicle(rng):
    speed = Step(3.0, 8.0, 15.0) + Step(60.0, 6.0, 10.0) + Step(120.0, 10.0, -20.0) \
        + Step(160.0, 5.0, -5.0)
    yaw = Const(0.5) + Step(20.0, 25.0, 90 * DEG) + Step(75.0, 30.0, -180 * DEG) \
        + Step(135.0, 20.0, 45 * DEG)
    pitch = Sine(5.0, 170.0, 0.01, 1.3, 3.0) + Sine(5.0, 170.0, 0.005, 2.1, 3.0, 1.0)
    roll = Sine(5.0, 170.0, 0.01, 1.1, 3.0)
    m = Motion(yaw, pitch, roll, speed=speed)
    return Scenario("vehicle", "", m, 180.0, 100.0, 25.0, "lsm6dsox+lis3mdl")


@scenario("vibration", "25 Hz / 0.5 g vibration with 60 Hz angular jitter during slow turns")
def _vibration(rng):
    pos = [Sine(4.0, 26.0, a * 0.5 * 9.80665 / (2 * np.pi * 25.0) ** 2, 25.0, 1.0, ph)
           for a, ph in ((0.3, 0.0), (0.4, 1.0), (1.0, 2.0))]
    yaw = Const(1.0) + Sine(4.0, 26.0, 0.6, 0.05, 3.0)
    pitch = Sine(4.0, 26.0, 0.2 * DEG, 60.0, 1.0)
    roll = Sine(4.0, 26.0, 0.2 * DEG, 47.0, 1.0, 0.5) + Sine(7.0, 24.0, 0.3, 0.07, 3.0)
    m = Motion(yaw, pitch, roll, position=pos)
    return Scenario("vibration", "", m, 30.0, 400.0, 50.0, "icm42688p+lis3mdl")


@scenario("tapping", "sharp 5 ms taps of 3-15 g (beyond the 8 g full scale) between rests")
def _tapping(rng):
    pos = [[], [], []]
    t = 3.0
    while t < 28.0:
        axis = int(rng.integers(0, 3))
        peak = rng.uniform(3.0, 15.0) * 9.80665
        dur = 0.005
        amp = peak / (6 * (np.pi / dur) ** 2)  # Bump's peak acceleration
        pos[axis].append(Bump(t, dur, rng.choice([-1, 1]) * amp))
        t += rng.uniform(0.8, 2.0)
    m = Motion(Const(-0.7), Const(0.15), Const(0.05), position=[Sum(p) for p in pos])
    return Scenario("tapping", "", m, 30.0, 400.0, 50.0, "lsm6dsox+lis3mdl")


@scenario("magnetic-disturbance", "a magnet passing twice and 20 s beside a steel structure, during slow turns")
def _magnetic(rng):
    dist = [DipolePass(25.0, 0.12, 0.3, (0.0, 0.5, 0.3), (1, 0, 0), (0, 1, 0.2)),
            DipolePass(45.0, 0.05, 0.5, (0.4, 0.0, -0.3), (0, 1, 0), (1, 0, -0.3)),
            SteelRegion(65.0, 90.0, (18.0, -12.0, 9.0), 4.0)]
    yaw = Const(0.2) + Sine(8.0, 110.0, 1.0, 0.03, 5.0)
    pitch = Sine(10.0, 100.0, 0.25, 0.07, 4.0)
    roll = Sine(12.0, 105.0, 0.3, 0.05, 4.0)
    m = Motion(yaw, pitch, roll, mag_disturbances=dist)
    return Scenario("magnetic-disturbance", "", m, 115.0, 100.0, 25.0, "lsm6dsox+lis3mdl")


@scenario("pitch-90", "poses through pitch +90 and -90 deg (gimbal lock of the Euler angles)")
def _pitch90(rng):
    pitch = Step(3.0, 4.0, 90 * DEG) + Step(12.0, 4.0, -90 * DEG) + Step(20.0, 5.0, -90 * DEG) \
        + Step(29.0, 4.0, 90 * DEG) + Sine(34.0, 54.0, 100 * DEG, 0.1, 2.0)
    yaw = Const(-1.0) + Sine(7.0, 12.0, 0.5, 0.2, 1.0) + Sine(25.0, 29.0, 0.4, 0.25, 1.0) \
        + Spin(40.0, 1.0, 4.0, 60 * DEG)
    roll = Sine(7.5, 11.5, 0.5, 0.25, 1.0) + Sine(25.0, 28.0, -0.4, 0.3, 1.0)
    m = Motion(yaw, pitch, roll)
    return Scenario("pitch-90", "", m, 58.0, 100.0, 25.0, "lsm6dsox+lis3mdl")


@scenario("bias-drift-30min", "30 minutes, mostly at rest with a turn every 2 minutes; gyro bias drifts")
def _drift(rng):
    yaw = [Const(0.0)]
    pitch = [Const(0.05)]
    for k in range(14):
        t = 60.0 + 120.0 * k
        yaw.append(Step(t, 6.0, rng.uniform(-2.0, 2.0)))
        pitch.append(Sine(t + 8.0, t + 20.0, rng.uniform(0.1, 0.4), 0.1, 2.0))
    m = Motion(Sum(yaw), Sum(pitch), Const(-0.03))
    return Scenario("bias-drift-30min", "", m, 1800.0, 25.0, 10.0, "mpu6050+lis3mdl",
                    gyr_bias_rw_factor=4.0)


@scenario("high-rate", "gyro and accel at 1 kHz, magnetometer at 100 Hz: mixed turns and moves")
def _high_rate(rng):
    yaw = Const(0.3) + Spin(3.5, 0.5, 1.5, 300 * DEG) + Sine(7.0, 14.5, 0.8, 0.3, 1.5)
    pitch = Step(4.0, 1.0, 40 * DEG) + Sine(6.0, 14.0, 0.5, 0.4, 1.5) + Step(11.0, 1.0, -40 * DEG)
    roll = Sine(5.0, 14.5, 0.6, 0.5, 1.5, 1.0)
    pos = [Step(8.0, 0.8, 0.4), Step(10.0, 0.8, -0.3), Sine(11.0, 14.0, 0.02, 4.0, 1.0)]
    m = Motion(yaw, pitch, roll, position=pos)
    return Scenario("high-rate", "", m, 15.0, 1000.0, 100.0, "icm42688p+lis3mdl")


def get(name: str, rng: np.random.Generator) -> "Scenario":
    """Builds scenario `name` (KeyError if unknown)."""
    description, fn = SCENARIOS[name]
    s = fn(rng)
    s.description = description
    return s
