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
"""
import argparse
import json
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile

import cycles

TARGETS = {"cortex-m4f": "mps2-an386", "cortex-m0plus": "microbit"}
TARGET_LABEL = {"cortex-m4f": "Cortex-M4F", "cortex-m0plus": "Cortex-M0+", "host": "host"}
# Float replay on target vs host: the same IEEE single operations in the same order give the
# same bits; libm calls (sinf, expf, atan2f...) may differ by an ulp or two between newlib and
# glibc, which after 512 steps stays far below this bound (about 8 ulp of 1.0).
F32_REPLAY_TOL = 1e-6
QEMU_TIMEOUT_S = 600
LIST_IMPLS = {"qimu_f32": "qimu-f32", "qimu_q30": "qimu-q30", "qimu_cf_q30": "qimu-q30-cf",
              "qimu_wire": "qimu-wire",
              "madgwick": "madgwick",
              "mahony": "mahony", "fusion": "fusion", "vqf": "vqf", "basicvqf": "basicvqf"}
# Objects (basename) that make up each implementation, for the per-module size table.
IMPL_MODULES = {"madgwick": ["madgwick"], "mahony": ["mahony"],
                "fusion": ["FusionAhrs", "FusionBias"], "vqf": ["vqf"], "basicvqf": ["basicvqf"]}
PEERS = ["fusion", "vqf", "basicvqf", "madgwick", "mahony"]
# The case lists of each fetched peer (bench/fetch_peers.sh names them by their PyPI package).
PEER_STATUS_LISTS = {"imufusion": ["fusion"], "vqf": ["vqf", "basicvqf"]}
# Cases whose "update" encodes one wire frame: their counts are per frame.
WIRE_IMPL = "qimu-wire"
# Bytes on the wire per frame type (wire.h: body + header + CRC + COBS byte + delimiter).
WIRE_FRAME_BYTES = {"orientation": 18 + 14, "raw": 32 + 14, "status": 36 + 14, "info": 28 + 14}


def per(impl):
    """The unit of one call of a case's update: a filter update or a wire frame."""
    return "frame" if impl == WIRE_IMPL else "update"


class BenchError(Exception):
    pass


def record(records, impl, target, mode, metric, value, **extra):
    r = {"impl": impl, "target": target, "mode": mode, "metric": metric, "value": value}
    r.update(extra)
    records.append(r)


def run(cmd, **kw):
    try:
        return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)
    except FileNotFoundError as e:
        raise BenchError(f"cannot run {cmd[0]}: {e}") from e
    except subprocess.CalledProcessError as e:
        raise BenchError(f"{' '.join(cmd)} failed ({e.returncode}): {e.stderr.strip()[-400:]}")
    except subprocess.TimeoutExpired as e:
        raise BenchError(f"{' '.join(cmd)} timed out after {e.timeout} s") from e


def symbols(elf):
    out = run(["arm-none-eabi-nm", elf]).stdout
    syms = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            syms[parts[2]] = int(parts[0], 16)
    return syms


# ---- on target ------------------------------------------------------------------------------
def parse_firmware(text):
    cases, calib, stacks, quats, null = [], [], {}, {}, None
    for line in text.splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "calib":
            calib.append((int(f[1]), int(f[2])))
        elif f[0] == "null":
            null = {"region": int(f[1]), "n": int(f[6])}
        elif f[0] == "case":
            cases.append({"region": int(f[1]), "impl": f[2], "mode": f[3], "numeric": f[4],
                          "state_bytes": int(f[5]), "n": int(f[6]), "update": int(f[7], 16)})
        elif f[0] == "stack":
            stacks[(f[1], f[2])] = int(f[3])
        elif f[0] == "quat":
            quats.setdefault((f[1], f[2]), []).append([int(x, 16) for x in f[4:8]])
        elif f[0] == "skip":
            print("bench: " + line, file=sys.stderr)
    if null is None or len(calib) != 2 or "end" not in text.split():
        raise BenchError("the firmware did not run to the end:\n" + text[-2000:])
    return cases, calib, stacks, quats, null


def run_target(out, target, plugin, hist=False):
    elf = os.path.join(out, target, "bench.elf")
    syms = symbols(elf)
    counts_path = os.path.join(out, target, "regions.txt")
    cmd = ["qemu-system-arm", "-M", TARGETS[target], "-nographic", "-monitor", "none",
           "-serial", "none", "-semihosting-config", "enable=on,target=native",
           "-kernel", elf, "-plugin",
           f"{plugin},start={syms['bench_start']:#x},stop={syms['bench_stop']:#x},out={counts_path}"
           + (",hist=1" if hist else "")]
    # qemu writes the semihosting console to stderr; its own messages are not bench lines.
    res = run(cmd, timeout=QEMU_TIMEOUT_S)
    text = res.stdout + res.stderr
    with open(os.path.join(out, target, "firmware.txt"), "w") as fh:
        fh.write(text)
    regions, hists = {}, {}
    with open(counts_path) as fh:
        for line in fh:
            f = line.split(None, 6)
            if f[0] == "hist":
                hists.setdefault(int(f[1]), []).append(
                    (int(f[2], 16), int(f[3]), int(f[4]), int(f[5]), f[6].strip()))
            elif f[0] == "region":
                regions[int(f[1])] = int(f[2])
            elif f[0] == "error":
                raise BenchError(f"{target}: plugin: {line.strip()}")
    cases, calib, stacks, quats, null = parse_firmware(text)
    (r0, extra0), (r1, extra1) = calib
    if regions[r1] - regions[r0] != extra1 - extra0:
        raise BenchError(f"{target}: plugin calibration failed: counted "
                         f"{regions[r1] - regions[r0]} for a sequence of {extra1 - extra0}")
    return {"cases": cases, "regions": regions, "hists": hists, "stacks": stacks, "quats": quats,
            "null": null, "calib_extra": regions[r1] - regions[r0], "elf": elf}


# ---- static stack analysis ------------------------------------------------------------------
REG_RANGE = re.compile(r"([rsd])(\d+)(?:-[rsd](\d+))?")


def reg_bytes(reglist):
    total = 0
    for kind, lo, hi in REG_RANGE.findall(reglist):
        n = int(hi) - int(lo) + 1 if hi else 1
        total += n * (8 if kind == "d" else 4)
    total += 4 * len(re.findall(r"\b(lr|ip|fp|sl|sb)\b", reglist))
    return total


def read_su(out, target):
    """Frame sizes from -fstack-usage (.su files next to every object of this target)."""
    frames = {}
    for root, _, files in os.walk(os.path.join(out, target)):
        for name in files:
            if name.endswith(".su"):
                with open(os.path.join(root, name)) as fh:
                    for line in fh:
                        parts = line.rstrip("\n").split("\t")
                        if len(parts) >= 3:
                            where = parts[0].split(":")
                            func = where[-1]
                            frame = (int(parts[1]), parts[2])
                            # by name, and by source file and name for the static functions
                            # that two files both define (the twin filters' step names)
                            frames[func] = frame
                            frames[f"{os.path.basename(where[0])}:{func}"] = frame
    return frames


def local_files(elf):
    """The source file of every local function of an ELF (its FILE symbol precedes it)."""
    table = run(["arm-none-eabi-readelf", "-sW", elf]).stdout
    files, cur = {}, None
    for line in table.splitlines():
        f = line.split()
        if len(f) >= 8 and f[3] == "FILE":
            cur = f[7]
        elif len(f) >= 8 and f[3] == "FUNC" and f[4] == "LOCAL" and cur is not None:
            files[int(f[1], 16) & ~1] = cur
    return files


def call_graph(elf):
    """Per function: prologue frame bytes, callees, indirect calls (from the disassembly)."""
    dis = run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", elf]).stdout
    funcs, addr_of, words, cur = {}, {}, {}, None
    head = re.compile(r"^([0-9a-f]+) <([^>]+)>:$")
    insn = re.compile(r"^\s+([0-9a-f]+):\s+(\S+)\s*(.*)$")
    # A function is named by its symbol, or by "file:symbol" where two files define a static
    # function of the same name; calls are resolved by address.
    heads = [(int(m.group(1), 16), m.group(2)) for m in map(head.match, dis.splitlines()) if m]
    seen = {}
    for _, name in heads:
        seen[name] = seen.get(name, 0) + 1
    files = local_files(elf)
    key_of = {a: (f"{files[a]}:{n}" if seen[n] > 1 and a in files else n) for a, n in heads}
    for line in dis.splitlines():
        m = head.match(line)
        if m:
            cur = key_of[int(m.group(1), 16)]
            funcs[cur] = {"frame": 0, "calls": set(), "indirect": False, "n": 0, "open": True}
            addr_of[int(m.group(1), 16)] = cur
            continue
        m = insn.match(line)
        if not m or cur is None:
            continue
        f, op, args = funcs[cur], m.group(2), m.group(3)
        f["n"] += 1
        words[int(m.group(1), 16)] = args
        target = re.search(r"<([^>+]+)>", args)
        at = re.match(r"([0-9a-f]+) <[^>+]+>", args)
        callee = key_of.get(int(at.group(1), 16), target.group(1)) if at and target else None
        lit = re.match(r"(r\d+), \[pc, #\d+\]\s+@ \(([0-9a-f]+)", args)
        if op.startswith("ldr") and lit:
            f.setdefault("lit", {})[lit.group(1)] = int(lit.group(2), 16)
        if op in ("bl", "blx") and target:
            f["calls"].add(callee or target.group(1))
        elif op == "blx" and args.strip() in f.get("lit", {}):
            # a call through a register loaded from the literal pool (ARMv6-M code does this
            # for repeated soft-float calls): resolved after the whole listing is read
            f.setdefault("lit_calls", []).append(f["lit"][args.strip()])
        elif op == "blx":
            f["indirect"] = True  # bx rN is a return (ARMv6-M epilogues pop into r3), not a call
        elif op.startswith("b") and target and "+" not in args.split("<", 1)[1]:
            if (callee or target.group(1)) != cur:
                f["calls"].add(callee or target.group(1))  # tail call
        if f["open"]:
            if op in ("push", "push.w", "stmdb", "vpush", "vpush.64", "vstmdb") and "{" in args:
                f["frame"] += reg_bytes(args[args.index("{"):])
            elif re.match(r"subw?(\.w)?$", op) and args.startswith("sp"):
                imm = re.search(r"#(\d+)", args)
                if imm:
                    f["frame"] += int(imm.group(1))
            elif op.startswith("b") or op.startswith("pop") or f["n"] > 16:
                f["open"] = False
    for f in funcs.values():
        for addr in f.pop("lit_calls", []):
            word = re.match(r"(0x)?([0-9a-f]{8})$", words.get(addr, "").split()[-1]
                            if words.get(addr) else "")
            callee = addr_of.get(int(word.group(2), 16) & ~1) if word else None
            if callee is None:
                f["indirect"] = True
            else:
                f["calls"].add(callee)
    return funcs, addr_of


def worst_stack(funcs, frames, root):
    memo, notes = {}, set()

    def visit(name, path):
        if name in memo:
            return memo[name]
        if name in path:
            notes.add(f"recursion through {name}")
            return 0
        f = funcs.get(name)
        if f is None:
            notes.add(f"unknown function {name}")
            return 0
        frame = frames[name][0] if name in frames else f["frame"]
        if name in frames and frames[name][1] != "static":
            notes.add(f"{name}: {frames[name][1]} frame")
        if f["indirect"]:
            notes.add(f"indirect call in {name}")
        deepest, via = 0, None
        for c in sorted(f["calls"]):
            d = visit(c, path | {name})
            if d > deepest:
                deepest, via = d, c
        memo[name] = frame + deepest
        child[name] = via
        return memo[name]

    child = {}
    total = visit(root, frozenset())
    chain, node = [], root
    while node is not None and len(chain) < 32:
        chain.append(node)
        node = child.get(node)
    return total, sorted(notes), chain


# ---- host -------------------------------------------------------------------------------------
def host_list(host_bin):
    cases = []
    for line in run([host_bin, "list"]).stdout.splitlines():
        f = line.split()
        cases.append({"impl": f[1], "mode": f[2], "numeric": f[3], "state_bytes": int(f[4])})
    return cases


def host_replay(host_bin):
    quats = {}
    for line in run([host_bin, "replay"]).stdout.splitlines():
        f = line.split()
        quats.setdefault((f[1], f[2]), []).append([int(x, 16) for x in f[4:8]])
    return quats


def callgrind_ir(host_bin, impl, mode, tmpdir):
    outf = os.path.join(tmpdir, f"cg.{impl}.{mode}")
    run(["valgrind", "--tool=callgrind", "--toggle-collect=bench_run",
         f"--callgrind-out-file={outf}", host_bin, "run", impl, mode])
    with open(outf) as fh:
        for line in fh:
            if line.startswith("summary:") or line.startswith("totals:"):
                return int(line.split()[1])
    raise BenchError(f"no totals in callgrind output for {impl} {mode}")


def f32(word):
    return struct.unpack("<f", struct.pack("<I", word))[0]


def compare_replay(target_q, host_q, numeric):
    """(max abs difference, number of differing words) of two replay printouts."""
    if len(target_q) != len(host_q):
        return float("inf"), -1
    worst, differ = 0.0, 0
    for a, b in zip(target_q, host_q):
        for x, y in zip(a, b):
            if x != y:
                differ += 1
                if numeric == "u32":
                    d = 1.0  # bytes: any difference is a failure
                elif numeric == "q30":
                    d = abs(((x + 2**31) % 2**32 - 2**31) - ((y + 2**31) % 2**32 - 2**31)) / 2**30
                else:
                    d = abs(f32(x) - f32(y))
                worst = max(worst, d if d == d else float("inf"))
    return worst, differ


def sizes(paths):
    out = run(["arm-none-eabi-size"] + paths).stdout.splitlines()[1:]
    res = {}
    for line in out:
        f = line.split()
        res[f[5]] = (int(f[0]), int(f[1]), int(f[2]))
    return res


# ---- measure ----------------------------------------------------------------------------------
def measure(args):
    out = args.out
    records, failures, notes = [], [], []
    plugin = os.path.join(out, "insn_count.so")
    host_bin = os.path.join(out, "host", "bench_host")
    host_q = host_replay(host_bin)
    targets = {}
    for target in TARGETS:
        t = run_target(out, target, plugin, hist=args.cycles)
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
        frames = read_su(out, target)
        funcs, addr_of = call_graph(t["elf"])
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
            if root is None:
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
    for path, (text, data, bss) in sizes(lib_objs + peer_objs).items():
        base = os.path.basename(path)[:-2]
        impl = next((i for i, mods in IMPL_MODULES.items() if base in mods), "qimu")
        for metric, v in (("module_text_bytes", text), ("module_data_bytes", data),
                          ("module_bss_bytes", bss)):
            record(records, impl, target, "-", metric, v, module=base)
    lists = args.lists.split()
    elfs = [os.path.join(out, target, f"minimal-{l}.elf") for l in ["none"] + lists]
    sz = sizes(elfs)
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


# ---- budgets ----------------------------------------------------------------------------------
def check_budgets(path, records):
    with open(path) as fh:
        spec = json.load(fh)
    index = {(r["impl"], r["target"], r["mode"], r["metric"]): r["value"] for r in records}
    bad, lines = [], []
    for b in spec["budgets"]:
        key = (b["impl"], b["target"], b["mode"], b["metric"])
        name = " ".join(key)
        if "pending" in b:
            lines.append(f"pending  {name} <= {b['max']}: {b['pending']}")
            continue
        if key not in index:
            bad.append(f"{name}: not measured (budget {b['max']})")
            continue
        v = index[key]
        if v > b["max"]:
            bad.append(f"{name}: {v:g} exceeds the budget {b['max']}")
        else:
            lines.append(f"ok       {name} = {v:g} <= {b['max']}")
    return bad, lines


# ---- report -----------------------------------------------------------------------------------
def fmt(v, digits=0):
    if v is None:
        return "–"
    return f"{v:,.{digits}f}"


def write_report(path, records, notes, peers_status, command, extra):
    idx = {}
    for r in records:
        idx[(r["impl"], r["target"], r["mode"], r["metric"])] = r["value"]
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
             "contraction anywhere), VQF with `VQF_SINGLE_PRECISION` (float like every other "
             "case). 384 warm-up samples (Fusion's start-up ramp is 3 s) are run before the 128 "
             "measured ones.", "",
             "Instructions per update are exact counts: on target by our qemu TCG plugin "
             "(bench/plugin/insn_count.c) between two marker functions, on the host by valgrind "
             "callgrind. Each figure is (count of the case's loop - count of the same loop "
             "calling an empty update) / 128, so it is the cost of one call of the case's "
             "update adapter (argument loads, call, the update itself), not of the bench loop. "
             "Cortex-M0+ code (`-mcpu=cortex-m0plus`, soft float) runs on qemu's `microbit` "
             "(Cortex-M0, the same ARMv6-M instruction set); Cortex-M4F on `mps2-an386`.", ""]
    lines += ["## Instructions per update", "",
              "| impl | mode | Cortex-M4F | Cortex-M0+ | host (callgrind) | host ns | "
              "state bytes (M4F) |", "|---|---|---:|---:|---:|---:|---:|"]
    for impl, mode in cases:
        lines.append(f"| {impl} | {mode} | {fmt(get(impl, 'cortex-m4f', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'cortex-m0plus', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'host', mode, 'insn_per_update'), 1)} "
                     f"| {fmt(get(impl, 'host', mode, 'ns_per_update'), 1)} "
                     f"| {fmt(get(impl, 'cortex-m4f', mode, 'state_bytes'))} |")
    null4 = get("harness-null", "cortex-m4f", "none", "insn_per_update")
    null0 = get("harness-null", "cortex-m0plus", "none", "insn_per_update")
    lines += ["", f"Harness loop overhead removed from every figure: {fmt(null4, 1)} "
              f"(M4F) and {fmt(null0, 1)} (M0+) instructions per update. Host ns are medians "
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
              "qimu-q30-cf: the fixed-point filter (6d, 9d), which includes the conversion of "
              "the float configuration (float code, soft float on M0+) done once at init; "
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
              "| impl | mode | max abs diff M4F | max abs diff M0+ |", "|---|---|---:|---:|"]
    for impl, mode in cases:
        a = get(impl, "cortex-m4f", mode, "replay_max_abs_diff")
        b = get(impl, "cortex-m0plus", mode, "replay_max_abs_diff")
        lines.append(f"| {impl} | {mode} | {a:.3g} | {b:.3g} |" if a is not None and b is not None
                     else f"| {impl} | {mode} | – | – |")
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
    lines += closing_note(get)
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
             "One frame = `qimu_wire_encode_<type>()` (pack the body, header, CRC-32C, COBS, "
             "delimiter) into a buffer, with the message filled from the bench sample first "
             "(bench/cases/wire.c), minus the empty loop, averaged over the 128 measured "
             "frames (COBS's work depends on the bytes). The frame bytes on target equal the "
             "host's (replay column).", "",
             "| frame | bytes | Cortex-M4F | Cortex-M0+ | host (callgrind) | host ns | "
             "stack M4F / M0+ | target bytes = host |", "|---|---:|---:|---:|---:|---:|---:|---|"]
    for m in modes:
        same = all(get(WIRE_IMPL, t, m, "replay_max_abs_diff") == 0 for t in TARGETS)
        lines.append(f"| {m} | {WIRE_FRAME_BYTES.get(m, '–')} "
                     f"| {fmt(get(WIRE_IMPL, 'cortex-m4f', m, 'insn_per_frame'), 1)} "
                     f"| {fmt(get(WIRE_IMPL, 'cortex-m0plus', m, 'insn_per_frame'), 1)} "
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
             "on both targets in qemu and on the host; every step's quaternion and flags are "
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
    lines += ["", "Fixed point: " + ("bit-exact on both targets." if fixed_exact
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
                  f"{r0['runs']} runs. Peers: their Python packages on the same samples as "
                  "`qimu eval` runs them, in memory (trace read before timing), so the ratio "
                  "compares a whole program with a library call and favours the peers.", "",
                  "| impl | mode | samples/s | " + " | ".join(f"/ {p}" for p in peers) + " |",
                  "|---|---|---:|" + "---:|" * len(peers)]
        for r in rep:
            ratios = {x["peer"]: x["value"] for x in recs if x.get("peer") and
                      x["impl"] == r["impl"] and x["mode"] == r["mode"]}
            lines.append(f"| {r['impl']} | {r['mode']} | {fmt(r['value'])} | " +
                         " | ".join(fmt(ratios.get(p), 2) if r["impl"].startswith("qimu") else ""
                                    for p in peers) + " |")
    return lines


def closing_note(get):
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
    lines += target_lines(get)
    return lines + [""]


def target_lines(get):
    """The issue's targets that bench/budgets.json lists as pending, against this run."""
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "budgets.json")
    try:
        with open(path) as fh:
            budgets = json.load(fh)["budgets"]
    except (OSError, ValueError, KeyError):
        return []
    out = []
    key = lambda b: (b["impl"], b["target"], b["mode"], b["metric"])
    enforced = {key(b) for b in budgets if "pending" not in b}
    for b in budgets:
        v = get(b["impl"], b["target"], b["mode"], b["metric"])
        if "pending" not in b or v is None:
            continue
        verdict = "met" if v <= b["max"] else f"NOT met, by {fmt(v - b['max'], 1)}"
        held = ("In CI this figure is held by the regression budget in bench/budgets.json, not "
                "by the target." if key(b) in enforced else
                "No enforced budget in bench/budgets.json holds this figure yet.")
        out.append(f"- Target {b['impl']} {b['target']} {b['mode']} {b['metric']} <= {b['max']} "
                   f"({b.get('basis', b['pending'])}): measured {fmt(v, 1)}, {verdict}. {held}")
    return out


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
    if args.skipped:
        with open(args.skipped) as fh:
            extra["skipped"] = [line.split(" ", 2)[2].strip() for line in fh
                                if line.startswith("skip ")]
    with open(os.path.join(args.out, "results.json"), "w") as fh:
        json.dump(records, fh, indent=1)
    peers_status = []
    lists = args.lists.split()
    if args.peers:
        with open(args.peers) as fh:
            for line in fh:
                name, state, rest = (line.rstrip("\n").split(" ", 2) + ["", ""])[:3]
                unmeasured = [l for l in PEER_STATUS_LISTS.get(name, []) if l not in lists]
                if state == "ok" and unmeasured:
                    peers_status.append(f"{name} {rest}: fetched from PyPI (sdist); "
                                        f"{', '.join(unmeasured)} NOT built or measured in this "
                                        "run (see below)")
                elif state == "ok":
                    peers_status.append(f"{name} {rest}: fetched from PyPI (sdist) and measured")
                else:
                    peers_status.append(f"{name}: NOT MEASURED: {rest}")
                    print(f"bench: peer {name} missing: {rest}", file=sys.stderr)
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
