"""The import boundary: core/ is pure (no click, pandas, pyarrow, matplotlib, no printing,
no file I/O), and never imports the layers above it (poliastro's rule)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import ggopt.core

CORE = Path(ggopt.core.__file__).parent
FORBIDDEN_MODULES = {"click", "pandas", "pyarrow", "matplotlib", "tomllib", "pathlib", "io", "sys", "shutil",
                     "tempfile", "csv", "json", "logging"}
FORBIDDEN_CALLS = {"print", "open", "input"}
ALLOWED_OS = {"cpu_count", "sched_getaffinity"}  # core may ask how many CPUs it has, nothing else


@pytest.mark.parametrize("path", sorted(CORE.glob("*.py")), ids=lambda p: p.name)
def test_core_is_pure(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""] if node.level == 0 else []
        else:
            names = []
        for name in names:
            root = name.split(".")[0]
            assert root not in FORBIDDEN_MODULES, f"{path.name} imports {name}"
            assert not name.startswith("ggopt.") or name.startswith("ggopt.core"), f"{path.name} imports {name}"
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "os":
            assert node.attr in ALLOWED_OS, f"{path.name} uses os.{node.attr}"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in FORBIDDEN_CALLS, f"{path.name} calls {node.func.id}()"


def test_every_core_parameter_is_documented():
    """python-control's meta-test: every public function's parameters appear in its docstring."""
    import inspect

    missing = []
    for name in ggopt.core.__all__:
        obj = getattr(ggopt.core, name)
        if not inspect.isfunction(obj):
            continue
        doc = inspect.getdoc(obj) or ""
        for p in inspect.signature(obj).parameters:
            if p not in doc:
                missing.append(f"{name}({p})")
    assert not missing, missing
