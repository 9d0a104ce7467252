#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""usage: compare_runs.py REFERENCE RUN...

Each file is the output of filter_run (tests/integration/filter_run.c). Every RUN must print
the lines of REFERENCE: the same words, the fixed-point quaternions and the flags exactly, the
float quaternion components within QUAT_TOL (the C and the C++ builds call the same library
objects with the same inputs, so they should agree to the last bit; the tolerance only allows
for a compiler rounding the printed value differently). Exit 1 with one line per mismatch
(at most 5), 2 on a bad invocation."""
import sys

QUAT_TOL = 1e-7  # float quaternion component, absolute (unit quaternion)


def mismatches(ref_lines: "list[str]", run_lines: "list[str]") -> "list[str]":
    out = []
    if len(ref_lines) != len(run_lines):
        out.append(f"{len(run_lines)} lines, the reference has {len(ref_lines)}")
    for n, (a, b) in enumerate(zip(ref_lines, run_lines), 1):
        wa, wb = a.split(), b.split()
        if len(wa) != len(wb):
            out.append(f"line {n}: {b!r} vs {a!r}")
            continue
        floats = wa.index("f32") + 1 if "f32" in wa else 0
        for k, (x, y) in enumerate(zip(wa, wb)):
            if floats and floats <= k < floats + 4:
                if abs(float(x) - float(y)) > QUAT_TOL:
                    out.append(f"line {n}: float component {y} vs {x} (tolerance {QUAT_TOL})")
            elif x != y:
                out.append(f"line {n}: {y!r} vs {x!r}")
    return out


def main(argv: "list[str]") -> int:
    if len(argv) < 3:
        print("usage: compare_runs.py REFERENCE RUN...", file=sys.stderr)
        return 2
    ref = open(argv[1], encoding="ascii").read().splitlines()
    if len(ref) < 2:
        print(f"compare_runs: {argv[1]}: no output to compare", file=sys.stderr)
        return 1
    rc = 0
    for path in argv[2:]:
        bad = mismatches(ref, open(path, encoding="ascii").read().splitlines())
        for line in bad[:5]:
            print(f"compare_runs: {path}: {line}", file=sys.stderr)
        if bad:
            rc = 1
        else:
            print(f"{path}: {len(ref)} lines as {argv[1]}")
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv))
