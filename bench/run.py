#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Run the qimu benchmark on what `make bench-build` produced and write the results.

On target: the bench firmware runs in qemu-system-arm with our instruction-counting plugin;
every case's count minus the null case's count, divided by the number of updates, is its
instructions per update. The firmware's replay printout is compared with the host build's.
On the host: instructions per update under callgrind, median ns per update (optional).
Footprint: section sizes per module and of minimal linked firmware, static worst-case stack of
the update path (-fstack-usage plus the call graph of the linked firmware), state bytes.
Standard library only.

The parts: measure.py (one run's figures) with qemu_target.py (the firmware in qemu), stack.py
(static stack analysis) and host_bench.py (the host program, callgrind); budgets.py (the check
of make test-budgets); report.py (docs/performance.md); impls.py (ours and the peers);
common.py (targets, records, running tools). This file is the command line.
"""
import argparse
import json
import os
import sys

from budgets import check_budgets
from common import BenchError
from impls import peer_status
from measure import measure
from report import write_report


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="bench build directory")
    ap.add_argument("--lists", default="", help="case lists with a minimal firmware")
    ap.add_argument("--lib-src", default="", help="library module names")
    ap.add_argument("--peers", help="peer fetch status file")
    ap.add_argument("--host-timing", action="store_true", help="measure host ns per update")
    ap.add_argument("--reps", type=int, default=301, help="timing repetitions (default: %(default)s)")
    ap.add_argument("--callgrind", action="store_true", help="host instructions via callgrind")
    ap.add_argument("--cycles", action="store_true",
                    help="estimated cycles from the plugin's instruction histogram")
    ap.add_argument("--report", help="write this Markdown report")
    ap.add_argument("--command", default="make bench", help="command named in the report")
    ap.add_argument("--budgets", help="check the records against this budget file")
    ap.add_argument("--trace-check", help="records of bench/check/trace_check.py (JSON)")
    ap.add_argument("--host-rates", help="records of bench/host_rates.py (JSON)")
    ap.add_argument("--skipped", help="bench/preflight.sh notes: what this run does not measure")
    args = ap.parse_args()
    if args.reps < 1:
        ap.error("--reps must be positive")
    try:
        records, failures, notes, _ = measure(args)
    except BenchError as e:
        print(f"bench: {e}", file=sys.stderr)
        return 1
    extra = {}
    if args.trace_check:
        with open(args.trace_check) as fh:
            extra["trace_check"] = json.load(fh)
        records += extra["trace_check"]
    if args.host_rates:
        with open(args.host_rates) as fh:
            hr = json.load(fh)
        extra["host_rates"] = hr["records"]
        records += hr["records"]
        notes += [f"host throughput: {n}" for n in hr.get("notes", [])]
    phases_json = os.path.join(args.out, "phases.json")
    if os.path.exists(phases_json):
        with open(phases_json) as fh:
            extra["phase_layout"] = json.load(fh)
    if args.skipped:
        with open(args.skipped) as fh:
            extra["skipped"] = [line.split(" ", 2)[2].strip() for line in fh
                                if line.startswith("skip ")]
    with open(os.path.join(args.out, "results.json"), "w") as fh:
        json.dump(records, fh, indent=1)
    peers_status = peer_status(args.peers, args.lists.split()) if args.peers else []
    if args.report:
        write_report(args.report, records, notes, peers_status, args.command, extra)
    status = 0
    for f in failures:
        print(f"FAIL: {f}", file=sys.stderr)
        status = 1
    if args.budgets:
        bad, lines = check_budgets(args.budgets, records)
        print("\n".join(lines))
        for b in bad:
            print(f"FAIL: budget: {b}", file=sys.stderr)
            status = 1
    n = len(records)
    print(f"bench: {n} records in {os.path.join(args.out, 'results.json')}"
          + (f", report {args.report}" if args.report else ""))
    return status


if __name__ == "__main__":
    sys.exit(main())
