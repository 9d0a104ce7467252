# SPDX-License-Identifier: MIT
"""The `qimu` command line: one subcommand per module.

Each module named in COMMANDS provides `add_parser(subparsers)`, which registers its subcommand
and sets `func` (taking the parsed arguments, returning an exit code) as its default.

Every error is one line on stderr, `qimu COMMAND: error: PROBLEM`, with exit status 2: the
usage errors argparse finds and the CliErrors a command raises alike. Output paths are checked
with check_output_file / check_output_folder before a command starts its work, so that a long
run or a recording is never lost to a name that cannot be written.
"""
import argparse
import importlib
import os
import sys

from qimu import __version__

# Modules of this package that provide a subcommand, in the order `--help` lists them.
COMMANDS = ["demo", "sim", "broad", "eval", "monitor", "record", "capture", "plot"]
VERSION = f"qimu {__version__}"


class CliError(Exception):
    """A user error: printed as one line on stderr, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: the command and the problem, with a hint
    to --help instead of the whole usage block. Subcommand parsers inherit it."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser():
    parser = Parser(
        prog="qimu",
        description="qimu host tools: IMU traces, evaluation and the orientation stream.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu sim vehicle -o vehicle.csv.gz\n  qimu eval vehicle.csv.gz\n"
               "  qimu COMMAND --help",
    )
    parser.add_argument("--version", action="version", version=VERSION)
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", dest="command")
    for name in COMMANDS:
        importlib.import_module(f"qimu.{name}").add_parser(sub)
    for p in sub.choices.values():
        p.add_argument("--version", action="version", version=VERSION,
                       help="show the version of the qimu host tools and exit")
    return parser


def check_output_file(path, suffixes, option="-o"):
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


def check_output_folder(path, option):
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


def _check_folder(option, path, folder):
    if not os.path.isdir(folder):
        raise CliError(f"cannot write {option} {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CliError(f"cannot write {option} {path}: the folder {folder} is not writable")


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.func(args) or 0
    except CliError as e:
        message = " ".join(str(e).splitlines())
        print(f"qimu {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
