#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Fixed vs float filter on the committed traces: run qimu-replay --filter f32 and q30 (6D and
9D) on every tests/data/*.csv.gz and require the RMS orientation difference to stay within the
bound (issue target: 0.1 deg). usage: cf_q30_agreement.py REPLAY BOUND_DEG TRACE.csv.gz..."""
import csv
import gzip
import math
import os
import subprocess
import sys
import tempfile


def quats(path):
    """The estimate quaternions of a qimu-replay output trace (columns est_qw..est_qz)."""
    with open(path, newline="") as f:
        rows = csv.reader(line for line in f if not line.startswith("#"))
        col = {name: i for i, name in enumerate(next(rows))}
        idx = [col[f"est_q{c}"] for c in "wxyz"]
        return [tuple(float(r[i]) for i in idx) for r in rows]


def angle_deg(p, q):
    """Rotation angle of conj(p) q from its vector part (accurate for small angles)."""
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    x = w1 * x2 - x1 * w2 - y1 * z2 + z1 * y2
    y = w1 * y2 - y1 * w2 - z1 * x2 + x1 * z2
    z = w1 * z2 - z1 * w2 - x1 * y2 + y1 * x2
    return math.degrees(2.0 * math.asin(min(1.0, math.sqrt(x * x + y * y + z * z))))


def main(argv):
    if len(argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    replay, bound, traces = argv[1], float(argv[2]), argv[3:]
    worst, failed = 0.0, []
    with tempfile.TemporaryDirectory() as tmp:
        for trace in traces:
            name = os.path.basename(trace).replace(".csv.gz", "")
            plain = os.path.join(tmp, name + ".csv")
            with gzip.open(trace, "rb") as src, open(plain, "wb") as dst:
                dst.write(src.read())
            for mode in ("6d", "9d"):
                out = {}
                for flt in ("f32", "q30"):
                    out[flt] = os.path.join(tmp, f"{name}.{mode}.{flt}.csv")
                    subprocess.run([replay, "--filter", flt, "--mode", mode, plain, "-o",
                                    out[flt]], check=True)
                a, b = quats(out["f32"]), quats(out["q30"])
                if len(a) != len(b) or not a:
                    failed.append(f"{name} {mode}: {len(a)} vs {len(b)} rows")
                    continue
                err = [angle_deg(p, q) for p, q in zip(a, b)]
                rms = math.sqrt(sum(e * e for e in err) / len(err))
                worst = max(worst, rms)
                print(f"  {name:24s} {mode}: rms {rms:.5f} deg, max {max(err):.5f} deg")
                if not rms <= bound:
                    failed.append(f"{name} {mode}: rms {rms:.5f} deg > {bound} deg")
    if failed:
        print("cf_q30 vs cf_f32 FAILED: " + "; ".join(failed), file=sys.stderr)
        return 1
    print(f"cf_q30 vs cf_f32: {len(traces)} traces, 6D and 9D, worst rms {worst:.5f} deg "
          f"<= {bound} deg")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
