#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Fails when the CMake build and the Makefile drift apart.

usage: check_cmake_build.py --make-src "LIB_SRC" --flags "FLAGS" COMPILE_COMMANDS.json...
           [--size-tool TOOL --make-objects DIR --cmake-archive LIB.a]

- The library sources: the files lib/src/*.c on disk, the Makefile's LIB_SRC (read from
  lib/sources.txt) and the lib/src/ files of each CMake build (its compile_commands.json) must
  be the same set.
- Every compile command of a lib/src/ file holds every flag of FLAGS (the Makefile's LIB_WARN
  for the host build; ARM_FLAGS_<target> and ARM_OPT for a cross build).
- With --size-tool: each object of the CMake cross build has the .text, .data and .bss sizes of
  the Makefile's object of the same source (same compiler and flags, so the same code).
One line per problem, exit status 1."""
import argparse
import glob
import json
import os
import shlex
import subprocess
import sys


def lib_sources(commands: "list[dict]") -> "dict[str, list[str]]":
    out = {}
    for c in commands:
        path = os.path.normpath(c["file"])
        parts = path.split(os.sep)
        if len(parts) >= 3 and parts[-3:-1] == ["lib", "src"]:
            args = c.get("arguments") or shlex.split(c["command"])
            out["lib/src/" + parts[-1]] = args
    return out


def sizes(tool: str, files: "list[str]") -> "dict[str, tuple[int, int, int]]":
    text = subprocess.run([tool, *files], check=True, capture_output=True, text=True).stdout
    out = {}
    for line in text.splitlines()[1:]:
        f = line.split()
        name = os.path.basename(f[5]).split(".")[0]
        out[name] = (int(f[0]), int(f[1]), int(f[2]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--make-src", required=True)
    ap.add_argument("--flags", required=True)
    ap.add_argument("--size-tool")
    ap.add_argument("--make-objects")
    ap.add_argument("--cmake-archive")
    ap.add_argument("compile_commands", nargs="+")
    a = ap.parse_args()
    problems = []
    disk = set(glob.glob("lib/src/*.c"))
    make = set(a.make_src.split())
    if disk != make:
        problems.append(f"lib/sources.txt and lib/src/*.c differ: only listed "
                        f"{sorted(make - disk)}, only on disk {sorted(disk - make)}")
    flags = a.flags.split()
    for path in a.compile_commands:
        with open(path, encoding="utf-8") as f:
            cmake = lib_sources(json.load(f))
        if set(cmake) != make:
            problems.append(f"{path}: CMake builds {sorted(cmake)}, the Makefile {sorted(make)}")
        for src, args in sorted(cmake.items()):
            missing = [x for x in flags if x not in args]
            if missing:
                problems.append(f"{path}: {src} built without {' '.join(missing)}")
    if a.size_tool:
        ours = sizes(a.size_tool, sorted(glob.glob(os.path.join(a.make_objects, "*.o"))))
        theirs = sizes(a.size_tool, [a.cmake_archive])
        if ours != theirs:
            problems.append(f"{a.cmake_archive}: text/data/bss {theirs}, the Makefile's {ours}")
        else:
            total = sum(t for t, _, _ in ours.values())
            print(f"check_cmake_build: {a.cmake_archive}: {len(ours)} objects, each of the size "
                  f"the Makefile builds ({total} bytes of .text in all)")
    if problems:
        sys.stderr.write("".join(f"check_cmake_build: {p}\n" for p in problems))
        return 1
    print(f"check_cmake_build: {len(make)} sources and their flags agree in "
          f"{len(a.compile_commands)} build(s)")
    return 0

if __name__ == "__main__":
    sys.exit(main())
