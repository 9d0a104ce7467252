# SPDX-License-Identifier: MIT
"""Magnetometer hard- and soft-iron fit on the host, and the calibration file formats.

The model and the conventions are those of docs/magcal.md:  m_cal = S (m_raw - h),  h the
hard-iron offset [uT], S the soft-iron matrix (symmetric). The fit is the algebraic least-squares
ellipsoid of Li and Griffiths ("Least squares ellipsoid specific fitting", GMP 2004, eq. 1 with
the constant fixed to 1, after centring), in double precision, every direction bin weighted
alike (as the on-device calibrator keeps one sample per bin, lib/include/qimu/magcal.h), with
samples beyond 4 median residuals (at least 3 % of the field) left out, refitted until the set
of samples used settles.
"""
import json
import math
import struct
import zlib
from dataclasses import dataclass
from typing import Optional

import numpy as np

from qimu.hints import ArrayLike

# The direction bins of the on-device calibrator (magcal.h): 8 bands of equal height in z
# (equal area) times 12 sectors of 30 deg.
BANDS = 8
SECTORS = 12
BINS = BANDS * SECTORS
MIN_SAMPLES = 50
MIN_SPREAD_UT = 2.0        # a field that moves less than this on every axis is constant
OUTLIER_MIN = 0.03         # residual beyond which a sample may be an outlier [fraction]
OUTLIER_MEDIANS = 4.0
MAX_ITERATIONS = 20
MIN_COVERAGE = 0.5         # the on-device calibrator's default (magcal.h)
SAVED_VERSION = 0x4D430001  # QIMU_MAGCAL_SAVED_VERSION


class FitError(ValueError):
    """The samples cannot give a calibration (one line: what is wrong and what to do)."""


def bin_index(v: np.ndarray) -> np.ndarray:
    """The direction bin of each row of v (n, 3); -1 for a zero vector."""
    n = np.linalg.norm(v, axis=1)
    ok = n > 1e-9
    z = np.where(ok, v[:, 2] / np.where(ok, n, 1.0), 0.0)
    band = np.clip(((z + 1.0) * (BANDS / 2)).astype(int), 0, BANDS - 1)
    sector = ((np.arctan2(v[:, 1], v[:, 0]) % (2 * np.pi)) // (2 * np.pi / SECTORS)).astype(int)
    return np.where(ok, band * SECTORS + np.minimum(sector, SECTORS - 1), -1)


def coverage(v: np.ndarray) -> float:
    """Fraction of the direction bins the rows of v (directions from the centre) fall in."""
    b = bin_index(v)
    return len(np.unique(b[b >= 0])) / BINS


@dataclass
class Calibration:
    """m_cal = soft_iron @ (m_raw - hard_iron_ut); the figures of the fit that gave it."""
    hard_iron_ut: np.ndarray
    soft_iron: np.ndarray
    field_ut: float
    coverage: float = float("nan")
    residual: float = float("nan")
    axis_ratio: float = float("nan")
    samples: int = 0
    used: int = 0

    def apply(self, m_raw: np.ndarray) -> np.ndarray:
        return (np.asarray(m_raw, float) - self.hard_iron_ut) @ self.soft_iron.T

    def residuals(self, m_raw: np.ndarray) -> np.ndarray:
        """|m_cal| / field - 1 per sample."""
        return np.linalg.norm(self.apply(m_raw), axis=1) / self.field_ut - 1.0


def check_samples(m: np.ndarray) -> np.ndarray:
    """The (n, 3) samples as floats, or FitError naming the first problem."""
    m = np.asarray(m, float)
    if m.ndim != 2 or m.shape[1] != 3:
        raise FitError(f"magnetometer samples must be rows of 3 values, got shape {m.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(m), axis=1))
    if bad.size:
        raise FitError(f"magnetometer sample {bad[0] + 1} is not finite (NaN or Inf)")
    if len(m) < MIN_SAMPLES:
        raise FitError(f"too few magnetometer samples: {len(m)} (a fit needs at least "
                       f"{MIN_SAMPLES}, from a device turned through every orientation)")
    spread = np.ptp(m, axis=0)
    if np.all(spread < MIN_SPREAD_UT):
        raise FitError(f"the field is constant (it moves by at most {spread.max():.2f} uT): turn "
                       "the device through every orientation while recording")
    return m


def _design(u: np.ndarray) -> np.ndarray:
    x, y, z = u.T
    return np.stack([x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z],
                    axis=1)


def _ellipsoid(m: np.ndarray, w: np.ndarray, centre: np.ndarray, scale: float,
               field_ut: float) -> Optional[Calibration]:
    """The weighted algebraic fit x^T A x + 2 b^T x = 1 of x = (m - centre) / scale, as h, S
    and the field; None when the samples determine no ellipsoid."""
    u = (m - centre) / scale
    sw = np.sqrt(w)[:, None]
    p, *_ = np.linalg.lstsq(_design(u) * sw, sw[:, 0], rcond=None)
    a = np.array([[p[0], p[3], p[4]], [p[3], p[1], p[5]], [p[4], p[5], p[2]]])
    try:
        x0 = -np.linalg.solve(a, p[6:])
    except np.linalg.LinAlgError:
        return None
    k = 1.0 + x0 @ a @ x0
    if not k > 0:
        return None
    evals, evecs = np.linalg.eigh(a / k)
    if evals.min() <= 0:
        return None
    root = evecs @ np.diag(np.sqrt(evals)) @ evecs.T
    f = field_ut / scale if field_ut > 0 else 1.0 / np.prod(np.sqrt(evals)) ** (1 / 3)
    return Calibration(centre + scale * x0, f * root, f * scale,
                       axis_ratio=float(np.sqrt(evals.max() / evals.min())))


def fit(m_raw: np.ndarray, field_ut: float = 0.0) -> Calibration:
    """The calibration of samples m_raw (n, 3) [uT]. field_ut > 0 scales S so that |m_cal| is
    that field; 0 makes det S = 1. Raises FitError for samples that cannot give one."""
    m = check_samples(m_raw)
    centre = 0.5 * (m.max(axis=0) + m.min(axis=0))
    scale = max(float(np.max(np.ptp(m, axis=0))) / 2, 1.0)
    used = np.ones(len(m), dtype=bool)
    cal = None
    for _ in range(MAX_ITERATIONS):
        b = bin_index(m - centre)
        counts = np.bincount(b[used & (b >= 0)], minlength=BINS)
        w = np.where(used & (b >= 0), 1.0 / np.maximum(counts[np.maximum(b, 0)], 1), 0.0)
        new = _ellipsoid(m, w, centre, scale, field_ut)
        if new is None:
            break
        cal = new
        r = np.abs(cal.residuals(m))
        bound = max(OUTLIER_MIN, OUTLIER_MEDIANS * float(np.median(r)))
        now = r <= bound
        moved = np.linalg.norm(cal.hard_iron_ut - centre)
        centre, scale = cal.hard_iron_ut, cal.field_ut
        if np.array_equal(now, used) and moved < 1e-6 * scale:
            break
        used = now
    if cal is None or used.sum() < MIN_SAMPLES:
        raise FitError("the samples fit no ellipsoid (a device turned about one axis only, or "
                       "mostly disturbed samples): turn it through every orientation")
    r = cal.residuals(m[used])
    cal.coverage = coverage(m[used] - cal.hard_iron_ut)
    cal.residual = float(np.sqrt(np.mean(r ** 2)))
    cal.samples, cal.used = len(m), int(used.sum())
    return cal


GRAVITY_M_S2 = 9.80665
ACC_STILL = 0.05  # |accel| within 5 % of g: gravity alone (as magcal.h)
ALIGN_ITERATIONS = 10


def align(cal: Calibration, m_raw: np.ndarray, acc: np.ndarray) -> float:
    """Turn cal.soft_iron by the rotation R the ellipsoid fit cannot see, S <- R S, so that
    the angle between gravity (the accelerometer samples acc, same rows and axes as m_raw,
    those within ACC_STILL of g) and the calibrated field is the same in every orientation
    (Gauss-Newton on a . (R c) = d; the dot-product invariant of Vasconcelos et al., IEEE
    Trans. Aerospace and Electronic Systems 47(2), 2011, as the on-device calibrator does).
    Returns the rotation angle [deg], 0 when too few samples qualify."""
    acc = np.asarray(acc, float)
    still = np.all(np.isfinite(acc), axis=1)
    still[still] = np.abs(np.linalg.norm(acc[still], axis=1) - GRAVITY_M_S2) <= ACC_STILL * GRAVITY_M_S2
    if still.sum() < MIN_SAMPLES:
        return 0.0
    a = acc[still] / np.linalg.norm(acc[still], axis=1, keepdims=True)
    c = cal.apply(m_raw[still])
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    rot = np.eye(3)
    for _ in range(ALIGN_ITERATIONS):
        c0 = c @ rot.T
        jac = np.column_stack([np.cross(c0, a), -np.ones(len(a))])
        x, *_ = np.linalg.lstsq(jac, -np.einsum("ij,ij->i", a, c0), rcond=None)
        th = float(np.linalg.norm(x[:3]))
        if th < 1e-12:
            break
        k = x[:3] / th
        kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        rot = (np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * kx @ kx) @ rot
    cal.soft_iron = rot @ cal.soft_iron
    return float(np.degrees(np.arccos(np.clip((np.trace(rot) - 1) / 2, -1.0, 1.0))))


# ---------------------------------------------------------------------------------------------
# Formats. Every one holds m_cal = S (m_raw - h); they differ in names, order and layout.
# ---------------------------------------------------------------------------------------------
def to_json(c: Calibration) -> str:
    """qimu's own: the model, the figures of the fit."""
    return json.dumps({
        "format": "qimu-magcal 1", "model": "m_cal = soft_iron (m_raw - hard_iron_ut)",
        "hard_iron_ut": [round(float(v), 6) for v in c.hard_iron_ut],
        "soft_iron": [[round(float(v), 8) for v in row] for row in c.soft_iron],
        "field_ut": round(float(c.field_ut), 6), "coverage": round(float(c.coverage), 4),
        "residual": round(float(c.residual), 6), "axis_ratio": round(float(c.axis_ratio), 6),
        "samples": c.samples, "used": c.used}, indent=2) + "\n"


def to_fusion(c: Calibration) -> str:
    """x-io Fusion's FusionCalibrationMagnetic(uncalibrated, softIronMatrix, hardIronOffset) =
    softIronMatrix (uncalibrated - hardIronOffset): the two arguments, row-major."""
    return json.dumps({"softIronMatrix": [[round(float(v), 8) for v in row] for row in c.soft_iron],
                       "hardIronOffset": [round(float(v), 6) for v in c.hard_iron_ut]},
                      indent=2) + "\n"


def to_motioncal(c: Calibration) -> str:
    """MotionCal's calibration block: one line per axis, the offset V[i] [uT] then row i of the
    soft-iron matrix invW (it applies invW (raw - V)), then the field magnitude."""
    lines = ["Magnetic Calibration (offset uT, then soft-iron matrix row)"]
    for i in range(3):
        lines.append(f"  {c.hard_iron_ut[i]:9.4f}   " + " ".join(f"{v:9.6f}" for v in c.soft_iron[i]))
    lines.append(f"Magnetic Field: {c.field_ut:.4f} uT")
    return "\n".join(lines) + "\n"


def to_magneto(c: Calibration) -> str:
    """Magneto's output: the combined bias b, then the correction matrix A^-1 (it applies
    A^-1 (h - b)), in the units of the samples (uT here)."""
    rows = "\n".join(" ".join(f"{v:.6f}" for v in row) for row in c.soft_iron)
    return ("Combined bias (b):\n" + " ".join(f"{v:.6f}" for v in c.hard_iron_ut) +
            "\nCorrection for combined scale factors, misalignments and soft iron (A^-1):\n" +
            rows + "\n")


def _numbers(text: str, want: int, what: str) -> "list[float]":
    found = []
    for token in text.replace(",", " ").replace("[", " ").replace("]", " ").split():
        try:
            found.append(float(token))
        except ValueError:
            continue
    if len(found) < want:
        raise FitError(f"{what}: expected {want} numbers, found {len(found)}")
    return found


def _checked(h: ArrayLike, s: ArrayLike, what: str,
             field_ut: float = float("nan")) -> Calibration:
    hv = np.asarray(h, float)
    sm = np.asarray(s, float).reshape(3, 3)
    if not (np.all(np.isfinite(hv)) and np.all(np.isfinite(sm))):
        raise FitError(f"{what}: the offset and the matrix must be finite")
    if abs(np.linalg.det(sm)) < 1e-6:
        raise FitError(f"{what}: the soft-iron matrix is singular")
    return Calibration(hv, sm, field_ut)


def from_text(text: str, fmt: str, what: str) -> Calibration:
    """A calibration in format fmt (json, fusion, motioncal, magneto) from its text. Fusion's
    and Magneto's hold no field magnitude: field_ut is NaN then (give it with --field)."""
    if fmt in ("json", "fusion"):
        try:
            d = json.loads(text)
            h, s = ((d["hard_iron_ut"], d["soft_iron"]) if fmt == "json"
                    else (d["hardIronOffset"], d["softIronMatrix"]))
            sv = np.ravel(np.asarray(s, float))
        except (ValueError, KeyError, TypeError) as e:
            raise FitError(f"{what}: not a {fmt} calibration ({type(e).__name__}: {e})") from None
        if sv.size != 9 or np.size(h) != 3:
            raise FitError(f"{what}: the offset needs 3 values and the matrix 3 x 3")
        cal = _checked(h, sv, what)
        if fmt == "json":
            for key in ("field_ut", "coverage", "residual", "axis_ratio"):
                if isinstance(d.get(key), (int, float)):
                    setattr(cal, key, float(d[key]))
        return cal
    if fmt == "motioncal":
        v = _numbers(text, 12, what)
        return _checked([v[0], v[4], v[8]], [v[1], v[2], v[3], v[5], v[6], v[7], v[9], v[10], v[11]],
                        what, v[12] if len(v) > 12 else float("nan"))
    if fmt == "magneto":
        v = _numbers(text, 12, what)
        return _checked(v[0:3], v[3:12], what)
    raise FitError(f"unknown calibration format '{fmt}'")


def saved_blob(c: Calibration) -> "tuple[list[float], int]":
    """The fields of qimu_magcal_saved_f32 as float32 values and its CRC-32 (zlib's, over the
    little-endian bytes before the checksum: version, then the 16 floats of the fit)."""
    if not c.field_ut > 0:
        raise FitError("the calibration has no field magnitude (Fusion's and Magneto's formats "
                       "hold none): give it with --field UT")
    fit = [*c.hard_iron_ut, *np.ravel(c.soft_iron), c.field_ut,
           0.0 if math.isnan(c.coverage) else c.coverage,
           0.0 if math.isnan(c.residual) else c.residual,
           1.0 if math.isnan(c.axis_ratio) else c.axis_ratio]
    f32 = [float(np.float32(v)) for v in fit]
    return f32, zlib.crc32(struct.pack("<I16f", SAVED_VERSION, *f32))


def to_c(c: Calibration, name: str = "qimu_magcal_saved") -> str:
    """A C initializer of qimu_magcal_saved_f32 for qimu_magcal_restore_f32() (magcal.h)."""
    f32, crc = saved_blob(c)
    lit = [f"{v:.9g}f" if ("e" in f"{v:.9g}" or "." in f"{v:.9g}") else f"{v:.9g}.0f" for v in f32]
    return (
        "/* Magnetometer calibration from qimu calibrate (docs/magcal.md):\n"
        " * m_cal = soft_iron (m_raw - hard_iron_ut). Restore it with\n"
        f" * qimu_magcal_restore_f32(&mc, &cfg, &{name}). */\n"
        "#include \"qimu/magcal.h\"\n\n"
        f"const qimu_magcal_saved_f32 {name} = {{\n"
        "    QIMU_MAGCAL_SAVED_VERSION,\n"
        f"    {{{{{lit[0]}, {lit[1]}, {lit[2]}}},\n"
        f"     {{{{{lit[3]}, {lit[4]}, {lit[5]}}},\n"
        f"      {{{lit[6]}, {lit[7]}, {lit[8]}}},\n"
        f"      {{{lit[9]}, {lit[10]}, {lit[11]}}}}},\n"
        f"     {lit[12]}, {lit[13]}, {lit[14]}, {lit[15]}}},\n"
        f"    0x{crc:08x}u /* CRC-32 of the bytes above */\n"
        "};\n")
