# SPDX-License-Identifier: MIT
"""The optional parts of the package (pyproject.toml's extras) and the one-line message of a
command that needs one that is not installed."""
import importlib
from types import ModuleType

from qimu.errors import CliError

# module -> (extra, distribution on PyPI)
EXTRAS = {
    "vqf": ("peers", "vqf"), "imufusion": ("peers", "imufusion"), "ahrs": ("peers", "ahrs"),
    "matplotlib": ("plot", "matplotlib"), "smbus2": ("capture", "smbus2"),
}


class MissingExtra(CliError):
    """A module of an extra is not installed (the message names the extra to install)."""


def message(module: str, what: str) -> str:
    """'WHAT needs DIST, which is not installed: pip install 'qimu[EXTRA]''"""
    extra, dist = EXTRAS[module]
    return f"{what} needs {dist}, which is not installed: pip install 'qimu[{extra}]'"


def need(module: str, what: str) -> ModuleType:
    """import module (a key of EXTRAS), or MissingExtra naming the extra for `what`."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(message(module, what)) from None
