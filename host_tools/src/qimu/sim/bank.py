# SPDX-License-Identifier: MIT
"""The scenario bank: families of failure classes, each drawn anew from a seed.

A family is not one fixed trace: its builder draws every parameter (durations, rates,
amplitudes, the sensor preset, the gyro range, ...) from the numpy Generator it is given, so
each seed is another draw of the same class of motion. `qimu sim FAMILY --seed N` writes one
draw; `qimu bank` runs the estimators over many (qimu.bank).

Every family is built from the pieces of qimu.sim.motion, so the truth stays exact and
physically consistent: the accelerometer reads the specific force of the motion (its second
derivative minus gravity, rotated into the sensor frame) and the gyro the body rate of the
orientation chain. What a family adds beside the motion (a configured gyro range, a
temperature drift of the gyro bias, sample-time faults) is a field of its Scenario.
"""
from dataclasses import dataclass
from typing import Callable

import numpy as np

from qimu.hints import Array, ArrayLike
from qimu.sim.motion import Const, Motion, Profile, Sine, Spin, Step, Sum
from qimu.sim.scenarios import Scenario

DEG = np.pi / 180.0
G = 9.80665
SETTLE_S = 3.0  # rows before this are not evaluated (the filters' start-up), as in scenarios
# A bias of the MPU-6050's size (+-20 deg/s before calibration, sensors.py) is learned only at
# rest, and VQF does not even detect a rest with it (its gyro rest threshold is 2 deg/s): the
# families draw from the parts with small offsets, so that the figures show the class.
LOW_BIAS_IMUS = ("icm42688p", "lsm6dsox")
MAG_PART = "lis3mdl"

# The smooth step S (motion._smooth) reaches its largest slope at u = 1/2: S'(1/2) = 140/64.
STEP_PEAK_SLOPE = 140.0 / 64.0

# Gyro zero-rate level change with temperature [deg/s per K], a bound per axis:
# MPU-6050 PS-MPU-6000A-00 section 6.1: ZRO variation over -40..+85 C of +-20 deg/s (over the
# 125 K range); ICM-42688-P DS-000347 section 3.1: +-0.005 deg/s/C; LSM6DSOX DS12814 table 2
# (zero-rate level change vs temperature): +-0.01 deg/s/C (both typical values).
GYRO_TEMPCO_DPS_K = {"mpu6050": 20.0 / 125.0, "icm42688p": 0.005, "lsm6dsox": 0.01}


@dataclass(frozen=True)
class Family:
    name: str
    description: str
    build: "Callable[[np.random.Generator], Scenario]"


FAMILIES: "dict[str, Family]" = {}


Builder = Callable[[np.random.Generator], Scenario]


def family(name: str, description: str) -> Callable[[Builder], Builder]:
    def register(fn: Builder) -> Builder:
        FAMILIES[name] = Family(name, description, fn)
        return fn
    return register


def get(name: str, rng: np.random.Generator) -> Scenario:
    """One draw of family `name` (KeyError if unknown)."""
    fam = FAMILIES[name]
    sc = fam.build(rng)
    sc.name, sc.description = name, fam.description
    return sc


# ------------------------------------------------------------------------------------------
# Drawing helpers
# ------------------------------------------------------------------------------------------
def _preset(rng, mag=True, parts=LOW_BIAS_IMUS):
    part = str(rng.choice(parts))
    return f"{part}+{MAG_PART}" if mag else part


def _sign(rng):
    return float(rng.choice([-1.0, 1.0]))


def _unit(rng, horizontal_weight=1.0):
    v = rng.normal(0.0, 1.0, 3) * np.array([horizontal_weight, horizontal_weight, 1.0])
    return v / np.linalg.norm(v)


def _wobble(rng, t0, t1, amp, fmin, fmax, n=2, ramp=2.0):
    """n sines of random frequency in [fmin, fmax] Hz and amplitude up to `amp` (the profile's
    unit), smoothly enveloped on [t0, t1]."""
    return Sum([Sine(t0, t1, rng.uniform(0.3, 1.0) * amp / n, rng.uniform(fmin, fmax), ramp,
                     rng.uniform(0, 2 * np.pi)) for _ in range(n)])


def _accel_sines(rng, t0, t1, acc_m_s2, fmin, fmax, n=2, ramp=1.0):
    """Position sines [m] whose accelerations reach about acc_m_s2 in all: amplitude
    a / (2 pi f)^2 each."""
    parts = []
    for _ in range(n):
        f = rng.uniform(fmin, fmax)
        a = rng.uniform(0.3, 1.0) * acc_m_s2 / n
        parts.append(Sine(t0, t1, a / (2 * np.pi * f) ** 2, f, ramp, rng.uniform(0, 2 * np.pi)))
    return Sum(parts)


def _pose(rng, tilt_rad=0.3):
    return (Const(rng.uniform(-np.pi, np.pi)), Const(rng.uniform(-tilt_rad, tilt_rad)),
            Const(rng.uniform(-tilt_rad, tilt_rad)))


def _step_for_peak(peak, duration):
    """The change of a Step over `duration` whose peak rate is `peak`."""
    return peak * duration / STEP_PEAK_SLOPE


def over_range_width(ratio: float) -> float:
    """Fraction of a Step's duration during which its rate is above 1/ratio of its peak: where
    S'(u) / S'(1/2) = (4 u (1 - u))^3 >= 1/ratio."""
    c = ratio ** (-1.0 / 3.0) / 4.0
    return float(np.sqrt(1.0 - 4.0 * c))


class SlowField:
    """A magnetic field that changes slowly (earth frame, uT): a sum of smooth steps, each moving
    the field by a vector over tens of seconds (a steel building, a vehicle's surroundings)."""

    def __init__(self, steps: "list[tuple[float, float, ArrayLike]]"):
        self.steps = [(Step(t0, dur, 1.0), np.asarray(v, float)) for t0, dur, v in steps]

    def field(self, t: ArrayLike) -> Array:
        b = np.zeros((len(np.asarray(t)), 3))
        for prof, v in self.steps:
            b += np.outer(prof.eval(t)[0], v)
        return b


def warmup_temperature_k(t: ArrayLike, rise_k: float, tau_s: float, slope_k_s: float) -> Array:
    """Temperature change [K] since t = 0 of a part warming up after power-on: a first-order
    rise of rise_k with time constant tau_s, plus a slow ambient drift slope_k_s."""
    t = np.asarray(t, float)
    return rise_k * (1.0 - np.exp(-t / tau_s)) + slope_k_s * t


class TempBias:
    """Gyro bias change [rad/s] from the warm-up temperature: coefficient [rad/s/K] per axis."""

    def __init__(self, coeff_rad_s_k: ArrayLike, rise_k: float, tau_s: float, slope_k_s: float):
        self.coeff = np.asarray(coeff_rad_s_k, float)
        self.rise_k, self.tau_s, self.slope_k_s = rise_k, tau_s, slope_k_s

    def __call__(self, t: np.ndarray) -> np.ndarray:
        return np.outer(warmup_temperature_k(t, self.rise_k, self.tau_s, self.slope_k_s), self.coeff)


def _speed_change(t, v_from, v_to, straight_s):
    """A Step of the speed over at least straight_s, at most 3 m/s^2 at its peak."""
    return Step(t, max(straight_s, STEP_PEAK_SLOPE * abs(v_to - v_from) / 3.0), v_to - v_from)


def _drive(rng, duration, turn_dps=(5.0, 15.0), hold_s=(10.0, 30.0), lat_m_s2=(2.5, 4.5),
           parked_s=0.0):
    """A car on the move from t = parked_s (from t = 0 when 0: never at rest): straights of
    15-45 s with speed changes (at most 3 m/s^2) and turns at a drawn yaw rate held for a drawn
    time, the speed set so that the centripetal acceleration v psi' is in lat_m_s2; suspension
    pitch and roll and road vibration throughout. Returns the Motion's keyword arguments."""
    v = 0.0 if parked_s else rng.uniform(8.0, 15.0)
    speed: "list[Profile]" = [Const(v)]
    yaw: "list[Profile]" = [Const(rng.uniform(-np.pi, np.pi))]
    t = parked_s + rng.uniform(2.0, 6.0) * (parked_s == 0.0)
    while t < duration - 25.0:
        rate = _sign(rng) * rng.uniform(*turn_dps) * DEG
        v_turn = float(np.clip(rng.uniform(*lat_m_s2) / abs(rate), 6.0, 35.0))
        step = _speed_change(t, v, v_turn, rng.uniform(15.0, 45.0))
        speed.append(step)
        t += step.T
        ramp, hold = rng.uniform(1.5, 3.0), rng.uniform(*hold_s)
        yaw.append(Spin(t, ramp, hold, rate))
        t += 2 * ramp + hold
        v = v_turn
    speed.append(_speed_change(t, v, rng.uniform(5.0, 25.0), 4.0))
    pre, post = (parked_s, duration + 4.0) if parked_s else (-4.0, duration + 4.0)
    pitch = _wobble(rng, pre, post, 0.6 * DEG, 0.8, 2.0) + Const(rng.uniform(-0.05, 0.05))
    roll = _wobble(rng, pre, post, 0.6 * DEG, 0.8, 2.0) + Const(rng.uniform(-0.05, 0.05))
    up = _accel_sines(rng, pre, post, rng.uniform(0.3, 1.0), 8.0, 15.0)
    return {"yaw": Sum(yaw), "pitch": pitch, "roll": roll, "speed": Sum(speed),
            "position": [None, None, up]}


def _handheld(rng, t0, t1, amp_rad, acc_m_s2, fmax_hz=0.6):
    """Ordinary handheld motion on [t0, t1]: yaw, pitch and roll sines up to amp_rad and
    translations with accelerations up to acc_m_s2. Returns the Motion's keyword arguments."""
    yaw, pitch, roll = _pose(rng)
    return {"yaw": yaw + _wobble(rng, t0, t1, amp_rad, 0.05, fmax_hz, 3),
            "pitch": pitch + _wobble(rng, t0, t1, 0.5 * amp_rad, 0.05, fmax_hz, 3),
            "roll": roll + _wobble(rng, t0, t1, 0.6 * amp_rad, 0.05, fmax_hz, 3),
            "position": [_accel_sines(rng, t0, t1, acc_m_s2, 0.2, 1.5, 2) for _ in range(3)]}


# ------------------------------------------------------------------------------------------
# The families
# ------------------------------------------------------------------------------------------
@family("car-drive", "minutes of driving, never at rest: 15-45 s straights with speed "
                     "changes, 10-30 s turns at 5-15 deg/s and 2.5-4.5 m/s^2 centripetal")
def _car_drive(rng):
    duration = rng.uniform(120.0, 180.0)
    m = Motion(**_drive(rng, duration))
    return Scenario("", "", m, duration, float(rng.choice([50.0, 100.0])), 25.0,
                    _preset(rng))


@family("gyro-over-range", "a handheld stick swung past the configured gyro full scale "
                           "(250-1000 deg/s) for 0.4-1.1 s, several times")
def _over_range(rng):
    duration = rng.uniform(40.0, 55.0)
    range_dps = float(rng.choice([250.0, 500.0, 1000.0]))
    rate_hz = float(rng.choice([200.0, 400.0]))
    kw = _handheld(rng, SETTLE_S, duration, 25 * DEG, 1.0, 0.4)
    swings = []
    t = SETTLE_S + rng.uniform(3.0, 6.0)
    while t < duration - 6.0:
        ratio = rng.uniform(1.3, 2.5)               # peak rate / full scale
        over_s = rng.uniform(0.4, 1.1)              # time above full scale
        dur = over_s / over_range_width(ratio)
        axis = _unit(rng)
        delta = _sign(rng) * _step_for_peak(ratio * range_dps * DEG, dur)
        swings.append((axis, Step(t, dur, delta)))
        t += dur + rng.uniform(0.3, 1.0)
        back = abs(delta) * STEP_PEAK_SLOPE / (rng.uniform(0.3, 0.7) * range_dps * DEG)
        swings.append((axis, Step(t, back, -delta)))  # back within the range
        t += back + rng.uniform(3.0, 8.0)
    m = Motion(extra=swings, **kw)
    return Scenario("", "", m, duration, rate_hz, 50.0, _preset(rng),
                    gyr_range_rad_s=range_dps * DEG)


@family("multirotor", "thrust changes and manoeuvres with 150-200 Hz motor vibration at "
                      "1 kHz, airborne from the first sample")
def _multirotor(rng):
    duration = rng.uniform(20.0, 30.0)
    pre, post = -4.0, duration + 4.0
    f_vib = rng.uniform(150.0, 200.0)
    vib_g = rng.uniform(0.3, 2.0)
    pos = []
    for k, a in enumerate((3.0, 3.0, 2.0)):
        p = _accel_sines(rng, pre, post, rng.uniform(0.5, 1.0) * a, 0.1, 1.0, 2)
        share = 1.0 if k == 2 else rng.uniform(0.3, 0.7)  # most of it along the thrust
        vib = Sine(pre, post, share * vib_g * G / (2 * np.pi * f_vib) ** 2, f_vib, 1.0,
                   rng.uniform(0, 2 * np.pi))
        pos.append(p + vib)
    jitter_rad = rng.uniform(0.005, 0.03) * DEG
    yaw = Const(rng.uniform(-np.pi, np.pi)) + _wobble(rng, pre, post, 60 * DEG, 0.05, 0.3)
    pitch = _wobble(rng, pre, post, 20 * DEG, 0.1, 1.0) \
        + Sine(pre, post, jitter_rad, f_vib * rng.uniform(0.98, 1.02), 1.0)
    roll = _wobble(rng, pre, post, 20 * DEG, 0.1, 1.0) \
        + Sine(pre, post, jitter_rad, f_vib * rng.uniform(0.98, 1.02), 1.0, 1.3)
    m = Motion(yaw, pitch, roll, position=pos)
    return Scenario("", "", m, duration, 1000.0, 100.0, _preset(rng))


@family("slow-turns", "slow continuous turns at 1-4 deg/s for 15-40 s, between 5-15 s rests")
def _slow_turns(rng):
    duration = rng.uniform(120.0, 170.0)
    yaw, pitch, roll = _pose(rng, 0.2)
    turns: "list[Profile]" = [yaw]
    extra = []
    t = SETTLE_S + rng.uniform(1.0, 5.0)
    while t < duration - 20.0:
        rate = _sign(rng) * rng.uniform(1.0, 4.0) * DEG
        ramp, hold = rng.uniform(1.0, 3.0), rng.uniform(15.0, 40.0)
        if rng.random() < 0.25:   # now and then about a tilted axis
            extra.append((_unit(rng, 0.5), Spin(t, ramp, hold, rate)))
        else:
            turns.append(Spin(t, ramp, hold, rate))
        t += 2 * ramp + hold + rng.uniform(5.0, 15.0)
    m = Motion(Sum(turns), pitch, roll, extra=extra)
    return Scenario("", "", m, duration, 100.0, 25.0, _preset(rng))


@family("no-rest-start", "handheld motion from the first sample on (no initial rest), 6D")
def _no_rest(rng):
    duration = rng.uniform(60.0, 90.0)
    kw = _handheld(rng, -6.0, duration + 4.0, 50 * DEG, 2.0, 0.8)
    kw["pitch"] = kw["pitch"] + Const(rng.uniform(-0.5, 0.5))
    m = Motion(**kw)
    return Scenario("", "", m, duration, float(rng.choice([100.0, 200.0])), 25.0,
                    _preset(rng, mag=False))


@family("handheld-fast", "fast handheld translations (up to about 4 g), swings of 45-180 deg "
                         "in 0.3-0.8 s and shaking, between short pauses")
def _handheld_fast(rng):
    duration = rng.uniform(40.0, 60.0)
    kw = _handheld(rng, SETTLE_S, duration, 15 * DEG, 0.5)
    pos = [[p] for p in kw.pop("position")]
    extra = []
    t = SETTLE_S + 1.0
    while t < duration - 4.0:
        kind = rng.random()
        if kind < 0.4:     # a quick move of 0.2-0.6 m
            dur = rng.uniform(0.25, 0.6)
            pos[int(rng.integers(0, 3))].append(Step(t, dur, _sign(rng) * rng.uniform(0.2, 0.6)))
        elif kind < 0.8:   # a swing
            dur = rng.uniform(0.3, 0.8)
            extra.append((_unit(rng), Step(t, dur, _sign(rng) * rng.uniform(45, 180) * DEG)))
        else:              # shaking at 2-5 Hz
            dur = rng.uniform(2.0, 4.0)
            axis = int(rng.integers(0, 3))
            pos[axis].append(_accel_sines(rng, t, t + dur, rng.uniform(1.0, 3.0) * G, 2.0, 5.0,
                                          1, 0.5))
        t += dur + rng.uniform(0.5, 2.5)
    m = Motion(extra=extra, position=[Sum(p) for p in pos], **kw)
    return Scenario("", "", m, duration, 200.0, 50.0, _preset(rng))


@family("sustained-accel", "long sustained acceleration: 15-40 s of speeding up or braking at "
                           "1.5-3.5 m/s^2 and 30-60 s circles at 1.5-4 m/s^2 centripetal")
def _sustained(rng):
    duration = rng.uniform(120.0, 160.0)
    v = 0.0
    speed: "list[Profile]" = [Const(0.0)]
    yaw: "list[Profile]" = [Const(rng.uniform(-np.pi, np.pi))]
    t = SETTLE_S + rng.uniform(0.5, 2.0)
    while t < duration - 15.0:
        dur = rng.uniform(15.0, 40.0)
        dv = _step_for_peak(rng.uniform(1.5, 3.5), dur)
        if v + dv > 45.0 or (v > 15.0 and rng.random() < 0.4):
            dv = -min(dv, v - 2.0)
        speed.append(Step(t, dur, dv))
        t += dur
        v += dv
        if t < duration - 35.0 and (len(yaw) == 1 or rng.random() < 0.6):
            rate = _sign(rng) * rng.uniform(1.5, 4.0) / max(v, 5.0)
            ramp, hold = rng.uniform(2.0, 4.0), rng.uniform(30.0, 60.0)
            yaw.append(Spin(t, ramp, hold, rate))
            t += 2 * ramp + hold
    grade = _wobble(rng, SETTLE_S, duration, 3 * DEG, 0.005, 0.02, 1, 10.0)
    m = Motion(Sum(yaw), grade + Const(rng.uniform(-0.05, 0.05)), Const(rng.uniform(-0.05, 0.05)),
               speed=Sum(speed))
    return Scenario("", "", m, duration, 100.0, 25.0, _preset(rng))


@family("mag-slow-change", "the field moves over 10-40 s to another 5-25 uT disturbance or "
                           "back to the earth's (steel building, vehicle) during handheld turns")
def _mag_slow(rng):
    duration = rng.uniform(120.0, 180.0)
    kw = _handheld(rng, SETTLE_S, duration, 60 * DEG, 0.5, 0.2)
    steps = []
    t = SETTLE_S + rng.uniform(5.0, 15.0)
    now = np.zeros(3)
    while t < duration - 10.0:
        dur = rng.uniform(10.0, 40.0)
        # to a new disturbance of 5-25 uT, or now and then back to the earth field alone
        target = np.zeros(3) if rng.random() < 0.3 else rng.uniform(5.0, 25.0) * _unit(rng)
        steps.append((t, dur, target - now))
        now = target
        t += dur + rng.uniform(0.0, 20.0)
    m = Motion(mag_disturbances=[SlowField(steps)], **kw)
    return Scenario("", "", m, duration, 100.0, 25.0, _preset(rng))


@family("temp-drift", "the gyro bias drifts with the part's warm-up (10-30 K rise, datasheet "
                      "temperature coefficients) during rests and turns, at 50 Hz")
def _temp_drift(rng):
    duration = rng.uniform(200.0, 300.0)
    preset = _preset(rng)
    tempco = GYRO_TEMPCO_DPS_K[preset.split("+")[0]] * DEG
    bias = TempBias(rng.uniform(-1.0, 1.0, 3) * tempco, rng.uniform(10.0, 30.0),
                    rng.uniform(60.0, 200.0), rng.uniform(-0.01, 0.01))
    yaw, pitch, roll = _pose(rng, 0.2)
    yaws: "list[Profile]" = [yaw]
    pitches: "list[Profile]" = [pitch]
    t = SETTLE_S + rng.uniform(5.0, 20.0)
    while t < duration - 15.0:
        dur = rng.uniform(3.0, 8.0)
        yaws.append(Step(t, dur, _sign(rng) * rng.uniform(30.0, 180.0) * DEG))
        if rng.random() < 0.5:
            pitches.append(Sine(t, t + dur, rng.uniform(10.0, 40.0) * DEG, 1.0 / dur, dur / 3))
        t += dur + rng.uniform(8.0, 30.0)
    m = Motion(Sum(yaws), Sum(pitches), roll)
    return Scenario("", "", m, duration, 50.0, 25.0, preset, gyr_bias_extra=bias)


@family("timing-faults", "sample-time jitter of 0.05-0.3 periods, 0.5-5 % dropped rows and "
                         "gaps of 0.05-0.5 s, during handheld motion")
def _timing(rng):
    duration = rng.uniform(60.0, 90.0)
    kw = _handheld(rng, SETTLE_S, duration, 60 * DEG, 1.5, 0.8)
    gaps = tuple((float(rng.uniform(SETTLE_S + 2.0, duration - 2.0)), float(rng.uniform(0.05, 0.5)))
                 for _ in range(int(rng.integers(3, 9))))
    m = Motion(**kw)
    return Scenario("", "", m, duration, float(rng.choice([100.0, 200.0, 400.0])), 25.0,
                    _preset(rng), jitter=float(rng.uniform(0.05, 0.3)),
                    drop=float(rng.uniform(0.005, 0.05)), gaps=gaps)


@family("mounted-angle", "the part mounted at an arbitrary angle (any axis, 0-180 deg) in a "
                         "car that drives off after a few seconds parked")
def _mounted(rng):
    duration = rng.uniform(70.0, 100.0)
    kw = _drive(rng, duration, turn_dps=(5.0, 20.0), hold_s=(5.0, 15.0), lat_m_s2=(1.5, 4.0),
                parked_s=rng.uniform(SETTLE_S + 2.0, SETTLE_S + 6.0))
    mount = [(_unit(rng), Const(rng.uniform(0.0, np.pi)))]
    m = Motion(extra=mount, **kw)
    return Scenario("", "", m, duration, 100.0, 25.0, _preset(rng))

