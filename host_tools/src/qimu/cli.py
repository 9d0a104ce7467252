# SPDX-License-Identifier: MIT
"""The `qimu` command line: one subcommand per module.

Each module in COMMANDS provides `add_parser(subparsers)`, which registers its subcommand and
sets `func` (taking the parsed arguments, returning an exit code) as its default.

Every error is one line on stderr, `qimu COMMAND: error: PROBLEM`, with exit status 2: the
usage errors argparse finds and the CliErrors (qimu.errors) a command raises alike. Output paths
are checked with qimu.outputs before a command starts its work.
"""
import argparse
import sys
from types import ModuleType
from typing import NoReturn, Optional, Sequence

from qimu import (__version__, bank, broad, capture, config, demo, eval, monitor, plot, sim,
                  stream_record, view)
from qimu.errors import run_command

# The modules that provide a subcommand, in the order `--help` lists them.
COMMANDS: "list[ModuleType]" = [demo, sim, broad, eval, bank, monitor, view, stream_record,
                               capture, plot, config]
VERSION = f"qimu {__version__}"


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: the command and the problem, with a hint
    to --help instead of the whole usage block. Subcommand parsers inherit it."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> Parser:
    parser = Parser(
        prog="qimu",
        description="qimu host tools: IMU traces, evaluation and the orientation stream.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  qimu sim vehicle -o vehicle.csv.gz\n  qimu eval vehicle.csv.gz\n"
               "  qimu COMMAND --help",
    )
    parser.add_argument("--version", action="version", version=VERSION)
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", dest="command")
    for module in COMMANDS:
        module.add_parser(sub)
    for p in sub.choices.values():
        p.add_argument("--version", action="version", version=VERSION,
                       help="show the version of the qimu host tools and exit")
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "func"):
        parser.print_help(sys.stderr)
        return 2
    return run_command(args.command, args.func, args)
