# SPDX-License-Identifier: MIT
"""Static worst-case stack of an update path: frame sizes from -fstack-usage (.su files) and
the call graph of the linked firmware (its disassembly)."""
import os
import re

from common import run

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
