# SPDX-License-Identifier: MIT
"""The package type-checks: mypy on host_tools/src/qimu (settings in host_tools/pyproject.toml,
[tool.mypy]) finds no error, and every public function (no leading underscore) has annotated
parameters and return type, so that mypy checks its body."""
import ast
import importlib.util
import os
import subprocess
import sys

import pytest

from conftest import REPO

HOST_TOOLS = REPO / "host_tools"
PACKAGE = HOST_TOOLS / "src" / "qimu"


def unannotated(source, name="<source>"):
    """'FILE:LINE name' of each public function (methods and nested functions included) whose
    parameters (other than self and cls) or return type are not annotated."""
    out = []
    for node in ast.walk(ast.parse(source, name)):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) \
                or node.name.startswith("_"):
            continue
        a = node.args
        params = a.posonlyargs + a.args + a.kwonlyargs + [p for p in (a.vararg, a.kwarg) if p]
        if node.returns is None or any(p.annotation is None for p in params
                                       if p.arg not in ("self", "cls")):
            out.append(f"{name}:{node.lineno} {node.name}")
    return out


def test_the_annotation_check_sees_what_is_missing():
    src = ("def f(a: int) -> int: ...\ndef g(a): ...\ndef h(a: int): ...\ndef _p(a): ...\n"
           "class C:\n    def m(self, *args) -> None: ...\n    def n(self) -> None: ...\n")
    assert unannotated(src) == ["<source>:2 g", "<source>:3 h", "<source>:6 m"]


def test_every_public_function_is_annotated():
    missing = []
    for path in sorted(PACKAGE.rglob("*.py")):
        missing += unannotated(path.read_text(), str(path.relative_to(REPO)))
    assert not missing, "public functions without type hints:\n" + "\n".join(missing)


def test_mypy_finds_no_error():
    if importlib.util.find_spec("mypy") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("mypy is not installed (pip install -e 'host_tools[test]')")
        pytest.skip("mypy is not installed: the qimu package is not type-checked")
    r = subprocess.run([sys.executable, "-m", "mypy", "--no-error-summary"], cwd=HOST_TOOLS,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"mypy (in host_tools/):\n{r.stdout}{r.stderr}"
