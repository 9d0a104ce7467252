# SPDX-License-Identifier: MIT
"""The user error of every subcommand and how a subcommand's run is reported.

Every error is one line on stderr, `qimu COMMAND: error: PROBLEM`, with exit status 2. This
module imports nothing of the package, so every subcommand can raise CliError without importing
the command line (qimu.cli), which imports them all.
"""
import argparse
import sys
from typing import Callable, Optional


class CliError(Exception):
    """A user error: printed as one line on stderr, exit status 2."""


def run_command(command: str, func: Callable[[argparse.Namespace], Optional[int]],
                args: argparse.Namespace) -> int:
    """func(args) as the command line runs a subcommand: its exit code (0 for None), a CliError
    printed as one line with status 2, Ctrl-C status 130."""
    try:
        return func(args) or 0
    except CliError as e:
        message = " ".join(str(e).splitlines())
        print(f"qimu {command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
