#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""On-target replay check: run bench/check's firmware in qemu on each target and the same code
on the host, and compare every printed step (quaternion words and flags).

  - qimu-q30 (fixed point) must match the host bit for bit on every target;
  - qimu-f32 must match within F32_TOL per quaternion component, and its flags exactly. The
    reason for any difference is reported by a second host build that takes the fmaf() path of
    cf_f32 (FP_FAST_FMAF) as the Cortex-M4F does: when the target matches that build bit for bit,
    fused multiply-add (one rounding instead of two per a*b+c) is the whole difference; the M0+
    and RV32IMC (soft float, no FMA) are compared with the plain host build and libm (newlib or
    picolibc vs glibc sinf, cosf, atan2f) is then the only possible source.

usage: trace_check.py --host BIN --host-fma BIN --target NAME=ELF... [--json OUT]
Exit status 1 when a comparison fails. Standard library only.
"""
import argparse
import json
import struct
import subprocess
import sys

# qemu and its machine per target (the RV32 firmware: ports/riscv, -bios none starts it).
MACHINES = {"cortex-m4f": ["qemu-system-arm", "-M", "mps2-an386"],
            "cortex-m0plus": ["qemu-system-arm", "-M", "microbit"],
            "rv32imc": ["qemu-system-riscv32", "-M", "virt", "-bios", "none"]}
# Float tolerance per quaternion component [1]: about 8 ulp of 1.0. The filter is contractive
# (every correction pulls the estimate towards the measurement), so differences of an ulp per
# rounding do not accumulate over the steps; a larger difference is a real divergence.
F32_TOL = 1e-6
QEMU_TIMEOUT_S = 300


class CheckError(Exception):
    pass


def run(cmd):
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=QEMU_TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise CheckError(f"{cmd[0]}: {e}") from None
    # qemu writes the semihosting console to stderr; the host program to stdout.
    text = res.stdout + res.stderr
    if res.returncode != 0:
        raise CheckError(f"{' '.join(cmd)} exited with {res.returncode}:\n{text[-1500:]}")
    return text


def parse(text, what):
    steps, ended = {}, False
    for line in text.splitlines():
        f = line.split()
        if not f:
            continue
        if f[0] == "q" and len(f) == 10:
            key = (f[1], f[2], f[3])
            steps.setdefault(key, []).append(([int(x, 16) for x in f[5:9]], int(f[9])))
        elif f[0] == "error":
            raise CheckError(f"{what}: {line}")
        elif f[0] == "end":
            ended = True
    if not ended or not steps:
        raise CheckError(f"{what}: the program did not run to the end:\n{text[-1500:]}")
    return steps


def value(word, impl):
    if impl == "qimu-q30":
        return ((word + 2**31) % 2**32 - 2**31) / 2**30
    return struct.unpack("<f", struct.pack("<I", word))[0]


def compare(a, b, impl):
    """max |difference| of the components, differing words, differing flags, steps."""
    if len(a) != len(b):
        return float("inf"), -1, -1, min(len(a), len(b))
    worst, words, flags = 0.0, 0, 0
    for (qa, fa), (qb, fb) in zip(a, b):
        flags += fa != fb
        for x, y in zip(qa, qb):
            if x != y:
                words += 1
                d = abs(value(x, impl) - value(y, impl))
                worst = max(worst, d if d == d else float("inf"))
    return worst, words, flags, len(a)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--host", required=True, help="host build of the check program")
    ap.add_argument("--host-fma", required=True, help="host build on cf_f32's fmaf() path")
    ap.add_argument("--target", action="append", default=[], metavar="NAME=ELF",
                    help=f"target firmware, NAME one of {', '.join(MACHINES)} (repeatable)")
    ap.add_argument("--json", help="write the comparison records here")
    args = ap.parse_args()
    targets = []
    for t in args.target:
        name, _, elf = t.partition("=")
        if name not in MACHINES or not elf:
            ap.error(f"--target wants NAME=ELF with NAME one of {', '.join(MACHINES)}, not '{t}'")
        targets.append((name, elf))
    if not targets:
        ap.error("give at least one --target")
    try:
        host = parse(run([args.host]), "host")
        host_fma = parse(run([args.host_fma]), "host (fmaf path)")
        results = {}
        for name, elf in targets:
            cmd = MACHINES[name] + ["-nographic", "-monitor", "none", "-serial", "none",
                                    "-semihosting-config", "enable=on,target=native",
                                    "-kernel", elf]
            results[name] = parse(run(cmd), name)
    except CheckError as e:
        print(f"trace_check: {e}", file=sys.stderr)
        return 1
    records, failures = [], []
    print(f"{'target':14} {'impl':9} {'mode':4} {'trace':22} {'steps':>5} {'max diff':>9} "
          f"{'words':>6} {'flags':>5}  vs host built with fmaf")
    for name, _ in targets:
        for key in sorted(host):
            impl, mode, trace = key
            got = results[name].get(key, [])
            worst, words, flags, steps = compare(got, host[key], impl)
            fworst, fwords, _, _ = compare(got, host_fma[key], impl)
            tol = 0.0 if impl == "qimu-q30" else F32_TOL
            ok = worst <= tol and flags == 0 and words >= 0
            records.append({"impl": impl, "target": name, "mode": mode, "trace": trace,
                            "metric": "trace_replay_max_abs_diff", "value": worst,
                            "tolerance": tol, "steps": steps, "differing_words": words,
                            "differing_flags": flags, "fma_host_max_abs_diff": fworst,
                            "fma_host_differing_words": fwords})
            print(f"{name:14} {impl:9} {mode:4} {trace:22} {steps:5} {worst:9.3g} {words:6} "
                  f"{flags:5}  {fworst:.3g} ({fwords} words)" + ("" if ok else "  FAIL"))
            if not ok:
                failures.append(f"{name} {impl} {mode} {trace}: max diff {worst:.3g} "
                                f"(tolerance {tol:g}), {words} words and {flags} flags differ")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(records, fh, indent=1)
    for f in failures:
        print(f"FAIL: {f}", file=sys.stderr)
    if not failures:
        print(f"trace_check: {len(records)} comparisons passed (fixed point bit-exact, float "
              f"within {F32_TOL:g})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
