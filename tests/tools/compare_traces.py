#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Compare regenerated simulated traces with the committed ones by value (make test-traces).

usage: compare_traces.py [--report] NEW_DIR REF_DIR NAME...
       compare_traces.py --self-test REF_FILE

For each NAME, NEW_DIR/NAME.csv.gz against REF_DIR/NAME.csv.gz (docs/trace-format.md):
  - the header lines (format, units, every metadata line) and the column line are identical;
  - the same number of rows; the flags (truth, eval, rest) and which fields are empty (no
    magnetometer sample, no truth) are identical;
  - every numeric column agrees within the tolerance of its group below; the truth quaternion
    up to its sign (q and -q are the same rotation).

The traces are not compared byte for byte: numpy's elementary functions take different SIMD
paths on different CPUs (and with NPY_DISABLE_CPU_FEATURES), which changes the last bit of some
intermediate values. Written with a fixed number of decimals (qimu.trace.DECIMALS), such a
difference shows as one unit of the last decimal when a value sits on a rounding boundary, or as
a flipped quaternion sign where the truth has w = 0 (the simulator makes w >= 0). The tolerances
are one unit of the last written decimal (below). --report prints the largest differences.
--self-test proves on REF_FILE that the comparison passes on the file itself and on a sign-
flipped quaternion, and fails on a difference just beyond each tolerance, a changed flag, a
removed value, a changed header line and a missing row.
"""
import gzip
import sys
from pathlib import Path

import numpy as np

# Tolerances per column group, in the units of docs/trace-format.md: one unit of the last
# decimal the file holds (6 for t, gyr and acc, 4 for mag, 8 for quat), with half a unit of margin
# for the float subtraction of two decimals (two units never pass). A last-bit difference moves
# a written value by at most that one unit, and only when the value sits on a rounding boundary.
# Measured (numpy 2.4.6, AMD EPYC, its default SIMD paths and with NPY_DISABLE_CPU_FEATURES
# taking it down to the X86_V2 baseline, against the committed traces): no value moved
# at all; two truth quaternions of rotations-rests (w = 0) came out with the other sign. The
# tolerances are 80 (mag) to 1600 (acc) times below a sensor LSB of the presets (gyro 1.07e-3
# rad/s, accel 2.39e-3 m/s^2, mag 0.0122 uT), so any change of the simulated signal shows.
T_TOL_S = 1.5e-6          # time [s]
GYR_TOL_RAD_S = 1.5e-6    # angular rate [rad/s]
ACC_TOL_M_S2 = 1.5e-6     # specific force [m/s^2]
MAG_TOL_UT = 1.5e-4       # magnetic field [uT]
QUAT_TOL = 1.5e-8         # truth quaternion components [1], up to the sign of q

GROUPS = (("t", slice(0, 1), T_TOL_S, "s"), ("gyr", slice(1, 4), GYR_TOL_RAD_S, "rad/s"),
          ("acc", slice(4, 7), ACC_TOL_M_S2, "m/s^2"), ("mag", slice(7, 10), MAG_TOL_UT, "uT"),
          ("quat", slice(10, 14), QUAT_TOL, "1"))
N_NUM, N_COLS = 14, 17


def parse(text, name):
    """(header lines, numeric rows (n, 14) with NaN for empty fields, flags (n, 3) as str)."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        i += 1
    if i >= len(lines):
        raise ValueError(f"{name}: no column line")
    header = lines[:i + 1]
    rows = [line.split(",") for line in lines[i + 1:]]
    for k, r in enumerate(rows):
        if len(r) != N_COLS:
            raise ValueError(f"{name}:{i + 2 + k}: {len(r)} fields, expected {N_COLS}")
    num = np.array([[float(x) if x else np.nan for x in r[:N_NUM]] for r in rows],
                   dtype=float).reshape(len(rows), N_NUM)
    flags = np.array([r[N_NUM:] for r in rows], dtype=str).reshape(len(rows), N_COLS - N_NUM)
    return header, num, flags, i + 2


def read(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:2] == b"\x1f\x8b":
        data = gzip.decompress(data)
    return parse(data.decode("utf-8"), str(path))


def differences(new, ref):
    """Per group: (largest |difference|, rows where it is nonzero); sign flips of the truth."""
    _, a, _, _ = new
    _, b, _, _ = ref
    out = {}
    for name, cols, _, _ in GROUPS:
        x, y = a[:, cols], b[:, cols]
        both = ~np.isnan(x) & ~np.isnan(y)
        d = np.where(both, np.abs(x - y), 0.0)
        if name == "quat":
            flipped = np.where(both, np.abs(x + y), 0.0)
            row_d, row_f = d.max(axis=1), flipped.max(axis=1)
            sign = row_f < row_d
            out["quat sign flips"] = int(np.sum(sign))
            per_row = np.minimum(row_d, row_f)
        else:
            per_row = d.max(axis=1)
        out[name] = (per_row, int(np.sum(per_row > 0)))
    return out


def compare(new, ref, new_name, ref_name):
    """The list of problems (empty: the traces agree)."""
    h_new, a, f_new, first = new
    h_ref, b, f_ref, _ = ref
    if h_new != h_ref:
        for k in range(max(len(h_new), len(h_ref))):
            x = h_new[k] if k < len(h_new) else "(none)"
            y = h_ref[k] if k < len(h_ref) else "(none)"
            if x != y:
                return [f"header line {k + 1}: {new_name} has '{x}', {ref_name} has '{y}'"]
    if len(a) != len(b):
        return [f"{len(a)} rows in {new_name}, {len(b)} in {ref_name}"]
    problems = []
    empty = np.isnan(a) != np.isnan(b)
    if np.any(empty):
        r, c = np.argwhere(empty)[0]
        problems.append(f"line {first + r}: column {c + 1} is empty in one trace only "
                        f"({np.sum(np.any(empty, axis=1))} rows)")
    bad = np.any(f_new != f_ref, axis=1)
    if np.any(bad):
        r = int(np.argmax(bad))
        problems.append(f"line {first + r}: flags {','.join(f_new[r])} vs {','.join(f_ref[r])} "
                        f"({int(np.sum(bad))} rows)")
    d = differences(new, ref)
    for name, cols, tol, unit in GROUPS:
        per_row, _ = d[name]
        over = per_row > tol
        if np.any(over):
            r = int(np.argmax(over))
            problems.append(
                f"line {first + r}: {name} differs by {per_row[r]:.3g} {unit} > {tol:g} {unit}"
                f"{' (up to sign)' if name == 'quat' else ''}: {a[r, cols].tolist()} vs "
                f"{b[r, cols].tolist()} ({int(np.sum(over))} rows over)")
    return problems


def report_line(name, new, ref):
    d = differences(new, ref)
    parts = [f"{g} {d[g][0].max(initial=0.0):.3g} {u} ({d[g][1]} rows)" for g, _, _, u in GROUPS]
    return f"{name}: largest differences: {', '.join(parts)}; quat sign flips {d['quat sign flips']}"


def self_test(path):
    """The comparison must pass on equal and sign-flipped data and fail on each real change."""
    ref = read(path)
    h, num, flags, first = ref
    failures = []

    def expect(label, new, ok):
        problems = compare(new, ref, "modified", "reference")
        if (not problems) != ok:
            failures.append(f"{label}: expected {'pass' if ok else 'failure'}, got "
                            f"{problems or 'pass'}")

    expect("the file itself", ref, True)
    truth = np.flatnonzero(~np.isnan(num[:, 10]))
    if len(truth) < 2:
        raise SystemExit(f"self-test: {path} needs at least two rows with truth")
    r = int(truth[len(truth) // 2])
    flipped = num.copy()
    flipped[r, 10:14] *= -1.0
    expect("truth quaternion with its sign flipped", (h, flipped, flags, first), True)
    for name, cols, tol, _ in GROUPS:
        c = cols.start
        rows = np.flatnonzero(~np.isnan(num[:, c]))
        k = int(rows[len(rows) // 3])
        within = num.copy()
        within[k, c] += tol * 0.5
        expect(f"{name} moved by half its tolerance", (h, within, flags, first), True)
        beyond = num.copy()
        beyond[k, c] += tol * 1.5
        expect(f"{name} moved by 1.5 times its tolerance", (h, beyond, flags, first), False)
    sign_and_more = num.copy()
    sign_and_more[r, 10:14] *= -1.0
    sign_and_more[r, 11] += QUAT_TOL * 1.5
    expect("flipped quaternion moved by 1.5 times the tolerance",
           (h, sign_and_more, flags, first), False)
    removed = num.copy()
    mag_rows = np.flatnonzero(~np.isnan(num[:, 7]))
    if len(mag_rows):
        removed[mag_rows[0], 7:10] = np.nan
        expect("a magnetometer sample removed", (h, removed, flags, first), False)
    removed = num.copy()
    removed[r, 10:14] = np.nan
    expect("a truth quaternion removed", (h, removed, flags, first), False)
    changed = flags.copy()
    changed[r, 2] = "1" if changed[r, 2] == "0" else "0"
    expect("a rest flag changed", (h, num, changed, first), False)
    expect("a header line changed", (h[:2] + [h[2] + "x"] + h[3:], num, flags, first), False)
    expect("the last row missing", (h, num[:-1], flags[:-1], first), False)
    if failures:
        for f in failures:
            print(f"compare_traces self-test FAILED: {f}", file=sys.stderr)
        return 1
    print(f"compare_traces self-test: {path} passes unchanged and sign-flipped, fails on each of "
          "the real differences")
    return 0


def main(argv):
    if len(argv) == 2 and argv[0] == "--self-test":
        return self_test(argv[1])
    report = bool(argv) and argv[0] == "--report"
    if report:
        argv = argv[1:]
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    new_dir, ref_dir, names = Path(argv[0]), Path(argv[1]), argv[2:]
    status = 0
    for name in names:
        new_path, ref_path = new_dir / f"{name}.csv.gz", ref_dir / f"{name}.csv.gz"
        new, ref = read(new_path), read(ref_path)
        if report:
            print(report_line(name, new, ref))
        problems = compare(new, ref, str(new_path), str(ref_path))
        for p in problems:
            print(f"{ref_path} differs from its regeneration {new_path}: {p}", file=sys.stderr)
        if problems:
            status = 1
    if status:
        print("run make traces if the simulator changed on purpose", file=sys.stderr)
    else:
        print(f"compare_traces: {len(names)} traces agree with their regeneration (header and "
              f"flags identical; t {T_TOL_S:g} s, gyr {GYR_TOL_RAD_S:g} rad/s, acc "
              f"{ACC_TOL_M_S2:g} m/s^2, mag {MAG_TOL_UT:g} uT, quat {QUAT_TOL:g} up to sign)")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
