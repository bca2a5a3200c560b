"""Meta-tests in the manner of python-control: every command-line option is documented,
every public library function documents its parameters."""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

import click
import pytest

from ggopt.cli.main import cli

README = Path(__file__).resolve().parents[1] / "README.md"
#: The user documentation: the README and the pages of docs/ (the options are documented there).
DOCS = Path(__file__).resolve().parents[1] / "docs"


def _user_docs() -> str:
    return "\n".join(p.read_text() for p in [README, *sorted(DOCS.rglob("*.md"))])


def _commands():
    ctx = click.Context(cli)
    for name in sorted(cli.list_commands(ctx)):  # commands load lazily
        yield name, cli.get_command(ctx, name)


@pytest.mark.parametrize("name, cmd", list(_commands()), ids=[n for n, _ in _commands()])
def test_every_option_has_help_and_is_in_the_readme(name, cmd):
    if not README.exists():
        pytest.skip("README.md is not beside the tests (installed copy)")
    text = _user_docs()
    assert f"ggopt {name}" in text, f"README and docs/ never show 'ggopt {name}'"
    assert cmd.help, f"ggopt {name} has no help text"
    for p in cmd.params:
        if not isinstance(p, click.Option) or p.hidden:
            continue
        assert p.help, f"ggopt {name} {p.opts[0]} has no help"
        long = [o for o in p.opts if o.startswith("--")]
        if long and long[0] != "--help":
            assert long[0] in text, f"README and docs/ never mention {long[0]} of ggopt {name}"


PUBLIC_MODULES = ["ggopt", "ggopt.core", "ggopt.core.objectives", "ggopt.core.environment.units", "ggopt.configs",
                  "ggopt.configs.files", "ggopt.studies", "ggopt.optimizers", "ggopt.optimizers.text",
                  "ggopt.studies.batch", "ggopt.reproduce"]


@pytest.mark.parametrize("modname", PUBLIC_MODULES)
def test_every_public_function_documents_its_parameters(modname):
    mod = importlib.import_module(modname)
    missing = []
    for name in getattr(mod, "__all__", []):
        obj = getattr(mod, name)
        if not inspect.isfunction(obj):
            continue
        doc = inspect.getdoc(obj)
        if not doc:
            missing.append(f"{name}: no docstring")
            continue
        for p in inspect.signature(obj).parameters:
            if p not in doc:
                missing.append(f"{name}({p})")
    assert not missing, f"{modname}: undocumented: {missing}"


def test_every_public_method_of_the_api_classes_documents_its_parameters():
    import ggopt

    missing = []
    for cname in ggopt.__all__:
        cls = getattr(ggopt, cname)
        if not inspect.isclass(cls) or issubclass(cls, BaseException) or not cls.__module__.startswith("ggopt"):
            continue
        for name, fn in vars(cls).items():
            if name.startswith("_") or not inspect.isfunction(fn):
                continue
            params = [p for p in inspect.signature(fn).parameters if p not in ("self", "cls")]
            doc = inspect.getdoc(fn) or ""
            missing += [f"{cname}.{name}({p})" for p in params if p not in doc]
    assert not missing, f"undocumented: {missing}"


#: Functions allowed over MAX_FUNCTION_LINES, with the reason a reader sees at once.
LONG_FUNCTIONS: dict[str, str] = {
    "core/analysis/compiled.py:_kinematics": "one numba kernel: the tree's rotations, positions, Jacobians and M(q) "
                                             "in one pass over the bodies (q only: the Jacobian's rate steps reuse it)",
    "core/analysis/compiled.py:_forces": "one numba kernel: Kane's generalized forces in one pass over the bodies "
                                         "from the kinematics, so the per-body intermediates never leave the frame",
    "core/analysis/compiled.py:_dop853": "scipy's DOP853 step loop (stages, error norm, step control, dense output, "
                                         "the tumble's bisection) as one compiled function, line for line with scipy's",
    "core/analysis/lanes.py:_kin": "compiled._kinematics over many designs (the design axis innermost): one pass "
                                   "over the bodies, the same statements as the one-design kernel",
    "core/analysis/lanes.py:_frc": "compiled._forces over many designs: Kane's generalized forces in one pass over "
                                   "the bodies, line for line with the one-design kernel",
    "core/analysis/lanes.py:_dop853_lanes": "compiled._dop853's step loop for every lane with one call site of the "
                                            "right-hand side (a second would compile the equations twice)",
    "core/analysis/fastmodal.py:__init__": "traces the whole modal program once (blocks, inverses, state matrices) "
                                           "on one tape; split, the tape's shared subexpressions would be traced twice",
}
MAX_FUNCTION_LINES = 60


def function_lengths(root: Path):
    """(lines without the docstring, "path:line name") of every function in the package's modules."""
    import ast

    files = [root / "__init__.py", root / "__main__.py"]
    for sub in ("core", "configs", "execution", "optimizers", "studies", "reproduce", "cli"):
        files += sorted((root / sub).rglob("*.py"))
    for f in files:
        rel = f.relative_to(root)
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                first = node.body[0]
                if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                        and isinstance(first.value.value, str):
                    n -= first.end_lineno - first.lineno + 1
                yield n, f"{rel}:{node.name}"


def test_no_function_over_60_lines():
    """docs: one idea per function; a long one needs its reason in LONG_FUNCTIONS."""
    root = Path(__file__).resolve().parents[1]
    found = list(function_lengths(root))
    assert len(found) > 300  # the walk saw the package
    long = [f"{where} ({n} lines)" for n, where in found if n > MAX_FUNCTION_LINES and where not in LONG_FUNCTIONS]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines (split, or give the reason): {long}"


def test_the_optimizers_hold_no_objective_names():
    """One registry per concept: the optimizers never branch on an objective's name.

    An objective name may be a default argument (Problem's ``"t_half"``, pareto's pair), but it
    never appears in a comparison, a ``match`` or as a key of a table in optimizers/: what an
    objective means comes from its own forms in the registry."""
    import ast

    from ggopt.core.objectives import OBJECTIVES

    root = Path(__file__).resolve().parents[1] / "optimizers"
    found, seen = [], 0
    for f in sorted(root.glob("*.py")):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Compare):
                names = [n for n in [node.left, *node.comparators] if isinstance(n, ast.Constant)]
            elif isinstance(node, ast.Dict):
                names = [k for k in node.keys if isinstance(k, ast.Constant)]
            elif isinstance(node, ast.match_case) and isinstance(node.pattern, ast.MatchValue):
                names = [node.pattern.value] if isinstance(node.pattern.value, ast.Constant) else []
            found += [f"{f.name}:{n.lineno} {n.value!r}" for n in names if n.value in OBJECTIVES]
            seen += isinstance(node, ast.Constant) and node.value in OBJECTIVES
    assert seen >= 1  # the walk sees names (Problem's default at least), so it can find a branch on one
    assert found == [], found

