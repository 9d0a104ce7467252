# SPDX-License-Identifier: MIT
"""Orientation estimators the evaluation can run, by name.

Every estimator takes a Recording and a mode ('6d': gyro + accel, '9d': gyro + accel + mag) and
returns an Estimate: one quaternion per sample, w x y z, orientation of the sensor frame
relative to ENU (v_earth = q v_sensor q*), the frame of the truth. Estimators that work in
another earth frame are converted here, and only here.

Adding an estimator is one `register(...)` call. An estimator that is an external program (the C
replay tool, for instance) is one entry made by `external(...)`: the program gets the trace file
and prints one quaternion per sample as CSV (see `external`).

Peers (PyPI packages; parameters as documented by each, and as tuned for BROAD in
D. Laidig et al., "BROAD - A Benchmark for Robust Inertial Orientation Estimation", Data 6(7):72,
2021, where published):

- vqf:            VQF (D. Laidig, T. Seel, "VQF: Highly accurate IMU orientation estimation with
                  bias estimation and magnetic disturbance rejection", Information Fusion 91, 2023),
                  package `vqf`, documented defaults.
- fusion:         x-io Fusion AHRS (package `imufusion`), AhrsSettings defaults (gain 0.5, no
                  gyroscope range, no acceleration or magnetic rejection).
- fusion-tuned:   Fusion with the settings its README calls appropriate for most applications
                  (rejection 10 deg, 5 s timeout, gyroscope range of the sensor) plus its
                  gyroscope offset (bias) correction.
- madgwick:       Madgwick gradient descent (package `ahrs`), defaults (beta 0.033 6D, 0.041 9D).
- madgwick-broad: beta = 0.12 (BROAD).
- mahony:         Mahony complementary filter (package `ahrs`), defaults (Kp 1.0, Ki 0.3).
- mahony-broad:   Kp = 0.74, Ki = 0.0012 (BROAD).

Inputs are fed sample by sample with the per-sample time step where the filter takes one (ahrs,
Fusion); VQF runs at the nominal rate. A magnetometer slower than the gyro is held (zero-order
hold) between its samples.
"""
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

import numpy as np

from qimu import repo, trace
from qimu.hints import Array, ArrayLike
from qimu.imu_data import Recording
from qimu.quaternion import (quat_conj, quat_from_axis_angle, quat_from_matrix, quat_mul,
                             quat_normalize)

MODES = ("6d", "9d")
STANDARD_GRAVITY_M_S2 = 9.80665
# Gyroscope range given to Fusion's angular rate recovery when the recording does not say.
FUSION_DEFAULT_GYRO_RANGE_DPS = 2000.0


class EstimatorError(Exception):
    """An estimator could not run on a recording (one-line message)."""


@dataclass
class Estimate:
    quat: np.ndarray  # N x 4, sensor -> ENU
    gyro_bias: Optional[np.ndarray] = None  # N x 3 [rad/s], the estimator's bias estimate


@dataclass(frozen=True)
class Estimator:
    name: str
    description: str
    params: str  # parameter values as shown in the table
    origin: str  # where the parameters come from: "defaults", "BROAD paper", ...
    run: Callable[[Recording, str], Estimate]  # run(recording, mode) -> Estimate
    modes: "tuple[str, ...]" = MODES


ESTIMATORS: "dict[str, Estimator]" = {}


def register(est: Estimator) -> Estimator:
    if est.name in ESTIMATORS:
        raise ValueError(f"estimator {est.name!r} registered twice")
    ESTIMATORS[est.name] = est
    return est


def get(name: str) -> Estimator:
    try:
        return ESTIMATORS[name]
    except KeyError:
        raise EstimatorError(
            f"unknown estimator {name!r} (known: {', '.join(sorted(ESTIMATORS))})"
        ) from None


# ---------------------------------------------------------------------------------------------
# Frames and the initial orientation
# ---------------------------------------------------------------------------------------------
# q_ENU_NWU maps NWU coordinates to ENU coordinates (north = NWU x = ENU y): +90 deg about z.
Q_ENU_NWU = quat_from_axis_angle([0.0, 0.0, 1.0], math.pi / 2)


def nwu_to_enu(q_nwu: ArrayLike) -> Array:
    """Sensor->NWU quaternion(s) to sensor->ENU: q_ENU_s = q_ENU_NWU * q_NWU_s."""
    return quat_mul(Q_ENU_NWU, q_nwu)


def enu_to_nwu(q_enu: ArrayLike) -> Array:
    return quat_mul(quat_conj(Q_ENU_NWU), q_enu)


def initial_enu(acc: ArrayLike, mag: Optional[Array] = None) -> Array:
    """Sensor->ENU orientation from one accelerometer (and magnetometer) sample.

    The accelerometer at rest reads +g along earth up. With a magnetometer, east = m x up and
    north = up x east (TRIAD with gravity as the primary vector); without one, the tilt-only
    rotation (smallest rotation taking the measured up to z, heading left at zero)."""
    up = np.asarray(acc, dtype=float)
    n = np.linalg.norm(up)
    if not n > 0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    up = up / n
    if mag is not None and np.all(np.isfinite(mag)):
        east = np.cross(mag, up)
        ne = np.linalg.norm(east)
        if ne > 0:
            east /= ne
            north = np.cross(up, east)
            return quat_from_matrix(np.vstack([east, north, up]))
    # q = rotation of up_s onto z: axis up x z, angle acos(up . z)
    w = 1.0 + up[2]
    if w < 1e-9:  # upside down: 180 deg about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    return quat_normalize(np.array([w, up[1], -up[0], 0.0]))


def _first_mag(rec):
    if rec.mag is None:
        return None
    ok = np.flatnonzero(np.isfinite(rec.mag).all(axis=1))
    return rec.mag[ok[0]] if ok.size else None


def _need_mag(rec, mode):
    if mode == "9d" and rec.mag is None:
        raise EstimatorError(f"{rec.name}: 9d needs a magnetometer and the recording has none")


# ---------------------------------------------------------------------------------------------
# VQF
# ---------------------------------------------------------------------------------------------
def _run_vqf(rec, mode):
    from vqf import VQF

    _need_mag(rec, mode)
    gyr = np.ascontiguousarray(rec.gyr)
    acc = np.ascontiguousarray(rec.acc)
    est = VQF(1.0 / rec.rate_hz)
    if mode == "9d":
        out = est.updateBatch(gyr, acc, np.ascontiguousarray(rec.mag_held()))
        q = out["quat9D"]
    else:
        out = est.updateBatch(gyr, acc)
        q = out["quat6D"]
    # VQF's earth frame is ENU (z up, 9D: y towards magnetic north).
    return Estimate(quat=np.asarray(q, dtype=float), gyro_bias=np.asarray(out["bias"], dtype=float))


register(Estimator("vqf", "VQF (vqf)", "tauAcc=3 s, tauMag=9 s", "documented defaults", _run_vqf))


# ---------------------------------------------------------------------------------------------
# x-io Fusion
# ---------------------------------------------------------------------------------------------
def _run_fusion(rec, mode, tuned):
    import imufusion

    _need_mag(rec, mode)
    settings = imufusion.AhrsSettings()
    # The AhrsSettings constructor ignores `convention`: set it afterwards.
    settings.convention = imufusion.CONVENTION_ENU
    settings.sample_rate = float(rec.rate_hz)
    bias = None
    if tuned:
        # README "Algorithm settings": values "appropriate for most applications".
        settings.gain = 0.5
        # Fusion takes the range in deg/s.
        rng = rec.gyro_range_rad_s
        settings.gyroscope_range = float(math.degrees(rng) if rng
                                         else FUSION_DEFAULT_GYRO_RANGE_DPS)
        settings.acceleration_rejection = 10.0
        settings.magnetic_rejection = 10.0
        settings.rejection_timeout = 5.0  # seconds at settings.sample_rate
        bias = imufusion.Bias()
        bias.set_settings(imufusion.BiasSettings(sample_rate=float(rec.rate_hz)))
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(settings)
    gyr_dps = np.degrees(rec.gyr)
    acc_g = rec.acc / STANDARD_GRAVITY_M_S2
    mag = rec.mag_held() if mode == "9d" else None
    dt = rec.dt
    n = len(rec)
    q = np.empty((n, 4))
    b = np.zeros((n, 3)) if bias is not None else None
    for i in range(n):
        g = gyr_dps[i]
        if bias is not None:
            g = bias.update(g)
            b[i] = bias.get_offset()
        ahrs.set_sample_period(float(dt[i]))
        if mag is not None:
            ahrs.update(g, acc_g[i], mag[i])
        else:
            ahrs.update_no_magnetometer(g, acc_g[i])
        q[i] = ahrs.get_quaternion()
    return Estimate(quat=q, gyro_bias=np.radians(b) if b is not None else None)


register(Estimator("fusion", "x-io Fusion (imufusion)", "gain=0.5, no rejection, no gyro range",
                   "AhrsSettings defaults", lambda rec, mode: _run_fusion(rec, mode, False)))
register(Estimator("fusion-tuned", "x-io Fusion (imufusion) + gyro offset",
                   "gain=0.5, rejection 10 deg, timeout 5 s, gyro offset",
                   "Fusion README",
                   lambda rec, mode: _run_fusion(rec, mode, True)))


# ---------------------------------------------------------------------------------------------
# Madgwick and Mahony from the `ahrs` package.
# Their magnetometer references differ: ahrs' Madgwick.updateMARG builds the earth field as
# b = (|h_xy|, 0, h_z), x towards magnetic north and z up, so its earth frame is NWU; ahrs'
# Mahony.updateMARG uses (0, |h_xy|, h_z), y north and z up: ENU. Both take gravity as +z.
# ahrs' own batch start for Madgwick MARG uses an NED e-compass quaternion, which does not match
# its update's frame, so the sample loop and the initial orientation are done here.
# ---------------------------------------------------------------------------------------------
def _loop_ahrs(filt, rec, mode, to_filter, from_filter, bias_attr=None):
    _need_mag(rec, mode)
    mag = rec.mag_held() if mode == "9d" else None
    q0 = initial_enu(rec.acc[0], _first_mag(rec) if mode == "9d" else None)
    q = to_filter(q0)
    dt = rec.dt
    n = len(rec)
    out = np.empty((n, 4))
    out[0] = q
    b = np.zeros((n, 3)) if bias_attr else None
    for i in range(1, n):
        if mag is not None:
            q = filt.updateMARG(q, rec.gyr[i], rec.acc[i], mag[i], dt=float(dt[i]))
        else:
            q = filt.updateIMU(q, rec.gyr[i], rec.acc[i], dt=float(dt[i]))
        out[i] = q
        if b is not None:
            # ahrs' Mahony subtracts b from the gyro rate, so b is its bias estimate
            b[i] = getattr(filt, bias_attr)
    return Estimate(quat=from_filter(out), gyro_bias=b)


def _run_madgwick(rec, mode, beta=None):
    from ahrs.filters import Madgwick

    filt = Madgwick(frequency=rec.rate_hz)
    if beta is not None:
        filt.gain = beta
    else:
        filt.gain = filt.gain_imu if mode == "6d" else filt.gain_marg
    return _loop_ahrs(filt, rec, mode, enu_to_nwu, nwu_to_enu)


def _run_mahony(rec, mode, kp=None, ki=None):
    from ahrs.filters import Mahony

    kwargs = {}
    if kp is not None:
        kwargs = {"k_P": kp, "k_I": ki}
    filt = Mahony(frequency=rec.rate_hz, **kwargs)
    return _loop_ahrs(filt, rec, mode, lambda q: q, lambda q: q, bias_attr="b")


register(Estimator("madgwick", "Madgwick (ahrs)", "beta=0.033 (6D), 0.041 (9D)",
                   "documented defaults",
                   lambda rec, mode: _run_madgwick(rec, mode)))
register(Estimator("madgwick-broad", "Madgwick (ahrs)", "beta=0.12", "BROAD paper",
                   lambda rec, mode: _run_madgwick(rec, mode, beta=0.12)))
register(Estimator("mahony", "Mahony (ahrs)", "Kp=1.0, Ki=0.3", "documented defaults",
                   lambda rec, mode: _run_mahony(rec, mode)))
register(Estimator("mahony-broad", "Mahony (ahrs)", "Kp=0.74, Ki=0.0012", "BROAD paper",
                   lambda rec, mode: _run_mahony(rec, mode, kp=0.74, ki=0.0012)))


# ---------------------------------------------------------------------------------------------
# External programs
# ---------------------------------------------------------------------------------------------
def parse_quaternion_csv(text: str, n: int, what: str) -> Array:
    """Quaternions from CSV text: one row per sample, the last four columns w x y z. Lines that
    are empty, start with '#', or do not parse as numbers (a header) are skipped."""
    rows: "list[list[float]]" = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        try:
            vals = [float(x) for x in line.split(",")]
        except ValueError:
            if rows:
                raise EstimatorError(f"{what}: bad output line {len(rows) + 1}: {line[:60]!r}") from None
            continue  # header
        if len(vals) < 4:
            raise EstimatorError(f"{what}: output line {len(rows) + 1} has fewer than 4 columns")
        rows.append(vals[-4:])
    if len(rows) != n:
        raise EstimatorError(f"{what}: printed {len(rows)} quaternions for {n} samples")
    return np.array(rows, dtype=float)


def parse_named_csv(text: str, n: int, what: str, quat_columns: Sequence[str],
                    bias_columns: Optional[Sequence[str]] = None) -> Estimate:
    """An Estimate from CSV text with a header line naming its columns: the quaternion from the
    four quat_columns (w x y z), the gyro bias [rad/s] from the three bias_columns if given."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    if not lines:
        raise EstimatorError(f"{what}: printed nothing")
    header = [h.strip() for h in lines[0].split(",")]
    want = list(quat_columns) + list(bias_columns or ())
    missing = [c for c in want if c not in header]
    if missing:
        raise EstimatorError(f"{what}: output header has no column {missing[0]!r}")
    if len(lines) - 1 != n:
        raise EstimatorError(f"{what}: printed {len(lines) - 1} quaternions for {n} samples")
    try:
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    except ValueError as e:
        raise EstimatorError(f"{what}: bad output: {str(e).splitlines()[0]}") from None
    if data.shape[1] != len(header):
        raise EstimatorError(f"{what}: output rows have {data.shape[1]} columns, header {len(header)}")
    col = {h: i for i, h in enumerate(header)}
    quat = data[:, [col[c] for c in quat_columns]]
    bias = data[:, [col[c] for c in bias_columns]] if bias_columns else None
    return Estimate(quat=quat, gyro_bias=bias)


def external(name: str, description: str, argv: "Sequence[Any]",
             params: str = "", origin: str = "", timeout_s: float = 600,
             quat_columns: Optional[Sequence[str]] = None,
             bias_columns: Optional[Sequence[str]] = None,
             missing_hint: str = "build it first") -> Estimator:
    """An estimator that runs a program on the trace file and reads its quaternions.

    argv is a list; in each item `{trace}` becomes the trace file, `{mode}` `6d` or `9d`. The
    program prints one CSV row per trace sample whose last four columns are the quaternion
    w x y z (sensor -> ENU); '#' lines and a header line are ignored. With quat_columns (and
    bias_columns) the header is required and the columns are taken by name instead. argv[0] may
    be a callable returning the program path when the estimator runs. A relative program path is
    taken from the working directory. A recording that was not read from a trace file is written
    to a temporary one first (needs the trace writer)."""

    def run(rec: Recording, mode: str) -> Estimate:
        _need_mag(rec, mode)
        try:
            prog = argv[0]() if callable(argv[0]) else argv[0]
        except EstimatorError as e:
            raise EstimatorError(f"{name}: {e}") from None
        if not os.path.exists(prog):
            raise EstimatorError(f"{name}: {prog} not found ({missing_hint})")
        with tempfile.TemporaryDirectory() as tmp:
            path = rec.source
            if not (path and (path.endswith(".csv") or path.endswith(".csv.gz"))):
                path = os.path.join(tmp, "trace.csv")
                meta = {}
                if rec.gyro_range_rad_s:
                    meta["gyr_range_rad_s"] = f"{rec.gyro_range_rad_s:.6f}"
                if rec.meta.get("mag_rate_hz"):  # the filters' magnetometer interval
                    meta["mag_rate_hz"] = rec.meta["mag_rate_hz"]
                trace.write_recording(rec, path, meta)
            cmd = [prog] + [a.replace("{trace}", path).replace("{mode}", mode) for a in argv[1:]]
            try:
                res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s, check=False)
            except (OSError, subprocess.TimeoutExpired) as e:
                raise EstimatorError(f"{name}: {e}") from None
        if res.returncode != 0:
            last = (res.stderr.strip().splitlines() or ["no message"])[-1]
            raise EstimatorError(f"{name}: exit status {res.returncode}: {last}")
        if quat_columns:
            return parse_named_csv(res.stdout, len(rec), name, quat_columns, bias_columns)
        return Estimate(quat=parse_quaternion_csv(res.stdout, len(rec), name))

    return Estimator(name, description, params, origin, run)


# ---------------------------------------------------------------------------------------------
# qimu's own filters, through the C replay tool (ports/host/replay.c, built by `make`)
# ---------------------------------------------------------------------------------------------
REPLAY_REL = os.path.join("build", "host", "bin", "qimu-replay")
REPLAY_ENV = "QIMU_REPLAY"


def replay_path() -> str:
    """The qimu-replay program: $QIMU_REPLAY if set, else build/host/bin/qimu-replay of the
    qimu source tree (qimu.repo.find: $QIMU_REPO, the tree this package is imported from, or
    the one the current folder is in; `make` builds it there). Raises EstimatorError when
    there is neither."""
    prog = os.environ.get(REPLAY_ENV)
    if prog:
        return prog
    try:
        return os.path.join(repo.find(), REPLAY_REL)
    except repo.RepoNotFound as e:
        raise EstimatorError(f"qimu-replay: {e}; or set {REPLAY_ENV} to the program") from None


FILTER_WHAT = {"f32": "complementary filter, float",
               "q30": "complementary filter, fixed point (float config converted once)"}


def replay_estimator(filt: str, prog: "Any" = replay_path, suffix: str = "") -> Estimator:
    """qimu's filter `filt` ('f32' or 'q30') through a qimu-replay program (a path, or a
    callable returning it), named qimu-FILT plus `suffix` (another build: suffix '-alt')."""
    # --frame enu: the evaluation's earth frame whatever the trace's; per-sample dt from the
    # trace's t column and the header's gyro range, as in qimu-replay's defaults.
    where = "" if prog is replay_path else f", {prog}"
    return external(
        f"qimu-{filt}{suffix}", f"qimu {FILTER_WHAT[filt]} (qimu-replay --filter {filt}{where})",
        [prog, "--filter", filt, "--mode", "{mode}", "--frame", "enu", "{trace}"],
        params="defaults (qimu/cf_f32.h)", origin="qimu",
        quat_columns=("qw", "qx", "qy", "qz"), bias_columns=("bias_x", "bias_y", "bias_z"),
        missing_hint=f"run make, or set {REPLAY_ENV}")


register(replay_estimator("f32"))
register(replay_estimator("q30"))
