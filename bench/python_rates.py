#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Samples per second of qimu's filter from Python: through the bindings (qimu.Filter, as `qimu
eval` and `qimu replay` run it) against the subprocess path it replaces (qimu-replay on the
trace file, the estimate columns of its output read back with numpy: what `qimu eval` paid per
run before), beside VQF's and
imufusion's Python packages on the same samples (run as qimu eval runs them:
VQF.updateBatch, imufusion's Ahrs sample by sample). Each figure is the best of REPEATS runs
(the least disturbed by other work on the machine); the ratios are what counts.

usage: python_rates.py REPLAY TRACE [--markdown FILE]"""
import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from qimu import estimators, inputs, replay, trace

REPEATS = 5


def best_rate(n, fn, repeats=REPEATS):
    """n / the shortest of `repeats` timed calls of fn() [samples/s]."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


def read_estimate(path):
    """The estimate columns of qimu-replay's output, read with numpy (the fast way; the
    evaluation read its former CSV so)."""
    with open(path) as f:
        skip = sum(1 for line in f if line.startswith("#")) + 1  # and the column line
    return np.loadtxt(path, delimiter=",", skiprows=skip, usecols=range(17, 25), ndmin=2)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("replay")
    p.add_argument("trace")
    p.add_argument("--markdown", help="write the table here as Markdown")
    args = p.parse_args(argv)
    tr = trace.read(args.trace)
    rec = inputs.load(args.trace)
    n = len(tr)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = str(Path(tmp) / "est.csv")
        for mode in ("6d", "9d"):
            for ar in ("f32", "q30"):
                bound = best_rate(n, lambda: replay.run(tr, ar, mode))

                def sub():
                    subprocess.run([args.replay, "--filter", ar, "--mode", mode, args.trace,
                                    "-o", out], check=True)
                    read_estimate(out)

                rows.append((f"qimu-{ar} {mode}", bound, best_rate(n, sub, 3)))
            for peer in ("vqf", "fusion"):
                rows.append((f"{peer} {mode}",
                             best_rate(n, lambda: estimators.get(peer).run(rec, mode), 3), None))
    lines = [f"{n} samples of {Path(args.trace).name}; best of {REPEATS} runs (3 for the "
             "subprocess and the peers)", "",
             "| estimator | samples/s in Python | subprocess path (qimu-replay) | bindings / "
             "subprocess |", "|---|---:|---:|---:|"]
    for name, rate, sub_rate in rows:
        if sub_rate is None:
            lines.append(f"| {name} | {rate:,.0f} | | |")
        else:
            lines.append(f"| {name} | {rate:,.0f} | {sub_rate:,.0f} | {rate / sub_rate:.1f}x |")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if args.markdown:
        Path(args.markdown).write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
