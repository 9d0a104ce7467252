# SPDX-License-Identifier: MIT
"""On the host: the bench_host program's case list and replay printout, instructions per update
under callgrind, and the comparison of a replay printout with the host's."""
import os
import struct

from common import BenchError, run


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
