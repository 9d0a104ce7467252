# SPDX-License-Identifier: MIT
"""The phase firmware (bench/firmware/phases.c) in qemu with the counting plugin: one region per
update; per implementation, mode, sequence and phase the maximum, the 99th percentile (nearest
rank) and the median of the instructions per update, minus the per-update harness overhead
(the null case through the same loop, which must cost the same at every update)."""
import json
import math
import os

from common import BenchError, record, run
from qemu_target import qemu_command, symbols


def percentile(sorted_values, p):
    """Nearest-rank percentile: the smallest value with at least p % of the values <= it."""
    k = max(1, math.ceil(p / 100.0 * len(sorted_values)))
    return sorted_values[k - 1]


def median(sorted_values):
    n = len(sorted_values)
    mid = n // 2
    return sorted_values[mid] if n % 2 else 0.5 * (sorted_values[mid - 1] + sorted_values[mid])


def parse(text):
    null, seqs, stacks = None, [], {}
    for line in text.splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "null":
            null = (int(f[1]), int(f[2]))
        elif f[0] == "seq":
            seqs.append({"region": int(f[1]), "impl": f[2], "mode": f[3], "seq": f[4],
                         "n": int(f[5])})
        elif f[0] == "stack":
            stacks[(f[1], f[2], f[3])] = int(f[4])
    if null is None or "end" not in text.split():
        raise BenchError("the phase firmware did not run to the end:\n" + text[-2000:])
    return null, seqs, stacks


def run_phases(elf, target, plugin, qemu_timeout):
    syms = symbols(elf, target)
    counts_path = os.path.join(os.path.dirname(elf), "regions.txt")
    res = run(qemu_command(target, elf, plugin, syms, counts_path), timeout=qemu_timeout)
    text = res.stdout + res.stderr
    with open(os.path.join(os.path.dirname(elf), "firmware.txt"), "w") as fh:
        fh.write(text)
    counts = []
    with open(counts_path) as fh:
        for line in fh:
            f = line.split()
            if f[0] == "region":
                if int(f[1]) != len(counts):
                    raise BenchError(f"{elf}: region {f[1]} out of order")
                counts.append(int(f[2]))
            elif f[0] == "error":
                raise BenchError(f"{target}: plugin: {line.strip()}")
    return parse(text), counts


def measure_phases(out, targets, plugin, records, qemu_timeout=900):
    """Every phase ELF that exists (phase-<contract>/<target>/phases.elf); returns the phase
    layout (phases.json) or None when there is no phase firmware."""
    path = os.path.join(out, "phases.json")
    if not os.path.exists(path):
        return None
    with open(path) as fh:
        layout = json.load(fh)
    seq_phases = {s["name"]: s["phases"] for s in layout["sequences"]}
    for contract in ("off", "fast"):
        for target in targets:
            elf = os.path.join(out, f"phase-{contract}", target, "phases.elf")
            if not os.path.exists(elf):
                continue
            (null, seqs, stacks), counts = run_phases(elf, target, plugin, qemu_timeout)
            first, n = null
            overhead = set(counts[first:first + n])
            if len(overhead) != 1:
                raise BenchError(f"{target} {contract}: the null update's count varies: "
                                 f"{sorted(overhead)}")
            base = overhead.pop()
            null_stack = stacks.get(("harness-null", "none", layout["sequences"][0]["name"]), 0)
            for s in seqs:
                per_update = [c - base for c in counts[s["region"]:s["region"] + s["n"]]]
                extra = {"contract": contract, "seq": s["seq"]}
                for ph in seq_phases[s["seq"]]:
                    v = sorted(per_update[ph["start"]:ph["start"] + ph["n"]])
                    for metric, value in (("phase_insn_max", v[-1]),
                                          ("phase_insn_p99", percentile(v, 99)),
                                          ("phase_insn_median", median(v))):
                        record(records, s["impl"], target, s["mode"], metric, value,
                               phase=ph["name"], n=ph["n"], **extra)
                record(records, s["impl"], target, s["mode"], "phase_insn_max", max(per_update),
                       phase="all", n=s["n"], **extra)
                used = stacks.get((s["impl"], s["mode"], s["seq"]))
                if used is not None:
                    record(records, s["impl"], target, s["mode"], "phase_stack_bytes_measured",
                           used - null_stack, phase="all", **extra)
    summarize(records)
    return layout


def summarize(records):
    """Over every sequence (seq "all"): the first update's maximum, the maximum of every other
    phase (phase "after-first"), and the deepest measured stack."""
    worst = {}
    for r in records:
        if r["metric"] not in ("phase_insn_max", "phase_stack_bytes_measured") or \
                r.get("seq") in (None, "all") or r["phase"] == "all" and \
                r["metric"] == "phase_insn_max":
            continue
        phase = r["phase"] if r["phase"] in ("first", "all") else "after-first"
        key = (r["impl"], r["target"], r["mode"], r["metric"], phase, r["contract"])
        worst[key] = max(worst.get(key, r["value"]), r["value"])
    for (impl, target, mode, metric, phase, contract), v in worst.items():
        record(records, impl, target, mode, metric, v, seq="all", phase=phase,
               contract=contract)
