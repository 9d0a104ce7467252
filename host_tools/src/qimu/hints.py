# SPDX-License-Identifier: MIT
"""Type names the package's signatures share."""
import argparse
import os
from typing import TYPE_CHECKING, Any, Union

import numpy.typing as npt

Array = npt.NDArray[Any]        # a numpy array (float, or bool for flags)
ArrayLike = npt.ArrayLike       # anything numpy turns into one
PathLike = Union[str, "os.PathLike[str]"]
# What add_parser(subparsers) of a subcommand module is given.
if TYPE_CHECKING:
    SubParsers = argparse._SubParsersAction[argparse.ArgumentParser]
else:
    SubParsers = argparse._SubParsersAction
