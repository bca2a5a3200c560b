"""The Pareto front (optimizers/pareto.py, docs/pareto.md): invariants and the 2-D hypervolume."""

from __future__ import annotations

import numpy as np
import pytest

from .paper import evaluate
from ggopt.core.objectives import compute
from ggopt.optimizers import OptimizeError
from ggopt.optimizers.pareto import hypervolume_2d, nondominated, pareto_front


def _grid_hypervolume(F, ref, n=2001):
    """An independent formulation: the dominated fraction of a fine grid of the reference box."""
    F = np.asarray(F)
    lo = F.min(axis=0)
    x = np.linspace(lo[0], ref[0], n)
    y = np.linspace(lo[1], ref[1], n)
    X, Y = np.meshgrid((x[:-1] + x[1:]) / 2, (y[:-1] + y[1:]) / 2)
    dom = np.zeros(X.shape, dtype=bool)
    for f1, f2 in F:
        dom |= (X >= f1) & (Y >= f2)
    return dom.mean() * (ref[0] - lo[0]) * (ref[1] - lo[1])


def test_hypervolume_of_a_staircase_matches_a_grid_count():
    F = np.array([[1.0, 5.0], [2.0, 3.0], [4.0, 1.0], [3.0, 4.0]])  # the last is dominated by (2, 3)
    ref = (6.0, 7.0)
    # by hand: (6-1)(7-5) + (6-2)(5-3) + (6-4)(3-1) = 10 + 8 + 4 = 22
    assert hypervolume_2d(F, ref) == pytest.approx(22.0, rel=1e-12)
    assert hypervolume_2d(F, ref) == pytest.approx(_grid_hypervolume(F, ref), rel=5e-3)
    assert list(nondominated(F)) == [True, True, True, False]


def test_longitudinal_front_is_verified_and_non_dominated():
    f = pareto_front("longitudinal", start="fig5", points=4, anchor_evals=1500, evals_per_point=300)
    assert len(f.points) >= 3
    F = np.array([p.values for p in f.points])
    assert nondominated(F).all()                       # invariant: nothing on it is dominated
    assert np.all(np.diff(F[:, 0]) > 0) and np.all(np.diff(F[:, 1]) < 0)  # a trade-off, ordered
    for p in f.points:                                 # each point re-evaluated afresh by the core
        v = compute(evaluate("longitudinal", p.design), ["t_half", "forced_pitch"])
        assert v["t_half"][0] == pytest.approx(p.values[0], rel=1e-12)
        assert v["forced_pitch"][0] == pytest.approx(p.values[1], rel=1e-12)
        if p.epsilon is not None:                      # the epsilon level holds
            assert p.values[1] <= p.epsilon * (1 + 1e-9)
    assert f.hypervolume == pytest.approx(_grid_hypervolume(F, f.reference), rel=5e-3)


def test_bad_objectives_name_the_parameter():
    with pytest.raises(OptimizeError, match="objectives"):
        pareto_front("longitudinal", objectives=("t_half", "t_half"))
    with pytest.raises(OptimizeError, match="points"):
        pareto_front("longitudinal", points=1)


def test_cli_writes_the_front_atomically_and_exits_0(tmp_path):
    import json

    import pandas as pd
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    out = tmp_path / "front"
    res = CliRunner().invoke(cli, ["pareto", "longitudinal", "--start", "fig5", "--points", "3",
                                   "--anchor-evals", "800", "--evals-per-point", "200", "--out", str(out),
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    csv = pd.read_csv(out / "front.csv")
    pq = pd.read_parquet(out / "front.parquet")
    assert len(csv) == len(pq) == len(doc["points"]) >= 2
    assert list(csv["t_half"]) == pytest.approx(list(pq["t_half"]), rel=1e-12)
    assert (out / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*.tmp"))  # no temporary file left behind


def test_cli_bad_objectives_is_one_line_exit_2():
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    res = CliRunner().invoke(cli, ["pareto", "longitudinal", "--objectives", "t_half"])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "--objectives" in lines[0] and "Traceback" not in res.output


def test_a_level_stopped_by_its_budget_says_so():
    import ggopt.optimizers.pareto as pareto
    from ggopt.configs import resolve_design

    spec = pareto._spec("longitudinal", ("t_half", "forced_pitch"), "fig5", None, (), (), None, None)
    fig5 = resolve_design("longitudinal", None, "fig5", []).design  # forced pitch 4.21 (docs/model.md section 7)
    r = pareto.solve_level((spec, 3.5, [fig5], 0, 60))
    # 60 evaluations cannot hold the final task's rounds of four minimax restarts (the convergence test,
    # optimizers/global_tasks.py): the level is flagged, never passed off as converged
    assert r["feasible"] and r["converged"] is False and r["nfev"] <= 200
    assert pareto._values(spec, r["design"])[1] <= 3.5 * (1 + 1e-9)  # the level holds all the same


def test_a_maximized_objective_enters_as_its_negation():
    import ggopt.optimizers.pareto as pareto

    spec = pareto._spec("three-axis", ("t_half", "ceiling_km@1"), None, "typical-rod", (), (), None, None)
    assert spec["signs"] == [1.0, -1.0]  # ceiling_km is maximized (its registry sense)
    c = pareto._bound(spec, 1, -300.0)  # a cost of -300 is a ceiling of at least 300 km
    assert (c.name, c.op, c.limit) == ("ceiling_km@1", ">=", 300.0)
    assert pareto._held(-300.0, 1e-3) == pytest.approx(-299.7, rel=1e-12)  # relaxed towards the worse side


def test_the_spec_of_an_expensive_objective_evaluates_no_design(monkeypatch):
    # issue 19: the spec (signs, limits, keys) evaluated ceiling_km at the start, seconds of orbit
    # simulation for nothing; an expensive objective is checked by the anchor search that evaluates it
    import ggopt.core.environment.solar as solar
    import ggopt.optimizers.pareto as pareto
    from ggopt.core.errors import GGoptError

    def never(*args, **kwargs):
        raise AssertionError("the spec evaluated ceiling_km")

    monkeypatch.setattr(solar, "ceiling_km", never)
    spec = pareto._spec("three-axis", ("t_half", "ceiling_km@1"), None, "typical-rod", (), (), None, None)
    assert spec["signs"] == [1.0, -1.0] and spec["free_keys"]
    # a cheap objective is still checked here, at once, by one evaluation of the start
    with pytest.raises(GGoptError, match="'forced_pitch' does not apply to the lateral group"):
        pareto._spec("lateral", ("t_half", "forced_pitch"), None, None, (), (), None, None)
    with pytest.raises(OptimizeError, match="rigid-body cannot be damped"):  # no evaluation needed to know
        pareto._spec("three-axis", ("t_half", "ceiling_km@1"), None, "rigid-body", (), (), None, None)


def test_an_unsolved_anchor_is_reported_never_made_a_constraint_level():
    # bug B1: an anchor search that found no feasible design (t_half inf: unstable) was held as the level
    # t_half <= inf of the lexicographic step, which Problem refuses ("limit = 'inf' is not a finite number").
    # t_half <= 0.01 orbits is below the three-axis optimum from A (0.9588, docs/pareto.md's reference), so
    # no design meets it: both anchors are unsolved, each reported with its reason, and the front is empty.
    import json

    from ggopt.configs.files import dumps_json

    f = pareto_front("three-axis", constraints=["t_half<=0.01"], points=3, anchor_evals=10, evals_per_point=10)
    assert f.points == [] and f.levels == [] and f.converged is False
    assert [d["anchor"] for d in f.dropped] == ["t_half", "forced_pitch"]
    assert all("no feasible design found in" in d["reason"] and d["epsilon"] is None for d in f.dropped)
    doc = json.loads(dumps_json(f.document()))  # valid JSON: no inf reference or value leaks out
    assert doc["reference"] == [None, None] and doc["hypervolume"] == 0.0


def test_a_dominated_anchor_is_reported(monkeypatch):
    # an anchor search stopped short: F2's anchor (3, 2) is dominated by F1's (1, 1.5); the front keeps
    # (1, 1.5) alone and lists F2's anchor with the point that dominates it (no silent drop), not converged
    import ggopt.optimizers.pareto as pareto

    monkeypatch.setattr(pareto, "_values", lambda spec, d: (d["f1"], d["f2"], d["f1"]))
    spec = {"group": "three-axis", "names": ["t_half", "forced_pitch"], "signs": [1.0, 1.0], "free_keys": []}
    f = pareto._Front(spec, None, None, 0, None, None)
    f.anchors = [((1.0, 1.5, 1.0), {"f1": 1.0, "f2": 1.5}, True), ((3.0, 2.0, 3.0), {"f1": 3.0, "f2": 2.0}, True)]
    front = f._assemble(None)
    assert [p.values for p in front.points] == [(1.0, 1.5)]
    assert [d["anchor"] for d in front.dropped] == ["forced_pitch"]
    assert "dominated by the point (1, 1.5)" in front.dropped[0]["reason"] and front.converged is False


def test_tiny_budgets_give_a_front_or_reasons_never_an_error():
    # the capability table's case (tests/capabilities.py, "pareto" on the three-axis description) with the
    # budget that raised B1: exit 0; every point finite and stable (re-evaluated by the core), every anchor
    # that added no point listed with its reason
    import json

    from click.testing import CliRunner

    from ggopt.cli.main import cli

    res = CliRunner().invoke(cli, ["pareto", "three-axis", "--preset", "three-axis", "--objectives", "t_half,period",
                                   "--points", "3", "--anchor-evals", "10", "--evals-per-point", "10",
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert all(np.isfinite(p["t_half"]) and np.isfinite(p["period"]) for p in doc["points"])
    anchors = sum(p["kind"] == "anchor" for p in doc["points"]) + sum(bool(d["anchor"]) for d in doc["dropped"])
    assert anchors == 2 and all(d["reason"] for d in doc["dropped"])


def test_a_continuation_path_is_solved_step_by_step_and_counted():
    import ggopt.optimizers.pareto as pareto
    from ggopt.configs import resolve_design

    spec = pareto._spec("longitudinal", ("t_half", "forced_pitch"), "fig5", None, (), (), None, None)
    fig5 = resolve_design("longitudinal", None, "fig5", []).design  # forced pitch 4.21 (docs/model.md section 7)
    plain = pareto.solve_level((spec, 3.5, [fig5], 0, 60))
    path = pareto.solve_level((spec, 3.5, [fig5], 0, 60, [3.9]))  # through forced pitch 3.9 first
    assert path["feasible"] and pareto._values(spec, path["design"])[1] <= 3.5 * (1 + 1e-9)  # the level holds
    assert path["nfev"] > plain["nfev"]  # the step's evaluations are counted with the level's


def _accounted(f) -> None:
    """The front's invariants (docs/pareto.md steps 4-5): no point dominated, each re-evaluated afresh by the
    core, each level held, and every anchor and solved level either a point or listed in ``dropped``."""
    from ggopt.core.objectives import compute as values_of

    F = np.array([p.values for p in f.points]).reshape(-1, 2)
    assert nondominated(F).all()
    for p in f.points:
        v = values_of(evaluate(f.group, p.design), list(f.objectives))
        assert (v[f.objectives[0]][0], v[f.objectives[1]][0]) == pytest.approx(p.values, rel=1e-12)
        if p.epsilon is not None:
            assert p.values[1] <= p.epsilon * (1 + 1e-9)
    levels = {lv["epsilon"] for lv in f.levels}
    on = {p.epsilon for p in f.points if p.epsilon is not None}
    dropped = {d["epsilon"] for d in f.dropped if d["anchor"] is None}
    assert levels == on | dropped and not on & dropped
    assert sum(p.kind == "anchor" for p in f.points) + sum(d["anchor"] is not None for d in f.dropped) >= 1


def test_a_lateral_front_on_a_tiny_budget_accounts_for_every_level():
    # lateral (roll-yaw, docs/model.md section 2) has no forced pitch: damping against the least-damped
    # mode's period; budgets far below convergence, where levels go slack and anchors stop short
    from ggopt.optimizers import pareto as P

    P._MEMO["a task of an earlier front"] = (0, None, 0)  # emptied when a front starts (its description afresh)
    f = pareto_front("lateral", objectives=("t_half", "period"), points=4, anchor_evals=100, evals_per_point=60)
    assert len(f.points) >= 2 and "a task of an earlier front" not in P._MEMO
    _accounted(f)


def test_a_level_solved_again_from_the_same_starts_takes_its_tasks_results(monkeypatch):
    """A level solve's tasks are memoized by what decides them (pareto._memo_task): solved again from the
    same starts, the level runs no task and gives the same bits; with the memo emptied it runs every task
    again and gives the same bits too (a task depends on its problem, start, budget and seed alone); on
    the general path (fastmodal.ENABLED False: other roundings) it runs its own."""
    from ggopt.optimizers import pareto as P

    spec = P._spec("three-axis", ("t_half", "forced_pitch"), None, None, {}, (), None, None)
    start = dict(zip(spec["free_keys"], (3.0104513634109358, 1.583934753350028, 0.13233733096317218,
                                         1.4181128016380486, 0.20992960927223284)))
    cons = [P.STABLE, P._bound(spec, 1, 2.3453)]
    key = P._problem_key(spec, "t_half", cons, start)

    def solve():
        design, converged, nfev = P._polish_at(P._problem(spec, "t_half", cons, start), [start], 0, 100, key)
        return {k: float(v).hex() for k, v in design.items()}, converged, nfev

    runs = []
    run_task = P.run_task
    monkeypatch.setattr(P, "run_task", lambda task: runs.append(task.kind) or run_task(task))
    monkeypatch.setattr(P, "_MEMO", {})
    first = solve()
    assert solve() == first and runs == ["restart", "final"]  # one start: its restart task, then the final one
    P._MEMO.clear()
    assert solve() == first and runs == ["restart", "final"] * 2

    class Ran(Exception):
        pass

    monkeypatch.setattr(P, "run_task", lambda task: (_ for _ in ()).throw(Ran()))
    monkeypatch.setattr(P.fastmodal, "ENABLED", False)  # the general path rounds otherwise: its own tasks
    with pytest.raises(Ran):
        solve()
