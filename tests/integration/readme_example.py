#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The README's code examples, pulled out as written.

  readme_example.py extract README NAME OUT.c     the fenced block between
      <!-- readme-example: NAME --> and <!-- end readme-example -->, its body only
  readme_example.py check README NAME OUTPUT      OUTPUT (what the program printed) against the
      block between <!-- readme-example-output: NAME --> and <!-- end readme-example-output -->:
      the same words, every number within one unit of its last printed decimal (the README
      rounds what a float computation prints, and another libm may round the last digit the
      other way)
  readme_example.py same-as README NAME FILE      the block NAME is FILE as written, less FILE's
      first line when that is its SPDX licence line

One-line errors and exit status 1 when a block is missing or the output differs."""
import re
import sys

NUMBER = re.compile(r"[-+]?\d+(?:\.(\d+))?")


def fenced_block(text: str, marker: str, end: str, name: str) -> str:
    m = re.search(rf"<!-- {marker}: {re.escape(name)} -->\n```[a-z]*\n(.*?)```\n<!-- {end} -->",
                  text, re.S)
    if not m:
        raise SystemExit(f"readme_example: no fenced block between '<!-- {marker}: {name} -->' "
                         f"and '<!-- {end} -->'")
    return m.group(1)


def tokens(text: str) -> "list[str]":
    return re.findall(r"[-+]?\d+(?:\.\d+)?|[^\s\d]+", text.replace(",", " , "))


def same(expected: str, got: str) -> bool:
    a, b = tokens(expected), tokens(got)
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        mx = NUMBER.fullmatch(x)
        if mx and NUMBER.fullmatch(y):
            unit = 10.0 ** -len(mx.group(1) or "")
            if abs(float(x) - float(y)) > unit * 1.0000001:
                return False
        elif x != y:
            return False
    return True


def main(argv: "list[str]") -> int:
    if len(argv) != 5 or argv[1] not in ("extract", "check", "same-as"):
        print(__doc__.splitlines()[2].strip(), file=sys.stderr)
        return 2
    cmd, readme, name, path = argv[1:]
    text = open(readme, encoding="utf-8").read()
    if cmd == "extract":
        with open(path, "w", encoding="utf-8") as f:
            f.write(fenced_block(text, "readme-example", "end readme-example", name))
        return 0
    if cmd == "same-as":
        block = fenced_block(text, "readme-example", "end readme-example", name)
        lines = open(path, encoding="utf-8").read().splitlines(keepends=True)
        body = "".join(lines[1:] if lines and "SPDX-License-Identifier" in lines[0] else lines)
        if block != body:
            print(f"readme_example: the README's {name} block is not {path} as written",
                  file=sys.stderr)
            return 1
        print(f"readme_example: the README's {name} block is {path}")
        return 0
    expected = fenced_block(text, "readme-example-output", "end readme-example-output", name)
    got = open(path, encoding="utf-8").read()
    if not same(expected, got):
        print(f"readme_example: {name} printed {got.strip()!r}, the README says "
              f"{expected.strip()!r}", file=sys.stderr)
        return 1
    print(f"readme_example: {name} prints what the README says: {got.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
