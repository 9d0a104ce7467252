# SPDX-License-Identifier: MIT
"""The qimu source tree, for what the package uses from it (the programs `make` builds there).

Found, in this order: the folder named by $QIMU_REPO; the source tree this package is imported
from (an editable install, or PYTHONPATH=host_tools/src); the current folder or the nearest of
its parents that is a qimu source tree. A package installed elsewhere therefore works from
inside a checkout, or anywhere with QIMU_REPO set; otherwise find() says how to point it there.
"""
import os
from pathlib import Path
from typing import Optional

ENV = "QIMU_REPO"
# Paths every qimu source tree has: the C library's headers and this package's project file.
MARKERS = (os.path.join("lib", "include", "qimu"), os.path.join("host_tools", "pyproject.toml"))


class RepoNotFound(LookupError):
    """No qimu source tree could be found (one-line message saying how to give one)."""


def is_repo(path: "str | os.PathLike[str]") -> bool:
    """Whether path is the top folder of a qimu source tree."""
    return all(os.path.exists(os.path.join(path, m)) for m in MARKERS)


def package_tree() -> Optional[Path]:
    """The source tree this package is imported from (host_tools/src/qimu inside it), or None
    when the package is installed elsewhere."""
    top = Path(__file__).resolve().parents[3]
    return top if is_repo(top) else None


def find(cwd: "str | os.PathLike[str] | None" = None) -> Path:
    """The qimu source tree (see the module's description). Raises RepoNotFound."""
    env = os.environ.get(ENV)
    if env:
        if not is_repo(env):
            raise RepoNotFound(f"{ENV}={env} is not a qimu source tree (it has no "
                               f"{' or no '.join(MARKERS)})")
        return Path(env).resolve()
    tree = package_tree()
    if tree is not None:
        return tree
    here = Path(cwd if cwd is not None else os.getcwd()).resolve()
    for folder in (here, *here.parents):
        if is_repo(folder):
            return folder
    raise RepoNotFound(f"no qimu source tree: the package is installed outside one and {here} "
                       f"is not inside one (run from a qimu checkout, or set {ENV} to it)")
