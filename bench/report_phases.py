# SPDX-License-Identifier: MIT
"""The phase sections of docs/performance.md: per phase the maximum, 99th percentile and median
instructions per update of every implementation (bench/phases.py), the contraction rows, the
measured stack over the sequences, and the issue's targets against them."""
from common import TARGET_LABEL


def fmt(v, digits=0):
    if v is None:
        return "–"
    return f"{v:,.{digits}f}"


class PhaseIndex:
    """Phase records by (impl, target, mode, metric, seq, phase, contract)."""

    def __init__(self, records):
        self.idx = {}
        self.impls = []
        self.targets = []
        for r in records:
            if not r["metric"].startswith("phase_"):
                continue
            self.idx[(r["impl"], r["target"], r["mode"], r["metric"], r["seq"], r["phase"],
                      r["contract"])] = r["value"]
            if (r["impl"], r["mode"]) not in self.impls:
                self.impls.append((r["impl"], r["mode"]))
            if r["target"] not in self.targets:
                self.targets.append(r["target"])

    def get(self, impl, target, mode, metric, seq, phase, contract="off"):
        return self.idx.get((impl, target, mode, metric, seq, phase, contract))


def phase_sections(records, layout):
    if layout is None:
        return []
    px = PhaseIndex(records)
    if not px.impls:
        return []
    seqs = layout["sequences"]
    lines = ["", "## Per phase: the worst case, not the average", "",
             "The phase firmware (bench/firmware/phases.c) runs every 6D / 9D filter from init "
             "through realistic sequences (bench/gen_inputs.py --phases, "
             f"{layout['rate_hz']} Hz, int16 counts of a 2000 deg/s, 16 g sensor, so over-range "
             "saturates as on a real part; the samples are expanded to each filter's units "
             "outside the counted region), every update counted on its own by the same plugin; "
             "per phase the maximum, the 99th percentile (nearest rank) and the median, minus "
             "the per-update harness overhead (the empty update through the same loop, the same "
             "count at every update). 9D cases get the magnetometer when the sample has a new "
             "one. Sequences and phases (samples):", ""]
    for s in seqs:
        lines.append(f"- `{s['name']}` ({s['samples']} samples"
                     + (f", magnetometer every {s['mag_every']}th sample" if s["mag_every"] > 1
                        else "") + "): "
                     + ", ".join(f"{p['name']} {p['n']}" for p in s["phases"]))
    lines += ["", "`first` is the first update after init; `stop` the 2 s after the motion ends "
              "(over 0.2 s), before and while rest is declared; `rest-mean` the next 3 s "
              "(qimu's rest-phase bias mean forming); `restart` the first 0.5 s of motion after "
              "a rest; `over-range` a 40 rad/s spin (clipped at 2000 deg/s) with 20 g impacts "
              "(clipped at 16 g). Built with `-ffp-contract=off` (the library's own build: "
              "`-std=c99`); the contraction section compares with `fast`.", ""]
    lines += summary_table(px)
    for t in px.targets:
        lines += ["", f"### Every phase on {TARGET_LABEL.get(t, t)} (max / p99 / median)", "",
                  "| impl | mode | " + " | ".join(s["name"] for s in seqs) + " |",
                  "|---|---|" + "---|" * len(seqs)]
        for impl, mode in px.impls:
            cells = []
            for s in seqs:
                parts = []
                for p in s["phases"]:
                    mx = px.get(impl, t, mode, "phase_insn_max", s["name"], p["name"])
                    p99 = px.get(impl, t, mode, "phase_insn_p99", s["name"], p["name"])
                    med = px.get(impl, t, mode, "phase_insn_median", s["name"], p["name"])
                    if mx is None:
                        continue
                    parts.append(f"{p['name']} {fmt(mx)}" if p["n"] == 1 else
                                 f"{p['name']} {fmt(mx)} / {fmt(p99)} / {fmt(med)}")
                cells.append("<br>".join(parts) or "–")
            lines.append(f"| {impl} | {mode} | " + " | ".join(cells) + " |")
    lines += contraction_section(px)
    lines += stack_section(px)
    return lines


def summary_table(px):
    lines = ["| impl | mode | " + " | ".join(
        f"{TARGET_LABEL.get(t, t)} first | {TARGET_LABEL.get(t, t)} max after first"
        for t in px.targets) + " |", "|---|---|" + "---:|---:|" * len(px.targets)]
    for impl, mode in px.impls:
        cells = []
        for t in px.targets:
            cells.append(fmt(px.get(impl, t, mode, "phase_insn_max", "all", "first")))
            cells.append(fmt(px.get(impl, t, mode, "phase_insn_max", "all", "after-first")))
        lines.append(f"| {impl} | {mode} | " + " | ".join(cells) + " |")
    return lines


def float_impls(px):
    return [(i, m) for i, m in px.impls
            if any(px.get(i, t, m, "phase_insn_max", "all", "after-first", "fast") is not None
                   for t in px.targets) and not i.startswith("qimu-q30")]


def worst_ratio(px, target, mode, contract, ours="qimu-f32", peer="fusion"):
    """The largest ours / peer ratio of the phase maxima over every phase of every sequence."""
    worst = None
    for k, v in px.idx.items():
        impl, t, m, metric, seq, phase, c = k
        if impl != ours or t != target or m != mode or metric != "phase_insn_max" or \
                c != contract or seq == "all" or phase == "all":
            continue
        pv = px.get(peer, t, m, metric, seq, phase, c)
        if pv:
            r = v / pv
            if worst is None or r > worst[0]:
                worst = (r, seq, phase, v, pv)
    return worst


def contraction_section(px):
    impls = float_impls(px)
    if not impls:
        return []
    lines = ["", "### Floating-point contraction: `-ffp-contract=off` and `fast`", "",
             "Every source (the library, the peers, the case adapters) built twice, once with "
             "`-ffp-contract=off` (no a*b+c fused unless written as `fmaf()`; what `-std=c99` "
             "gives) and once with `-ffp-contract=fast` (GCC may fuse any a*b+c, what "
             "`-std=gnu99` gives), with the same `-O2` and target flags. qimu calls `fmaf()` "
             "itself where it wants a fused multiply-add, so it fuses in both builds; the peers "
             "fuse only in `fast`. On the Cortex-M0+ (soft float) there is no fused instruction "
             "and the two builds are the same code. Median over the main motion phase, maximum "
             "over every phase after the first update.", "",
             "| impl | mode | target | median motion off | median motion fast | max off | "
             "max fast |", "|---|---|---|---:|---:|---:|---:|"]
    for t in px.targets:
        for impl, mode in impls:
            row = [fmt(px.get(impl, t, mode, "phase_insn_median", "motion-rest-motion",
                              "motion", c), 1) for c in ("off", "fast")]
            row += [fmt(px.get(impl, t, mode, "phase_insn_max", "all", "after-first", c))
                    for c in ("off", "fast")]
            lines.append(f"| {impl} | {mode} | {TARGET_LABEL.get(t, t)} | " + " | ".join(row)
                         + " |")
    rat = []
    for t in px.targets:
        for mode in ("6d", "9d"):
            for c in ("off", "fast"):
                w = worst_ratio(px, t, mode, c)
                if w:
                    rat.append(f"| {TARGET_LABEL.get(t, t)} | {mode} | {c} | {w[0]:.2f} | "
                               f"{w[1]} / {w[2]} ({fmt(w[3])} vs {fmt(w[4])}) |")
    if rat:
        lines += ["", "qimu-f32 / Fusion, the largest ratio of the per-phase maxima over every "
                  "phase of every sequence (first update included), each built with the same "
                  "contraction:", "",
                  "| target | mode | contraction | worst ratio | in (qimu-f32 vs Fusion) |",
                  "|---|---|---|---:|---|"] + rat
    return lines


def stack_section(px):
    lines = ["", "### Stack measured over the phase sequences", "",
             "Deepest use of a painted stack over all updates of every sequence (init not "
             "included), minus the harness, bytes; `-ffp-contract=off` build.", "",
             "| impl | mode | " + " | ".join(TARGET_LABEL.get(t, t) for t in px.targets) + " |",
             "|---|---|" + "---:|" * len(px.targets)]
    for impl, mode in px.impls:
        lines.append(f"| {impl} | {mode} | " + " | ".join(
            fmt(px.get(impl, t, mode, "phase_stack_bytes_measured", "all", "all"))
            for t in px.targets) + " |")
    return lines


def exceeding(px, impl, target, mode, limit, layout):
    """Phases (all but the first update) whose maximum exceeds @p limit, with by how much."""
    out = []
    for s in layout["sequences"]:
        for p in s["phases"]:
            if p["name"] == "first":
                continue
            v = px.get(impl, target, mode, "phase_insn_max", s["name"], p["name"])
            if v is not None and v > limit:
                out.append(f"{s['name']}/{p['name']} {fmt(v)} (+{fmt(v - limit)})")
    return out


def target_notes(records, layout):
    """The closing note's lines on issue 15's targets, measured in this run."""
    px = PhaseIndex(records)
    if layout is None or not px.impls:
        return []
    lines = []
    for mode in ("6d", "9d"):
        for c in ("off", "fast"):
            w = worst_ratio(px, "cortex-m4f", mode, c)
            ours = px.get("qimu-f32", "cortex-m4f", mode, "phase_insn_max", "all", "after-first", c)
            theirs = px.get("fusion", "cortex-m4f", mode, "phase_insn_max", "all", "after-first", c)
            if w:
                overall = (f"; the largest update after the first, any phase: {fmt(ours)} vs "
                           f"{fmt(theirs)} ({ours / theirs:.2f}x)" if ours and theirs else "")
                lines.append(f"- Target Cortex-M4F float <= 0.9x Fusion per {mode.upper()} "
                             f"update, every phase's maximum, both `-ffp-contract={c}`: worst "
                             f"phase {w[0]:.2f}x ({w[1]}/{w[2]}: {fmt(w[3])} vs {fmt(w[4])})"
                             f"{overall}: " + ("met." if w[0] <= 0.9 else "NOT met."))
    for mode, limit in (("6d", 2000), ("9d", 2600)):
        v = px.get("qimu-q30", "cortex-m0plus", mode, "phase_insn_max", "all", "after-first")
        first = px.get("qimu-q30", "cortex-m0plus", mode, "phase_insn_max", "all", "first")
        if v is None:
            continue
        over = exceeding(px, "qimu-q30", "cortex-m0plus", mode, limit, layout)
        lines.append(f"- Target Cortex-M0+ fixed point {mode.upper()} <= {limit:,} in every "
                     f"phase: max {fmt(v)}, " + ("met" if v <= limit else "NOT met")
                     + f"; the first update costs {fmt(first)}"
                     + (f"; phases above {limit:,}: " + "; ".join(over) if over else "") + ".")
    for impl, limit in (("qimu-f32", 160), ("qimu-q30", 256)):
        vals = [(t, m, px.get(impl, t, m, "phase_stack_bytes_measured", "all", "all"))
                for t in px.targets for m in ("6d", "9d")]
        vals = [(t, m, v) for t, m, v in vals if v is not None]
        if vals:
            worst = max(v for _, _, v in vals)
            lines.append(f"- Target {impl} update stack <= {limit} bytes, measured: "
                         + ", ".join(f"{TARGET_LABEL.get(t, t)} {m} {v}" for t, m, v in vals)
                         + (": met." if worst <= limit else ": NOT met."))
    return lines
