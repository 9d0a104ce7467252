# SPDX-License-Identifier: MIT
"""BROAD trials (numpy .npz files) and `qimu import-broad`.

BROAD: D. Laidig, M. Caruso, A. Cereatti, T. Seel, "BROAD - A Benchmark for Robust Inertial
Orientation Estimation", Data 6(7):72, 2021, doi:10.3390/data6070072, CC-BY-4.0.

Each trial file holds rate_hz, gyr [rad/s], acc [m/s^2], mag [uT], quat (truth, sensor -> ENU,
NaN where occluded), movement (evaluate here) and gt_valid; a trials.json beside the files gives
each trial's groups. In the trace format the BROAD rest phases (movement false) are flagged
`rest`: the IMU lies still there.
"""
import argparse
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from qimu import trace
from qimu.errors import CliError
from qimu.hints import PathLike, SubParsers
from qimu.imu_data import Recording
from qimu.outputs import check_output_file, check_output_folder

ATTRIBUTION = (
    "BROAD: D. Laidig, M. Caruso, A. Cereatti, T. Seel, \"BROAD - A Benchmark for Robust "
    "Inertial Orientation Estimation\", Data 6(7):72, 2021, doi:10.3390/data6070072, "
    "licensed CC-BY-4.0 (https://creativecommons.org/licenses/by/4.0/)."
)
DATASET = "BROAD"
KEYS = ("rate_hz", "gyr", "acc", "mag", "quat", "movement", "gt_valid")


class BroadError(ValueError):
    """A BROAD file is missing or malformed (one-line message)."""


def trial_info(path: PathLike) -> "dict[str, Any]":
    """The trials.json entry of a trial file ({} when there is no trials.json or no entry)."""
    path = Path(path)
    meta = path.parent / "trials.json"
    if not meta.is_file():
        return {}
    try:
        trials = json.loads(meta.read_text()).get("trials", {})
    except (OSError, ValueError) as e:
        raise BroadError(f"{meta}: cannot be read: {e}") from None
    return trials.get(path.stem, {})


def load(path: PathLike) -> Recording:
    """A BROAD trial as a Recording (truth normalized; eval = movement and valid truth)."""
    path = Path(path)
    try:
        if not zipfile.is_zipfile(path):
            raise BroadError(f"{path}: not a valid .npz file (a BROAD trial is a numpy .npz: a "
                             "zip archive of arrays)")
        with np.load(path, allow_pickle=False) as d:
            missing = [k for k in KEYS if k not in d.files]
            if missing:
                raise BroadError(f"{path}: not a BROAD trial: missing {', '.join(missing)}")
            arrays = {k: np.asarray(d[k]) for k in KEYS}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        if isinstance(e, BroadError):
            raise
        why = e.strerror if isinstance(e, OSError) and e.strerror else e
        raise BroadError(f"{path}: cannot be read as .npz: {why}") from None
    rate = float(arrays["rate_hz"])
    n = len(arrays["gyr"])
    if not rate > 0 or n < 2:
        raise BroadError(f"{path}: bad rate_hz {rate} or too few samples ({n})")
    quat = np.asarray(arrays["quat"], dtype=float)
    valid = np.asarray(arrays["gt_valid"], dtype=bool) & np.isfinite(quat).all(axis=1)
    quat[~valid] = np.nan
    quat[valid] /= np.linalg.norm(quat[valid], axis=1, keepdims=True)
    movement = np.asarray(arrays["movement"], dtype=bool)
    info = trial_info(path)
    try:
        rec = Recording(
            name=path.stem,
            t=np.arange(n) / rate,
            gyr=arrays["gyr"],
            acc=arrays["acc"],
            mag=arrays["mag"],
            quat=quat,
            evaluate=movement & valid,
            at_rest=~movement,
            groups=list(info.get("groups", [])),
            rate_hz=rate,
            source=str(path),
            dataset=DATASET,
        )
    except ValueError as e:
        raise BroadError(f"{path}: {e}") from None
    return rec


# ---------------------------------------------------------------------------------------------
# qimu import-broad
# ---------------------------------------------------------------------------------------------
def trace_meta(rec: Recording, path: PathLike) -> "dict[str, str]":
    """Header keys of the trace converted from a BROAD trial."""
    meta = {
        "sensor_frame": "myon aktos-t IMU axes (BROAD)",
        "source": "recorded",
        "device": "myon aktos-t",
        "dataset": DATASET,
        "trial": rec.name,
        "license": "CC-BY-4.0, doi:10.3390/data6070072",
    }
    if rec.groups:
        meta["groups"] = " ".join(rec.groups)
    return meta


def _outputs(files, out):
    """(input, output) pairs. out: a file name (one input, ending .csv or .csv.gz) or a folder."""
    if out is not None and str(out).endswith((".csv", ".csv.gz")):
        if len(files) != 1:
            raise CliError(f"-o {out} is a file name but there are {len(files)} trials: give a folder")
        return [(files[0], Path(out))]
    folder = Path(out) if out is not None else Path(".")
    return [(f, folder / f"{f.stem}.csv.gz") for f in files]


def _run_import(args):
    files = []
    for p in map(Path, args.trials):
        if p.is_dir():
            found = sorted(p.glob("*.npz"))
            if not found:
                raise CliError(f"{p}: no .npz files in this folder")
            files += found
        elif p.is_file():
            if p.suffix != ".npz":
                raise CliError(f"{p}: not a BROAD trial (.npz)")
            files.append(p)
        else:
            raise CliError(f"{p}: no such file or folder")
    pairs = _outputs(files, args.output)
    if args.output is not None and str(args.output).endswith(trace.SUFFIXES):
        check_output_file(args.output, trace.SUFFIXES)
    elif args.output is not None:
        check_output_folder(args.output, "-o")
        try:
            Path(args.output).mkdir(exist_ok=True)
        except OSError as e:
            raise CliError(f"cannot make the folder {args.output}: {e.strerror or e}") from None
    for src, dst in pairs:
        try:
            rec = load(src)
        except BroadError as e:
            raise CliError(str(e)) from None
        try:
            trace.write_recording(rec, dst, trace_meta(rec, src))
        except OSError as e:
            raise CliError(f"{dst}: {e.strerror or e}") from None
        if not args.quiet:
            print(f"{src} -> {dst} ({len(rec)} samples)")
    return 0


def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "import-broad",
        help="convert BROAD trials (.npz) to trace files",
        description="Convert BROAD trials (numpy .npz, groups from trials.json beside them) to "
                    "qimu trace files: truth in ENU, eval = movement phase with valid truth, "
                    "rest = the rest phases. " + ATTRIBUTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu import-broad data/broad/ -o traces/\n"
               "  qimu import-broad data/broad/trial.npz -o trial.csv.gz",
    )
    p.add_argument("trials", nargs="+", metavar="TRIAL", help="a trial .npz or a folder of them")
    g = p.add_argument_group("output")
    g.add_argument("-o", "--output", metavar="OUT",
                   help="output file (.csv or .csv.gz, one trial only) or folder; in a folder each "
                        "trial becomes NAME.csv.gz (default: the current folder)")
    g.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=_run_import)
