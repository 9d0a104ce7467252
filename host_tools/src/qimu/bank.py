# SPDX-License-Identifier: MIT
"""`qimu bank`: every estimator on every draw of the scenario bank (qimu.sim.bank).

Each family of failure classes is simulated with several seeds in two splits kept apart: the
tuning draws (seed set A: 101, 102, ...) that a filter may be tuned on, and the evaluation
draws (seed set B: 201, 202, ...) that it is only measured on. Every estimator of qimu eval
runs on every draw, in 6D and, where the draw has a magnetometer, in 9D. Per family, split,
estimator and mode the report gives the mean over the draws and the single worst draw of the
total and the inclination RMS error, and the targets (CATASTROPHIC_*, FAMILY_RATIO, AGREE_DEG):

- catastrophic: a draw on which qimu's total or inclination error is above 2x the best
  peer's on that draw and above 5 deg at once;
- per family, the 6D inclination and the 9D total of qimu (mean over the draws) at or below
  1.1x the best peer's (the peer with the lowest mean), and below the best peer's (better than
  every peer) on the sustained-acceleration and over-range families;
- fixed point: on every draw and mode the RMS angle between qimu-q30 and qimu-f32 at most
  0.1 deg.

--replay-alt adds qimu-f32-alt and qimu-q30-alt from another qimu-replay build, so that a
filter change is measured before and after in one run.
"""
import argparse
import json
import math
import os
import shlex
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from functools import lru_cache
from typing import Any, Optional, Sequence

import numpy as np

from qimu import estimators, inputs, trace
from qimu import eval as qeval
from qimu.errors import CliError
from qimu.hints import Array, SubParsers
from qimu.outputs import check_output_file
from qimu.sim import bank as families
from qimu.sim import simulate
from qimu.targets import OURS_PREFIX, Records

TUNE_SEED_BASE = 100      # set A: 101, 102, ...
EVAL_SEED_BASE = 200      # set B: 201, 202, ...
SPLITS = {"tune": TUNE_SEED_BASE, "eval": EVAL_SEED_BASE}
DEFAULT_DRAWS = {"tune": 2, "eval": 4}
CATASTROPHIC_RATIO = 2.0
CATASTROPHIC_DEG = 5.0
FAMILY_RATIO = 1.1
# Families on which qimu must be better than every peer (a ratio below 1).
STRICT_FAMILIES = ("sustained-accel", "gyro-over-range")
AGREE_DEG = 0.1
FIGURES = ("total_deg", "inclination_deg")
# The family targets: 6D inclination (heading is not observable) and 9D total.
FAMILY_TARGETS = (("6d", "inclination_deg"), ("9d", "total_deg"))
ALT_SUFFIX = "-alt"
# A run that fails is tried again once before the bank gives up (a program that could not
# start on a loaded machine should not cost the other runs of a long bank).
RUN_ATTEMPTS = 2
# Relative cost per sample, to start the slow runs first (ahrs' filters loop in Python).
SLOW_PEERS = ("madgwick", "mahony")


def seeds(split: str, n: int) -> "list[int]":
    return [SPLITS[split] + k for k in range(1, n + 1)]


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------
def add_parser(sub: SubParsers) -> None:
    p = sub.add_parser(
        "bank", help="run every estimator on draws of the scenario bank's failure classes",
        description=__doc__.split("\n\n", 1)[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu bank -j 2 --markdown docs/accuracy-bank.md\n"
               "  qimu bank --family car-drive --draws 1 --split tune\n"
               "  qimu bank --family multirotor -e qimu-f32,vqf --replay-alt old/qimu-replay\n\n"
               "families:\n" + "\n".join(f"  {f.name:16s} {f.description}"
                                         for f in families.FAMILIES.values()))
    p.add_argument("--family", action="append", metavar="NAME",
                   help="family to run (repeat or separate by commas; default: all)")
    p.add_argument("--split", choices=("tune", "eval", "both"), default="both",
                   help="tuning draws (seeds %d+), evaluation draws (seeds %d+) or both "
                        "(default: %%(default)s)" % (TUNE_SEED_BASE + 1, EVAL_SEED_BASE + 1))
    p.add_argument("--draws", type=qeval._positive_int, metavar="N",
                   help="draws per family in each split (default: %d tuning, %d evaluation)"
                        % (DEFAULT_DRAWS["tune"], DEFAULT_DRAWS["eval"]))
    p.add_argument("-e", "--estimator", action="append", metavar="NAME",
                   help="estimator to run (repeat or separate by commas; default: all of "
                        "qimu eval)")
    p.add_argument("--replay-alt", metavar="PROG",
                   help="another qimu-replay build: adds qimu-f32-alt and qimu-q30-alt")
    p.add_argument("--max-duration", type=qeval._positive_float, metavar="S",
                   help="cut every draw to its first S seconds (default: the family's)")
    p.add_argument("--out", default=os.path.join("build", "bank"), metavar="DIR",
                   help="folder for the simulated draws (default: %(default)s)")
    p.add_argument("--json", metavar="FILE", help="write every run and figure as JSON")
    p.add_argument("--markdown", metavar="FILE",
                   help="write the report (FILE.md, the form of docs/accuracy-bank.md)")
    p.add_argument("--from-json", metavar="FILE",
                   help="run nothing: write the tables and reports of an earlier --json FILE")
    p.add_argument("-j", "--jobs", type=qeval._positive_int, default=1, metavar="N",
                   help="parallel processes (default: %(default)s)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _family_names(args):
    if not args.family:
        return list(families.FAMILIES)
    names = []
    for item in args.family:
        for name in item.split(","):
            name = name.strip()
            if name not in families.FAMILIES:
                raise CliError(f"unknown family {name!r} (known: {', '.join(families.FAMILIES)})")
            if name not in names:
                names.append(name)
    return names


def _estimator_names(args):
    names = qeval._estimator_names(args)
    if args.replay_alt:
        if not os.path.isfile(args.replay_alt) or not os.access(args.replay_alt, os.X_OK):
            raise CliError(f"--replay-alt {args.replay_alt}: not an executable file")
        names += [n + ALT_SUFFIX for n in names if n in ("qimu-f32", "qimu-q30")]
    return names


# ---------------------------------------------------------------------------------------------
# Work: simulate the draws, then one job per estimator, draw and mode (in worker processes)
# ---------------------------------------------------------------------------------------------
def draw_name(fam: str, split: str, seed: int) -> str:
    return f"{fam}-{split}-seed{seed}"


def _simulate_one(job):
    fam, seed, path, max_duration = job
    tr, _ = simulate(fam, seed=seed)
    if max_duration is not None and tr.t[-1] > max_duration:
        tr, _ = simulate(fam, seed=seed, duration_s=max_duration)
    trace.write(tr, path)
    return path, len(tr.t), bool(np.isfinite(tr.mag).any())


def _estimator(name, alt):
    if name.endswith(ALT_SUFFIX):
        filt = name[len(OURS_PREFIX):-len(ALT_SUFFIX)]
        return estimators.replay_estimator(filt, os.path.abspath(alt), ALT_SUFFIX)
    return estimators.get(name)


@lru_cache(maxsize=2)
def _load(path):
    return inputs.load(path)


def _run_one(job):
    """One estimator on one draw in one mode -> (record, quaternions of ours or None)."""
    name, path, mode, alt, meta = job
    rec = _load(path)
    t0 = time.perf_counter()
    for attempt in range(RUN_ATTEMPTS):
        try:
            out = _estimator(name, alt).run(rec, mode)
            break
        except estimators.EstimatorError as e:
            if attempt == RUN_ATTEMPTS - 1:
                return {"error": str(e)}, None
    runtime = time.perf_counter() - t0
    fig, _ = qeval.figures(rec, out, mode)
    r = dict(meta, estimator=name, mode=mode, rows=len(rec), runtime_s=runtime)
    r.update(fig)
    return r, (out.quat if name.startswith(OURS_PREFIX) else None)


def _cost(job, rows):
    return rows[job[1]] * (15 if job[0].split("-")[0] in SLOW_PEERS else 1)


class LineProgress:
    """The progress as a line per tenth of each task on stderr, where no bar can be drawn (a
    log file, CI); the same add_task / advance calls as rich's Progress."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.tasks: "list[list[Any]]" = []
        self.t0 = time.perf_counter()

    def __enter__(self) -> "LineProgress":
        return self

    def __exit__(self, *exc: Any) -> None:
        return None

    def add_task(self, description: str, total: int) -> int:
        self.tasks.append([description, total, 0])
        return len(self.tasks) - 1

    def advance(self, task: int) -> None:
        t = self.tasks[task]
        t[2] += 1
        if not self.quiet and (t[2] == t[1] or t[2] * 10 // t[1] > (t[2] - 1) * 10 // t[1]):
            print(f"{t[0]}: {t[2]} of {t[1]} ({time.perf_counter() - self.t0:.0f} s)",
                  file=sys.stderr, flush=True)


def _progress(quiet):
    return qeval._progress(quiet, 2) if sys.stderr.isatty() else LineProgress(quiet)


def _pool_map(fn, jobs, n_jobs, prog, task):
    """fn over jobs, in n_jobs processes (in this one for 1), advancing the progress task;
    results in the order of the jobs."""
    out: "list[Any]" = [None] * len(jobs)
    if n_jobs == 1:
        for i, job in enumerate(jobs):
            out[i] = fn(job)
            prog.advance(task)
        return out
    with ProcessPoolExecutor(max_workers=n_jobs) as pool:
        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            out[futures[fut]] = fut.result()
            prog.advance(task)
    return out


def execute(draws: "Sequence[tuple[str, str, int]]", names: Sequence[str], out_dir: str,
            alt: Optional[str], max_duration: Optional[float], n_jobs: int,
            quiet: bool) -> "tuple[Records, Records]":
    """Simulates the draws [(family, split, seed)] into out_dir and runs the estimators.
    Returns (records, agreements)."""
    os.makedirs(out_dir, exist_ok=True)
    sim_jobs = [(f, s, os.path.join(out_dir, draw_name(f, sp, s) + ".csv.gz"), max_duration)
                for f, sp, s in draws]
    with _progress(quiet) as prog:
        task = prog.add_task("simulating", total=len(sim_jobs))
        made = _pool_map(_simulate_one, sim_jobs, n_jobs, prog, task)
        rows = {path: n for path, n, _ in made}
        jobs = []
        for (fam, split, seed), (path, _, has_mag) in zip(draws, made):
            meta = {"family": fam, "split": split, "seed": seed, "draw": draw_name(fam, split, seed),
                    "file": path}
            for mode in ("6d", "9d") if has_mag else ("6d",):
                jobs += [(name, path, mode, alt, meta) for name in names]
        # the slowest draws first, each draw's runs together (a worker's load cache hits)
        order = sorted(range(len(jobs)), key=lambda i: (-rows[jobs[i][1]], jobs[i][1],
                                                        -_cost(jobs[i], rows)))
        task = prog.add_task("evaluating", total=len(jobs))
        results = _pool_map(_run_one, [jobs[i] for i in order], n_jobs, prog, task)
    errors = [r["error"] for r, _ in results if "error" in r]
    if errors:
        raise CliError(errors[0])
    records = [r for r, _ in results]
    quats = {(r["draw"], r["mode"], r["estimator"]): q for r, q in results if q is not None}
    return records, agreements(records, quats)


def angle_rms_deg(qa: Array, qb: Array) -> float:
    """RMS over the samples of the rotation angle between two quaternion series [deg]: the angle
    of conj(qa) qb from its vector part (accurate for small angles), as in
    tests/tools/cf_q30_agreement.py."""
    w1, v1 = qa[:, :1], qa[:, 1:]
    w2, v2 = qb[:, :1], qb[:, 1:]
    v = w1 * v2 - w2 * v1 - np.cross(v1, v2)
    ang = 2.0 * np.arcsin(np.clip(np.linalg.norm(v, axis=1), 0.0, 1.0))
    return float(np.degrees(np.sqrt(np.mean(ang * ang))))


def agreements(records: Records, quats: "dict[tuple[str, str, str], Array]") -> Records:
    """Fixed point vs float, per draw and mode, for qimu and for the alternative build."""
    out = []
    for r in records:
        if r["estimator"] not in ("qimu-q30", "qimu-q30" + ALT_SUFFIX):
            continue
        f32 = r["estimator"].replace("q30", "f32")
        qf = quats.get((r["draw"], r["mode"], f32))
        if qf is None:
            continue
        d = {k: r[k] for k in ("family", "split", "seed", "draw", "mode")}
        d.update(pair=f"{r['estimator']} vs {f32}",
                 rms_deg=angle_rms_deg(quats[(r["draw"], r["mode"], r["estimator"])], qf))
        out.append(d)
    return out


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------
def _sel(records, **kw):
    return [r for r in records if all(r[k] == v for k, v in kw.items())]


def is_ours(name: str) -> bool:
    return name.startswith(OURS_PREFIX)


def sort_records(records: Records, names: Sequence[str]) -> Records:
    """The runs in the order of the families, splits, seeds, modes and estimators (the pool
    finishes them in any order)."""
    fam = {f: i for i, f in enumerate(families.FAMILIES)}
    split = {s: i for i, s in enumerate(SPLITS)}
    est = {n: i for i, n in enumerate(names)}
    return sorted(records, key=lambda r: (fam.get(r["family"], len(fam)), split[r["split"]],
                                          r["seed"], r["mode"], est.get(r["estimator"], len(est))))


def summarize(records: Records, names: Sequence[str]) -> Records:
    """Per (family, split, mode, estimator): mean and worst draw of each figure."""
    out = []
    keys = dict.fromkeys((r["family"], r["split"], r["mode"]) for r in records)
    for fam, split, mode in keys:
        for name in names:
            rs = _sel(records, family=fam, split=split, mode=mode, estimator=name)
            if not rs:
                continue
            d: "dict[str, Any]" = {"family": fam, "split": split, "mode": mode, "estimator": name,
                                   "n_draws": len(rs)}
            for f in FIGURES:
                vals = [r[f] for r in rs]
                worst = int(np.argmax(vals))
                d[f"mean_{f}"] = float(np.mean(vals))
                d[f"worst_{f}"] = float(vals[worst])
                d[f"worst_{f}_seed"] = rs[worst]["seed"]
            out.append(d)
    return out


def best_peer(summary: Records, fam: str, split: str, mode: str, fig: str) -> Optional[dict]:
    """The peer with the lowest mean of `fig` (None when no peer ran)."""
    rs = [s for s in summary if (s["family"], s["split"], s["mode"]) == (fam, split, mode)
          and not is_ours(s["estimator"])]
    return min(rs, key=lambda s: s[f"mean_{fig}"]) if rs else None


def _find(summary, fam, split, mode, name):
    for s in summary:
        if (s["family"], s["split"], s["mode"], s["estimator"]) == (fam, split, mode, name):
            return s
    return None


def catastrophic(records: Records) -> Records:
    """Every (draw, mode, qimu estimator, figure) above CATASTROPHIC_RATIO x the best peer of
    that draw and above CATASTROPHIC_DEG."""
    out = []
    for key in dict.fromkeys((r["draw"], r["mode"]) for r in records):
        rs = _sel(records, draw=key[0], mode=key[1])
        peers = [r for r in rs if not is_ours(r["estimator"])]
        if not peers:
            continue
        for f in FIGURES:
            bp = min(peers, key=lambda r: r[f])
            for r in rs:
                if is_ours(r["estimator"]) and r[f] > CATASTROPHIC_RATIO * bp[f] \
                        and r[f] > CATASTROPHIC_DEG:
                    out.append({"family": r["family"], "split": r["split"], "seed": r["seed"],
                                "mode": r["mode"], "estimator": r["estimator"], "figure": f,
                                "value": r[f], "best_peer": bp["estimator"],
                                "best_peer_value": bp[f]})
    return out


def family_checks(summary: Records, names: Sequence[str]) -> Records:
    """qimu's 6D inclination and 9D total against FAMILY_RATIO x the best peer's (below the
    best peer's on STRICT_FAMILIES), per family and split."""
    out = []
    for fam, split in dict.fromkeys((s["family"], s["split"]) for s in summary):
        for mode, fig in FAMILY_TARGETS:
            bp = best_peer(summary, fam, split, mode, fig)
            if bp is None:
                continue
            for name in filter(is_ours, names):
                s = _find(summary, fam, split, mode, name)
                if s is None:
                    continue
                ratio = s[f"mean_{fig}"] / bp[f"mean_{fig}"] if bp[f"mean_{fig}"] > 0 else math.inf
                strict = fam in STRICT_FAMILIES
                out.append({"family": fam, "split": split, "mode": mode, "figure": fig,
                            "estimator": name, "value": s[f"mean_{fig}"],
                            "best_peer": bp["estimator"], "best_peer_value": bp[f"mean_{fig}"],
                            "ratio": ratio, "bound": 1.0 if strict else FAMILY_RATIO,
                            "met": bool(ratio < 1.0 if strict else ratio <= FAMILY_RATIO)})
    return out


# ---------------------------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------------------------
def _f(x, digits=2):
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _mw(s, fig):
    return "-" if s is None else f"{_f(s[f'mean_{fig}'])} / {_f(s[f'worst_{fig}'])}"


def _split_seeds(records, split):
    return sorted({r["seed"] for r in records if r["split"] == split})


def summary_rows(summary: Records, names: Sequence[str], split: str) -> "list[list[str]]":
    """Rows: family, mode, then per figure qimu-f32, qimu-q30 (mean / worst), the best peer
    (name: mean / worst) and the ratio qimu-f32 / best peer (means)."""
    rows = []
    ours = [n for n in names if is_ours(n)]
    for fam, mode in dict.fromkeys((s["family"], s["mode"]) for s in summary if s["split"] == split):
        row = [fam, mode.upper()]
        for fig in FIGURES:
            for name in ours:
                row.append(_mw(_find(summary, fam, split, mode, name), fig))
            bp = best_peer(summary, fam, split, mode, fig)
            f32 = _find(summary, fam, split, mode, "qimu-f32")
            row.append(f"{bp['estimator']}: {_mw(bp, fig)}" if bp else "-")
            row.append(_f(f32[f"mean_{fig}"] / bp[f"mean_{fig}"]) if bp and f32 and
                       bp[f"mean_{fig}"] > 0 else "-")
        rows.append(row)
    return rows


def summary_header(names: Sequence[str]) -> "list[str]":
    head = ["family", "mode"]
    for fig in ("total", "incl"):
        head += [f"`{n}` {fig}" for n in names if is_ours(n)]
        head += [f"best peer {fig}", f"f32/peer {fig}"]
    return head


def markdown(records: Records, summary: Records, agree: Records, names: Sequence[str],
             command: str, wall_s: float) -> str:
    md = qeval._md_table
    splits = [s for s in SPLITS if any(r["split"] == s for r in records)]
    fams = list(dict.fromkeys(r["family"] for r in records))
    out = ["# Scenario bank: the filters on failure classes", "",
           "Generated by the command below; do not edit by hand (`make accuracy-bank` "
           "regenerates it).", "", "```", command, "```", "",
           f"{len(records)} runs in {wall_s:.0f} s wall time; the runs themselves took "
           f"{sum(r['runtime_s'] for r in records):.0f} s, of which "
           f"{sum(r['runtime_s'] for r in records if r['estimator'].split('-')[0] in SLOW_PEERS):.0f}"
           " s in Madgwick and Mahony (ahrs, a Python loop per sample). Peer packages: "
           f"{qeval._peer_versions()}.", "",
           "Each family is a class of motion whose parameters (durations, rates, amplitudes, "
           "sensor preset, ...) are drawn anew from each seed (`qimu sim FAMILY --seed N` "
           "writes one draw; host_tools/src/qimu/sim/bank.py). Tuning draws: seeds "
           + ", ".join(map(str, _split_seeds(records, "tune"))) + "; evaluation draws (never "
           "tuned on): seeds " + ", ".join(map(str, _split_seeds(records, "eval"))) + ". "
           "Errors as in docs/accuracy.md: RMS over the evaluated samples (from 3 s on) of the "
           "total and inclination angle [deg], the constant heading offset removed in 6D. "
           "Cells: mean over the draws / the single worst draw. Best peer: the peer with the "
           "lowest mean; f32/peer: qimu-f32's mean over the best peer's.", "",
           md(["family", "what the motion is", "modes"],
              [[f, families.FAMILIES[f].description,
                " ".join(sorted({r["mode"].upper() for r in records if r["family"] == f}))]
               for f in fams]), ""]
    cat = catastrophic(records)
    checks = family_checks(summary, names)
    for split in splits:
        label = "evaluation" if split == "eval" else "tuning"
        out += [f"## Targets, {label} draws", ""]
        c = [x for x in cat if x["split"] == split]
        out.append(f"No catastrophic draw (qimu's total or inclination above {CATASTROPHIC_RATIO:g}x "
                   f"the best peer's on the draw and above {CATASTROPHIC_DEG:g} deg): "
                   + ("**met**." if not c else f"**missed** on {len(c)}:"))
        out.append("")
        if c:
            out += [md(["family", "seed", "mode", "estimator", "figure", "value", "best peer"],
                       [[x["family"], str(x["seed"]), x["mode"].upper(), f"`{x['estimator']}`",
                         x["figure"].split("_")[0], _f(x["value"]),
                         f"{x['best_peer']} {_f(x['best_peer_value'])}"] for x in c]), ""]
        rows = [[x["family"], f"{x['mode'].upper()} {x['figure'].split('_')[0]}",
                 f"`{x['estimator']}`", _f(x["value"]), f"{x['best_peer']} {_f(x['best_peer_value'])}",
                 _f(x["ratio"]), ("< 1" if x["bound"] == 1.0 else f"<= {x['bound']:g}"),
                 "met" if x["met"] else "**missed**"]
                for x in checks if x["split"] == split]
        out += [f"Per family, 6D inclination and 9D total (means) at most {FAMILY_RATIO:g}x the "
                "best peer's, and below it (better than every peer) on "
                + " and ".join(STRICT_FAMILIES) + ": "
                f"{sum(x['met'] for x in checks if x['split'] == split)} of {len(rows)} met.", "",
                md(["family", "figure", "estimator", "mean", "best peer", "ratio", "bound",
                    "target"], rows), ""]
        a = [x for x in agree if x["split"] == split]
        if a:
            rows = []
            for fam in fams:
                for pair in dict.fromkeys(x["pair"] for x in a):
                    xs = [x for x in a if x["family"] == fam and x["pair"] == pair]
                    if xs:
                        w = max(xs, key=lambda x: x["rms_deg"])
                        rows.append([fam, pair, f"{w['rms_deg']:.4f} (seed {w['seed']} "
                                     f"{w['mode'].upper()})",
                                     "met" if w["rms_deg"] <= AGREE_DEG else "**missed**"])
            bad = sum(x["rms_deg"] > AGREE_DEG for x in a)
            out += [f"Fixed point within {AGREE_DEG:g} deg RMS of float on every draw and mode: "
                    + ("**met**" if not bad else f"**missed** on {bad} of {len(a)}") + ".", "",
                    md(["family", "pair", "worst RMS [deg]", "target"], rows), ""]
        out += [f"## Summary, {label} draws [deg]: mean / worst", "",
                md(summary_header(names), summary_rows(summary, names, split)), ""]
    out += ["## Per family [deg]: mean / worst over the draws", ""]
    for fam in fams:
        out += [f"### {fam}", "", families.FAMILIES[fam].description + ".", ""]
        for split in splits:
            modes = [m for m in ("6d", "9d") if _sel(records, family=fam, split=split, mode=m)]
            head = ["estimator"] + [f"{split} {m.upper()} {f.split('_')[0]}"
                                    for m in modes for f in FIGURES]
            rows = [[f"`{n}`"] + [_mw(_find(summary, fam, split, m, n), f)
                                  for m in modes for f in FIGURES] for n in names]
            out += [md(head, rows), ""]
    return "\n".join(out).rstrip() + "\n"


def print_summary(summary: Records, names: Sequence[str]) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    if not console.is_terminal:
        console = Console(width=200)
    for split in SPLITS:
        rows = summary_rows(summary, names, split)
        if not rows:
            continue
        tab = Table(title=escape(f"{split} draws: RMSE [deg], mean / worst"))
        for h in summary_header(names):
            tab.add_column(h.replace("`", ""), justify="right")
        for row in rows:
            tab.add_row(*row)
        console.print(tab)


def command_line(args: argparse.Namespace) -> str:
    words = ["qimu", "bank"]
    for opt in ("family", "estimator"):
        for item in getattr(args, opt) or []:
            words += [f"--{opt}", item]
    if args.split != "both":
        words += ["--split", args.split]
    for opt in ("draws", "max_duration", "replay_alt", "json", "markdown"):
        v = getattr(args, opt)
        if v is not None:
            words += [f"--{opt.replace('_', '-')}", f"{v:g}" if isinstance(v, float) else str(v)]
    if args.jobs != 1:
        words += ["-j", str(args.jobs)]
    return shlex.join(words)


def _earlier(path):
    """(records, agreements, estimator names, wall time, command) of an earlier --json."""
    try:
        with open(path) as f:
            doc = json.load(f)
        return doc["runs"], doc["agreement"], doc["estimators"], doc["wall_s"], doc["command"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise CliError(f"--from-json {path}: not a qimu bank JSON ({e})") from None


def run(args: argparse.Namespace) -> int:
    fams = _family_names(args)
    names = _estimator_names(args)
    if args.json:
        check_output_file(args.json, (".json",), "--json")
    if args.markdown:
        check_output_file(args.markdown, (".md",), "--markdown")
    splits = list(SPLITS) if args.split == "both" else [args.split]
    draws = [(f, sp, s) for f in fams for sp in splits
             for s in seeds(sp, args.draws or DEFAULT_DRAWS[sp])]
    if args.from_json:
        records, agree, names, wall, command = _earlier(args.from_json)
        fams = list(dict.fromkeys(r["family"] for r in records))
        splits = [sp for sp in SPLITS if any(r["split"] == sp for r in records)]
    else:
        t0 = time.perf_counter()
        try:
            records, agree = execute(draws, names, args.out, args.replay_alt, args.max_duration,
                                     args.jobs, args.quiet)
        except OSError as e:
            raise CliError(f"{args.out}: {e.strerror or e}") from None
        wall = time.perf_counter() - t0
        command = command_line(args)
    records = sort_records(records, names)
    summary = summarize(records, names)
    print_summary(summary, names)
    if args.json:
        doc = {"command": command, "peers": qeval._peer_versions(), "wall_s": wall,
               "families": {f: families.FAMILIES[f].description for f in fams},
               "seeds": {sp: _split_seeds(records, sp) for sp in splits},
               "estimators": names,
               "runs": records, "summary": summary, "agreement": agree,
               "catastrophic": catastrophic(records),
               "family_checks": family_checks(summary, names)}
        qeval._write(args.json, json.dumps(doc, indent=1) + "\n")
    if args.markdown:
        qeval._write(args.markdown, markdown(records, summary, agree, names, command, wall))
    if not args.quiet:
        n_draws = len({r["draw"] for r in records})
        print(f"{len(records)} runs on {n_draws} draws in {wall:.1f} s", file=sys.stderr)
    return 0
