"""``global`` as independent tasks (docs/optimize-global.md, docs/scale.md).

Invariants, not values: a task's result depends on its inputs only, so the
run is the same in this process and on a Dask LocalCluster, and a run stopped
after some tasks and resumed from its journal ends exactly where an
uninterrupted run ends (x, fun, every evaluation of the history).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.optimizers import Problem, minimize
from ggopt.optimizers.global_tasks import LocalTask, run_task

from .conftest import DASK

#: A small budget: every stage runs (samples, polish and restart tasks, the final polish) in a few seconds.
BUDGET = 900


def _problem():
    return Problem("lateral", start="A")


def test_a_task_depends_on_its_inputs_only():
    p = _problem()
    u = p.to_unit(p.x0)
    task = LocalTask(p, u, 200, 4, "restart", 1, {"hops": 1})
    a = run_task(task)
    run_task(LocalTask(p, u * 0.9, 150, 4, "polish", 0, {}))  # something else ran in between
    b = run_task(task)
    assert a.nfev == b.nfev <= 200
    assert np.array_equal(a.best.x, b.best.x)
    assert [ph for ph, _, _ in a.chunks] == [ph for ph, _, _ in b.chunks]


def test_resume_after_k_tasks_gives_the_uninterrupted_result(tmp_path):
    whole = minimize(_problem(), "global", seed=2, max_evals=BUDGET)
    calls = []

    def stop_after_three(state):
        calls.append(state.nfev)
        return len(calls) == 3  # the third finished task ends the run (status 5)

    cut = minimize(_problem(), "global", seed=2, max_evals=BUDGET, checkpoint=tmp_path, callback=stop_after_three)
    assert cut.status == 5 and cut.nfev < whole.nfev
    assert len(list((tmp_path / ".tasks").glob("*.pkl"))) >= 3
    again = minimize(_problem(), "global", seed=2, max_evals=BUDGET, checkpoint=tmp_path, resume=True)
    assert np.array_equal(again.x, whole.x) and again.fun == whole.fun
    assert again.nfev == whole.nfev and again.status == whole.status
    assert again.log.csv_text() == whole.log.csv_text()


def test_resume_refuses_a_different_run(tmp_path):
    from ggopt.execution import SchedulerError

    minimize(_problem(), "global", seed=2, max_evals=300, checkpoint=tmp_path, callback=lambda s: True)
    with pytest.raises(SchedulerError, match="different run"):
        minimize(_problem(), "global", seed=3, max_evals=300, checkpoint=tmp_path, resume=True)
    # the same name, keys, values and bounds, another tree (the boom hinges moved): another run
    from dataclasses import replace

    from ggopt.configs.spacecraft import load_spacecraft

    sc = load_spacecraft("etkin-lateral")
    moved = replace(sc, bodies=(sc.bodies[0],) + tuple(replace(b, hinge=tuple(1.01 * h if isinstance(h, float) else h
                                                                               for h in b.hinge))
                                                       for b in sc.bodies[1:]))
    assert moved.name == sc.name and moved.defaults == sc.defaults and moved.bodies != sc.bodies
    with pytest.raises(SchedulerError, match="different run"):
        minimize(Problem("lateral", moved, start="A"), "global", seed=2, max_evals=300, checkpoint=tmp_path,
                 resume=True)


def test_cli_resume_continues_to_the_uninterrupted_result(tmp_path):
    whole = minimize(_problem(), "global", seed=2, max_evals=BUDGET)
    out = tmp_path / "o"
    minimize(_problem(), "global", seed=2, max_evals=BUDGET, checkpoint=out, callback=lambda s: True)
    res = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", "--method", "global", "--seed", "2",
                                   "--max-evals", str(BUDGET), "--out", str(out), "--resume", "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads((out / "result.json").read_text())
    assert doc["best"]["design"] == whole.design and doc["evaluations"] == whole.nfev
    assert not (out / ".tasks").exists()  # a finished run clears its journal


@pytest.mark.parametrize("args, needle", [
    (["--method", "epigraph", "--resume"], "--resume continues a --method global run"),
    (["--method", "global", "--resume"], "without --out"),
    (["--method", "epigraph", "--scheduler", "local"], "--scheduler runs the tasks of --method global"),
])
def test_task_options_need_global(args, needle):
    res = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", *args])
    assert res.exit_code == 2 and needle in res.output and "Traceback" not in res.output


def test_resume_without_a_journal_is_one_line(tmp_path):
    res = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", "--method", "global", "--seed", "1",
                                   "--max-evals", "50", "--out", str(tmp_path / "none"), "--resume"])
    assert res.exit_code == 2 and "no interrupted run" in res.output, res.output
    assert len(res.output.strip().splitlines()) == 1


#: In the child: the same run in this process and on a LocalCluster of 2 workers (the run's shared one, by
#: its address: argv[1]); their histories' digests.
_CLUSTER_CHILD = """
import hashlib, json, sys
from ggopt.optimizers import Problem, minimize
from ggopt.execution import get_executor
def digest(r):
    return {"x": r.x.tolist(), "fun": r.fun, "nfev": r.nfev,
            "history": hashlib.sha256(r.log.csv_text().encode()).hexdigest()}
here = minimize(Problem("lateral", start="A"), "global", seed=5, max_evals=%d)
with get_executor(sys.argv[1]) as ex:
    there = minimize(Problem("lateral", start="A"), "global", seed=5, max_evals=%d, executor=ex)
print(json.dumps([digest(here), digest(there)]))
"""


@DASK
def test_a_local_cluster_gives_the_identical_result(dask_cluster):
    """Every evaluation the same, bit for bit. Dask's workers run single-threaded BLAS
    (OPENBLAS_NUM_THREADS=1), so the in-process run does too: a threaded BLAS rounds differently
    (docs/scale.md)."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    p = subprocess.run([sys.executable, "-c", _CLUSTER_CHILD % (BUDGET, BUDGET), dask_cluster.address], env=env, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    here, there = json.loads(p.stdout.strip().splitlines()[-1])
    assert here == there


def test_a_methods_capabilities_not_its_name_decide_resume(monkeypatch, tmp_path):
    """Registry invariant: --resume and --scheduler follow Capabilities.tasks. With epigraph's capabilities
    declaring tasks, the CLI's check lets it journal; with global's withdrawn, global is refused."""
    from dataclasses import replace

    from ggopt.cli.errors import UsageError
    from ggopt.cli.optimize import _check_tasks
    from ggopt.optimizers.base import METHODS

    assert [name for name, m in METHODS.items() if m.capabilities.tasks] == ["global"]
    for name, tasks in (("epigraph", True), ("global", False)):
        m = METHODS[name]
        monkeypatch.setitem(METHODS, name, replace(m, capabilities=replace(m.capabilities, tasks=tasks)))
    assert _check_tasks("epigraph", tmp_path, True, "local") is True
    with pytest.raises(UsageError, match="--resume continues a --method epigraph run"):
        _check_tasks("global", tmp_path, True, None)
