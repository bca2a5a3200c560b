"""The public API of ``ggopt`` (its ``__init__``): frozen names, laziness, evaluate/optimize/sweep,
the typed Problem, the objective registry's continuous forms and the reprs."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import ggopt
from ggopt.configs import load_preset
from .paper import evaluate as core_evaluate
from ggopt.optimizers import Constraint, OptimizeError, Problem

#: The public names; a change here is a change of the API (and of docs/api).
PUBLIC = [
    "ConfigError", "Constraint", "DesignError", "DesignList", "Evaluation", "GGoptError", "GROUPS", "Grid",
    "GridAxis", "GroupError", "LatinHypercube", "Mode", "OBJECTIVES", "Objective", "ObjectiveError",
    "OptimizeError", "OptimizeResult", "Problem", "RobustProblem", "SweepError", "SweepResult", "SweepSpec", "__version__",
    "evaluate", "get_objective", "load_preset", "load_start", "method_names", "minimize", "objectives",
    "objectives_for", "optimize", "preset_names", "resolve_design", "run_sweep", "sweep",
]

#: etkin-lateral as shipped (b_a 3, bp_a 2.5, gamma2 0.73, i_hat 0): t_half 1.3530 orbits,
#: docs/model.md section 7 row 8 (the optimum over gamma2 is flat: 0.734 vs 0.73 differ < 1e-4).
ROW8_T_HALF = 1.3530


def test_all_is_frozen():
    assert ggopt.__all__ == PUBLIC


def test_every_public_name_resolves():
    for name in ggopt.__all__:
        assert getattr(ggopt, name) is not None, name
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        ggopt.nope  # noqa: B018


def run_python(code: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=120)


def test_import_ggopt_is_lazy(tmp_path):
    r = run_python("import ggopt, sys; assert 'scipy.optimize' not in sys.modules, 'scipy.optimize'; "
                   "assert 'ggopt.optimizers' not in sys.modules, 'optimizers'; "
                   "assert 'ggopt.studies' not in sys.modules, 'studies'", tmp_path)
    assert r.returncode == 0, r.stderr


def test_ggopt_help_is_lazy(tmp_path):
    r = run_python("import sys\nfrom ggopt.cli.main import main\nsys.argv = ['ggopt', '--help']\n"
                   "try:\n    main()\nexcept SystemExit:\n    pass\n"
                   "assert 'scipy.optimize' not in sys.modules, 'scipy.optimize'", tmp_path)
    assert r.returncode == 0, r.stderr
    assert "optimize" in r.stdout and "sweep" in r.stdout


def test_optimize_help_lists_the_registered_methods():
    from ggopt.cli.optimize import _METHODS_HELP

    assert _METHODS_HELP == ", ".join(ggopt.method_names())


def test_the_one_liner_from_another_directory(tmp_path):
    r = run_python("import ggopt; print(ggopt.evaluate('lateral', b_a=3.0).t_half())", tmp_path)
    assert r.returncode == 0, r.stderr
    assert float(r.stdout) == pytest.approx(ROW8_T_HALF, abs=1e-4)


def test_evaluate_fills_missing_keys_from_the_group_preset():
    ev = ggopt.evaluate("lateral", b_a=3.5)
    full = dict(load_preset("etkin-lateral").design, b_a=3.5)  # the same design, built by hand
    ref = core_evaluate("lateral", full)
    assert isinstance(ev.t_half(), float) and isinstance(ev.stable(), bool)
    assert ev.t_half() == ref.t_half()[0]
    assert ev.period() == ref.period()[0]
    assert ev.design() == full


def test_evaluate_design_mapping_then_overrides_then_preset():
    ev = ggopt.evaluate("lateral", {"b_a": 2.0, "gamma2": 0.5}, preset="three-axis", b_a=4.0)
    full = dict(load_preset("three-axis").design, gamma2=0.5, b_a=4.0)
    assert ev.design() == full
    assert ev.max_real() == core_evaluate("lateral", full).max_real()[0]


def test_evaluate_arrays_are_a_batch_of_the_scalar_designs():
    b = np.array([2.0, 3.0, 4.5])
    batch = ggopt.evaluate("lateral", b_a=b, gamma2=0.6)
    assert batch.n == 3 and batch.t_half().shape == (3,)
    for i, bi in enumerate(b):
        assert batch.t_half()[i] == pytest.approx(ggopt.evaluate("lateral", b_a=bi, gamma2=0.6).t_half(), rel=1e-12)


def test_evaluate_errors_name_the_key():
    with pytest.raises(ggopt.DesignError, match="unknown design key 'gama2'") as e:
        ggopt.evaluate("lateral", gama2=0.5)
    assert isinstance(e.value, ValueError)
    with pytest.raises(ggopt.DesignError, match=r"b_a = -1\.0 is out of range; valid: > 0"):
        ggopt.evaluate("lateral", b_a=-1.0)


def test_optimize_returns_the_result_of_its_best_design():
    r = ggopt.optimize("lateral", start="A", max_iter=3)
    assert isinstance(r, ggopt.OptimizeResult)
    # invariant: the reported t_half is the evaluator's at the reported design
    assert r.t_half == ggopt.evaluate("lateral", r.design).t_half()
    # docs/model.md section 7 row 10: point A has t_half 0.4680; three steps must improve on it
    assert r.start["t_half_orbits"] == pytest.approx(0.4680, abs=1e-4) and r.t_half < 0.4680


def test_sweep_in_memory_is_the_grid_in_c_order():
    cols = ggopt.sweep("lateral", {"b_a": (2.0, 4.0, 3), "gamma2": (0.5, 1.0, 2)})
    b, g = np.meshgrid([2.0, 3.0, 4.0], [0.5, 1.0], indexing="ij")  # last axis fastest
    assert np.array_equal(cols["b_a"], b.ravel()) and np.array_equal(cols["gamma2"], g.ravel())
    ref = ggopt.evaluate("lateral", b_a=b.ravel(), gamma2=g.ravel())
    np.testing.assert_array_equal(cols["t_half"], ref.t_half())
    assert list(cols) == list(ggopt.load_preset("etkin-lateral").design) + ["t_half", "period", "stable", "decay_rate"]


def test_sweep_to_a_file_writes_the_same_rows(tmp_path):
    import csv

    res = ggopt.sweep("lateral", {"gamma2": (0.2, 1.0, 5)}, tmp_path / "s.csv", objectives=["t_half"])
    assert isinstance(res, ggopt.SweepResult) and res.rows == 5
    rows = list(csv.DictReader(open(res.path)))
    cols = ggopt.sweep("lateral", {"gamma2": (0.2, 1.0, 5)}, objectives=["t_half"])
    assert [float(r["t_half"]) for r in rows] == list(cols["t_half"])


# -- typed Problem -------------------------------------------------------------

def test_problem_takes_typed_values():
    p = Problem("lateral", start="A", design={"b_a": 3.1}, bounds={"b_a": (2, 4)}, ties={},
                constraints=[("t_half", "<=", 2.5), Constraint("PERIOD", ">=", 0.5)])
    assert p.base_design["b_a"] == 3.1
    assert (p.lower[0], p.upper[0]) == (2.0, 4.0)
    assert [c.expr for c in p.constraints] == ["t_half<=2.5", "period>=0.5"]  # canonical names


@pytest.mark.parametrize("kw, needle", [
    ({"bounds": {"b_a": (5, 1)}}, "bounds['b_a'] = (5, 1): lo 5 > hi 1; valid: lo < hi"),
    ({"bounds": {"b_a": (0, 4)}}, "bounds['b_a'] = (0, 4): 0 is out of range; valid: b_a > 0"),
    ({"bounds": ["b_a=1:4"]}, "bounds[0] = 'b_a=1:4' is not a (key, value) pair"),
    ({"ties": {"b_a": "gamma2"}}, "ties['b_a'] = 'gamma2': b_a is a rod length (in a) but gamma2 is a hinge damping"),
    ({"constraints": ["t_half<=2"]}, "constraints[0] = 't_half<=2' is not a Constraint or (name, op, limit)"),
    ({"constraints": [("t_half", "<=", -1)]}, "constraints[0] t_half<=-1: t_half<=VALUE needs VALUE > 0, got -1"),
    ({"free": ["gamma1"]}, "free[0]: gamma1 does not enter the lateral equations"),
    ({"tolerance": {"mu": 0.1}}, "tolerance['mu'] = 0.1: mu is not free"),
    ({"tolerance": 1.5}, "the relative tolerance must be >= 0 and < 1"),
    ({"design": "b_a=3"}, "design = 'b_a=3' is text"),
])
def test_problem_errors_name_the_parameter_not_a_flag(kw, needle):
    from ggopt.optimizers import RobustProblem

    tolerance = kw.pop("tolerance", None)
    with pytest.raises(OptimizeError) as e:
        p = Problem("lateral", start="A", **kw)
        if tolerance is not None:
            RobustProblem(p, tolerance)
    assert needle in str(e.value)
    assert "--" not in str(e.value)


def test_cli_translates_parameter_names_to_flags():
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    r = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", "--bounds", "b_a=5:1"])
    assert r.exit_code == 2
    assert r.output.strip() == "Error: --bounds b_a = (5, 1): lo 5 > hi 1; valid: lo < hi"


# -- the registry's continuous forms --------------------------------------------

@pytest.mark.parametrize("name, op, limit", [
    ("t_half", "<=", 0.9), ("t_half", ">=", 0.9), ("t_half_symmetric", "<=", 0.5), ("period", "<=", 1.7),
    ("decay_rate", ">=", 0.05), ("stable", ">=", 1.0), ("stable", "<=", 0.0),
])
def test_constraint_form_is_feasible_exactly_where_the_value_satisfies_it(name, op, limit):
    """The defining invariant of a continuous constraint form (core/objectives/ docstring): g <= 0 iff value op limit."""
    gamma2 = np.linspace(0.02, 3.0, 60)
    ev = core_evaluate("lateral", dict(load_preset("etkin-lateral").design, gamma2=gamma2, i_hat=0.15))
    obj = ggopt.get_objective(name)
    value, g = obj(ev), obj.constraint(ev, op, limit)
    literal = value <= limit if op == "<=" else value >= limit
    clear = np.abs(g) > 1e-9  # not on the boundary itself
    assert clear.sum() > 40
    assert np.array_equal((g <= 0)[clear], literal[clear])


def test_form_is_continuous_across_the_stability_boundary():
    """t_half is inf past the boundary; its form max Re s stays finite and crosses 0 there (docs/model.md section 5)."""
    b_a = np.linspace(1.0, 10.0, 200)  # three-axis preset: half of these are unstable (measured: 100 of 200)
    ev = core_evaluate("three-axis", dict(load_preset("three-axis").design, b_a=b_a))
    obj = ggopt.get_objective("t_half")
    value, form = obj(ev), obj.surrogate(ev)
    assert np.isinf(value).any() and np.isfinite(value).any()
    assert np.all(np.isfinite(form))
    assert np.array_equal(np.isinf(value), form >= 0)


def test_every_optimizable_objective_carries_its_forms():
    for o in ggopt.objectives():
        assert o.continuous and o.constraint_form is not None, o.name
        if o.eigen:  # its form is the max Re s of the selected modes
            ev = core_evaluate(o.groups[-1], load_preset("three-axis").design)
            assert o.surrogate(ev)[0] == ev.max_real(*o.modes)[0]


def test_forced_pitch_presumes_pitch_stability():
    """forced_pitch is inf where pitch is not stable (docs/model.md section 3): an implicit constraint."""
    p = Problem("longitudinal", start="fig5", objective="forced_pitch")
    assert [c.label for c in p.implicit] == ["pitch stable (implicit)"]
    assert Problem("longitudinal", start="fig5").implicit == ()


# -- reprs ----------------------------------------------------------------------

def test_reprs_are_one_short_informative_line():
    ev = ggopt.evaluate("lateral", b_a=3.0, vectors=True)
    texts = {
        "Evaluation": repr(ev),
        "batch": repr(ggopt.evaluate("lateral", b_a=[2.0, 3.0])),
        "Mode": repr(ev.modes()[0]),
        "Problem": repr(Problem("lateral", start="A")),
        "Objective": repr(ggopt.get_objective("t_half")),
        "SweepSpec": repr(ggopt.SweepSpec("lateral", ggopt.Grid((ggopt.GridAxis("b_a", 2.0, 4.0, 3),)))),
        "OptimizeResult": repr(ggopt.optimize("lateral", start="A", max_iter=1)),
    }
    for what, text in texts.items():
        assert "\n" not in text and len(text) < 200, (what, text)
    assert "t_half 1.353" in texts["Evaluation"]  # ROW8_T_HALF
    assert texts["batch"].startswith("Evaluation('lateral', 2 designs")
    assert "t_half 1.353" in texts["Mode"] and "lateral" in texts["Mode"]
    assert "start='A'" in texts["Problem"] and "b_a" in texts["Problem"]
    assert "3 designs" in texts["SweepSpec"]
    assert texts["OptimizeResult"].startswith("OptimizeResult(lateral, steepest-descent")
