# SPDX-License-Identifier: MIT
"""The C extension qimu._core, built from the C library's sources at install time.

The sources live outside host_tools/ in the repository: lib/ (the library) and
ports/host/filter_run.[ch] (the filter step qimu-replay runs, so that both give the same
floats). Built from the repository (`pip install ./host_tools`, `pip install -e host_tools`)
they are read from there; an sdist carries a copy of them under ext/vendor/ (made by the sdist
command below), which a build from the sdist uses. Everything else is in pyproject.toml.
"""
import shutil
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.sdist import sdist

HERE = Path(__file__).resolve().parent
VENDOR = Path("ext") / "vendor"  # relative to HERE: setuptools wants relative source paths
# What the extension needs from the repository, relative to its root.
C_DIRS = ("lib/include/qimu", "lib/src")
C_FILES = ("lib/sources.txt", "ports/host/filter_run.c", "ports/host/filter_run.h", "LICENSE")


def c_root() -> Path:
    """Where lib/ and ports/host/ are: the sdist's copy, else the repository around us."""
    if (HERE / VENDOR / "lib" / "sources.txt").is_file():
        return VENDOR
    repo = HERE.parent
    if not (repo / "lib" / "src").is_dir():
        raise SystemExit("qimu: the C library sources (lib/) are neither in ext/vendor/ (an "
                         "sdist) nor beside host_tools/ (the repository)")
    return Path("..")


class SdistWithLib(sdist):
    """An sdist that carries the C sources it builds from (ext/vendor/)."""

    def make_release_tree(self, base_dir, files):  # type: ignore[no-untyped-def]
        # The extension's sources outside host_tools/ (../lib/...) are listed by setuptools
        # with their relative paths; they go to ext/vendor/ instead of beside the release tree.
        files = [f for f in files if not Path(f).parts[0] == ".."]
        super().make_release_tree(base_dir, files)
        root = HERE / c_root()
        dest = Path(base_dir) / VENDOR
        for d in C_DIRS:
            shutil.copytree(root / d, dest / d, dirs_exist_ok=True)
        for f in C_FILES:
            (dest / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / f, dest / f)


def lib_sources(root: Path) -> "list[str]":
    """The library's sources: lib/sources.txt, the one list every build of it reads."""
    text = (HERE / root / "lib" / "sources.txt").read_text()
    return [str(root / "lib" / line.strip()) for line in text.splitlines()
            if line.strip() and not line.startswith("#")]


root = c_root()
sources = ["ext/qimu_core.c", str(root / "ports/host/filter_run.c")] + lib_sources(root)

core = Extension(
    "qimu._core",
    sources=sources,
    include_dirs=[str(root / "lib/include"), str(root / "lib/src"), str(root / "ports/host")],
    # No contraction of a * b + c into one fused multiply-add (the library is built as ISO C99,
    # where gcc contracts nothing): the same operations as qimu-replay, on every target.
    extra_compile_args=["-std=c99", "-ffp-contract=off"],
)

setup(ext_modules=[core], cmdclass={"sdist": SdistWithLib})
