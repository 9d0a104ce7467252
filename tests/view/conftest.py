# SPDX-License-Identifier: MIT
"""The Python tests' rule here too (under CI=true a skipped test is a failure), and their
stream functions (tests/python/wire_model.py) on the path."""
import importlib.util
import sys
from pathlib import Path

PYTHON_TESTS = Path(__file__).resolve().parents[1] / "python"
sys.path.insert(0, str(PYTHON_TESTS))
_spec = importlib.util.spec_from_file_location("qimu_python_tests_conftest",
                                               PYTHON_TESTS / "conftest.py")
_shared = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_shared)
pytest_runtest_makereport = _shared.pytest_runtest_makereport
