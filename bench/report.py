# SPDX-License-Identifier: MIT
"""The Markdown report (docs/performance.md) from the records of a run."""
import json
import os

from common import F32_REPLAY_TOL, TARGET_LABEL, TARGETS, record_key
from impls import WIRE_FRAME_BYTES, WIRE_IMPL
from report_phases import phase_sections, target_notes


def fmt(v, digits=0):
    if v is None:
        return "–"
    return f"{v:,.{digits}f}"


def write_report(path, records, notes, peers_status, command, extra):
    idx = {}
    for r in records:
        if "seq" not in r:
            idx[(r["impl"], r["target"], r["mode"], r["metric"])] = r["value"]
    full = {record_key(r): r["value"] for r in records}
    cases = []
    for r in records:
        if r["metric"] == "insn_per_update" and r["target"] == "cortex-m4f" \
                and r["impl"] != "harness-null":
            cases.append((r["impl"], r["mode"]))
    get = lambda i, t, m, k: idx.get((i, t, m, k))
    lines = ["<!-- SPDX-License-Identifier: MIT -->", "# Performance", "",
             f"Produced by `{command}` (bench/run.py); the raw records are in "
             "`build/bench/results.json`.", "",
             "Every implementation runs the same seeded input sequence (bench/gen_inputs.py: "
             "512 samples at 100 Hz of smooth random motion, noisy gyro with bias, accelerometer "
             "and magnetometer), with the same flags: the library's own (`-O2`, `-std=c99`, "
             "on Cortex-M `-ffunction-sections -fdata-sections`), peers built with the same "
             "optimisation and target flags (`-std=c99` / `-std=c++14`, so no implicit FMA "
             "contraction anywhere: `-ffp-contract=off`; the phase section below has every float "
             "implementation built with `-ffp-contract=off` and with `-ffp-contract=fast`), VQF with `VQF_SINGLE_PRECISION` (float like every other "
             "case). 384 warm-up samples (Fusion's start-up ramp is 3 s) are run before the 128 "
             "measured ones.", "",
             "Instructions per update are exact counts: on target by our qemu TCG plugin "
             "(bench/plugin/insn_count.c) between two marker functions, on the host by valgrind "
             "callgrind. Each figure is (count of the case's loop - count of the same loop "
             "calling an empty update) / 128, so it is the cost of one call of the case's "
             "update adapter (argument loads, call, the update itself), not of the bench loop. "
             "Cortex-M0+ code (`-mcpu=cortex-m0plus`, soft float) runs on qemu's `microbit` "
             "(Cortex-M0, the same ARMv6-M instruction set); Cortex-M4F on `mps2-an386`. "
             "RV32IMC (ESP32-C3, CH32V, GD32V class; `-march=rv32imc -mabi=ilp32`, soft float, "
             "Debian's gcc-riscv64-unknown-elf with picolibc, whose libgcc and libm are its "
             "rv32im build) runs on qemu-system-riscv32 `virt` with the same plugin "
             "(ports/riscv: startup and memory map); Debian's toolchain has no C++ library for "
             "it, so VQF and BasicVQF are not built there.", ""]
    lines += ["## Instructions per update", "",
              "| impl | mode | Cortex-M4F | Cortex-M0+ | RV32IMC | host (callgrind) | host ns | "
              "state bytes (M4F) |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for impl, mode in cases:
        lines.append(f"| {impl} | {mode} | {fmt(get(impl, 'cortex-m4f', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'cortex-m0plus', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'rv32imc', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'host', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'host', mode, 'ns_per_update'), 1)} "
                     f"| {fmt(get(impl, 'cortex-m4f', mode, 'state_bytes'))} |")
    null4 = get("harness-null", "cortex-m4f", "none", "insn_per_update")
    null0 = get("harness-null", "cortex-m0plus", "none", "insn_per_update")
    nullr = get("harness-null", "rv32imc", "none", "insn_per_update")
    lines += ["", f"Harness loop overhead removed from every figure: {fmt(null4, 1)} "
              f"(M4F), {fmt(null0, 1)} (M0+) and {fmt(nullr, 1)} (RV32IMC) instructions per "
              "update. Host ns are medians "
              "of repeated runs with all cases interleaved in the same run, minus the empty "
              "loop; they vary with the machine and are reported, never asserted.", ""]
    if any(mode.endswith("-rest") or mode.endswith("-rest-mean") for _, mode in cases):
        lines += ["The modes `6d` and `9d` are in motion (the bench inputs: rotations with noise "
                  "and a gyro bias). `6d-rest` and `9d-rest` feed a still, tilted sensor with a "
                  "gyro bias, so that rest is declared in the warm-up and every measured update "
                  "takes the at-rest path (the rest-phase bias mean at gain dt / rest_tau_s); "
                  "`6d-rest-mean` sets rest_tau_s to 8 s, so that the measured updates fall "
                  "while that mean still forms (gain dt / t_in, a division). "
                  "bench/cases/qimu.c.", ""]
    ratios = [r for r in records if r["metric"] == "ns_ratio"]
    if ratios:
        peers = sorted({(r["peer"], r["peer_mode"]) for r in ratios})
        lines += ["## Host time relative to the peers (same run)", "",
                  "| impl | mode | " + " | ".join(f"/ {p} {m}" for p, m in peers) + " |",
                  "|---|---|" + "---:|" * len(peers)]
        for impl, mode in cases:
            if not impl.startswith("qimu"):
                continue
            vals = {(r["peer"], r["peer_mode"]): r["value"] for r in ratios
                    if r["impl"] == impl and r["mode"] == mode}
            lines.append(f"| {impl} | {mode} | " +
                         " | ".join(fmt(vals.get(p), 2) for p in peers) + " |")
        lines.append("")
    lines += ["## Footprint", "",
              "| impl | mode | stack M4F | stack M0+ | stack measured M4F / M0+ | "
              "state M0+ | state host |", "|---|---|---:|---:|---:|---:|---:|"]
    for impl, mode in cases:
        lines.append(f"| {impl} | {mode} | {fmt(get(impl, 'cortex-m4f', mode, 'stack_bytes'))} "
                     f"| {fmt(get(impl, 'cortex-m0plus', mode, 'stack_bytes'))} "
                     f"| {fmt(get(impl, 'cortex-m4f', mode, 'stack_bytes_measured'))} / "
                     f"{fmt(get(impl, 'cortex-m0plus', mode, 'stack_bytes_measured'))} "
                     f"| {fmt(get(impl, 'cortex-m0plus', mode, 'state_bytes'))} "
                     f"| {fmt(get(impl, 'host', mode, 'state_bytes'))} |")
    lines += ["", "Stack: worst case of the update path in bytes, from `-fstack-usage` frames "
              "(prologue analysis of the disassembly for library code without .su, e.g. "
              "libgcc's soft float) over the call graph of the linked firmware; measured: "
              "deepest use of a painted stack during the replay, minus the harness. "
              "State: `sizeof` of everything the update needs (Fusion: AHRS + bias; VQF: the "
              "whole object).", "",
              "| impl | linked .text M4F | .data M4F | linked .text M0+ | .data M0+ |",
              "|---|---:|---:|---:|---:|"]
    impls = sorted({r["impl"] for r in records if r["metric"] == "linked_text_bytes"})
    for impl in impls:
        lines.append(f"| {impl} | {fmt(get(impl, 'cortex-m4f', 'all', 'linked_text_bytes'))} "
                     f"| {fmt(get(impl, 'cortex-m4f', 'all', 'linked_data_bytes'))} "
                     f"| {fmt(get(impl, 'cortex-m0plus', 'all', 'linked_text_bytes'))} "
                     f"| {fmt(get(impl, 'cortex-m0plus', 'all', 'linked_data_bytes'))} |")
    lines += ["", "Linked: a minimal firmware (bench/firmware/minimal.c: init + one update of "
              "each of the implementation's cases, `--gc-sections`, newlib-nano, libm, "
              "libgcc) minus the same firmware without any implementation "
              f"({fmt(get('startup', 'cortex-m4f', '-', 'firmware_text_bytes'))} bytes .text "
              f"on M4F, {fmt(get('startup', 'cortex-m0plus', '-', 'firmware_text_bytes'))} on "
              "M0+). It includes what the update pulls in from the C library (soft-float "
              "helpers on M0+, sqrtf's errno path). qimu-f32: the float filter and core (all "
              "its cases); qimu-q30: the fixed-point quaternion core (integrate, core6d); "
              "qimu-q30-cf: the fixed-point filter (6d, 9d), started from a configuration "
              "made on the host by `qimu config --q30` (bench/cases/cf_q30_config.h), so with "
              "no float code at all (no soft-float helper on M0+); "
              "qimu-wire: the encoders of the four frame types.", "",
              "| module | impl | .text/.data/.bss M4F | .text/.data/.bss M0+ |",
              "|---|---|---:|---:|"]
    mods = {}
    for r in records:
        if r["metric"].startswith("module_"):
            mods.setdefault((r["module"], r["impl"]), {})[(r["target"], r["metric"])] = r["value"]
    for (mod, impl), v in sorted(mods.items()):
        cell = lambda t: "/".join(str(v.get((t, f"module_{k}_bytes"), "–"))
                                  for k in ("text", "data", "bss"))
        lines.append(f"| {mod} | {impl} | {cell('cortex-m4f')} | {cell('cortex-m0plus')} |")
    lines += ["", "## On-target replay vs host (bench inputs)", "",
              "The firmware prints the quaternion after each of the 128 measured steps; the "
              "host build of the same sources prints the same. Fixed point must match bit for "
              f"bit; float within {F32_REPLAY_TOL:g} per component.", "",
              "| impl | mode | max abs diff M4F | max abs diff M0+ | max abs diff RV32IMC |",
              "|---|---|---:|---:|---:|"]
    diff = lambda v: "–" if v is None else f"{v:.3g}"
    for impl, mode in cases:
        lines.append(f"| {impl} | {mode} | " + " | ".join(
            diff(get(impl, t, mode, "replay_max_abs_diff"))
            for t in ("cortex-m4f", "cortex-m0plus", "rv32imc")) + " |")
    lines += phase_sections(records, extra.get("phase_layout"))
    lines += cycles_section(cases, get)
    lines += wire_section(records, get)
    lines += trace_check_section(extra.get("trace_check", []))
    lines += host_rates_section(extra.get("host_rates", []))
    lines += ["", "## Peers", ""]
    lines += [f"- {s}" for s in peers_status] or ["- no peer status (peers not fetched)"]
    lines += [f"- {n}" for n in notes]
    lines += [f"- Not measured in this run: {n}" for n in extra.get("skipped", [])]
    lines += ["- Fusion: one update = FusionBiasUpdate + FusionAhrsUpdate(NoMagnetometer), with the "
              "settings of Fusion's README example (gain 0.5, 2000 deg/s range, 10 deg "
              "acceleration/magnetic rejection, 5 s timeout); its cost depends on these "
              "settings. VQF/BasicVQF: default parameters, `VQF_SINGLE_PRECISION`.",
              "- Madgwick (2010 report) and Mahony (Mahony, Hamel, Pflimlin 2008) are the plain "
              "reference implementations in bench/peers/, written from the papers.", ""]
    lines += closing_note(get, full, records, extra.get("phase_layout"))
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def cycles_section(cases, get):
    if get(cases[0][0], "cortex-m4f", cases[0][1], "cycles_est_low_per_update") is None:
        return []
    lines = ["", "## Estimated cycles per update (an ESTIMATE, not a measurement)", "",
             "From the plugin's per-instruction histogram of the same runs (`hist=1`), each "
             "instruction charged its documented cycles (bench/cycles.py: Cortex-M4 TRM "
             "table 3-1 and FPU table 7-1; Cortex-M0+ TRM table 3-1), taken branches as often "
             "as they were taken, zero wait states, minus the empty loop. Cortex-M4F: a range "
             "(pipeline refill P = 1..3 cycles per taken branch, load/store pipelining, IT "
             "folding, SDIV/UDIV 2..12). Cortex-M0+: single-cycle multiplier. Real parts add "
             "flash wait states (e.g. at 48+ MHz) and bus contention.", "",
             "| impl | mode | M4F cycles (low - high) | M4F cycles / insn | M0+ cycles | "
             "M0+ cycles / insn |", "|---|---|---:|---:|---:|---:|"]
    for impl, mode in cases:
        lo = get(impl, "cortex-m4f", mode, "cycles_est_low_per_update")
        hi = get(impl, "cortex-m4f", mode, "cycles_est_high_per_update")
        m0 = get(impl, "cortex-m0plus", mode, "cycles_est_low_per_update")
        i4 = get(impl, "cortex-m4f", mode, "insn_per_update")
        i0 = get(impl, "cortex-m0plus", mode, "insn_per_update")
        if lo is None:
            continue
        lines.append(f"| {impl} | {mode} | {fmt(lo)} - {fmt(hi)} | "
                     f"{fmt(lo / i4, 2)} - {fmt(hi / i4, 2)} | {fmt(m0)} | {fmt(m0 / i0, 2)} |"
                     if i4 and i0 and m0 is not None else f"| {impl} | {mode} | – | – | – | – |")
    return lines


def wire_section(records, get):
    modes = [r["mode"] for r in records if r["impl"] == WIRE_IMPL and
             r["metric"] == "insn_per_frame" and r["target"] == "cortex-m4f"]
    if not modes:
        return []
    lines = ["", "## Wire encoder: instructions per frame", "",
             "One frame = `qimu_wire_encode_<type>()` (header, body, CRC-32C, COBS, "
             "delimiter) into a buffer, with the message filled from the bench sample first "
             "(bench/cases/wire.c; the orientation frame sends the sample's true orientation in "
             "Q2.30), minus the empty loop, averaged over the 128 measured frames (COBS's work "
             "depends on the bytes). The encoder makes one pass from the fields to the stuffed "
             "bytes: each payload word goes into the CRC-32C through a 256-entry table (1,024 "
             "bytes of const data, in flash; `-DQIMU_WIRE_CRC_NIBBLE_TABLE` selects the "
             "64-byte nibble table, two lookups per byte) and is copied whole unless it holds a "
             "zero byte (lib/src/wire.c). The orientation and raw frames are encoded from their "
             "fields, the others from their packed bodies. The frame bytes on target equal the "
             "host's (replay column).", "",
             "| frame | bytes | Cortex-M4F | Cortex-M0+ | RV32IMC | host (callgrind) | host ns | "
             "stack M4F / M0+ | target bytes = host |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    for m in modes:
        same = all(get(WIRE_IMPL, t, m, "replay_max_abs_diff") in (0, None) for t in TARGETS)
        lines.append(f"| {m} | {WIRE_FRAME_BYTES.get(m, '–')} "
                     f"| {fmt(get(WIRE_IMPL, 'cortex-m4f', m, 'insn_per_frame'), 1)} "
                     f"| {fmt(get(WIRE_IMPL, 'cortex-m0plus', m, 'insn_per_frame'), 1)} "
                     f"| {fmt(get(WIRE_IMPL, 'rv32imc', m, 'insn_per_frame'), 1)} "
                     f"| {fmt(get(WIRE_IMPL, 'host', m, 'insn_per_frame'), 1)} "
                     f"| {fmt(get(WIRE_IMPL, 'host', m, 'ns_per_frame'), 1)} "
                     f"| {fmt(get(WIRE_IMPL, 'cortex-m4f', m, 'stack_bytes'))} / "
                     f"{fmt(get(WIRE_IMPL, 'cortex-m0plus', m, 'stack_bytes'))} "
                     f"| {'yes' if same else 'NO'} |")
    return lines


def trace_check_section(recs):
    if not recs:
        return []
    traces = sorted({r["trace"] for r in recs})
    steps = max(r["steps"] for r in recs)
    tol = max(r["tolerance"] for r in recs)
    lines = ["", "## On-target replay of recorded traces", "",
             f"bench/check/: the first {steps} samples of {', '.join(traces)} (tests/data, "
             "converted into a C array at build time) through qimu-f32 and qimu-q30, 6D and 9D, "
             "exactly as qimu-replay feeds them (per-row dt, Q formats via quat_q30_float.h), "
             "on every target in qemu and on the host; every step's quaternion and flags are "
             "compared (also `make test-target-replay`). Fixed point must match bit for bit, "
             f"float within {tol:g} per component. The last column compares with a host build "
             "whose cf_f32 takes the `fmaf()` path (FP_FAST_FMAF) that the Cortex-M4F's VFMA "
             "takes.", "",
             "| target | impl | mode | max abs diff vs host | words differing | flags differing "
             "| max diff vs host with fmaf |", "|---|---|---|---:|---:|---:|---:|"]
    agg = {}
    for r in recs:
        a = agg.setdefault((r["target"], r["impl"], r["mode"]), [0.0, 0, 0, 0.0, 0])
        a[0] = max(a[0], r["value"])
        a[1] += r["differing_words"]
        a[2] += r["differing_flags"]
        a[3] = max(a[3], r["fma_host_max_abs_diff"])
        a[4] += r["fma_host_differing_words"]
    for (t, i, m), a in sorted(agg.items(), key=lambda kv: (kv[0][0] != "cortex-m4f", kv[0])):
        lines.append(f"| {TARGET_LABEL[t]} | {i} | {m} | {a[0]:.3g} | {a[1]} | {a[2]} "
                     f"| {a[3]:.3g} ({a[4]} words) |")
    m4 = [a for (t, i, m), a in agg.items() if t == "cortex-m4f" and i == "qimu-f32"]
    m0 = [a for (t, i, m), a in agg.items() if t == "cortex-m0plus" and i == "qimu-f32"]
    fixed_exact = all(a[1] == 0 for (t, i, m), a in agg.items() if i == "qimu-q30")
    lines += ["", "Fixed point: " + ("bit-exact on every target." if fixed_exact
                                     else "NOT bit-exact (see the table).")]
    if m4:
        why = ("it matches the fmaf host build bit for bit, so fused multiply-add (one rounding "
               "per a*b+c instead of two) is the whole difference"
               if all(a[4] == 0 for a in m4) else
               "it does not match the fmaf host build either, so libm (newlib vs glibc) also "
               "contributes")
        lines.append(f"Float on Cortex-M4F: max {max(a[0] for a in m4):.3g}; {why}.")
    if m0:
        lines.append("Float on Cortex-M0+ (soft float, no FMA, newlib's libm): "
                     + ("bit-exact with the host." if all(a[1] == 0 for a in m0) else
                        f"max {max(a[0] for a in m0):.3g} (libm differences)."))
    rv = [a for (t, i, m), a in agg.items() if t == "rv32imc" and i == "qimu-f32"]
    if rv:
        lines.append("Float on RV32IMC (soft float, no FMA, picolibc's libm): "
                     + ("bit-exact with the host." if all(a[1] == 0 for a in rv) else
                        f"max {max(a[0] for a in rv):.3g} (libm differences)."))
    return lines


def host_rates_section(recs):
    if not recs:
        return []
    lines = ["", "## Host throughput (wall clock, reported, never asserted)", "",
             "These depend on the machine and on its load during the run (other jobs may share "
             "its cores); compare figures of the same run only.", ""]
    dec = [r for r in recs if r["metric"] == "frames_per_s"]
    if dec:
        d = dec[0]
        lines += [f"Python decoder (`qimu.wire`): a stream from the C encoder "
                  f"(`qimu-wire-emit --raw`: a raw and an orientation frame per sample, "
                  f"{d['frames']:,} frames, {d['bytes']:,} bytes) fed in 4096-byte reads; "
                  f"median of {d['runs']} runs. No peer decodes this protocol.", "",
                  "| what | frames/s |", "|---|---:|"]
        lines += [f"| {r['mode']} | {fmt(r['value'])} |" for r in dec]
    rep = [r for r in recs if r["metric"] == "replay_samples_per_s"]
    if rep:
        r0 = rep[0]
        peers = sorted({r["peer"] for r in recs if "peer" in r})
        lines += ["", f"`qimu-replay` over {r0['trace']} ({r0['samples']:,} samples), the whole "
                  "process (read the gzip CSV, filter, write the CSV to /dev/null), median of "
                  f"{r0['runs']} runs, every program once per round. `fusion-harness` is the "
                  "same job with x-io Fusion as the filter (bench/host/fusion_replay.c: gzip -dc, "
                  "fgets, strtod, the bench's Fusion case, printf of qimu-replay's columns), the "
                  "peer of qimu-replay as a program. `fusion` and `vqf`: their Python packages "
                  "on the same samples as `qimu eval` runs them, in memory (trace read before "
                  "timing), so that ratio compares a whole program with a library call and "
                  "favours the peers. qimu-replay reads and writes numbers through "
                  "ports/host/numfmt.c (the bytes and values of strtod and printf without their "
                  "arbitrary-precision work, which took 2/3 of its instructions: callgrind over "
                  "this trace, 238 M instructions before, 84 M after).", "",
                  "| impl | mode | samples/s | " + " | ".join(f"/ {p}" for p in peers) + " |",
                  "|---|---|---:|" + "---:|" * len(peers)]
        for r in rep:
            ratios = {x["peer"]: x["value"] for x in recs if x.get("peer") and
                      x["impl"] == r["impl"] and x["mode"] == r["mode"]}
            lines.append(f"| {r['impl']} | {r['mode']} | {fmt(r['value'])} | " +
                         " | ".join(fmt(ratios.get(p), 2) if r["impl"].startswith("qimu") else ""
                                    for p in peers) + " |")
    return lines


def closing_note(get, full, records, layout):
    lines = ["## Closing note", ""]
    f6 = get("fusion", "cortex-m4f", "6d", "insn_per_update")
    v6 = get("vqf", "cortex-m4f", "6d", "insn_per_update")
    ours = [(i, m) for (i, m) in (("qimu-f32", "6d"), ("qimu-f32", "9d"), ("qimu-q30", "6d"),
                                  ("qimu-q30", "9d"))
            if get(i, "cortex-m4f", m, "insn_per_update") is not None]
    if not ours:
        lines.append("The filter (6D/9D update) does not exist yet; the rows above for qimu are "
                     "the quaternion core's workloads (`integrate`: one exact gyro step; "
                     "`core6d`: integrate + rotate + normalize). For scale: "
                     + ", ".join(f"{n} {fmt(v, 0)}" for n, v in (
                         ("one qimu-f32 gyro step on M4F costs",
                          get("qimu-f32", "cortex-m4f", "integrate", "insn_per_update")),
                         ("a whole Fusion 6D update", f6), ("a VQF 6D update", v6))
                         if v is not None) + " instructions.")
    else:
        for i, m in ours:
            parts = []
            for t in ("cortex-m4f", "cortex-m0plus"):
                f = get("fusion", t, m, "insn_per_update")
                v = get("vqf", t, m, "insn_per_update")
                parts.append(f"{fmt(get(i, t, m, 'insn_per_update'), 1)} instructions on "
                             f"{TARGET_LABEL[t]} (Fusion {fmt(f, 1)}, VQF {fmt(v, 1)})")
            lines.append(f"- {i} {m}: " + "; ".join(parts) +
                         f"; state {fmt(get(i, 'cortex-m4f', m, 'state_bytes'))} bytes (Fusion "
                         f"{fmt(get('fusion', 'cortex-m4f', m, 'state_bytes'))}, VQF "
                         f"{fmt(get('vqf', 'cortex-m4f', m, 'state_bytes'))}); worst-case stack "
                         f"M4F {fmt(get(i, 'cortex-m4f', m, 'stack_bytes'))} bytes (Fusion "
                         f"{fmt(get('fusion', 'cortex-m4f', m, 'stack_bytes'))}, VQF "
                         f"{fmt(get('vqf', 'cortex-m4f', m, 'stack_bytes'))}).")
    lines += target_notes(records, layout)
    lines += replay_target(records)
    lines += target_lines(full)
    return lines + [""]


def replay_target(records):
    """Issue 15: qimu-replay at least as many samples/s as the Fusion harness (same mode)."""
    ratios = [r for r in records if r["metric"] == "replay_rate_ratio" and
              r.get("peer") == "fusion-harness"]
    if not ratios:
        return []
    worst = min(ratios, key=lambda r: r["value"])
    return [f"- Target qimu-replay >= the Fusion harness in samples/s (same trace, same mode, "
            f"wall clock of this run): lowest ratio {worst['value']:.2f} ({worst['impl']} "
            f"{worst['mode']}; " + ", ".join(f"{r['impl']} {r['mode']} {r['value']:.2f}"
                                           for r in ratios) + "), "
            + ("met." if worst["value"] >= 1.0 else "NOT met.")]


def target_lines(full):
    """The issue's targets in bench/budgets.json (basis "issue ... target"), against this
    run."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "budgets.json")
    try:
        with open(path) as fh:
            budgets = json.load(fh)["budgets"]
    except (OSError, ValueError, KeyError):
        return []
    out = []
    enforced = {record_key(b) for b in budgets if "pending" not in b and
                "target" not in b.get("basis", "")}
    for b in budgets:
        v = full.get(record_key(b))
        if "target" not in b.get("basis", "") or v is None or "phase" in b:
            continue  # the phase targets are in target_notes
        verdict = "met" if v <= b["max"] else f"NOT met, by {fmt(v - b['max'], 1)}"
        held = ("In CI this figure is held by the regression budget in bench/budgets.json, not "
                "by the target." if "pending" in b and record_key(b) in enforced else
                "Enforced in CI." if "pending" not in b else
                "No enforced budget in bench/budgets.json holds this figure yet.")
        out.append(f"- Target {b['impl']} {b['target']} {b['mode']} {b['metric']} <= {b['max']} "
                   f"({b['basis']}): measured {fmt(v, 1)}, {verdict}. {held}")
    return out
