"""The Pareto front as tasks (optimizers/pareto.py, docs/scale.md "Pareto fronts" and "Checkpoints and
resume"): the adaptive levels, an interrupted run resumed, and a run on a Dask LocalCluster."""

from __future__ import annotations

import numpy as np
import pytest

import ggopt.optimizers.pareto as pareto
from ggopt.optimizers.pareto import pareto_front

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


def test_gaps_get_levels_by_their_hypervolume_contribution():
    # three points; the rectangles between neighbours: (2-1)(5-3) = 2 and (9-2)(3-2.5) = 3.5
    front = [(1.0, 5.0, {"k": 0}), (2.0, 3.0, {"k": 1}), (9.0, 2.5, {"k": 2})]
    one = pareto._gaps(front, (10.0, 6.0), [], 1)  # the larger gap, bisected at the middle of its f2
    assert [lv for lv, _ in one] == [pytest.approx(2.75, rel=1e-12)] and one[0][1] == {"k": 2}
    # three levels: 3.5/1 > 2/1 > 3.5/2 > 2/2: two in the larger gap (f2 split in thirds), one in the other,
    # each warm-started from its gap's end that meets the level
    three = pareto._gaps(front, (10.0, 6.0), [], 3)
    assert [lv for lv, _ in three] == pytest.approx([4.0, 3.0 - 0.5 / 3, 3.0 - 1.0 / 3], rel=1e-12)
    assert [d["k"] for _, d in three] == [1, 2, 2]
    # a reference inside the larger rectangle clips it: (4-2)(3-2.5) = 1 < 2, the other gap goes first
    assert pareto._gaps(front, (4.0, 6.0), [], 1)[0][0] == pytest.approx(4.0, rel=1e-12)
    # a gap whose middle was already tried is closed (its level would give the same task again)
    assert [g[0] for g in pareto._gaps(front, (10.0, 6.0), [2.75], 1)] == [pytest.approx(4.0, rel=1e-12)]


def test_adaptive_rounds_fill_the_front(uninterrupted):
    f = uninterrupted
    # points - 2 = 3 levels: ceil(3/2) = 2 evenly spaced (round 0), then one adaptive round of batch 1
    assert [lv["round"] for lv in f.levels] == [0, 0, 1]
    assert f.tasks_seen == ["anchor", "anchor", "level", "level", "level"]  # on_task: each task as it finished
    F = np.array([p.values for p in f.points])
    assert pareto.nondominated(F).all() and np.all(np.diff(F[:, 1]) < 0)  # invariant: a non-dominated trade-off
    for p in f.points:
        if p.epsilon is not None:  # each level holds (the epsilon constraint, module docs step 2)
            assert p.values[1] <= p.epsilon * (1 + 1e-9)


def test_an_interrupted_run_resumes_to_the_same_front(tmp_path, monkeypatch, uninterrupted):
    real = pareto.solve_level
    calls = []

    def interrupted_after_one(item):
        if len(calls) == 1:  # the second level task is interrupted (Ctrl-C inside the task)
            raise KeyboardInterrupt
        calls.append(item[1])
        return real(item)

    monkeypatch.setattr(pareto, "solve_level", interrupted_after_one)
    with pytest.raises(KeyboardInterrupt):
        pareto_front("longitudinal", **SMALL, checkpoint=tmp_path)
    journal = list((tmp_path / ".tasks").glob("*.pkl"))
    assert len(journal) == 3  # the two anchors and the one finished level are kept

    counted = []

    def counting(item):
        counted.append(item[1])
        return real(item)

    monkeypatch.setattr(pareto, "solve_level", counting)
    resumed = pareto_front("longitudinal", **SMALL, checkpoint=tmp_path, resume=True)
    assert len(counted) == 2 and calls[0] not in counted  # the finished level is not solved again
    _same(resumed, uninterrupted)
    resumed.journal.clear()
    assert not (tmp_path / ".tasks").exists()


def test_a_resume_with_other_arguments_is_refused(tmp_path, monkeypatch):
    from ggopt.optimizers.executor import SchedulerError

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


def test_a_local_cluster_gives_the_same_front(uninterrupted):
    pytest.importorskip("distributed")
    on_dask = pareto_front("longitudinal", **SMALL, scheduler="local", workers=2)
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
