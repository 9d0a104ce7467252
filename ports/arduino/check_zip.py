#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Check that the Arduino library zip holds exactly the laid-out tree, file for file.

usage: check_zip.py ZIP DIR   (DIR: build/arduino/qimu; the zip's entries start with qimu/)
Standard library only.
"""
import os
import sys
import zipfile


def main():
    if len(sys.argv) != 3:
        print("usage: check_zip.py ZIP DIR", file=sys.stderr)
        return 2
    zpath, root = sys.argv[1], sys.argv[2]
    top = os.path.basename(os.path.normpath(root))
    tree = {}
    for d, _, files in os.walk(root):
        for f in files:
            p = os.path.join(d, f)
            tree[os.path.join(top, os.path.relpath(p, root))] = open(p, "rb").read()
    try:
        with zipfile.ZipFile(zpath) as z:
            got = {n: z.read(n) for n in z.namelist() if not n.endswith("/")}
    except (OSError, zipfile.BadZipFile) as e:
        print(f"check_zip.py: {zpath}: {e}", file=sys.stderr)
        return 1
    bad = sorted(set(tree) ^ set(got)) + sorted(n for n in tree if n in got and tree[n] != got[n])
    for key in ("library.properties", "src/qimu.h"):
        if os.path.join(top, key) not in got:
            bad.append(f"{top}/{key} missing")
    if bad:
        print(f"check_zip.py: {zpath} differs from {root}: {', '.join(bad[:5])}", file=sys.stderr)
        return 1
    print(f"{zpath}: {len(got)} files, the same as {root}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
