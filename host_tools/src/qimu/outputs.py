# SPDX-License-Identifier: MIT
"""Output paths, checked before a command starts its work, so that a long run or a recording is
never lost to a name that cannot be written. Each check raises CliError; nothing is created."""
import os

from qimu.errors import CliError


def check_output_file(path: "str | os.PathLike[str]", suffixes: "tuple[str, ...] | list[str]",
                      option: str = "-o") -> None:
    """Raises CliError unless a file named path can be written: its name ends in one of
    suffixes, it is not a folder, its folder exists and is writable (and so is the file, when
    it exists). Nothing is created."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise CliError(f"cannot write {option} {path}: it is a folder, not a file name")
    if suffixes and not path.endswith(tuple(suffixes)):
        names = " or ".join(", ".join(suffixes).rsplit(", ", 1))
        raise CliError(f"cannot write {option} {path}: the name must end in {names}")
    _check_folder(option, path, os.path.dirname(path) or ".")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise CliError(f"cannot write {option} {path}: the file exists and is not writable")


def check_output_folder(path: "str | os.PathLike[str]", option: str) -> None:
    """Raises CliError unless path is a writable folder or can be made one: its parent must
    exist (only the last part of the name is created, later)."""
    path = os.fspath(path)
    if os.path.isdir(path):
        if not os.access(path, os.W_OK | os.X_OK):
            raise CliError(f"cannot write into {option} {path}: the folder is not writable")
        return
    if os.path.lexists(path):
        raise CliError(f"cannot write into {option} {path}: it exists and is not a folder")
    _check_folder(option, path, os.path.dirname(os.path.normpath(path)) or ".")


def _check_folder(option: str, path: str, folder: str) -> None:
    if not os.path.isdir(folder):
        raise CliError(f"cannot write {option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CliError(f"cannot write {option} {path}: the folder {folder} is not writable")
