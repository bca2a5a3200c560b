"""Tests of ggopt.optimizers and ``ggopt optimize``.

Known answers used here:
- the symmetric pitch mode, docs/model.md section 6: (B2 - B3) s^2 + G1 s + 3 B1 = 0 with
  G1 = gamma1 B_b decays fastest at critical damping, G1* = 2 sqrt(3 B1 (B2 - B3)), where
  s = -sqrt(3 B1 / (B2 - B3)) (a double root); B1, B2, B3 from docs/model.md section 3;
- docs/model.md section 7: start point A has t_half 0.4680; the paper reaches 0.28 after 12
  steepest-descent iterations;
- invariants: constraints hold at the result (checked by an independent evaluate()),
  a seed reproduces a run, every evaluation is in the history.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from .paper import evaluate
from ggopt.optimizers import OptimizeError, Problem, get_method, method_names, minimize
from ggopt.optimizers.sensitivity import mode_gradients
from ggopt.optimizers.steepest import min_norm_hull

MU, B_B0 = 0.0025, 0.6  # etkin-longitudinal preset (docs/model.md section 5)


def symmetric_optimum(b: float):
    """(gamma1*, s*) of the symmetric pitch mode at critical damping (docs/model.md 3 and 6), a = 1."""
    mp = 2 * MU * b
    m = 1 + 2 * mp  # no yaw stabilizer in etkin-longitudinal
    Bp = mp * b * b / 3
    B1 = Bp + mp * b * (1 + b)
    B2 = Bp + mp * b * b * (1 - mp / m)
    B3 = (mp / m) * mp * b * b
    G1 = 2 * math.sqrt(3 * B1 * (B2 - B3))
    return G1 / B_B0, -math.sqrt(3 * B1 / (B2 - B3))


GAMMA1_STAR, S_STAR = symmetric_optimum(5.0)


def sym_problem(**kw):
    return Problem("longitudinal", start="fig5", objective="t_half_symmetric", free=["gamma1"],
                   bounds={"gamma1": (0.1, 10.0)}, **kw)


def test_critical_damping_is_the_models_double_root_inside_the_box():
    """docs/model.md section 6: at gamma1* the symmetric block's quadratic has the double root s*.

    The analytic answer the methods are tested against, checked against the evaluator (an
    independent formulation), and an interior point of the box (0.1, 10), so it is findable."""
    from ggopt.configs import resolve_design

    assert 0.1 < GAMMA1_STAR < 10.0
    d = resolve_design("longitudinal", start="fig5", sets={"gamma1": GAMMA1_STAR}).design
    s = evaluate("longitudinal", d).eigenvalues(symmetry="symmetric")[0]
    assert len(s) == 2 and np.allclose(s, S_STAR, atol=1e-6)  # a double root splits by ~sqrt(eps)


@pytest.mark.parametrize("method, kw, tol", [
    ("steepest-descent", {"max_iter": 200}, 1e-6),
    ("global", {"seed": 3, "max_evals": 1500}, 1e-6),
    ("epigraph", {"max_evals": 400}, 1e-6),
    ("nlopt:LN_BOBYQA", {"max_evals": 400}, 1e-4),
    ("nlopt:LN_COBYLA", {"max_evals": 400}, 1e-4),
    ("nlopt:LN_NELDERMEAD", {"max_evals": 400}, 1e-4),
    ("nlopt:LN_SBPLX", {"max_evals": 400}, 1e-4),
    ("nlopt:LD_MMA", {"max_evals": 600}, 1e-4),
    # DIRECT divides the box into thirds and stops on its own criterion: coarser
    ("nlopt:GN_DIRECT_L", {"max_evals": 600}, 1e-3),
    ("nlopt:GN_CRS2_LM", {"seed": 1, "max_evals": 1500}, 1e-4),
])
def test_every_method_finds_critical_damping(method, kw, tol):
    r = minimize(sym_problem(), method, **kw)
    # global spends its whole budget, so it ends as a budget stop: not converged, best point returned
    # (docs/conventions.md); every other method here passes its own convergence test
    assert r.success or (method == "global" and r.status == 1 and r.feasible), r.message
    # max Re s is sqrt-shaped on the overdamped side, so Re s is the sharp measure:
    # within tol (1/rad) of the double root's; gamma1 within 1 % of critical damping.
    assert r.fun == pytest.approx(S_STAR, abs=tol)
    assert r.design["gamma1"] == pytest.approx(GAMMA1_STAR, rel=1e-2)
    assert r.objective_value == pytest.approx(math.log(2) / (2 * math.pi * -S_STAR), rel=1e-3)


def test_steepest_descent_reaches_the_paper_from_A():
    # docs/model.md 7: A evaluates to 0.4680; the paper reaches 0.28 after 12 iterations
    r = minimize(Problem("lateral", start="A"), "steepest-descent", max_iter=12)
    assert r.start["t_half_orbits"] == pytest.approx(0.4680, abs=5e-5)
    assert r.iterations == 12 and len(r.path) == 12
    assert r.t_half <= 0.28
    th = [p["t_half_orbits"] for p in r.path]
    assert all(b < a for a, b in zip(th, th[1:])), "each iteration is a descent step"
    # the reported design evaluates independently to the reported t_half
    assert evaluate("lateral", r.design).t_half()[0] == pytest.approx(r.t_half, rel=1e-12)


def test_global_beats_the_paper_on_lateral():
    r = minimize(Problem("lateral", start="A"), "global", seed=1, max_evals=1000)
    # a budget stop is not a success (scipy's convention), but its best point is feasible
    assert r.feasible and r.status == 1 and not r.success
    assert r.t_half < 0.25  # clearly better than the paper's 0.28 (docs/model.md 7)


def test_seed_reproduces_and_differs():
    p = Problem("lateral", start="A")
    a = minimize(p, "global", seed=7, max_evals=300)
    b = minimize(p, "global", seed=7, max_evals=300)
    c = minimize(p, "global", seed=8, max_evals=300)
    assert a.design == b.design and a.nfev == b.nfev <= 300  # same run, within the budget
    assert a.log.csv_text() == b.log.csv_text()
    assert a.log.csv_text() != c.log.csv_text()
    isres = [minimize(p, "nlopt:GN_ISRES", seed=5, max_evals=200).design for _ in range(2)]
    assert isres[0] == isres[1]


def test_unseeded_stochastic_run_reports_its_seed():
    r = minimize(Problem("lateral", start="A"), "global", max_evals=100)
    assert isinstance(r.seed, int)
    again = minimize(Problem("lateral", start="A"), "global", max_evals=100, seed=r.seed)
    assert again.design == r.design


@pytest.mark.parametrize("method", ["nlopt:LN_COBYLA", "nlopt:LN_BOBYQA", "steepest-descent", "epigraph", "global"])
def test_constraints_are_met_at_the_result(method):
    p = Problem("longitudinal", start="fig5", constraints=[("forced_pitch", "<=", 3.0)])
    r = minimize(p, method, max_evals=1500, seed=2)
    assert r.feasible and (r.success or (method == "global" and r.status == 1)), r.message  # global: budget stop
    ev = evaluate("longitudinal", r.design)
    assert ev.forced_pitch()[0] <= 3.0 + 1e-9  # independent check of the constraint
    assert r.constraints["forced_pitch<=3"]["value"] == pytest.approx(ev.forced_pitch()[0], rel=1e-12)
    assert ev.stable()[0]
    if method == "nlopt:LN_BOBYQA":
        assert "AUGLAG" in r.message  # BOBYQA has no constraints: routed


def test_infeasible_problem_is_a_result():
    # stable>=1 and stable<=0 contradict each other: no design satisfies both
    p = Problem("longitudinal", start="fig5", constraints=[("stable", ">=", 1), ("stable", "<=", 0)])
    r = minimize(p, "nlopt:LN_COBYLA", max_evals=100)
    assert not r.success and not r.feasible
    assert r.max_violation > 0 and "no feasible point" in r.message


def test_tie_keeps_keys_equal():
    p = Problem("three-axis", start="A", ties={"gamma1": "gamma2"})
    assert "gamma1" not in p.free and "gamma2" in p.free
    r = minimize(p, "nlopt:LN_BOBYQA", max_evals=150)
    assert r.design["gamma1"] == r.design["gamma2"]


def test_sensitivities_match_finite_differences():
    p = Problem("lateral", start="A")
    u = p.to_unit(p.x0)
    s, dS = mode_gradients(p, u)
    i = int(np.argmax(s.real))
    h = 1e-6
    f = lambda v: p.evaluate(p.from_unit(v)[None, :]).max_real[0]
    fd = np.array([(f(u + h * e) - f(u - h * e)) / (2 * h) for e in np.eye(p.n)])
    assert np.allclose(dS[i].real, fd, rtol=1e-5, atol=1e-7)


def test_mode_values_are_the_gradients_values_to_the_last_bit():
    """Invariant: mode_values (a line-search point's modes, no stencil) is mode_gradients' s bit for bit:
    nominal and on a tolerance box, inside the box and on its bounds (a stencil across a bound)."""
    from ggopt.optimizers.robust import RobustProblem
    from ggopt.optimizers.sensitivity import mode_values

    nominal = Problem("lateral", start="A")
    robust = RobustProblem(Problem("lateral", start="A"), (0.02, {"gamma2": 0.01}))
    rng = np.random.default_rng(3)
    for p in (nominal, robust):
        points = [p.to_unit(p.x0), np.zeros(p.n), np.ones(p.n)] + list(rng.uniform(size=(4, p.n)))
        for u in points:
            s, _ = mode_gradients(p, u)
            v = mode_values(p, u)
            assert v.dtype == s.dtype and v.tobytes() == s.tobytes()
            # given the point's own evaluation (the centre's matrices from its outputs), or another point's
            # (not used): the same bits
            for b in (p.evaluate(p.from_unit(u[None, :])), p.evaluate(p.from_unit(points[-1][None, :]))):
                w = mode_values(p, u, b=b)
                assert w.dtype == s.dtype and w.tobytes() == s.tobytes()
            assert np.array_equal(mode_values(p, u, "lateral", "antisymmetric"),
                                  mode_gradients(p, u, "lateral", "antisymmetric")[0])


def test_one_design_is_its_batch_row_to_the_last_bit():
    """Invariant: Problem._evaluate of one design (Python floats, Evaluated built field by field) gives the
    row of a batch (arrays, more than fastmodal.SMALL_BATCH designs) bit for bit, every field."""
    from ggopt.core.analysis import fastmodal

    for group, kw in (("lateral", {}), ("three-axis", {"constraints": [("forced_pitch", "<=", 2.5)]})):
        p = Problem(group, start="A", **kw)
        U = np.random.default_rng(11).uniform(size=(fastmodal.SMALL_BATCH + 4, p.n))
        X = p.from_unit(U)
        batch = p.evaluate(X)
        for i in range(len(X)):
            one = p.evaluate(X[i:i + 1])
            row = batch.take(slice(i, i + 1))
            for f in ("x", "objective", "surrogate", "t_half", "max_real", "constraint_values", "g",
                      "violation", "feasible", "nominal_objective", "worst_t_half"):
                a, b = getattr(one, f), getattr(row, f)
                assert a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes(), (group, i, f)
            assert {k: v.tobytes() for k, v in one.design.items()} == {k: v.tobytes() for k, v in row.design.items()}


def test_one_designs_design_is_built_when_asked_the_batch_rows_bits():
    """Invariant: a one-design Evaluated builds its ``design`` arrays only when asked for (a search's step
    rarely asks), and then they are its batch row's, bit for bit: from the step itself, from the copy kept
    without its evaluation (the history's), after pickling (to a worker) and through dataclasses.replace."""
    import dataclasses
    import pickle

    from ggopt.core.analysis import fastmodal

    p = Problem("three-axis", start="A", constraints=[("forced_pitch", "<=", 2.5)])
    X = p.from_unit(np.random.default_rng(5).uniform(size=(fastmodal.SMALL_BATCH + 2, p.n)))
    batch = p.evaluate(X)
    for i in (0, 3):
        row = {k: v.tobytes() for k, v in batch.take(slice(i, i + 1)).design.items()}
        one = p.evaluate(X[i:i + 1])
        assert isinstance(one.evaluation, fastmodal._OneEvaluation) and "design" not in vars(one)
        for b in (one.without_evaluation(), pickle.loads(pickle.dumps(one.without_evaluation())), one,
                  dataclasses.replace(one, evaluation=None)):
            assert {k: v.tobytes() for k, v in b.design.items()} == row
    with pytest.raises(AttributeError):
        one.no_such_field


def test_clip_of_one_design_is_numpys_to_the_last_bit():
    """Invariant: Problem.evaluate clips one design (Python floats) as numpy's clip clips a batch row: inside,
    at and beyond each bound, at signed zeros on a bound of 0 or -0, nan and +-inf."""
    from ggopt.optimizers.problem import _clip

    p = Problem("lateral", start="A")
    for lower, upper in ((p.lower, p.upper), (np.zeros(p.n), np.ones(p.n)), (np.full(p.n, -0.0), np.full(p.n, 0.5)),
                         (np.full(p.n, -1.0), np.zeros(p.n)), (np.full(p.n, -1.0), np.full(p.n, -0.0))):
        p.lower, p.upper = lower, upper
        vals = sorted({*lower.tolist(), *upper.tolist(), 0.0, -0.0, 0.25, -2.0, 7.0, np.nan, np.inf, -np.inf},
                      key=str)
        rng = np.random.default_rng(7)
        X = np.array([rng.choice(vals, size=p.n) for _ in range(300)], dtype=float)
        batch = _clip(X, lower, upper)
        for x, row in zip(X, batch):
            assert np.array(p._clip_row(x.tolist())).tobytes() == row.tobytes(), (x, row)


def test_from_unit_of_one_point_is_the_batch_formula_to_the_last_bit():
    """Invariant: one point (an optimizer's step, Python floats) maps as a batch row does (numpy's clip,
    the start's own values where a coordinate sits on the start), also outside [0, 1], at nan and inf."""
    p = Problem("three-axis", start="A")
    rng = np.random.default_rng(5)
    U = np.vstack([rng.uniform(-0.2, 1.2, size=(200, p.n)), p.to_unit(p.x0), np.zeros(p.n), np.ones(p.n),
                   -np.zeros(p.n), np.full(p.n, np.nan), np.full(p.n, np.inf), np.full(p.n, -np.inf)])
    batch = p.from_unit(np.vstack([U, U]))[: len(U)]  # two rows or more: the array path
    for u, row in zip(U, batch):
        one = p.from_unit(u[None, :])
        assert one.shape == (1, p.n) and one.tobytes() == row.tobytes()


def test_epigraph_with_gradients_only_where_asked_is_the_same_search(monkeypatch):
    """Invariant: the epigraph form computes the stencil only where SLSQP asks for a gradient; with the
    stencil at every point (mode_values replaced by mode_gradients' s) the search is the same, bit for bit."""
    import ggopt.optimizers.epigraph as epigraph

    p = Problem("lateral", start="A")
    lazy = minimize(p, "epigraph", max_evals=120)
    monkeypatch.setattr(epigraph, "mode_values", lambda *a, b=None: mode_gradients(*a)[0])
    eager = minimize(p, "epigraph", max_evals=120)
    assert lazy.x.tobytes() == eager.x.tobytes() and lazy.fun == eager.fun and lazy.nfev == eager.nfev
    assert lazy.njev == eager.njev < lazy.nfev  # a stencil (njev) only where SLSQP asked for a gradient


def test_min_norm_hull_closed_form():
    # the min-norm point of the segment [(1,0), (0,1)] is (1/2, 1/2)
    assert np.allclose(min_norm_hull(np.array([[1.0, 0.0], [0.0, 1.0]])), [0.5, 0.5], atol=1e-6)
    # a segment through the origin's side: [(1,1), (1,-1)] -> (1, 0)
    assert np.allclose(min_norm_hull(np.array([[1.0, 1.0], [1.0, -1.0]])), [1.0, 0.0], atol=1e-6)


def test_registry_capabilities_and_case():
    assert get_method("Steepest-Descent").name == "steepest-descent"
    m = get_method("nlopt:ld_mma")
    assert m.name == "nlopt:LD_MMA" and m.capabilities.gradient and m.capabilities.scope == "local"
    g = get_method("nlopt:GN_ISRES").capabilities
    assert g.scope == "global" and g.stochastic and g.constraints
    assert get_method("global").capabilities.stochastic
    assert "nlopt:ALGORITHM" in method_names()
    with pytest.raises(OptimizeError, match="unknown option 'stepz'"):
        minimize(Problem("lateral", start="A"), "steepest-descent", options={"stepz": 1})


def test_budgets_are_exact():
    p = Problem("lateral", start="A")
    r = minimize(p, "global", seed=1, max_evals=123)
    assert r.evaluations == 123 and r.status == 1
    r = minimize(p, "nlopt:LD_MMA", max_evals=50)
    assert r.evaluations <= 50


def test_history_and_result_files(tmp_path):
    out = tmp_path / "run"
    res = CliRunner().invoke(cli, ["optimize", "longitudinal", "--start", "fig5", "--method", "nlopt:LN_COBYLA",
                                   "--constraint", "forced_pitch<=3", "--max-evals", "80", "--out", str(out),
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    for key in ("group", "method", "start", "best", "success", "status", "message", "evaluations",
                "iterations", "history"):
        assert key in doc
    assert set(doc["best"]) >= {"design", "objective", "t_half_orbits", "constraints"}
    assert json.loads((out / "result.json").read_text()) == doc
    rows = list(csv.DictReader((out / "history.csv").open()))
    assert len(rows) == doc["evaluations"] == 80
    assert [int(r["eval"]) for r in rows] == list(range(80))
    assert {"phase", "b_a", "gamma1", "objective", "forced_pitch<=3", "feasible"} <= set(rows[0])
    assert rows[0]["phase"] == "start"
    # the best design is one of the recorded evaluations, at full precision
    best = doc["best"]["design"]
    assert any(float(r["b_a"]) == best["b_a"] and float(r["gamma1"]) == best["gamma1"] for r in rows)
    assert sorted(p.name for p in out.iterdir()) == ["history.csv", "result.json"]  # no temp files left


def test_sigterm_returns_best_so_far(tmp_path):
    import os
    import signal

    def cb(res):
        if res.nit == 3:
            os.kill(os.getpid(), signal.SIGTERM)

    hist = tmp_path / "h.csv"
    r = minimize(Problem("lateral", start="A"), "steepest-descent", max_iter=50, callback=cb, history=hist)
    assert r.status == 4 and "interrupted" in r.message
    assert r.iterations == 3 and r.t_half < 0.4680
    assert sum(1 for _ in hist.open()) == r.evaluations + 1


def test_table_output_shows_start_and_best():
    res = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", "--max-iter", "2"])
    assert res.exit_code == 0, res.output
    assert "start A (reconstructed)" in res.output and "least-damped modes" in res.output
    assert "0.4680" in res.output  # the start's t_half, docs/model.md 7


@pytest.mark.parametrize("args, needle", [
    (["lateral", "--start", "A", "--method", "newton"], "valid: steepest-descent, epigraph, minimax, global, nlopt:ALGORITHM"),
    (["lateral", "--start", "A", "--method", "nlopt:LN_FOO"], "unknown NLopt algorithm"),
    (["lateral", "--start", "A", "--bounds", "b_a=5:1"], "lo 5 > hi 1"),
    (["lateral", "--start", "A", "--bounds", "b_a=1"], "expected KEY=LO:HI"),
    (["lateral", "--start", "A", "--bounds", "b_a=0:4"], "valid: b_a > 0"),
    (["lateral", "--start", "A", "--bounds", "b_a=3.5:9"], "outside its bounds 3.5:9"),
    (["lateral", "--start", "A", "--objective", "t_halff"], "unknown objective 't_halff'"),
    (["lateral", "--start", "A", "--objective", "forced_pitch"], "does not apply to the lateral group"),
    (["lateral", "--start", "A", "--constraint", "t_half<0.3"], "malformed --constraint"),
    (["lateral", "--start", "A", "--constraint", "t_half<=abc"], "is not a number"),
    (["lateral", "--start", "A", "--constraint", "t_half<=-1"], "t_half<=VALUE needs VALUE > 0, got -1"),
    (["lateral", "--start", "A", "--free", "b_a,gamma1"], "gamma1 does not enter the lateral equations"),
    (["lateral", "--start", "A", "--free", "b_x"], "unknown design key 'b_x'"),
    (["three-axis", "--start", "A", "--tie", "b_a=gamma1"], "b_a is a rod length (in a) but gamma1 is a hinge damping"),
    (["lateral", "--start", "A", "--tie", "gamma2"], "malformed --tie"),
    (["lateral", "--start", "A", "--max-evals", "0"], "--max-evals '0' is out of range; valid: N >= 1"),
    (["lateral", "--start", "A", "--seed", "-1"], "--seed '-1' is out of range; valid: N >= 0"),
    (["lateral", "--start", "nowhere"], "unknown start point 'nowhere'"),
    (["longitudinal", "--start", "fig5", "--objective", "forced_pitch"], "steepest-descent optimizes the damping"),
    (["three-axis", "--start", "A", "--method", "nlopt:G_MLSL:GN_DIRECT"], "not a local NLopt algorithm"),
])
def test_bad_input_is_one_line_exit_2(args, needle):
    res = CliRunner().invoke(cli, ["optimize", *args])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), res.output
    assert needle in lines[0]
    assert "Traceback" not in res.output


#: Run in the child: ``ggopt optimize`` whose run touches READY once its best point beats the start
#: (t_half 0.4680 at A, docs/model.md section 7 row 10), i.e. once the signal handlers are in place and
#: there is progress to keep. The test waits for that file instead of sleeping.
_READY_CHILD = """
import sys
from pathlib import Path
import ggopt.optimizers.base as base
ready = Path(sys.argv[1])
evaluate = base.Run.evaluate
def signalling(self, *args, **kw):
    b = evaluate(self, *args, **kw)
    if self.best is not None and self.best.t_half[0] < 0.4680 and not ready.exists():
        ready.touch()
    return b
base.Run.evaluate = signalling
from ggopt.cli.main import main
sys.argv = ["ggopt", *sys.argv[2:]]
main()
"""


def test_ctrl_c_on_the_command_line_exits_130_with_the_history(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out, ready = tmp_path / "run", tmp_path / "ready"
    proc = subprocess.Popen([sys.executable, "-c", _READY_CHILD, str(ready), "optimize", "lateral", "--start", "A",
                             "--method", "global", "--seed", "1", "--max-evals", "10000000", "--max-time", "60",
                             "--out", str(out), "--format", "json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not ready.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert ready.exists(), "the run never improved on the start"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    doc = json.loads((out / "result.json").read_text())
    assert doc["status"] == 4 and "interrupted" in doc["message"]
    assert doc["start"]["t_half_orbits"] == pytest.approx(0.4680, abs=1e-4)  # docs/model.md section 7 row 10
    assert doc["best"]["t_half_orbits"] < 0.4680  # the best so far is kept, not the start
    rows = sum(1 for _ in (out / "history.csv").open()) - 1
    assert rows == doc["evaluations"] > 0


@pytest.mark.parametrize("constrained", [False, True])
def test_every_nlopt_algorithm_returns_a_result(constrained):
    # invariants for any algorithm: never an exception, never over budget, the best point is
    # inside the bounds and no worse than the start (the start is the first evaluation)
    from ggopt.optimizers.nlopt_methods import nlopt_algorithms

    p = Problem("longitudinal", start="fig5", constraints=[("forced_pitch", "<=", 4.5)] if constrained else [])
    f0 = p.evaluate(p.x0[None, :]).surrogate[0]
    for name in nlopt_algorithms():
        r = minimize(p, "nlopt:" + name, max_evals=25, seed=0)
        assert r.evaluations <= 25, name
        assert np.all(r.x >= p.lower) and np.all(r.x <= p.upper), name
        assert r.feasible, name  # fig5 satisfies forced_pitch 4.2115 <= 4.5 (docs/model.md 7)
        assert r.fun <= f0, name


def test_forced_pitch_constraint_is_not_met_where_pitch_is_unstable():
    # A in three-axis: pitch diverges (the yaw stabilizers, docs/model.md 7), so no steady forced
    # oscillation exists and forced_pitch<=2.5 cannot count as met, even though the raw
    # particular solution is finite
    p = Problem("three-axis", start="A", constraints=[("forced_pitch", "<=", 2.5)])
    r = minimize(p, "steepest-descent", max_iter=1)
    c = r.start["constraints"]["forced_pitch<=2.5"]
    assert c["value"] == math.inf and c["satisfied"] is False

