# SPDX-License-Identifier: MIT
"""On target: the bench firmware in qemu (qemu-system-arm, qemu-system-riscv32) with our instruction-counting plugin, its
printout parsed, the plugin's count checked against its calibration sequence."""
import os
import sys

from common import QEMU, TOOL_PREFIX, BenchError, run

QEMU_TIMEOUT_S = 600


def symbols(elf, target):
    out = run([TOOL_PREFIX[target] + "nm", elf]).stdout
    syms = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 3:
            syms[parts[2]] = int(parts[0], 16)
    return syms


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


def qemu_command(target, elf, plugin, syms, counts_path, hist=False):
    """qemu running @p elf with the counting plugin between the two marker functions."""
    return QEMU[target] + ["-nographic", "-monitor", "none",
            "-serial", "none", "-semihosting-config", "enable=on,target=native",
            "-kernel", elf, "-plugin",
            f"{plugin},start={syms['bench_start']:#x},stop={syms['bench_stop']:#x},"
            f"out={counts_path}" + (",hist=1" if hist else "")]


def run_target(out, target, plugin, hist=False):
    elf = os.path.join(out, target, "bench.elf")
    syms = symbols(elf, target)
    counts_path = os.path.join(out, target, "regions.txt")
    cmd = qemu_command(target, elf, plugin, syms, counts_path, hist)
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
