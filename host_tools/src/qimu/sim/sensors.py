# SPDX-License-Identifier: MIT
"""MEMS sensor models and presets with datasheet figures.

A triad measures  y = M x + b(t) + n,  then is quantized to the LSB of a 16-bit output at its
full scale and saturated there:
- M = (I + diag(scale errors)) (I + off-diagonal cross-axis errors); for the magnetometer the
  soft-iron matrix of the mounting multiplies as well, and b includes the hard-iron offset;
- b(t) = b0 + a random walk with coefficient `bias_rw` (rate random walk for a gyro);
- n white with `noise_density` D: per-sample sigma = D sqrt(f_s). Under this convention the
  Allan deviation of the output is D / sqrt(tau) (D is the angle/velocity random walk
  coefficient), the usual reading of a datasheet "noise density" in IMU calibration practice.
  Some authors read it as a one-sided PSD, which would be a factor sqrt(2) lower in Allan
  deviation; the test checks the convention stated here.
The magnetometer's noise is given per sample (datasheets state RMS noise, not a density).

Error draws are normal with sigma = tolerance / 3 (a datasheet's +- tolerance read as 3 sigma).
Figures without a datasheet value (bias random walk, magnetometer mounting) are marked
"assumed" with the reason.
"""
from dataclasses import dataclass, replace
from typing import Optional, cast

import numpy as np

DEG = np.pi / 180.0
G = 9.80665
UT_PER_GAUSS = 100.0


@dataclass(frozen=True)
class TriadSpec:
    name: str
    full_scale: float          # +- full scale, SI unit of the triad
    noise_density: float       # white noise: SI unit / sqrt(Hz); for a magnetometer per sample
    noise_per_sample: bool     # True: noise_density is an RMS per sample (magnetometers)
    bias_tol: float            # +- offset tolerance (3 sigma), SI unit
    scale_tol: float           # +- scale-factor tolerance (3 sigma), fraction
    cross_tol: float           # +- cross-axis sensitivity (3 sigma), fraction
    bias_rw: float             # bias random walk, SI unit / sqrt(s)
    bits: int = 16


@dataclass(frozen=True)
class Part:
    name: str
    source: str                # datasheet and section
    gyr: Optional[TriadSpec] = None
    acc: Optional[TriadSpec] = None
    mag: Optional[TriadSpec] = None


# Bias random walk: datasheets of these parts give none. Assumed values typical of consumer
# MEMS as seen in published Allan deviation studies: gyro 2e-5 rad/s/sqrt(s) (MPU-6050: 5e-5),
# accel 1e-4 m/s^2/sqrt(s).
_GYR_RW = 2e-5
_ACC_RW = 1e-4

IMU_PARTS = {
    # TDK InvenSense MPU-6000/MPU-6050 Product Specification PS-MPU-6000A-00 rev 3.4,
    # section 6.1 (gyroscope: rate noise spectral density 0.005 dps/sqrt(Hz), initial ZRO
    # tolerance +-20 dps, sensitivity scale factor tolerance +-3 %, cross-axis +-2 %) and
    # section 6.2 (accelerometer: noise power spectral density 400 ug/sqrt(Hz), zero-g initial
    # calibration tolerance +-50 mg X/Y (+-80 mg Z; X/Y used), initial calibration tolerance
    # +-3 %, cross-axis +-2 %). Full scale used: +-2000 dps, +-8 g.
    "mpu6050": Part(
        "mpu6050", "MPU-6050 PS-MPU-6000A-00 sections 6.1, 6.2",
        gyr=TriadSpec("gyr", 2000 * DEG, 0.005 * DEG, False, 20 * DEG, 0.03, 0.02, 5e-5),
        acc=TriadSpec("acc", 8 * G, 400e-6 * G, False, 0.050 * G, 0.03, 0.02, _ACC_RW)),
    # TDK InvenSense ICM-42688-P datasheet DS-000347, section 3.1 (gyroscope: rate noise
    # spectral density 0.0028 dps/sqrt(Hz), ZRO +-0.5 dps, sensitivity tolerance +-0.5 %,
    # cross-axis +-1.25 %) and section 3.2 (accelerometer: noise spectral density
    # 70 ug/sqrt(Hz), zero-g +-20 mg, sensitivity tolerance +-0.5 %, cross-axis +-1 %).
    "icm42688p": Part(
        "icm42688p", "ICM-42688-P DS-000347 sections 3.1, 3.2",
        gyr=TriadSpec("gyr", 2000 * DEG, 0.0028 * DEG, False, 0.5 * DEG, 0.005, 0.0125, _GYR_RW),
        acc=TriadSpec("acc", 8 * G, 70e-6 * G, False, 0.020 * G, 0.005, 0.01, _ACC_RW)),
    # STMicroelectronics LSM6DSOX datasheet DS12814, table 2 "Mechanical characteristics"
    # (gyroscope rate noise density 3.8 mdps/sqrt(Hz) in high-performance mode, zero-rate level
    # +-1 dps; accelerometer noise density 80 ug/sqrt(Hz) at +-8 g in high-performance mode,
    # zero-g offset +-20 mg; sensitivity tolerance +-1 %). The table gives no cross-axis figure:
    # assumed +-1 %.
    "lsm6dsox": Part(
        "lsm6dsox", "LSM6DSOX DS12814 table 2",
        gyr=TriadSpec("gyr", 2000 * DEG, 3.8e-3 * DEG, False, 1.0 * DEG, 0.01, 0.01, _GYR_RW),
        acc=TriadSpec("acc", 8 * G, 80e-6 * G, False, 0.020 * G, 0.01, 0.01, _ACC_RW)),
}

MAG_PARTS = {
    # STMicroelectronics LIS3MDL datasheet DocID024204 rev 4, table 2 "Magnetic
    # characteristics": +-4 gauss full scale (6842 LSB/gauss), RMS noise 3.2 mgauss (X, Y) /
    # 3.5 mgauss (Z) in ultra-high-performance mode (X/Y used), zero-gauss level +-1 gauss.
    # The offset of a raw part (+-1 gauss) is far beyond what a filter tolerates, so by default
    # the residual after a hard/soft-iron calibration is simulated (assumed: 1 uT, 1 %); raw
    # uses the datasheet offset and 5 % soft iron.
    "lis3mdl": Part(
        "lis3mdl", "LIS3MDL DocID024204 table 2",
        mag=TriadSpec("mag", 4 * UT_PER_GAUSS, 0.32, True, 3.0, 0.03, 0.03, 0.0)),
}
MAG_RAW_BIAS_TOL = 1.0 * UT_PER_GAUSS
MAG_RAW_SOFT_TOL = 0.15


def preset_names() -> "list[str]":
    names = list(IMU_PARTS)
    names += [f"{i}+{m}" for i in IMU_PARTS for m in MAG_PARTS]
    return names + ["ideal", "ideal+mag"]


@dataclass(frozen=True)
class Preset:
    name: str
    gyr: TriadSpec
    acc: TriadSpec
    mag: Optional[TriadSpec] = None
    sources: tuple = ()
    quantize: bool = True      # False only for the ideal presets


def _ideal(spec):
    return replace(spec, noise_density=0.0, bias_tol=0.0, scale_tol=0.0, cross_tol=0.0,
                   bias_rw=0.0)


def get_preset(name: str) -> "Preset":
    """'PART' or 'PART+MAG' (e.g. 'lsm6dsox+lis3mdl'), or 'ideal' / 'ideal+mag' (no errors, no
    quantization: the exact truth). Raises KeyError with the known names."""
    if name in ("ideal", "ideal+mag"):
        base = IMU_PARTS["lsm6dsox"]
        return Preset(name, _ideal(base.gyr), _ideal(base.acc),
                      _ideal(MAG_PARTS["lis3mdl"].mag) if name == "ideal+mag" else None,
                      ("no errors, no quantization",), quantize=False)
    imu, _, mag = name.partition("+")
    if imu not in IMU_PARTS or (mag and mag not in MAG_PARTS):
        raise KeyError(name)
    p = IMU_PARTS[imu]
    m = MAG_PARTS[mag] if mag else None
    # An IMU part has both triads (only a magnetometer part has neither).
    return Preset(name, cast(TriadSpec, p.gyr), cast(TriadSpec, p.acc), m.mag if m else None,
                  tuple(x.source for x in (p, m) if x is not None))


class Triad:
    """One sensor triad with its errors drawn once from `rng`."""

    def __init__(self, spec, rng, quantize=True, bias_tol=None, soft_tol=0.0):
        self.spec = spec
        self.quantize = quantize
        s = spec
        bias_tol = s.bias_tol if bias_tol is None else bias_tol
        self.bias0 = rng.normal(0.0, bias_tol / 3.0, 3)
        scale = np.diag(1.0 + rng.normal(0.0, s.scale_tol / 3.0, 3))
        cross = np.eye(3) + (1.0 - np.eye(3)) * rng.normal(0.0, s.cross_tol / 3.0, (3, 3))
        m = scale @ cross
        if soft_tol:
            a = rng.normal(0.0, soft_tol / 3.0, (3, 3))
            m = m @ (np.eye(3) + 0.5 * (a + a.T))
        self.matrix = m
        self.lsb = s.full_scale / 2 ** (s.bits - 1)

    def measure(self, x: np.ndarray, t: np.ndarray, rate_hz: float,
                rng: np.random.Generator) -> "tuple[np.ndarray, int]":
        """Sensor output for true values x (n, 3) at times t (n,): errors, noise, quantization,
        saturation. Returns (output, count of saturated values)."""
        s = self.spec
        n = len(t)
        y = x @ self.matrix.T + self.bias0
        if s.bias_rw > 0:
            dt = np.diff(t, prepend=t[0])
            steps = rng.normal(0.0, 1.0, (n, 3)) * (s.bias_rw * np.sqrt(dt))[:, None]
            y = y + np.cumsum(steps, axis=0)
        if s.noise_density > 0:
            sigma = s.noise_density if s.noise_per_sample else s.noise_density * np.sqrt(rate_hz)
            y = y + rng.normal(0.0, sigma, (n, 3))
        if not self.quantize:
            return y, 0
        top = 2 ** (s.bits - 1)
        counts = np.rint(y / self.lsb)
        saturated = int(np.count_nonzero((counts > top - 1) | (counts < -top)))
        counts = np.clip(counts, -top, top - 1).astype(np.int64)
        return counts * self.lsb, saturated
