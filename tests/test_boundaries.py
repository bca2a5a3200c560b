"""The import boundary: core/ is pure (no click, pandas, pyarrow, matplotlib, no printing,
no file I/O), and never imports the layers above it (poliastro's rule)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import ggopt.core

CORE = Path(ggopt.core.__file__).parent
FORBIDDEN_MODULES = {"click", "pandas", "pyarrow", "matplotlib", "tomllib", "pathlib", "io", "sys", "shutil",
                     "tempfile", "csv", "json", "logging"}
FORBIDDEN_CALLS = {"print", "open", "input"}
ALLOWED_OS = {"cpu_count", "sched_getaffinity"}  # core may ask how many CPUs it has, nothing else


#: Every module of core/, its topic subpackages (spacecraft/, analysis/, environment/, objectives/) included.
CORE_FILES = sorted(CORE.rglob("*.py"))


def test_core_walk_reaches_the_subpackages():
    """The purity check below sees every room of core/, not only its top level."""
    rooms = {p.parent.relative_to(CORE).as_posix() for p in CORE_FILES}
    assert {".", "spacecraft", "analysis", "environment", "objectives"} <= rooms, rooms


@pytest.mark.parametrize("path", CORE_FILES, ids=lambda p: p.relative_to(CORE).as_posix())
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
            assert root not in FORBIDDEN_MODULES, f"{path.relative_to(CORE)} imports {name}"
            assert not name.startswith("ggopt.") or name.startswith("ggopt.core"), f"{path.relative_to(CORE)} imports {name}"
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "os":
            assert node.attr in ALLOWED_OS, f"{path.relative_to(CORE)} uses os.{node.attr}"
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in FORBIDDEN_CALLS, f"{path.relative_to(CORE)} calls {node.func.id}()"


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


# -- the repository boundary: nothing refers to a file outside the checkout ----------------

CHECKOUT = Path(__file__).resolve().parent.parent
SKIP_DIRS = {".git", ".venv", "site", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis",
             ".mypy_cache", ".import_linter_cache", "out"}
TEXT_SUFFIXES = {".py", ".md", ".toml", ".yml", ".yaml", ".txt", ".csv", ".cfg", ".ini", ""}
#: What a reference to the project's outside looks like (the spec and seed folders beside the repository).
OUTSIDE = ("../shared", "/work/shared", "MODEL.md")


def _project_files():
    """(relative path, path) of the checkout's text files, not walking into SKIP_DIRS."""
    import os

    for root, dirs, files in os.walk(CHECKOUT):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info"))
        for name in sorted(files):
            path = Path(root) / name
            if path.suffix in TEXT_SUFFIXES:
                yield path.relative_to(CHECKOUT), path


def test_no_file_refers_outside_the_repository():
    """Invariant: the physics lives in docs/model.md; no file cites a spec outside the checkout."""
    this = Path(__file__).resolve()
    hits = [f"{rel}: {needle}" for rel, path in _project_files() if path.resolve() != this
            for needle in OUTSIDE if needle in path.read_text(errors="replace")]
    assert not hits, hits


MD_LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("rel", [rel for rel, _ in _project_files() if rel.suffix == ".md"], ids=str)
def test_markdown_links_stay_in_the_repository(rel):
    """Every link of the README and docs/ is relative and names a file of the checkout (an anchor
    may follow); no web links in the README. mkdocs --strict checks the anchors of docs/."""
    page = CHECKOUT / rel
    bad = []
    for target in MD_LINK.findall(page.read_text()):
        if target.startswith("#"):
            continue
        if "://" in target or target.startswith(("/", "mailto:")):
            bad.append(target)
            continue
        resolved = (page.parent / target.split("#")[0]).resolve()
        if CHECKOUT not in resolved.parents and resolved != CHECKOUT or not resolved.exists():
            bad.append(target)
    assert not bad, f"{rel}: links outside the repository or to nothing: {bad}"
