# SPDX-License-Identifier: MIT
"""Files the evaluation reads, as Recordings: trace files (.csv, .csv.gz) and BROAD trials
(.npz, with trials.json beside them), or folders holding them (not recursive)."""
import math
from pathlib import Path
from typing import Iterable

import numpy as np

from qimu import broad, trace
from qimu.hints import PathLike
from qimu.quaternion import quat_from_axis_angle, quat_mul
from qimu.imu_data import Recording

TRACE_SUFFIXES = trace.SUFFIXES


class InputError(ValueError):
    """An input file or folder cannot be used (one-line message)."""


def is_trace(path: PathLike) -> bool:
    return str(path).endswith(TRACE_SUFFIXES)


def expand(paths: "Iterable[PathLike]") -> "list[Path]":
    """Files named by paths: a folder stands for its trace and .npz files, sorted by name."""
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.is_file() and (is_trace(f) or f.suffix == ".npz"))
            if not found:
                raise InputError(f"{p}: no trace (.csv, .csv.gz) or BROAD (.npz) files in this folder")
            out += found
        elif p.is_file():
            if not (is_trace(p) or p.suffix == ".npz"):
                raise InputError(f"{p}: not a trace (.csv, .csv.gz) or BROAD trial (.npz)")
            out.append(p)
        elif p.exists():
            raise InputError(f"{p}: not a regular file or a folder")
        else:
            raise InputError(f"{p}: no such file or folder")
    return out


# Quaternions taking coordinates in the named earth frame to ENU coordinates.
TO_ENU = {
    "ENU": np.array([1.0, 0.0, 0.0, 0.0]),
    "NWU": quat_from_axis_angle([0.0, 0.0, 1.0], math.pi / 2),
    # NED -> ENU swaps x and y and flips z: 180 deg about (1, 1, 0) / sqrt(2)
    "NED": quat_from_axis_angle([1.0, 1.0, 0.0], math.pi),
}


def _float_meta(meta, key):
    try:
        return float(meta[key])
    except (KeyError, ValueError):
        return None


def from_trace(tr: trace.Trace, path: PathLike) -> Recording:
    """A Recording from a qimu.trace.Trace; the truth is converted to ENU."""
    meta = dict(tr.meta)
    frame = meta.get("earth_frame", "ENU")
    quat = np.where(tr.truth_valid[:, None], tr.quat, np.nan)
    if frame != "ENU":
        quat = quat_mul(TO_ENU[frame], quat)
    if "groups" in meta:
        groups = meta["groups"].split()
    elif "scenario" in meta:
        groups = [meta["scenario"]]
    else:
        groups = []
    dataset = meta.get("dataset") or ("simulated" if meta.get("source") == "sim" else Path(path).parent.name)
    rng = _float_meta(meta, "gyr_range_rad_s")
    name = Path(path).name
    for suffix in TRACE_SUFFIXES[::-1]:
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    est = tr.estimate
    est_quat = est_bias = None
    est_mode = ""
    if est is not None:
        est_quat = np.asarray(est.quat, dtype=float)
        est_frame = meta.get("estimate_earth_frame", "ENU")
        if est_frame != "ENU":
            est_quat = quat_mul(TO_ENU[est_frame], est_quat)
        bias = np.asarray(est.bias_rad_s, dtype=float)
        est_bias = bias if np.isfinite(bias).all() else None
        est_mode = meta.get("estimate_mode") or ("9d" if tr.has_mag else "6d")
        if not tr.has_mag:
            est_mode = "6d"
    return Recording(
        name=meta.get("trial", name),
        t=tr.t,
        gyr=tr.gyr,
        acc=tr.acc,
        mag=tr.mag if tr.has_mag else None,
        quat=quat,
        evaluate=tr.evaluate & tr.truth_valid,
        at_rest=tr.at_rest,
        groups=groups,
        rate_hz=tr.rate_hz,
        source=str(path),
        dataset=dataset,
        gyro_range_rad_s=rng if rng else None,
        meta=meta,
        est_quat=est_quat,
        est_bias=est_bias,
        est_mode=est_mode,
        estimator=meta.get("estimator", ""),
    )


def load(path: PathLike) -> Recording:
    """One file as a Recording. Raises InputError with a one-line message."""
    path = Path(path)
    if path.suffix == ".npz":
        try:
            return broad.load(path)
        except broad.BroadError as e:
            raise InputError(str(e)) from None
    try:
        tr = trace.read(path)
    except trace.TraceError as e:
        raise InputError(str(e)) from None
    except OSError as e:
        raise InputError(f"{path}: {e.strerror or e}") from None
    try:
        return from_trace(tr, path)
    except ValueError as e:
        raise InputError(f"{path}: {e}") from None
