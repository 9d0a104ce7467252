#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""usage: config_q30_test.py QIMU LIBQIMU OUTDIR

`qimu config` (QIMU: the command, or - for its main() in this Python) against the library (LIBQIMU: libqimu.a built for this host):
for each case below, its options are given to `qimu config` and `qimu config --q30`, and
written as C field assignments on top of qimu_cf_config_default_f32() (the C defaults); then
config_q30_check.c, compiled with what the tool emitted, requires qimu_cf_config_check() and
qimu_cf_config_to_q30() to accept exactly when the tool did and every field to be equal. A
refusal must be one line on stderr, `qimu config: error: ...`, with exit status 2; a bad
number too. Exit status 1 if any case fails."""
import contextlib
import io
import os
import subprocess
import sys

OK, Q30_REFUSED, REFUSED = "ok", "q30-refused", "refused"
CASES = [
    (OK, []),
    (OK, ["--sample-rate-hz", "200"]),
    (OK, ["--sample-rate-hz", "1000", "--tau-accel-s", "2", "--tau-mag-s", "20",
          "--startup-s", "0.5"]),
    (OK, ["--sample-rate-hz", "50", "--mag-rate-hz", "20", "--earth-frame", "ned"]),
    (OK, ["--sample-rate-hz", "833", "--bias-tau-motion-s", "0", "--rest-tau-s", "3",
          "--rest-gyro-rad-s", "0.05", "--rest-accel-m-s2", "0.3", "--rest-time-s", "2.5"]),
    (OK, ["--sample-rate-hz", "104", "--alignment", "0.70710678", "0", "0", "0.70710678",
          "--accel-reject-rad", "0.3", "--accel-recovery-s", "8", "--mag-tol", "0.2",
          "--mag-reject-max-s", "30", "--gyro-range-rad-s", "34.9", "--max-gap-s", "0.25",
          "--earth-frame", "nwu"]),
    (OK, ["--sample-rate-hz", "400", "--accel-reject-rad", "2"]),
    (OK, ["--sample-rate-hz", "12.5", "--startup-s", "2", "--tau-accel-s", "5"]),
    (OK, ["--sample-rate-hz", "3200", "--bias-limit-rad-s", "1.5", "--alignment", "0", "1", "0",
          "0", "--bias-tau-motion-s", "37.5", "--tau-mag-s", "0.9"]),
    (REFUSED, ["--tau-accel-s", "0"]),
    (REFUSED, ["--sample-rate-hz", "200000"]),
    (REFUSED, ["--bias-tau-motion-s", "1"]),
    (REFUSED, ["--alignment", "1", "1", "0", "0"]),
    (REFUSED, ["--sample-rate-hz", "5"]),
    (REFUSED, ["--mag-tol", "1001"]),
    (Q30_REFUSED, ["--max-gap-s", "2"]),
    (Q30_REFUSED, ["--bias-limit-rad-s", "3"]),
    (Q30_REFUSED, ["--sample-rate-hz", "100", "--mag-rate-hz", "0.5", "--startup-s", "20",
                   "--tau-mag-s", "100"]),
    (Q30_REFUSED, ["--rest-gyro-rad-s", "1.5"]),
    (Q30_REFUSED, ["--rest-time-s", "300"]),
    (Q30_REFUSED, ["--sample-rate-hz", "70000"]),
]
# Not numbers: argparse's own one-line error.
BAD_VALUES = [["--tau-accel-s", "abc"], ["--sample-rate-hz", "nan"], ["--earth-frame", "up"]]
FRAMES = {"enu": "QIMU_EARTH_ENU", "ned": "QIMU_EARTH_NED", "nwu": "QIMU_EARTH_NWU"}


def c_float(v: str) -> str:
    return v + "f" if "." in v or "e" in v else v + ".0f"


def assignments(opts: "list[str]") -> "list[str]":
    """The options as C statements on `c`, a qimu_cf_config_f32 holding the C defaults."""
    out, i = [], 0
    while i < len(opts):
        name = opts[i][2:].replace("-", "_")
        if name == "alignment":
            for comp, v in zip("wxyz", opts[i + 1:i + 5]):
                out.append(f"c->alignment.{comp} = {c_float(v)};")
            i += 5
        elif name == "earth_frame":
            out.append(f"c->earth_frame = {FRAMES[opts[i + 1]]};")
            i += 2
        else:
            out.append(f"c->{name} = {c_float(opts[i + 1])};")
            i += 2
    return out


def run_tool(qimu: str, args: "list[str]") -> "tuple[int, str]":
    """`qimu config ARGS`: its exit status and what it wrote on stderr. With QIMU "-", the
    command line's main() in this process (the same code as the console script, without a
    Python start per case)."""
    if qimu != "-":
        p = subprocess.run([qimu, "config", *args], capture_output=True, text=True)
        return p.returncode, p.stderr
    from qimu import cli
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = cli.main(["config", *args])
        except SystemExit as e:
            rc = e.code if isinstance(e.code, int) else 1
    return rc, err.getvalue()


def one_line_error(rc: int, err: str) -> bool:
    lines = err.splitlines()
    return rc == 2 and len(lines) == 1 and lines[0].startswith("qimu config: error: ")


def main(argv: "list[str]") -> int:
    if len(argv) != 4:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    qimu, lib, out = argv[1:]
    here = os.path.dirname(os.path.abspath(__file__))
    os.makedirs(out, exist_ok=True)
    failures = 0
    for n, (expect, opts) in enumerate(CASES):
        d = os.path.abspath(os.path.join(out, f"case{n}"))
        os.makedirs(d, exist_ok=True)
        rc_f, err_f = run_tool(qimu, [*opts, "--name", "emitted_f32", "-o", f"{d}/f32.h"])
        rc_q, err_q = run_tool(qimu, [*opts, "--q30", "--name", "emitted_q30", "-o", f"{d}/q30.h"])
        want = (expect != REFUSED, expect == OK)
        got = (rc_f == 0, rc_q == 0)
        problem = None
        if got != want:
            problem = f"qimu config exit {rc_f} ({err_f.strip()}), --q30 exit {rc_q} " \
                      f"({err_q.strip()}); expected {expect}"
        elif not all(rc == 0 or one_line_error(rc, e) for rc, e in ((rc_f, err_f), (rc_q, err_q))):
            problem = f"a refusal that is not one line with status 2: {err_f!r} {err_q!r}"
        else:
            with open(f"{d}/config.h", "w") as f:
                f.write('#include "qimu/cf_config.h"\n'
                        "static void case_config(qimu_cf_config_f32 *c)\n{\n"
                        "    qimu_cf_config_default_f32(c);\n"
                        + "".join(f"    {s}\n" for s in assignments(opts)) + "}\n")
            build = subprocess.run(
                [os.environ.get("CC", "cc"), "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
                 f"-I{os.path.dirname(os.path.dirname(here))}/lib/include",
                 f'-DCASE_CONFIG="{d}/config.h"', f'-DCASE_F32="{d}/f32.h"',
                 f'-DCASE_Q30="{d}/q30.h"', f"-DEXPECT_F32_OK={int(got[0])}",
                 f"-DEXPECT_Q30_OK={int(got[1])}", f"{here}/config_q30_check.c", lib, "-lm",
                 "-o", f"{d}/check"], capture_output=True, text=True)
            if build.returncode:
                problem = f"the emitted initializers do not compile: {build.stderr.strip()}"
            else:
                check = subprocess.run([f"{d}/check"], capture_output=True, text=True)
                if check.returncode:
                    problem = "; ".join(check.stdout.splitlines()[:4])
        label = " ".join(opts) or "(defaults)"
        if problem:
            print(f"FAIL config case {n} {label}: {problem}", file=sys.stderr)
            failures += 1
        else:
            print(f"ok   config case {n} {label}: {expect}"
                  + (", every field equal" if expect != REFUSED else ", refused by both"))
    for opts in BAD_VALUES:
        rc, err = run_tool(qimu, ["--q30", *opts])
        if rc != 2 or len(err.splitlines()) != 1:
            print(f"FAIL {' '.join(opts)}: exit {rc}, stderr {err!r}", file=sys.stderr)
            failures += 1
        else:
            print(f"ok   {' '.join(opts)}: {err.strip()}")
    print(f"config_q30_test: {len(CASES) + len(BAD_VALUES) - failures} of "
          f"{len(CASES) + len(BAD_VALUES)} cases as the library")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
