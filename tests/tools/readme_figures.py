#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The figures README.md quotes, produced by the commands that make them.

usage: readme_figures.py run OUT_DIR             run every block's command, its output in OUT_DIR
       readme_figures.py update README OUT_DIR   rewrite README's blocks from that output
       readme_figures.py check README OUT_DIR    README's blocks against that output, by value
       readme_figures.py --self-test README      check() passes and fails where it must

`make readme-figures` is run + update; `make test-readme-figures` is run + check. A block of
README.md is the text between

    <!-- readme-figures NAME: COMMAND -->
    ...
    <!-- end readme-figures -->

and holds the output of COMMAND (a fenced block: `$ COMMAND`, then its output from its first
line in START on, the progress lines cut down to the first two and the last). check compares it
with a fresh run line by line: the words of every line must be the same (spacing aside), and every number too,
within one unit of the last decimal it is printed with (FIGURE_TOL_UNITS): 0.43 may come out as
0.42 or 0.44 on another machine (a float on a rounding boundary), an integer is exact. Lines
that say how the run was scheduled (TIMING: progress lines, qimud's status line) are compared
by their words only: their numbers count wall-clock events.
"""
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

# The commands whose output the README quotes, by block name, and the prefix of the first line
# of the command's output that the block shows (what comes before is make building things).
COMMANDS = {
    "demo": "make demo",
    "demo-replay": 'make demo DEMO_ARGS="--source replay"',
}
START = "qimu demo: "

# A printed number may differ by this many units of its last printed decimal (see above).
FIGURE_TOL_UNITS = 1.5
# Lines whose numbers depend on scheduling, not on the data: compared by their words only.
TIMING = (re.compile(r"^  t +[0-9.]+ s "), re.compile(r"^  \.\.\.$"),
          re.compile(r"^qimud: status: "))
PROGRESS = TIMING[0]

BEGIN_RE = re.compile(r"^<!-- readme-figures ([a-z0-9-]+): (.*) -->$")
END = "<!-- end readme-figures -->"
NUM_RE = re.compile(r"(?<![A-Za-z0-9_.])[-+]?[0-9][0-9,]*(?:\.[0-9]+)?(?![0-9A-Za-z_])")


class FigureError(Exception):
    pass


def command_line(command):
    """The argv of a block's command, with the make that runs this (MAKE) for `make`."""
    argv = shlex.split(command)
    if argv[0] == "make":
        argv = shlex.split(os.environ.get("MAKE", "make")) + ["--no-print-directory"] + argv[1:]
    return argv


def run(out_dir):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, command in COMMANDS.items():
        log = out / f"{name}.log"
        print(f"readme-figures: {command} > {log}", flush=True)
        with open(log, "w") as fh:
            rc = subprocess.run(command_line(command), stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL).returncode
        if rc != 0:
            tail = log.read_text().splitlines()[-15:]
            raise FigureError(f"`{command}` failed (exit {rc}); the end of {log}:\n"
                              + "\n".join(tail))


def block_text(command, log_text):
    """The README block for a command's output: `$ COMMAND`, its lines from START on, the
    progress lines cut to the first two, `  ...` and the last."""
    lines = log_text.splitlines()
    first = next((i for i, line in enumerate(lines) if line.startswith(START)), None)
    if first is None:
        raise FigureError(f"`{command}` printed no line starting with '{START}'")
    lines = [line for line in lines[first:] if not line.startswith("make")]
    progress = [i for i, line in enumerate(lines) if PROGRESS.match(line)]
    if len(progress) > 3:
        keep = set(progress[:2] + progress[-1:])
        cut = []
        for i, line in enumerate(lines):
            if i in keep or i not in progress:
                cut.append(line)
            elif i == progress[2]:
                cut.append("  ...")
        lines = cut
    return ["```", f"$ {command}"] + lines + ["```"]


def blocks(readme_lines, path):
    """{name: (command, index of the begin line, index of the end line)}."""
    found, i = {}, 0
    while i < len(readme_lines):
        m = BEGIN_RE.match(readme_lines[i])
        if m:
            name, command = m.groups()
            end = next((j for j in range(i + 1, len(readme_lines)) if readme_lines[j] == END), None)
            if end is None:
                raise FigureError(f"{path}:{i + 1}: block '{name}' has no '{END}'")
            if name in found:
                raise FigureError(f"{path}:{i + 1}: block '{name}' given twice")
            found[name] = (command, i, end)
            i = end
        i += 1
    for name, command in COMMANDS.items():
        if name not in found:
            raise FigureError(f"{path}: no block '{name}' (<!-- readme-figures {name}: {command} -->)")
        if found[name][0] != command:
            raise FigureError(f"{path}: block '{name}' names `{found[name][0]}`, the figures "
                              f"come from `{command}`")
    unknown = set(found) - set(COMMANDS)
    if unknown:
        raise FigureError(f"{path}: unknown blocks {sorted(unknown)}")
    return found


def fresh_blocks(out_dir):
    return {name: block_text(command, (Path(out_dir) / f"{name}.log").read_text())
            for name, command in COMMANDS.items()}


def update(readme, out_dir):
    path = Path(readme)
    lines = path.read_text().split("\n")
    new = fresh_blocks(out_dir)
    # from the last block up, so that the indices of the earlier ones stay valid
    for name, (command, begin, end) in sorted(blocks(lines, path).items(),
                                              key=lambda kv: -kv[1][1]):
        lines[begin + 1:end] = new[name]
    path.write_text("\n".join(lines))
    print(f"readme-figures: wrote {len(new)} blocks of {path}")


def _numbers(line):
    return [m.group(0) for m in NUM_RE.finditer(line)]


def _words(line):
    """The line without its numbers, runs of spaces as one (numbers are padded to widths)."""
    return " ".join(NUM_RE.sub("#", line).split())


def _value(text):
    return float(text.replace(",", ""))


def _unit(text):
    return 10.0 ** -len(text.split(".")[1]) if "." in text else 1.0


def compare_lines(old, new, where):
    """Problems between the README block (old) and a fresh run (new)."""
    if len(old) != len(new):
        return [f"{where}: {len(old)} lines in the README, {len(new)} in a fresh run"]
    problems = []
    for k, (a, b) in enumerate(zip(old, new)):
        if _words(a) != _words(b):
            problems.append(f"{where}, line {k + 1}: the README says '{a}', a fresh run '{b}'")
            continue
        if any(p.match(a) for p in TIMING):
            continue
        for x, y in zip(_numbers(a), _numbers(b)):
            unit = _unit(x) if _unit(x) == _unit(y) else max(_unit(x), _unit(y))
            tol = FIGURE_TOL_UNITS * unit if unit < 1.0 else 0.0
            if abs(_value(x) - _value(y)) > tol:
                problems.append(f"{where}, line {k + 1}: {x} in the README, {y} in a fresh run "
                                f"(tolerance {tol:g}): '{b}'")
    return problems


def check_blocks(readme_lines, new, path):
    problems = []
    for name, (command, begin, end) in blocks(readme_lines, path).items():
        problems += compare_lines(readme_lines[begin + 1:end], new[name],
                                  f"{path} block '{name}' (`{command}`)")
    return problems


def check(readme, out_dir):
    path = Path(readme)
    problems = check_blocks(path.read_text().split("\n"), fresh_blocks(out_dir), path)
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print("readme-figures: README.md is stale: run make readme-figures (and read the diff)",
              file=sys.stderr)
        return 1
    print(f"readme-figures: the {len(COMMANDS)} blocks of {path} agree with a fresh run "
          f"(numbers within {FIGURE_TOL_UNITS:g} units of their last decimal)")
    return 0


def self_test(readme):
    """check_blocks on the README's own blocks: passes unchanged and with a number one unit of
    its last decimal off; fails with a number two units off, a changed integer, a changed word
    and a missing line."""
    path = Path(readme)
    lines = path.read_text().split("\n")
    found = blocks(lines, path)
    own = {name: lines[b + 1:e] for name, (_, b, e) in found.items()}
    failures = []

    def expect(label, new, ok):
        problems = check_blocks(lines, new, path)
        if (not problems) != ok:
            failures.append(f"{label}: expected {'pass' if ok else 'failure'}, got "
                            f"{problems or 'pass'}")

    def changed(name, k, line):
        new = {n: list(b) for n, b in own.items()}
        new[name][k] = line
        return new

    expect("the README's own blocks", own, True)
    decimal = integer = None
    for name, block in own.items():
        for k, line in enumerate(block):
            if any(p.match(line) for p in TIMING):
                continue
            for m in NUM_RE.finditer(line):
                if "." in m.group(0) and decimal is None:
                    decimal = (name, k, m)
                if "." not in m.group(0) and integer is None and m.group(0) != "0":
                    integer = (name, k, m)
    if decimal is None or integer is None:
        raise FigureError(f"{path}: the blocks need a decimal and an integer figure")

    def shifted(where, units):
        name, k, m = where
        text = m.group(0)
        dec = len(text.split(".")[1]) if "." in text else 0
        value = _value(text) + units * _unit(text)
        line = own[name][k]
        return changed(name, k, line[:m.start()] + f"{value:.{dec}f}" + line[m.end():])

    expect("a decimal figure one unit of its last decimal off", shifted(decimal, 1), True)
    expect("a decimal figure two units of its last decimal off", shifted(decimal, 2), False)
    expect("an integer figure off by one", shifted(integer, 1), False)
    name, k, _ = integer
    expect("a changed word", changed(name, k, own[name][k].replace(" ", "  ", 1) + " x"), False)
    short = {n: list(b) for n, b in own.items()}
    del short[name][k]
    expect("a missing line", short, False)
    if failures:
        for f in failures:
            print(f"readme_figures self-test FAILED: {f}", file=sys.stderr)
        return 1
    print("readme_figures self-test: the check passes on README.md's blocks and within one unit "
          "of a last decimal, fails on two units, on an integer, a word and a line")
    return 0


def main(argv):
    try:
        if len(argv) == 2 and argv[0] == "run":
            run(argv[1])
            return 0
        if len(argv) == 3 and argv[0] == "update":
            update(argv[1], argv[2])
            return 0
        if len(argv) == 3 and argv[0] == "check":
            return check(argv[1], argv[2])
        if len(argv) == 2 and argv[0] == "--self-test":
            return self_test(argv[1])
    except FigureError as e:
        print(f"readme-figures: {e}", file=sys.stderr)
        return 1
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
