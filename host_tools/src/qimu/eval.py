# SPDX-License-Identifier: MIT
"""`qimu eval`: run orientation estimators over recordings and measure their errors.

Inputs are trace files (.csv, .csv.gz) or BROAD trials (.npz, groups from the trials.json beside
them), or folders of them. Every estimator runs on every input in each mode (6d: gyro + accel,
heading offset removed; 9d: with magnetometer); the metrics are those of qimu.metrics. Results:
a table on stdout, and on request JSON (--json), PNG plots (--plot) and a Markdown report
(--markdown, the form of docs/accuracy.md).
"""
import argparse
import json
import math
import os
import shlex
import sys
import time
from collections import OrderedDict
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from importlib import metadata
from typing import TYPE_CHECKING, Any, Optional, Sequence, cast

import numpy as np

from qimu import broad, estimators, extras, inputs, metrics, targets
from qimu.errors import CliError
from qimu.hints import Array, SubParsers
from qimu.imu_data import Recording
from qimu.outputs import check_output_file, check_output_folder
from qimu.targets import Records

if TYPE_CHECKING:
    from rich.console import Console

PEER_PACKAGES = ("vqf", "imufusion", "ahrs")


def _crop_arg(text):
    try:
        a, b = text.split(":")
        start = float(a) if a else None
        stop = float(b) if b else None
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP in seconds, got {text!r}") from None
    if start is not None and stop is not None and stop <= start:
        raise argparse.ArgumentTypeError(f"STOP must be after START in {text!r}")
    return (start, stop)


def _positive_int(text):
    try:
        v = int(text)
    except ValueError:
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _positive_float(text):
    try:
        v = float(text)
    except ValueError:
        v = -1.0
    if not v > 0 or not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "eval",
        help="run orientation estimators over traces and measure their errors",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu eval tests/data/vehicle.csv.gz\n"
               "  qimu eval -e qimu-f32,vqf --mode 6d --crop 10: --json r.json traces/\n\n"
               "estimators:\n" + "\n".join(
            f"  {e.name:15s} {e.description}: {e.params} [{e.origin}]"
            for e in estimators.ESTIMATORS.values()),
    )
    p.add_argument("traces", nargs="*", metavar="TRACE",
                   help="trace file (.csv, .csv.gz), BROAD trial (.npz) or a folder of them")
    g = p.add_argument_group("estimators")
    g.add_argument("-e", "--estimator", action="append", metavar="NAME",
                   help="estimator to run (repeat or separate by commas; default: all listed below)")
    g.add_argument("--mode", choices=("6d", "9d", "both"), default="both",
                   help="6d (gyro+accel), 9d (+mag) or both; both runs 9d only where the trace "
                        "has a magnetometer (default: %(default)s)")
    g.add_argument("--list", action="store_true", help="list the estimators and exit")
    g = p.add_argument_group("data")
    g.add_argument("--crop", type=_crop_arg, metavar="START:STOP",
                   help="use only the samples from START to STOP seconds after each trace's "
                        "first sample (either may be empty) (default: whole trace)")
    g.add_argument("--converge-deg", type=_positive_float, default=metrics.CONVERGE_DEG,
                   metavar="DEG", help="threshold of the convergence time (default: %(default)s)")
    g = p.add_argument_group("output")
    g.add_argument("--json", metavar="FILE",
                   help="write every run and group figure as JSON (FILE.json)")
    g.add_argument("--plot", metavar="DIR", help="write PNG plots (error over time per trace, "
                                                 "bars per group) into DIR (made if its parent "
                                                 "exists)")
    g.add_argument("--markdown", metavar="FILE",
                   help="write a Markdown report (FILE.md, the form of docs/accuracy.md)")
    g.add_argument("--per-trace", action="store_true",
                   help="also print one table row per trace (default: groups and mean only)")
    g.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("execution")
    g.add_argument("-j", "--jobs", type=_positive_int, default=1, metavar="N",
                   help="run N estimator runs in parallel processes (default: %(default)s)")
    p.set_defaults(func=run)


def _estimator_names(args):
    """The estimators asked for; by default all but the stored estimate, which _plan adds
    for the traces that carry one."""
    if not args.estimator:
        return [n for n in estimators.ESTIMATORS if n != estimators.STORED]
    names = []
    for item in args.estimator:
        for name in item.split(","):
            name = name.strip()
            if not name:
                raise CliError(f"empty estimator name in {item!r}")
            try:
                estimators.get(name)
            except estimators.EstimatorError as e:
                raise CliError(str(e)) from None
            if name not in names:
                names.append(name)
    return names


@lru_cache(maxsize=4)
def _load(path, crop):
    rec = inputs.load(path)
    if crop is not None:
        rec = rec.crop(*crop)
    return rec


def figures(rec: Recording, out: estimators.Estimate, mode: str,
            converge_deg: float = metrics.CONVERGE_DEG
            ) -> "tuple[dict[str, Any], metrics.ErrorResult]":
    """The figures of one estimate (an estimators.Estimate) of a recording in one mode, as the
    JSON record keys of docs/evaluation.md, and the metrics.ErrorResult they come from."""
    truth = cast(Array, rec.quat)  # the recordings evaluated have truth
    res = metrics.evaluate(out.quat, truth, rec.eval_mask, mode == "6d", rec.t, converge_deg)
    bias: Optional[float] = None
    if rec.gyro_bias is not None and out.gyro_bias is not None:
        bias = metrics.bias_error(out.gyro_bias, rec.gyro_bias, rec.eval_mask)
    rest_bias: "list[float]" = []
    if out.gyro_bias is not None and rec.at_rest is not None:
        rest_bias = metrics.rest_bias_errors(out.gyro_bias, rec.gyr, rec.t, rec.at_rest)
    fig = {
        "total_deg": res.total_deg,
        "heading_deg": res.heading_deg,
        "inclination_deg": res.inclination_deg,
        "max_total_deg": res.max_total_deg,
        "heading_offset_deg": res.heading_offset_deg,
        "converge_s": res.converge_s,
        "total_after_deg": res.total_after_deg,
        "max_total_after_deg": res.max_total_after_deg,
        "inclination_after_deg": res.inclination_after_deg,
        "max_inclination_after_deg": res.max_inclination_after_deg,
        "bias_err_deg_s": bias,
        "rest_bias_rms_deg_s": metrics.rms(rest_bias) if rest_bias else None,
        "rest_bias_max_deg_s": max(rest_bias) if rest_bias else None,
        "n_rests": len(rest_bias),
        "n_eval": res.n_eval,
    }
    return fig, res


def _one_run(job):
    """One estimator on one recording in one mode -> (record, series or None). Runs in a worker."""
    name, path, crop, mode, converge_deg, want_series = job
    rec = _load(path, crop)
    est = estimators.get(name)
    t0 = time.perf_counter()
    try:
        out = est.run(rec, mode)
    except estimators.EstimatorError as e:
        return {"error": str(e)}, None
    runtime = time.perf_counter() - t0
    fig, res = figures(rec, out, mode, converge_deg)
    rec_out = {"estimator": name, "trace": rec.name, "mode": mode}
    rec_out.update(fig)
    rec_out.update({"dataset": rec.dataset, "groups": rec.groups, "file": str(path),
                    "runtime_s": runtime})
    series = None
    if want_series:
        series = (rec.t - rec.t[0], res.series_total_deg.astype(np.float32), rec.eval_mask)
    return rec_out, series


def _plan(args, names):
    files = inputs.expand(args.traces)
    recs = []
    for f in files:
        rec = _load(str(f), args.crop)
        if not rec.has_truth:
            raise CliError(f"{f}: has no truth quaternion: nothing to evaluate")
        if not rec.eval_mask.any():
            raise CliError(f"{f}: no sample is flagged for evaluation with valid truth")
        if args.mode == "9d" and not rec.has_mag:
            raise CliError(f"{f}: has no magnetometer, so --mode 9d cannot run on it")
        recs.append((str(f), rec))
    seen = {}
    for f, rec in recs:
        if rec.name in seen:
            raise CliError(f"two inputs named {rec.name!r}: {seen[rec.name]} and {f}")
        seen[rec.name] = f
    stored = estimators.STORED
    if stored in names and not any(rec.est_quat is not None for _, rec in recs):
        raise CliError(f"-e {stored}: no input has estimate columns (a trace written by "
                       "qimu-replay or qimu replay has them)")
    if not args.estimator and any(rec.est_quat is not None for _, rec in recs):
        names.append(stored)
    jobs = []
    for f, rec in recs:
        modes = ["6d", "9d"] if args.mode == "both" else [args.mode]
        for mode in modes:
            if mode == "9d" and not rec.has_mag:
                continue
            for name in names:
                if name == stored and (rec.est_quat is None or rec.est_mode != mode):
                    continue  # the stored estimate is of one mode
                jobs.append((name, f, args.crop, mode, args.converge_deg, bool(args.plot)))
    return recs, jobs


def _progress(quiet, total):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.progress import TimeRemainingColumn
    from rich.console import Console

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True),
                    disable=quiet or total < 2, transient=True)


def _execute(jobs, n_jobs, quiet):
    results = [None] * len(jobs)
    with _progress(quiet, len(jobs)) as prog:
        task = prog.add_task("evaluating", total=len(jobs))
        if n_jobs == 1:
            for i, job in enumerate(jobs):
                prog.update(task, description=f"{job[0]} {os.path.basename(job[1])} {job[3]}")
                results[i] = _one_run(job)
                prog.advance(task)
        else:
            # one file's runs together, so that each worker's load cache is hit
            with ProcessPoolExecutor(max_workers=n_jobs) as pool:
                futures = {pool.submit(_one_run, job): i for i, job in enumerate(jobs)}
                from concurrent.futures import as_completed

                for fut in as_completed(futures):
                    results[futures[fut]] = fut.result()
                    prog.advance(task)
    errors = [r[0]["error"] for r in results if "error" in r[0]]
    if errors:
        raise CliError(errors[0])
    return results


# ---------------------------------------------------------------------------------------------
# Aggregation
# ---------------------------------------------------------------------------------------------
FIGURES = ("total_deg", "heading_deg", "inclination_deg")


def group_figures(runs: Records) -> Records:
    """Plain means of trace RMSEs per (dataset, estimator, mode, group); group "all" is every
    trace of the dataset. Returns a list of dicts in first-seen order."""
    acc: "OrderedDict[tuple[str, ...], Records]" = OrderedDict()
    for r in runs:
        for group in ["all"] + list(r["groups"]):
            key = (r["dataset"], r["estimator"], r["mode"], group)
            acc.setdefault(key, []).append(r)
    out = []
    for (dataset, est, mode, group), rs in acc.items():
        d = {"dataset": dataset, "estimator": est, "mode": mode, "group": group, "n_traces": len(rs)}
        for f in FIGURES:
            d[f] = float(np.mean([r[f] for r in rs]))
        out.append(d)
    return out


def _fmt(x, digits=2):
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def _datasets(runs):
    return list(OrderedDict.fromkeys(r["dataset"] for r in runs))


def _groups_of(runs, dataset):
    return list(OrderedDict.fromkeys(g for r in runs if r["dataset"] == dataset for g in r["groups"]))


def _index(groups):
    return {(g["dataset"], g["estimator"], g["mode"], g["group"]): g for g in groups}


def print_tables(runs: Records, groups: Records, names: Sequence[str], per_trace: bool,
                 console: "Console") -> None:
    from rich.markup import escape
    from rich.table import Table

    gi = _index(groups)
    for ds in _datasets(runs):
        modes = [m for m in ("6d", "9d") if any(r["dataset"] == ds and r["mode"] == m for r in runs)]
        summary = Table(title=escape(f"{ds or 'traces'}: RMSE [deg], mean over traces "
                                     "(total / heading / inclination)"))
        summary.add_column("estimator", no_wrap=True)
        summary.add_column("parameters")
        for m in modes:
            summary.add_column(f"{m.upper()} total", justify="right")
            summary.add_column(f"{m.upper()} head", justify="right")
            summary.add_column(f"{m.upper()} incl", justify="right")
        for name in names:
            est = estimators.get(name)
            cells = [name, escape(f"{est.params} [{est.origin}]")]
            for m in modes:
                g = gi.get((ds, name, m, "all"))
                cells += [_fmt(g[f]) if g else "-" for f in FIGURES]
            summary.add_row(*cells)
        console.print(summary)
        for m in modes:
            tab = Table(title=escape(f"{ds or 'traces'} {m.upper()}: total RMSE [deg]"))
            tab.add_column("trace / group", no_wrap=True)
            for name in names:
                tab.add_column(name, justify="right")
            if per_trace:
                for tr in OrderedDict.fromkeys(r["trace"] for r in runs if r["dataset"] == ds):
                    row = [escape(tr)]
                    for name in names:
                        rr = [r for r in runs if r["trace"] == tr and r["estimator"] == name
                              and r["mode"] == m]
                        row.append(_fmt(rr[0]["total_deg"]) if rr else "-")
                    tab.add_row(*row)
                tab.add_section()
            for grp in _groups_of(runs, ds) + ["all"]:
                row = [escape(f"group {grp}") if grp != "all" else "mean (all)"]
                for name in names:
                    g = gi.get((ds, name, m, grp))
                    row.append(_fmt(g["total_deg"]) if g else "-")
                tab.add_row(*row, style="bold" if grp == "all" else None)
            console.print(tab)


# ---------------------------------------------------------------------------------------------
# Markdown
# ---------------------------------------------------------------------------------------------
def _peer_versions():
    out = []
    for pkg in PEER_PACKAGES:
        try:
            out.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            pass
    return ", ".join(out)


def _md_table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def markdown(runs: Records, groups: Records, names: Sequence[str], command: str) -> str:
    gi = _index(groups)
    out = [
        "# Accuracy of the orientation estimators",
        "",
        "Generated by the command below; do not edit by hand (`make accuracy` and "
        "`make accuracy-draws` regenerate it).",
        "",
        "```",
        command,
        "```",
        "",
        "Errors as defined for BROAD (qimu/metrics.py): per sample q_e = q_est * conj(q_ref) in "
        "the earth frame; total angle 2 acos(|w_e|), heading 2 atan(|z_e / w_e|), inclination "
        "2 acos(sqrt(w_e^2 + z_e^2)); RMS over the evaluated samples, in degrees. In 6D the "
        "constant heading offset (circular mean of the heading error) is removed first. A group's "
        "figure is the plain mean of its traces' RMSEs; *mean* is over all traces of the set. "
        "Cells: total / heading / inclination.",
        "",
        f"Peer packages: {_peer_versions()}.",
        "",
        "Estimators:",
        "",
    ]
    for name in names:
        est = estimators.get(name)
        out.append(f"- `{name}`: {est.description}: {est.params} [{est.origin}]")
    tlines = targets.markdown(runs, groups, names)
    if tlines:
        out += [""] + tlines
    for ds in _datasets(runs):
        dsr = [r for r in runs if r["dataset"] == ds]
        modes = [m for m in ("6d", "9d") if any(r["mode"] == m for r in dsr)]
        ntr = len(OrderedDict.fromkeys(r["trace"] for r in dsr))
        out += ["", f"## {ds or 'traces'} ({ntr} traces)", ""]
        if ds == broad.DATASET:
            out += [f"Data: {broad.ATTRIBUTION} Converted to numpy files without changing any "
                    "value; the errors are measured only in the movement phase, on samples "
                    "with valid truth.", ""]
        header = ["estimator"] + [f"{m.upper()} {f.split('_')[0]}" for m in modes for f in FIGURES]
        rows = []
        for name in names:
            row = [f"`{name}`"]
            for m in modes:
                g = gi.get((ds, name, m, "all"))
                row += [_fmt(g[f]) if g else "-" for f in FIGURES]
            rows.append(row)
        out += [f"### Mean RMSE [deg] over the {ntr} traces", "", _md_table(header, rows), ""]
        for m in modes:
            out += [f"### {m.upper()} by group [deg]: total / heading / inclination", ""]
            rows = []
            for grp in _groups_of(runs, ds) + ["all"]:
                row = [grp if grp != "all" else "**mean**"]
                for name in names:
                    g = gi.get((ds, name, m, grp))
                    row.append(" / ".join(_fmt(g[f]) for f in FIGURES) if g else "-")
                rows.append(row)
            out += [_md_table(["group"] + [f"`{n}`" for n in names], rows), ""]
            out += [f"### {m.upper()} per trace [deg]: total / heading / inclination", ""]
            rows = []
            for tr in OrderedDict.fromkeys(r["trace"] for r in dsr):
                row = [tr]
                for name in names:
                    rr = [r for r in dsr if r["trace"] == tr and r["estimator"] == name and r["mode"] == m]
                    row.append(" / ".join(_fmt(rr[0][f]) for f in FIGURES) if rr else "-")
                rows.append(row)
            out += [_md_table(["trace"] + [f"`{n}`" for n in names], rows), ""]
        out += _bias_convergence_md(dsr, names, modes)
    return "\n".join(out).rstrip() + "\n"


def _bias_convergence_md(dsr, names, modes):
    """Per trace: gyro bias error at the end of the rests and convergence time, in the richest
    mode of the run (9D where there is one)."""
    mode = modes[-1]
    rows = []
    for tr in OrderedDict.fromkeys(r["trace"] for r in dsr):
        row = [tr]
        for name in names:
            rr = [r for r in dsr if r["trace"] == tr and r["estimator"] == name and r["mode"] == mode]
            if not rr:
                row.append("-")
                continue
            r = rr[0]
            bias = (f"{_fmt(r.get('rest_bias_max_deg_s'), 3)} ({r.get('n_rests', 0)})"
                    if r.get("rest_bias_max_deg_s") is not None else "-")
            conv = _fmt(r.get("converge_s")) if r.get("converge_s") is not None else "never"
            row.append(f"{bias} / {conv}")
        rows.append(row)
    if not rows:
        return []
    return [f"### {mode.upper()} bias error after rests [deg/s] (rests) / convergence time [s]", "",
            "Bias error: the largest, over the rests of at least "
            f"{metrics.REST_MIN_S:g} s, of |estimated bias at the rest's end - mean gyro over the "
            "rest| (`-`: no bias output or no rest). Convergence: until the total error stays "
            f"<= {metrics.CONVERGE_DEG:g} deg for {metrics.CONVERGE_HOLD_S:g} s.", "",
            _md_table(["trace"] + [f"`{n}`" for n in names], rows), ""]


# ---------------------------------------------------------------------------------------------
# Plots
# ---------------------------------------------------------------------------------------------
def _safe(name):
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name)


def plot(runs: Records, series: "Sequence[Optional[tuple[Array, Array, Array]]]", groups: Records,
         names: Sequence[str], outdir: str) -> "list[str]":
    matplotlib = extras.need("matplotlib", "qimu eval --plot")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not os.path.isdir(outdir):
        os.mkdir(outdir)  # the folder only: its parent must exist
    written = []
    by_trace: "OrderedDict[str, list[tuple[dict[str, Any], Any]]]" = OrderedDict()
    for r, s in zip(runs, series):
        by_trace.setdefault(r["trace"], []).append((r, s))
    for trace, items in by_trace.items():
        modes = [m for m in ("6d", "9d") if any(r["mode"] == m for r, _ in items)]
        fig, axes = plt.subplots(len(modes), 1, figsize=(10, 3.2 * len(modes)), sharex=True,
                                 squeeze=False)
        for ax, m in zip(axes[:, 0], modes):
            for r, (t, err, ev) in items:
                if r["mode"] == m:
                    ax.plot(t, err, lw=0.8, label=f"{r['estimator']} ({_fmt(r['total_deg'])})")
            t, _, ev = items[0][1]
            ax.fill_between(t, 0, 1, where=ev, color="0.9", transform=ax.get_xaxis_transform(),
                            label="evaluated")
            ax.set_ylabel(f"{m.upper()} total error [deg]")
            ax.set_yscale("log")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7, loc="upper right", ncol=2)
        axes[-1, 0].set_xlabel("time [s]")
        fig.suptitle(trace)
        fig.tight_layout()
        path = os.path.join(outdir, f"{_safe(trace)}.png")
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    for ds in _datasets(runs):
        grps = _groups_of(runs, ds) + ["all"]
        for m in ("6d", "9d"):
            sel = [g for g in groups if g["dataset"] == ds and g["mode"] == m]
            if not sel:
                continue
            gi = _index(sel)
            fig, ax = plt.subplots(figsize=(max(6, 0.9 * len(grps) * max(1, len(names)) / 3), 4))
            width = 0.8 / len(names)
            x = np.arange(len(grps))
            for k, name in enumerate(names):
                vals = [gi[(ds, name, m, g)]["total_deg"] if (ds, name, m, g) in gi else np.nan
                        for g in grps]
                ax.bar(x + (k - (len(names) - 1) / 2) * width, vals, width, label=name)
            ax.set_xticks(x, [g if g != "all" else "mean" for g in grps], rotation=30, ha="right",
                          fontsize=8)
            ax.set_ylabel(f"{m.upper()} total RMSE [deg]")
            ax.set_title(f"{ds or 'traces'} {m.upper()}: mean total RMSE by group")
            ax.grid(True, axis="y", alpha=0.3)
            ax.legend(fontsize=7, ncol=2)
            fig.tight_layout()
            path = os.path.join(outdir, f"groups-{_safe(ds or 'traces')}-{m}.png")
            fig.savefig(path, dpi=90)
            plt.close(fig)
            written.append(path)
    return written


# ---------------------------------------------------------------------------------------------
def command_line(args: argparse.Namespace) -> str:
    """The command, rebuilt from the parsed arguments (options that change the output only)."""
    words = ["qimu", "eval"]
    for item in args.estimator or []:
        words += ["-e", item]
    if args.mode != "both":
        words += ["--mode", args.mode]
    if args.crop is not None:
        a, b = args.crop
        words += ["--crop", f"{'' if a is None else f'{a:g}'}:{'' if b is None else f'{b:g}'}"]
    if args.converge_deg != metrics.CONVERGE_DEG:
        words += ["--converge-deg", f"{args.converge_deg:g}"]
    for opt in ("json", "plot", "markdown"):
        if getattr(args, opt):
            words += [f"--{opt}", getattr(args, opt)]
    if args.per_trace:
        words.append("--per-trace")
    if args.jobs != 1:
        words += ["-j", str(args.jobs)]
    return shlex.join(words + list(args.traces))


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    if args.list:
        for e in estimators.ESTIMATORS.values():
            print(f"{e.name:15s} {e.description}: {e.params} [{e.origin}]")
        return 0
    if not args.traces:
        raise CliError("no TRACE given (a trace file, a BROAD .npz or a folder)")
    names = _estimator_names(args)
    if args.json:
        check_output_file(args.json, (".json",), "--json")
    if args.markdown:
        check_output_file(args.markdown, (".md",), "--markdown")
    if args.plot:
        check_output_folder(args.plot, "--plot")
    try:
        _recs, jobs = _plan(args, names)
    except (inputs.InputError, ValueError) as e:
        raise CliError(str(e)) from None
    t0 = time.perf_counter()
    results = _execute(jobs, args.jobs, args.quiet)
    wall = time.perf_counter() - t0
    runs = [r for r, _ in results]
    series = [s for _, s in results]
    groups = group_figures(runs)
    command = command_line(args)
    console = Console()
    if not console.is_terminal:
        console = Console(width=160)
    print_tables(runs, groups, names, args.per_trace, console)
    if args.json:
        doc = {"command": command, "peers": _peer_versions(), "wall_s": wall,
               "estimators": {n: {"description": estimators.get(n).description,
                                  "params": estimators.get(n).params,
                                  "origin": estimators.get(n).origin} for n in names},
               "runs": runs, "groups": groups,
               "targets": targets.all_checks(runs, groups, names)}
        _write(args.json, json.dumps(doc, indent=1) + "\n")
    if args.markdown:
        _write(args.markdown, markdown(runs, groups, names, command))
    if args.plot:
        try:
            plot(runs, series, groups, names, args.plot)
        except OSError as e:
            raise CliError(f"--plot {args.plot}: {e.strerror or e}") from None
    if not args.quiet:
        print(f"{len(runs)} runs in {wall:.1f} s", file=sys.stderr)
    return 0


def _write(path, text):
    try:
        with open(path, "w") as f:
            f.write(text)
    except OSError as e:
        raise CliError(f"{path}: {e.strerror or e}") from None
