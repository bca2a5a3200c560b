"""The Pareto front as tasks (optimizers/pareto.py, docs/scale.md "Pareto fronts" and "Checkpoints and
resume"): the adaptive levels, an interrupted run resumed, and a run on a Dask LocalCluster."""

from __future__ import annotations

import numpy as np
import pytest

import ggopt.optimizers.pareto as pareto
from ggopt.optimizers.pareto import pareto_front

from .conftest import DASK

#: The "dask" xdist group (tests/conftest.py): one worker runs this module, so its module-scoped fixtures are
#: computed once (pyproject: --dist loadgroup), and the run's shared LocalCluster is there.
pytestmark = DASK

#: A small longitudinal front (fig5's spacecraft: docs/model.md section 7), cheap enough to run three times.
SMALL = dict(start="fig5", points=5, anchor_evals=600, evals_per_point=150, batch=1, seed=3)


def _same(a, b) -> None:
    """Two fronts are the same: the same designs, values and levels, to the last bit."""
    assert [p.values for p in a.points] == [p.values for p in b.points]
    assert [p.design for p in a.points] == [p.design for p in b.points]
    assert a.levels == b.levels and a.evaluations == b.evaluations and a.hypervolume == b.hypervolume


@pytest.fixture(scope="module")
def uninterrupted():
    seen = []
    front = pareto_front("longitudinal", **SMALL, on_task=lambda kind, result: seen.append(kind))
    front.tasks_seen = seen
    return front


def _fake(anchors, found):
    """A front's state without solving anything: (f1, f2) values stand for designs ({"k": value})."""
    f = pareto._Front(None, None, None, 0, None, None)
    f.anchors = [((a1, a2, a1), {"k": a1}, True) for a1, a2 in anchors]
    f.found = {lv: ((v1, v2, v1), {"k": v1}, True) for lv, (v1, v2) in found.items()}
    f.solves = [{"epsilon": lv} for lv in found]
    for v, d, _ in f.anchors + list(f.found.values()):
        f._cache[tuple(sorted(d.items()))] = v
    return f


def test_normalized_space_is_log_over_a_decade():
    # f1 spans 1 to 100 (two decades): log10 scaled to [0, 1]; f2 spans 1 to 5: linear (docs/pareto.md step 3)
    N = pareto.normalized(np.array([[1.0, 5.0], [2.0, 3.0], [100.0, 1.0]]))
    assert N[:, 0] == pytest.approx([0.0, np.log10(2.0) / 2, 1.0], rel=1e-12, abs=1e-15)
    assert N[:, 1] == pytest.approx([1.0, 0.5, 0.0], rel=1e-12, abs=1e-15)


def test_levels_go_to_the_longest_gaps_warm_started_from_both_ends():
    # normalized: (0, 1), (0.1505, 0.5), (1, 0): gaps of length 0.5222 and 0.9857
    f = _fake([(1.0, 5.0), (100.0, 1.0)], {3.0: (2.0, 3.0)})
    one = f._gaps(1, 0.1)  # the longer gap, bisected at the middle of its f2, from both ends (the one meeting it first)
    assert [lv for lv, _, _ in one] == [pytest.approx(2.0, rel=1e-12)]
    assert [d["k"] for d in one[0][1]] == [100.0, 2.0]
    # three levels: 0.9857/1 > 0.5222/1 > 0.9857/2: two in the longer gap (f2 in thirds), one in the other
    three = f._gaps(3, 0.1)
    assert [lv for lv, _, _ in three] == pytest.approx([4.0, 3.0 - 2.0 / 3, 3.0 - 4.0 / 3], rel=1e-12)
    # a gap at most the resolution long is done, and a gap gets levels only while its pieces would be longer:
    # at 0.6 only the longer gap (0.9857 > 0.6 > 0.5222), one level (0.9857 / 2 < 0.6)
    assert [lv for lv, _, _ in f._gaps(3, 0.6)] == [pytest.approx(2.0, rel=1e-12)]
    assert f._gaps(3, 1.0) == []  # every gap within the resolution: the front is done


def test_a_dominated_level_is_solved_again_from_the_dominating_point_then_takes_it(monkeypatch):
    # the level 3.0's solution (4, 2.9) is dominated by the level 2.5's (3, 2.4), which meets level 3.0 too
    f = _fake([(1.0, 5.0), (100.0, 1.0)], {2.5: (3.0, 2.4), 3.0: (4.0, 2.9)})
    resolves = {}
    for n in range(1, pareto.RESOLVES + 1):
        todo = f._dominated(resolves)
        assert [(lv, [d["k"] for d in starts], again) for lv, starts, again in todo] == [(3.0, [3.0], n)]
    # no better after its re-solves: the level takes the dominating point (its best design known, since that
    # point meets the level), so it is the same point, once on the front, and no level is dominated
    assert f._dominated(resolves) == [] and f.found[3.0][1] is f.found[2.5][1]
    assert [p[:2] for p in f._front()] == [(1.0, 5.0), (3.0, 2.4), (100.0, 1.0)] and f._dominated(resolves) == []
    # and the level is listed (no silent drop): the same design as the point of level 2.5
    monkeypatch.setattr(pareto, "_values", lambda spec, d: (d["k"], f.values(d)[1], d["k"]))
    f.spec = {"group": "longitudinal", "names": ["t_half", "forced_pitch"], "signs": [1.0, 1.0], "free_keys": []}
    front = f._assemble(None)
    assert [p.epsilon for p in front.points] == [None, 2.5, None]
    assert [(d["epsilon"], d["reason"][:37]) for d in front.dropped] == [(3.0, "the same design as the point of level")]


def test_adaptive_rounds_fill_the_front(uninterrupted):
    f = uninterrupted
    # points - 2 = 3 levels at most, one per round (batch 1), unless the front is within the resolution first
    assert [lv["round"] for lv in f.levels if not lv["resolve"]] == list(range(len([lv for lv in f.levels
                                                                                   if not lv["resolve"]])))
    assert len({lv["epsilon"] for lv in f.levels}) <= 3
    assert f.tasks_seen[:2] == ["anchor", "anchor"] and f.tasks_seen[2:] == ["level"] * len(f.levels)
    F = np.array([p.values for p in f.points])
    assert pareto.nondominated(F).all() and np.all(np.diff(F[:, 1]) < 0)  # invariant: a non-dominated trade-off
    for p in f.points:
        if p.epsilon is not None:  # each level holds (the epsilon constraint, module docs step 2)
            assert p.values[1] <= p.epsilon * (1 + 1e-9)
    # no silent drop: every level solved is a point of the front or listed as dropped, with a reason
    on = {p.epsilon for p in f.points} | {d["epsilon"] for d in f.dropped}
    assert {lv["epsilon"] for lv in f.levels} <= on and all(d["reason"] for d in f.dropped)


def test_an_interrupted_run_resumes_to_the_same_front(tmp_path, monkeypatch, uninterrupted):
    real = pareto.solve_level
    calls = []

    def interrupted_after_one(item):
        if len(calls) == 1:  # the second level task is interrupted (Ctrl-C inside the task)
            raise KeyboardInterrupt
        calls.append((item[1], len(item)))  # the level, and whether it has a continuation path
        return real(item)

    monkeypatch.setattr(pareto, "solve_level", interrupted_after_one)
    with pytest.raises(KeyboardInterrupt):
        pareto_front("longitudinal", **SMALL, checkpoint=tmp_path)
    journal = list((tmp_path / ".tasks").glob("*.pkl"))
    assert len(journal) == 3  # the two anchors and the one finished level are kept

    counted = []

    def counting(item):
        counted.append((item[1], len(item)))
        return real(item)

    monkeypatch.setattr(pareto, "solve_level", counting)
    resumed = pareto_front("longitudinal", **SMALL, checkpoint=tmp_path, resume=True)
    # the finished task is not solved again (its level may be: once more from its final neighbours, a path)
    assert len(counted) == len(uninterrupted.levels) - 1 and calls[0] not in counted
    _same(resumed, uninterrupted)
    resumed.journal.clear()
    assert not (tmp_path / ".tasks").exists()


def test_a_resume_with_other_arguments_is_refused(tmp_path, monkeypatch):
    from ggopt.execution import SchedulerError

    with pytest.raises(SchedulerError, match="resume"):
        pareto_front("longitudinal", **SMALL, checkpoint=tmp_path, resume=True)  # nothing to resume

    def interrupted(item):
        raise KeyboardInterrupt

    monkeypatch.setattr(pareto, "solve_anchor", interrupted)
    with pytest.raises(KeyboardInterrupt):
        pareto_front("longitudinal", **SMALL, checkpoint=tmp_path)  # a journal of this run, no task finished
    other = dict(SMALL, seed=SMALL["seed"] + 1)
    with pytest.raises(SchedulerError, match="different run"):  # another seed is another front
        pareto_front("longitudinal", **other, checkpoint=tmp_path, resume=True)


def test_a_local_cluster_gives_the_same_front(uninterrupted, dask_cluster):
    """On a LocalCluster of 2 workers (the run's shared one, by its address; ``scheduler="local"`` starting its
    own is tests/test_sweep_dask.py's and tests/test_executor.py's)."""
    on_dask = pareto_front("longitudinal", **SMALL, scheduler=dask_cluster.address)
    _same(on_dask, uninterrupted)  # tasks are pure: where they ran does not matter (docs/scale.md)


def test_cli_resume_needs_out_and_parses_constraints_and_bounds(tmp_path):
    import pandas as pd
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    res = CliRunner().invoke(cli, ["pareto", "longitudinal", "--resume"])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--resume" in res.output
    out = tmp_path / "f"
    res = CliRunner().invoke(cli, ["pareto", "longitudinal", "--start", "fig5", "--points", "3",
                                   "--anchor-evals", "400", "--evals-per-point", "100",
                                   "--constraint", "forced_pitch<=4.5", "--bounds", "b_a=2:8", "--out", str(out)])
    assert res.exit_code == 0, res.output
    df = pd.read_csv(out / "front.csv")
    assert len(df) >= 1
    assert (df["forced_pitch"] <= 4.5).all()             # the user's constraint holds on every point
    assert df["b_a"].between(2.0, 8.0).all()             # and the bounds
    assert not (out / ".tasks").exists()                 # the checkpoint is removed once the outputs are written


def test_a_level_above_the_chord_is_solved_again_by_continuation_from_its_looser_neighbour():
    # normalized: (0, 1), (0.5, 0.5), (1, 0) lies on the chord: nothing to do. Moving the middle point to
    # f1 = 40 (log10 40 / 2 = 0.80 > 0.5) puts it on the worse side: solved again, once, from both neighbours,
    # the looser one (f2 = 5, outside the level 3) through the level halfway to it, (5 + 3) / 2 = 4
    f = _fake([(1.0, 5.0), (100.0, 1.0)], {3.0: (10.0, 3.0)})
    assert f._kinks() == []
    f = _fake([(1.0, 5.0), (100.0, 1.0)], {3.0: (40.0, 3.0)})
    todo = f._kinks()
    assert [(lv, [d["k"] for d in starts], again, path) for lv, starts, again, path in todo] == \
        [(3.0, [100.0, 1.0], "neighbours", [4.0])]
    assert f._kinks() == []  # once per level
    # on the chord but stopped on its budget (converged False): solved again the same way, once
    f = _fake([(1.0, 5.0), (100.0, 1.0)], {3.0: (10.0, 3.0)})
    f.found[3.0] = f.found[3.0][:2] + (False,)
    assert [(lv, path) for lv, _, _, path in f._kinks()] == [(3.0, [4.0])] and f._kinks() == []
    # at most k a round, the others kept for the next round (not marked done unsolved)
    f = _fake([(1.0, 5.0), (100.0, 1.0)], {4.0: (2.0, 4.0), 2.0: (50.0, 2.0)})
    f.found = {lv: v[:2] + (False,) for lv, v in f.found.items()}
    assert [lv for lv, *_ in f._kinks(1)] == [4.0] and [lv for lv, *_ in f._kinks(1)] == [2.0] and f._kinks(1) == []
