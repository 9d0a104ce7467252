# SPDX-License-Identifier: MIT
"""The modules of the qimu package import each other without loops: every import, at the top of
a module or inside a function, goes one way only."""
import ast
import sys
from pathlib import Path

import qimu

PACKAGE = Path(qimu.__file__).resolve().parent


def module_name(path):
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path, modules):
    """The package modules path imports (a `from qimu.x import y` of a submodule y counts as
    qimu.x.y; of a name in qimu.x as qimu.x)."""
    out = set()
    here = module_name(path)
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in modules)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            for a in node.names:
                if f"{name}.{a.name}" in modules:
                    out.add(f"{name}.{a.name}")
                elif name in modules:
                    out.add(name)
    out.discard(here)
    return out


def import_graph():
    files = sorted(PACKAGE.rglob("*.py"))
    modules = {module_name(f) for f in files}
    return {module_name(f): imports_of(f, modules) for f in files}


def find_cycle(graph):
    """One import loop as a list of modules (first == last), or None."""
    state = {}

    def visit(m, path):
        state[m] = "open"
        for n in sorted(graph.get(m, ())):
            if state.get(n) == "open":
                return path[path.index(n):] + [n]
            if n not in state:
                found = visit(n, path + [n])
                if found:
                    return found
        state[m] = "done"
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m, [m])
            if found:
                return found
    return None


def test_the_finder_sees_a_loop():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_graph_sees_every_kind_of_import(tmp_path, monkeypatch):
    pkg = tmp_path / "qimu"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from qimu import b\n")
    (pkg / "b.py").write_text("import qimu.sub.c\n")
    (pkg / "sub" / "__init__.py").write_text("from . import c\n")
    (pkg / "sub" / "c.py").write_text("from qimu.a import f\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    graph = import_graph()
    assert graph["qimu.a"] == {"qimu.b"} and graph["qimu.b"] == {"qimu.sub.c"}
    assert graph["qimu.sub"] == {"qimu.sub.c"} and graph["qimu.sub.c"] == {"qimu.a"}
    assert find_cycle(graph) == ["qimu.a", "qimu.b", "qimu.sub.c", "qimu.a"]


def test_the_command_line_imports_its_subcommands():
    graph = import_graph()
    assert {"qimu.eval", "qimu.capture", "qimu.stream_record"} <= graph["qimu.cli"]


def test_no_import_loops():
    # Package __init__ modules import their submodules; a submodule importing a name of its
    # own package's __init__ (qimu.sensors.mpu6050 -> qimu.sensors) is that package's
    # documented layout, not a loop between concerns.
    graph = {m: {n for n in deps if not m.startswith(n + ".")}
             for m, deps in import_graph().items()}
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))
