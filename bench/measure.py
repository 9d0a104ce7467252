# SPDX-License-Identifier: MIT
"""Every figure of one run: on both targets (instructions, cycle estimates, stack, state,
replay against the host), footprint, and on the host (state, callgrind, ns per update)."""
import os
import shutil
import tempfile

import cycles
from common import ARM_TARGETS, F32_REPLAY_TOL, TARGETS, TOOL_PREFIX, record, run
from host_bench import callgrind_ir, compare_replay, host_list, host_replay
from impls import IMPL_MODULES, LIST_IMPLS, PEERS, WIRE_IMPL, per
from phases import measure_phases
from qemu_target import run_target
from stack import call_graph, read_su, worst_stack


def sizes(paths, target):
    out = run([TOOL_PREFIX[target] + "size"] + paths).stdout.splitlines()[1:]
    res = {}
    for line in out:
        f = line.split()
        res[f[5]] = (int(f[0]), int(f[1]), int(f[2]))
    return res


def measure(args):
    out = args.out
    records, failures, notes = [], [], []
    plugin = os.path.join(out, "insn_count.so")
    host_bin = os.path.join(out, "host", "bench_host")
    host_q = host_replay(host_bin)
    targets = {}
    # A target whose firmware was not built (its toolchain missing) is left out.
    present = [t for t in TARGETS if os.path.exists(os.path.join(out, t, "bench.elf"))]
    for target in present:
        arm = target in ARM_TARGETS
        t = run_target(out, target, plugin, hist=args.cycles and arm)
        targets[target] = t
        core = "cortex-m4" if target == "cortex-m4f" else "cortex-m0plus"
        est = {}
        for reg, sites in t["hists"].items():
            (lo, hi), unknown = cycles.region_cycles(core, sites)
            est[reg] = (lo, hi)
            for mnem, n in unknown.items():
                note = (f"cycle estimate, {target}: '{mnem}' not in the timing table "
                        f"({n} executions charged 1 cycle)")
                if note not in notes:
                    notes.append(note)
        regions, null = t["regions"], t["null"]
        null_count = regions[null["region"]]
        null_stack = t["stacks"][("harness-null", "none")]
        record(records, "harness-null", target, "none", "insn_per_update",
               null_count / null["n"])
        frames = read_su(out, target) if arm else None
        funcs, addr_of = call_graph(t["elf"]) if arm else ({}, {})
        for c in t["cases"]:
            impl, mode = c["impl"], c["mode"]
            insn = (regions[c["region"]] - null_count) / c["n"]
            record(records, impl, target, mode, f"insn_per_{per(impl)}", insn)
            if c["region"] in est and null["region"] in est:
                (lo, hi), (nlo, nhi) = est[c["region"]], est[null["region"]]
                record(records, impl, target, mode, f"cycles_est_low_per_{per(impl)}",
                       (lo - nlo) / c["n"], method="estimate")
                record(records, impl, target, mode, f"cycles_est_high_per_{per(impl)}",
                       (hi - nhi) / c["n"], method="estimate")
            record(records, impl, target, mode, "state_bytes", c["state_bytes"])
            root = addr_of.get(c["update"] & ~1)
            if not arm:
                pass  # static stack analysis reads Arm code only; the measured stack below
            elif root is None:
                failures.append(f"{target} {impl} {mode}: update function not found")
            else:
                stack, why, chain = worst_stack(funcs, frames, root)
                record(records, impl, target, mode, "stack_bytes", stack, method="static",
                       notes=why, path=chain)
            record(records, impl, target, mode, "stack_bytes_measured",
                   t["stacks"][(impl, mode)] - null_stack, method="painted")
            tq = t["quats"].get((impl, mode), [])
            hq = host_q.get((impl, mode))
            if hq is None:
                failures.append(f"{target} {impl} {mode}: no host replay")
                continue
            worst, differ = compare_replay(tq, hq, c["numeric"])
            tol = F32_REPLAY_TOL if c["numeric"] == "f32" else 0.0
            record(records, impl, target, mode, "replay_max_abs_diff", worst,
                   steps=len(tq), differing_words=differ, tolerance=tol)
            if worst > tol:
                failures.append(f"{target} {impl} {mode}: replay differs from the host by "
                                f"{worst:.3g} (tolerance {tol:g}, {differ} words differ)")
        footprint(out, target, args, records)
    measure_phases(out, present, plugin, records)
    hcases = host_list(host_bin)
    for c in hcases:
        if c["impl"] != "harness-null":
            record(records, c["impl"], "host", c["mode"], "state_bytes", c["state_bytes"])
    if args.callgrind:
        if shutil.which("valgrind") is None:
            notes.append("valgrind is missing (apt-get install valgrind): no host instruction counts")
        else:
            with tempfile.TemporaryDirectory() as tmp:
                ir = {(c["impl"], c["mode"]): callgrind_ir(host_bin, c["impl"], c["mode"], tmp)
                      for c in hcases}
            null_ir = ir[("harness-null", "none")]
            for (impl, mode), v in ir.items():
                if impl != "harness-null":
                    record(records, impl, "host", mode, f"insn_per_{per(impl)}",
                           (v - null_ir) / 128.0, method="callgrind")
    if args.host_timing:
        ns = {}
        for line in run([host_bin, "time", str(args.reps)]).stdout.splitlines():
            f = line.split()
            ns[(f[1], f[2])] = float(f[3])
        for (impl, mode), v in ns.items():
            if impl == "harness-null":
                continue
            record(records, impl, "host", mode, f"ns_per_{per(impl)}", v)
        for (impl, mode), v in ns.items():
            if not impl.startswith("qimu") or impl == WIRE_IMPL:
                continue
            for (peer, pmode), pv in ns.items():
                if peer in PEERS and pv > 0:
                    record(records, impl, "host", mode, "ns_ratio", v / pv, peer=peer,
                           peer_mode=pmode)
    return records, failures, notes, targets


def footprint(out, target, args, records):
    lib_objs = [os.path.join(out, target, "lib", m + ".o") for m in args.lib_src.split()]
    obj_dir = os.path.join(out, target, "obj")
    peer_objs = []
    for root, _, files in os.walk(obj_dir):
        if os.sep + os.path.join("bench", "cases") in root:
            continue  # the case adapters, not the implementations
        for name in files:
            base = name[:-2]
            if name.endswith(".o") and any(base in mods for mods in IMPL_MODULES.values()):
                peer_objs.append(os.path.join(root, name))
    for path, (text, data, bss) in sizes(lib_objs + peer_objs, target).items():
        base = os.path.basename(path)[:-2]
        impl = next((i for i, mods in IMPL_MODULES.items() if base in mods), "qimu")
        for metric, v in (("module_text_bytes", text), ("module_data_bytes", data),
                          ("module_bss_bytes", bss)):
            record(records, impl, target, "-", metric, v, module=base)
    lists = [l for l in args.lists.split()
             if os.path.exists(os.path.join(out, target, f"minimal-{l}.elf"))]
    elfs = [os.path.join(out, target, f"minimal-{l}.elf") for l in ["none"] + lists]
    sz = sizes(elfs, target)
    base = sz[elfs[0]]
    record(records, "startup", target, "-", "firmware_text_bytes", base[0])
    record(records, "startup", target, "-", "firmware_data_bytes", base[1])
    for l, e in zip(lists, elfs[1:]):
        text, data, _ = sz[e]
        if text == base[0]:
            continue  # an empty list (that core is not there yet)
        impl = LIST_IMPLS.get(l, l)
        record(records, impl, target, "all", "linked_text_bytes", text - base[0],
               firmware_text_bytes=text)
        record(records, impl, target, "all", "linked_data_bytes", data - base[1])
