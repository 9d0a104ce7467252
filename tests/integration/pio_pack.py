#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""usage: pio_pack.py OUTDIR   (run from the repository, with PlatformIO's Python)
       pio_pack.py build LIBDIR MAIN.c PROGRAM

build: compile a library PlatformIO installed (LIBDIR, e.g. .pio/libdeps/ENV/qimu) as its
library.json tells PlatformIO to (the C files of build.srcDir, the include path
build.includeDir, build.flags), with MAIN.c, into PROGRAM, with the host's cc ($CC).

library.json checked by PlatformIO's own packer, `pio pkg pack`, which validates the manifest
and writes the package OUTDIR/qimu-VERSION.tar.gz. The packer needs the network for one thing
only: its licence check downloads the SPDX licence list. That list is taken here instead from
the PyPI package license-expression (its SPDX keys, an offline copy of the SPDX list), handed to
PlatformIO's validator in place of the download, so the packer's own licence check still runs.
The licence is also checked on its own: library.json's "license" is a valid SPDX expression
(license-expression), the same as host_tools/pyproject.toml's, and LICENSE is that licence's
text (for MIT: its title line and its grant and warranty sentences).
Then the package must hold every source of lib/sources.txt and every public header, and its
version must be QIMU_VERSION_STRING. One-line errors, exit status 1."""
import json
import os
import re
import sys
import tarfile
import tomllib

# The licences whose text this check knows: the title line and sentences every copy holds.
LICENCE_TEXT = {
    "MIT": ["MIT License",
            "Permission is hereby granted, free of charge, to any person obtaining a copy",
            'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND'],
}


def fail(msg: str) -> "None":
    raise SystemExit(f"pio_pack: {msg}")


def spdx_ids() -> "list[str]":
    from license_expression import get_license_index
    ids = []
    for item in get_license_index():
        if item.get("spdx_license_key"):
            ids.append(item["spdx_license_key"])
    return ids


def check_licence(manifest: dict) -> str:
    from license_expression import get_spdx_licensing
    lic = manifest.get("license", "")
    info = get_spdx_licensing().validate(lic, strict=True)
    if info.errors:
        fail(f"library.json: license {lic!r} is not a valid SPDX expression: {info.errors[0]}")
    with open("host_tools/pyproject.toml", "rb") as f:
        py = tomllib.load(f)["project"]["license"]
    if py != lic:
        fail(f"library.json says license {lic!r}, host_tools/pyproject.toml {py!r}")
    if lic not in LICENCE_TEXT:
        fail(f"library.json: no check of LICENSE's text for {lic!r} (pio_pack.py LICENCE_TEXT)")
    text = " ".join(open("LICENSE", encoding="utf-8").read().split())
    for sentence in LICENCE_TEXT[lic]:
        if sentence not in text:
            fail(f"LICENSE is not the {lic} licence: it lacks {sentence!r}")
    return lic


def pack(outdir: str) -> None:
    from platformio.__main__ import main as pio_main
    from platformio.package.manifest.schema import ManifestSchema
    ids = spdx_ids()
    ManifestSchema.load_spdx_licenses = staticmethod(
        lambda: {"licenses": [{"licenseId": i} for i in ids]})
    rc = pio_main(["pio", "pkg", "pack", ".", "--output", outdir])
    if rc:
        fail(f"pio pkg pack exited with {rc}")


def check_package(path: str, version: str) -> int:
    with tarfile.open(path) as t:
        names = set(t.getnames())
        manifest = json.load(t.extractfile("library.json"))
    if manifest["version"] != version:
        fail(f"{path}: version {manifest['version']}, lib/include/qimu/version.h {version}")
    wanted = ["lib/" + line.strip() for line in open("lib/sources.txt")
              if line.strip() and not line.startswith("#")]
    wanted += [f"lib/include/qimu/{h}" for h in sorted(os.listdir("lib/include/qimu"))]
    missing = [w for w in wanted if w not in names]
    if missing:
        fail(f"{path} lacks {', '.join(missing)}")
    return len(wanted)


def build(libdir: str, main_c: str, program: str) -> int:
    import subprocess
    with open(os.path.join(libdir, "library.json"), encoding="utf-8") as f:
        b = json.load(f).get("build", {})
    src = os.path.join(libdir, b.get("srcDir", "src"))
    inc = os.path.join(libdir, b.get("includeDir", "include"))
    sources = sorted(os.path.join(src, n) for n in os.listdir(src) if n.endswith(".c"))
    cmd = [os.environ.get("CC", "cc"), *b.get("flags", []), "-Wall", "-Wextra", "-Werror",
           f"-I{inc}", main_c, *sources, "-lm", "-o", program]
    if subprocess.run(cmd).returncode:
        fail(f"the installed library does not build as its library.json says: {' '.join(cmd)}")
    print(f"pio_pack: {libdir}: {len(sources)} sources of {b.get('srcDir')} built with "
          f"-I{b.get('includeDir')} {' '.join(b.get('flags', []))}")
    return 0


def main(argv: "list[str]") -> int:
    if len(argv) == 5 and argv[1] == "build":
        return build(*argv[2:])
    if len(argv) != 2:
        print(__doc__.splitlines()[0], file=sys.stderr)
        return 2
    outdir = argv[1]
    with open("library.json", encoding="utf-8") as f:
        manifest = json.load(f)
    lic = check_licence(manifest)
    m = re.search(r'#define QIMU_VERSION_STRING "([^"]+)"',
                  open("lib/include/qimu/version.h").read())
    version = m.group(1) if m else fail("no QIMU_VERSION_STRING in version.h")
    os.makedirs(outdir, exist_ok=True)
    path = os.path.join(outdir, f"qimu-{version}.tar.gz")
    if os.path.exists(path):
        os.remove(path)
    pack(outdir)
    if not os.path.exists(path):
        fail(f"pio pkg pack wrote no {path}")
    n = check_package(path, version)
    print(f"pio_pack: {path}: packed by pio pkg pack, version {version}, licence {lic} (SPDX, "
          f"as pyproject.toml, LICENSE its text), {n} sources and headers")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
