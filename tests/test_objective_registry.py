"""The objective registry's decorator and the one direction of imports around it.

An objective is registered by :func:`ggopt.core.objectives.register` on the function that gives
its value (docs/guide/objectives.md, "Defining an objective"); the analyses it wraps
(core/analysis, core/environment, core/spacecraft) never import the registry back.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

import ggopt
import ggopt.core
from ggopt.core.errors import ObjectiveError
from ggopt.core.objectives import OBJECTIVES, get_objective, objectives_for, register
from ggopt.core.objectives import registry

CHECKOUT = Path(__file__).resolve().parent.parent
CORE = Path(ggopt.core.__file__).parent


@pytest.fixture
def scratch():
    """Names registered by a test are removed afterwards (and the NAME@VALUE cache cleared)."""
    before = list(OBJECTIVES)
    yield
    for name in [n for n in OBJECTIVES if n not in before]:
        del OBJECTIVES[name]
    registry._at.cache_clear()


def _docs_example() -> str:
    page = (CHECKOUT / "docs" / "guide" / "objectives.md").read_text()
    section = page.split("## Defining an objective", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_documented_example_registers_a_parametrized_objective(scratch):
    """docs/guide/objectives.md's example, run as written: the plain name is the entry at the default
    (b_a > 3), NAME@VALUE binds the value (b_a > 4), the description is formatted at it, and the
    values are the definition's (b_a = 2, 3.5, 5 against the thresholds, by hand)."""
    exec(compile(_docs_example(), "docs/guide/objectives.md", "exec"), {})
    ev = ggopt.evaluate("longitudinal", b_a=np.array([2.0, 3.5, 5.0]))
    assert get_objective("stiff_rod")(ev).tolist() == [0.0, 1.0, 1.0]
    at4 = get_objective("stiff_rod@4", "longitudinal")
    assert at4.name == "stiff_rod@4" and at4.parameter.default == 3.0
    assert at4(ev).tolist() == [0.0, 0.0, 1.0]
    assert at4.description == "1 where b_a exceeds 4, else 0"
    assert OBJECTIVES["stiff_rod"].description == "1 where b_a exceeds 3, else 0"
    assert "stiff_rod" in [o.name for o in objectives_for("longitudinal")]
    with pytest.raises(ObjectiveError, match=r"b_a threshold B = '200' .* valid: 0 <= B < 100"):
        get_objective("stiff_rod@200")


def test_register_binds_the_parameter_in_every_form(scratch):
    """With a parameter, the function, form and constraint form get the value last: the constraint
    ``value <= limit`` of a value v - b is sign * (form - limit), here with form = value (invariant)."""
    def value(ev, b):
        return np.asarray(ev.params["b_a"], float) - b

    register("shifted_b_a", "-", ("lateral",), "b_a - {value:g}", form=value,
             constraint_form=lambda ev, op, limit, b: registry.sign(op) * (value(ev, b) - limit),
             limit_range=registry.positive,
             parameter=registry.Parameter("S", "-", -10.0, 10.0, 1.0, "shift"))(value)
    ev = ggopt.evaluate("lateral", b_a=np.array([2.0, 4.0]))
    obj = get_objective("shifted_b_a@1.5")
    np.testing.assert_array_equal(obj(ev), [0.5, 2.5])
    np.testing.assert_array_equal(obj.surrogate(ev), [0.5, 2.5])
    np.testing.assert_array_equal(obj.constraint(ev, "<=", 1.0), [-0.5, 1.5])
    np.testing.assert_array_equal(obj.constraint(ev, ">=", 1.0), [0.5, -1.5])
    assert obj.limit_error("<=", -1.0) == "shifted_b_a@1.5<=VALUE needs VALUE > 0, got -1"


def test_a_name_is_registered_once(scratch):
    register("once_only", "-", ("lateral",), "a test entry")(lambda ev: np.zeros(ev.n))
    with pytest.raises(ValueError, match="'once_only' is registered twice"):
        register("once_only", "-", ("lateral",), "again")(lambda ev: np.ones(ev.n))
    with pytest.raises(ValueError, match="'t_half' is registered twice"):
        register("t_half", "orbits", ("lateral",), "again")(lambda ev: np.ones(ev.n))


def _imports(path: Path) -> list[str]:
    """The modules a core file imports, relative ones resolved to dotted names under ggopt.core."""
    rel = path.relative_to(CORE).with_suffix("")
    package = ["ggopt", "core", *rel.parts[:-1]]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            out += [mod] if node.module else [f"{mod}.{a.name}" for a in node.names]
    return out


def test_the_analyses_never_import_the_registry():
    """One direction: the objectives wrap the analyses (floquet, solar, evaluate ...); no module of
    core/analysis, core/environment or core/spacecraft imports ggopt.core.objectives, not even inside a
    function (the import cycle the registry had with floquet.py and solar.py)."""
    rooms = [p for room in ("analysis", "environment", "spacecraft") for p in sorted((CORE / room).glob("*.py"))]
    assert len(rooms) > 15  # the walk saw the rooms
    bad = [f"{p.relative_to(CORE)} imports {m}" for p in rooms for m in _imports(p)
           if m == "ggopt.core.objectives" or m.startswith("ggopt.core.objectives.")]
    assert not bad, bad


def test_the_registry_order_is_the_documented_one():
    """docs/guide/objectives.md's table lists the objectives in registry order (eigen, elliptic, solar)."""
    page = (CHECKOUT / "docs" / "guide" / "objectives.md").read_text()
    table = page.split("$ ggopt objectives\n", 1)[1].split("\n\n", 1)[0].splitlines()[2:]
    assert [row.split()[0] for row in table] == list(OBJECTIVES)


def test_the_spacecraft_model_imports_no_other_room():
    """docs/layout.md: core/spacecraft/ is the bottom room; it imports nothing of analysis/, environment/
    or objectives/ (the analyses are built on the model, never the reverse)."""
    files = sorted((CORE / "spacecraft").glob("*.py"))
    assert len(files) > 8
    above = ("ggopt.core.analysis", "ggopt.core.environment", "ggopt.core.objectives")
    bad = [f"{p.name} imports {m}" for p in files for m in _imports(p) if m.startswith(above)]
    assert not bad, bad
