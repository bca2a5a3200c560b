"""`ggopt optimize` and batch optimize studies on spacecraft descriptions (docs/spacecraft.md, docs/guide/optimize.md).

A description's [parameters] are the design keys; the default bounds come from their min/max (no max: 3 times
the default value, docs/guide/optimize.md "Spacecraft descriptions"). Each result is checked against a fresh
evaluation of the same design (ggopt.core.evaluate with the description, an invariant), and the paper
presets' behaviour is covered by the existing tests (tests/test_optimize.py).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs import config_path
from ggopt.configs.spacecraft import load_spacecraft
from .paper import evaluate
from ggopt.optimizers import OptimizeError, Problem, minimize
from ggopt.optimizers.sensitivity import mode_gradients

BOOM = "damped-boom"


def fresh_t_half(sc, design) -> float:
    """t_half of one design, evaluated afresh by the core (not through the Problem)."""
    return float(evaluate("three-axis", design, spacecraft=sc).t_half()[0])


def test_default_bounds_follow_the_descriptions_parameters():
    """damped-boom: L has min 0 (open), no max -> 0.01 of the way to the default .. 3 x 6; c_hinge, k_hinge min 0,
    no max -> 0 .. 3 x default (docs/guide/optimize.md); the default free keys are the boom's length and hinge."""
    p = Problem("three-axis", spacecraft=BOOM)
    assert p.free == ("L", "c_hinge", "k_hinge")
    np.testing.assert_allclose(p.lower, [0.06, 0.0, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(p.upper, [18.0, 0.9, 1.5], rtol=1e-15)
    np.testing.assert_array_equal(p.x0, [6.0, 0.3, 0.5])  # the file's defaults are the start


@pytest.mark.parametrize("method, budget", [("steepest-descent", {"max_iter": 8}),
                                            ("global", {"max_evals": 400, "seed": 3})])
def test_optimize_lowers_t_half_of_damped_boom(method, budget):
    """Both methods lower t_half from the default design; the best is feasible, inside the bounds, and a fresh
    evaluation of it equals the reported t_half (invariant, rtol 1e-12)."""
    sc = load_spacecraft(BOOM)
    p = Problem("three-axis", spacecraft=BOOM)
    t0 = fresh_t_half(sc, sc.defaults)
    r = minimize(p, method, **budget)
    assert r.start["t_half_orbits"] == pytest.approx(t0, rel=1e-12)
    assert r.t_half < 0.5 * t0  # from 285 orbits: at least halved
    assert r.feasible
    x = np.array([r.design[k] for k in p.free])
    assert np.all(x >= p.lower) and np.all(x <= p.upper)
    assert fresh_t_half(sc, r.design) == pytest.approx(r.t_half, rel=1e-12)
    assert r.objective_value == pytest.approx(r.t_half, rel=1e-12)  # objective t_half


def test_mode_gradients_of_a_description_match_differences_of_its_eigenvalues():
    """d Re s / du of the least-damped mode (eigenvalue sensitivity, description matrices) equals a central
    difference of max Re s between two fresh evaluations (an independent formulation), to 1e-5 relative."""
    p = Problem("three-axis", spacecraft=BOOM)
    u = p.to_unit(p.x0)
    s, g = mode_gradients(p, u)
    i = int(np.argmax(s.real))
    h = 1e-5
    for j in range(p.n):
        up, dn = u.copy(), u.copy()
        up[j] += h
        dn[j] -= h
        fd = (p.evaluate(p.from_unit(up)[None]).max_real[0] - p.evaluate(p.from_unit(dn)[None]).max_real[0]) / (2 * h)
        assert g[i, j].real == pytest.approx(fd, rel=1e-5, abs=1e-10)


def test_optimize_cli_on_a_description_file(tmp_path):
    """A FILE.toml (damped-boom with L = 5 by default): exit 0, the JSON keys of a paper-preset run, the start
    is the file's default, and the best t_half equals a fresh evaluation (invariant)."""
    text = config_path("descriptions", f"{BOOM}.toml").read_text()
    assert 'L      = { value = 6.0,' in text
    f = tmp_path / "boom5.toml"
    f.write_text(text.replace('L      = { value = 6.0,', 'L      = { value = 5.0,'))
    runner = CliRunner()
    r = runner.invoke(cli, ["optimize", "three-axis", "--preset", str(f), "--max-iter", "3", "--format", "json",
                            "--set", "m_tip=0.02"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    ref = runner.invoke(cli, ["optimize", "lateral", "--start", "A", "--max-iter", "1", "--format", "json"])
    assert ref.exit_code == 0, ref.output
    assert set(doc) == set(json.loads(ref.output))
    assert doc["start"]["design"]["L"] == 5.0 and doc["start"]["design"]["m_tip"] == 0.02
    sc = load_spacecraft(str(f))
    assert list(doc["best"]["design"]) == list(sc.keys)
    assert fresh_t_half(sc, doc["best"]["design"]) == pytest.approx(doc["best"]["t_half_orbits"], rel=1e-12)
    assert doc["best"]["t_half_orbits"] < doc["start"]["t_half_orbits"]


def test_unknown_free_key_names_the_descriptions_keys():
    """--free b_a (and --set b_a=3) on damped-boom: exit 2, one line naming the key and the description's keys."""
    r = CliRunner().invoke(cli, ["optimize", "three-axis", "--preset", BOOM, "--free", "L,b_a"])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "unknown design key 'b_a'" in r.output
    assert "valid: " + ", ".join(load_spacecraft(BOOM).keys) in r.output
    r = CliRunner().invoke(cli, ["optimize", "three-axis", "--preset", BOOM, "--set", "b_a=3"])
    assert r.exit_code == 2 and "unknown design key 'b_a'" in r.output and "Traceback" not in r.output


def test_no_default_bounds_without_a_min_and_objectives_that_do_not_apply(tmp_path):
    """A free key with no min has no default bounds (one line asking for bounds); with bounds it runs. The
    symmetric-mode objective needs the paper's mirror symmetry, which one boom lacks (docs/spacecraft.md)."""
    text = config_path("descriptions", f"{BOOM}.toml").read_text()
    old = 'k_hinge = { value = 0.5, min = 0, description = "hinge spring per axis, m_b a^2 omega_0^2 per rad" }'
    assert old in text
    f = tmp_path / "nomin.toml"
    f.write_text(text.replace(old, "k_hinge = 0.5"))
    with pytest.raises(OptimizeError, match=r"k_hinge .* has no min .* bounds\['k_hinge'\]"):
        Problem("three-axis", spacecraft=str(f))
    p = Problem("three-axis", spacecraft=str(f), bounds={"k_hinge": (0.0, 1.0)})
    assert (p.lower[2], p.upper[2]) == (0.0, 1.0)
    with pytest.raises(OptimizeError, match="t_half_symmetric' does not apply to damped-boom"):
        Problem("three-axis", spacecraft=BOOM, objective="t_half_symmetric")


def test_batch_optimize_study_on_a_description(tmp_path):
    """A batch study of kind optimize on damped-boom: exit 0, its expectations on the description's keys
    (lower case) pass (t_half at least halved from the default), and the measured t_half equals a fresh evaluation of result.json's design."""
    sc = load_spacecraft(BOOM)
    t0 = fresh_t_half(sc, sc.defaults)
    b = tmp_path / "b.toml"
    b.write_text(f'''
[[study]]
name = "boom"
kind = "optimize"
group = "three-axis"
preset = "{BOOM}"
method = "steepest-descent"
max_iter = 4
set = ["m_tip=0.05"]
expect = ["t_half_orbits <= {0.5 * t0:.6g}", "l >= 0.06", "m_tip == 0.05", "stable == true"]
''')
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["batch", str(b), "--out", str(out)])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "summary.json").read_text())
    (study,) = doc["studies"]
    assert study["status"] == "passed" and all(e["holds"] for e in study["expectations"])
    assert study["preset"] == BOOM
    result = json.loads(next(out.rglob("result.json")).read_text())
    assert fresh_t_half(sc, result["best"]["design"]) == pytest.approx(result["best"]["t_half_orbits"], rel=1e-12)
    assert result["best"]["t_half_orbits"] < t0
    header = next(out.rglob("history.csv")).read_text().splitlines()[0].split(",")
    assert header[3:3 + len(sc.keys)] == list(sc.keys)


def test_tip_masses_at_zero_follow_the_papers_optimization_path():
    """etkin-tip-masses with m_tip = 0 and the three-axis preset's values is the paper's spacecraft: steepest
    descent (4 steps) follows the same path as on the preset, whose equations are Eqs. (26)-(27)
    (docs/model.md section 3, an independent formulation): designs to 1e-8, t_half to 1e-9 relative."""
    from ggopt.configs import load_preset

    free = ["b_a", "gamma1", "gamma2"]
    bounds = {"b_a": (1.0, 10.0), "gamma1": (0.01, 3.0), "gamma2": (0.01, 3.0)}
    paper = Problem("three-axis", free=free, bounds=bounds)
    sets = dict(load_preset("three-axis").design, m_tip=0.0)
    general = Problem("three-axis", spacecraft="etkin-tip-masses", design=sets, free=free, bounds=bounds)
    r1 = minimize(paper, "steepest-descent", max_iter=4)
    r2 = minimize(general, "steepest-descent", max_iter=4)
    assert r1.t_half < r1.start["t_half_orbits"]
    assert r2.t_half == pytest.approx(r1.t_half, rel=1e-9)
    for k in free:
        assert r2.design[k] == pytest.approx(r1.design[k], abs=1e-8)


#: damped-boom (configs/descriptions/damped-boom.toml) typed in Python: the same tables as the file.
BOOM_IN_PYTHON = {
    "group": "three-axis",
    "parameters": {
        "L": {"value": 6.0, "min": 0, "min_open": True}, "mu": {"value": 0.005, "min": 0},
        "m_tip": {"value": 0.05, "min": 0}, "c_hinge": {"value": 0.3, "min": 0},
        "k_hinge": {"value": 0.5, "min": 0}, "A": {"value": 0.4, "min": 0, "min_open": True},
        "B": {"value": 0.6, "min": 0, "min_open": True}, "C": {"value": 0.3, "min": 0, "min_open": True},
    },
    "body": [
        {"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": ["A", "B", "C"]}}]},
        {"name": "boom", "parent": "body", "hinge": [0, 0, -1], "joint": "universal", "axes": ["y", "x"],
         "coordinates": ["alpha", "kappa"], "damping": ["c_hinge", "c_hinge"],
         "stiffness": ["k_hinge", "k_hinge"],
         "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, "-L"], "mass_per_length": "mu"}},
                   {"point": {"at": [0, 0, "-L"], "mass": "m_tip"}}]},
    ],
}


@pytest.mark.parametrize("method, budget", [("steepest-descent", {"max_iter": 3}),
                                            ("global", {"max_evals": 30, "seed": 1})])
def test_a_spacecraft_and_design_built_in_python_optimize_as_the_shipped_name(method, budget):
    """Problem(group, spacecraft, design): damped-boom as a mapping typed in Python (and as the Spacecraft
    object built from it) with a design dict gives, bit for bit, the optimization of the shipped name with
    the same design (one model path: the same description, the same equations)."""
    from ggopt.configs import spacecraft_of

    design = {"L": 5.0, "m_tip": 0.08}
    by_name = ggopt_optimize("three-axis", BOOM, design, method, budget)
    obj = spacecraft_of(BOOM_IN_PYTHON)
    shipped = load_spacecraft(BOOM)
    assert obj.name == "spacecraft" and obj.bodies == shipped.bodies and obj.defaults == shipped.defaults
    for sc in (BOOM_IN_PYTHON, obj):
        r = ggopt_optimize("three-axis", sc, design, method, budget)
        assert r.design == by_name.design  # every key, to the last digit
        np.testing.assert_array_equal(r.x, by_name.x)
        assert (r.t_half, r.objective_value, r.nfev) == (by_name.t_half, by_name.objective_value, by_name.nfev)
    assert by_name.start["design"]["L"] == 5.0 and by_name.start["design"]["m_tip"] == 0.08
    import ggopt

    assert ggopt.evaluate("three-axis", design, preset=BOOM_IN_PYTHON).t_half() == \
        ggopt.evaluate("three-axis", design, preset=BOOM).t_half()


def ggopt_optimize(group, spacecraft, design, method, budget):
    import ggopt

    return ggopt.optimize(group, spacecraft=spacecraft, design=design, method=method, **budget)


def test_optimize_keeps_the_older_spellings_preset_and_sets():
    """ggopt.optimize took preset= and sets= (docs/guide/library.md, docs/spacecraft.md before Problem(spacecraft,
    design)): they still mean spacecraft= and design=, bit for bit; both spellings at once is one-line error."""
    import ggopt

    a = ggopt.optimize("three-axis", preset=BOOM, sets={"L": 5.0}, max_iter=2)
    b = ggopt.optimize("three-axis", spacecraft=BOOM, design={"L": 5.0}, max_iter=2)
    assert a.design == b.design and a.t_half == b.t_half and a.start["design"]["L"] == 5.0
    with pytest.raises(OptimizeError, match="sets and design are both given") as e:
        ggopt.optimize("three-axis", sets={"L": 5.0}, design={"L": 5.0})
    assert "\n" not in str(e.value)


def test_evaluate_and_sweep_take_the_spacecraft_and_design_as_optimize_does():
    """One spelling across the library: ``spacecraft=``/``design=`` as Problem's, ``preset=``/``sets=`` their
    older names (the same numbers, bit for bit); both at once is a one-line error."""
    import ggopt
    from ggopt.configs import spacecraft_of
    from ggopt.core.errors import ConfigError
    from ggopt.studies import SweepError

    old = ggopt.evaluate("three-axis", preset=BOOM, L=5.0).t_half()
    assert ggopt.evaluate("three-axis", spacecraft=BOOM, L=5.0).t_half() == old
    assert ggopt.evaluate("three-axis", spacecraft=spacecraft_of(BOOM), L=5.0).t_half() == old
    grid = ggopt.Grid([ggopt.GridAxis("L", 4.0, 6.0, 3)])
    a = ggopt.sweep("three-axis", grid, preset=BOOM, sets={"c_hinge": 0.02})["t_half"]
    b = ggopt.sweep("three-axis", grid, spacecraft=BOOM, design={"c_hinge": 0.02})["t_half"]
    assert a.tolist() == b.tolist() and a[1] == ggopt.evaluate("three-axis", spacecraft=BOOM, L=5.0,
                                                                c_hinge=0.02).t_half()
    with pytest.raises(ConfigError, match="preset and spacecraft are both given") as e:
        ggopt.evaluate("three-axis", spacecraft=BOOM, preset=BOOM)
    assert "\n" not in str(e.value)
    with pytest.raises(SweepError, match="sets and design are both given"):
        ggopt.sweep("three-axis", grid, spacecraft=BOOM, design={"L": 5.0}, sets={"L": 5.0})


def test_pareto_and_yield_take_the_spacecraft_and_design_as_optimize_does():
    """pareto_front and design_yield: spacecraft=/design= as Problem's, preset=/sets= their older names
    (optimizers.problem.older_names): the same numbers; both spellings at once is a one-line error."""
    from ggopt.optimizers import Constraint
    from ggopt.optimizers.pareto import pareto_front
    from ggopt.optimizers.yield_ import design_yield

    req = [Constraint("t_half", "<=", 1000.0)]
    a = design_yield("three-axis", req, preset=BOOM, sets={"L": 5.0}, relative={"L": 0.01}, samples=8)
    b = design_yield("three-axis", req, spacecraft=BOOM, design={"L": 5.0}, relative={"L": 0.01}, samples=8)
    assert a.nominal == b.nominal and a.nominal["L"] == 5.0 and a.samples == b.samples == 8
    budget = dict(objectives=("t_half", "period"), points=2, anchor_evals=20, evals_per_point=10)
    fa = pareto_front("three-axis", preset=BOOM, sets={"L": 5.0}, **budget)
    fb = pareto_front("three-axis", spacecraft=BOOM, design={"L": 5.0}, **budget)
    assert [p.values for p in fa.points] == [p.values for p in fb.points]
    with pytest.raises(OptimizeError, match="preset and spacecraft are both given") as e:
        design_yield("three-axis", req, spacecraft=BOOM, preset=BOOM)
    assert "\n" not in str(e.value)
