"""The task seam ``ggopt.execution``: in-process and on a real Dask LocalCluster.

What is asserted is the seam's contract (docs/scale.md): ``map`` yields
``fn(item)`` in item order, ``map_unordered`` yields every ``(index,
fn(item))`` exactly once, a task's exception reaches the caller, at most
``window`` items are drawn ahead of what has been handed out, a bad scheduler
is a one-line SchedulerError naming it, and a TaskJournal never recomputes a
finished task. The reference values are plain Python (``[f(x) for x in
items]``), an independent formulation of the same computation.
"""

from __future__ import annotations

import json
import os
import pickle
import socket
import subprocess
import sys
import time
from types import SimpleNamespace

import pytest

from ggopt.core.errors import GGoptError
from ggopt.execution import executor as exe
from ggopt.execution import (DaskExecutor, InProcess, SchedulerError, TaskJournal, check_scheduler, get_executor,
                             journal_path, ordered, read_journal, task_key)

from .conftest import DASK


#: The "dask" xdist group (tests/conftest.py): one worker runs this module, so its module-scoped fixtures are
#: computed once (pyproject: --dist loadgroup) and its cluster is the run's shared one.
pytestmark = DASK
distributed = pytest.importorskip("distributed")


# -- tasks ----------------------------------------------------------------------
# Made inside a function: plain pickle cannot take a local function, so Dask sends
# them by value (cloudpickle); the workers cannot import this test module.

def _tasks() -> SimpleNamespace:
    def square(x):
        return x * x

    def late_first(x):
        """Item 0 finishes last (it sleeps), so completion order differs from item order."""
        if x == 0:
            time.sleep(0.5)
        return x * x

    def nap(x):
        """Every task takes a while, so tasks are in flight on both workers."""
        time.sleep(0.2)
        return x * x

    def fail_on_three(x):
        if x == 3:
            raise ArithmeticError(f"task {x} failed")
        return x

    def fail_from_three(x):
        """Items 3, 4, 5 fail; item 3 fails last (it sleeps)."""
        if x == 3:
            time.sleep(0.5)
        if x >= 3:
            raise ArithmeticError(f"task {x} failed")
        return x

    return SimpleNamespace(square=square, late_first=late_first, nap=nap, fail_on_three=fail_on_three,
                           fail_from_three=fail_from_three)


T = _tasks()
square, late_first, nap, fail_on_three, fail_from_three = (T.square, T.late_first, T.nap, T.fail_on_three,
                                                            T.fail_from_three)


class Counting:
    """A task that counts its calls (in-process only: a worker's count is its own)."""

    def __init__(self):
        self.calls = []

    def __call__(self, x):
        self.calls.append(x)
        return square(x)


@pytest.fixture
def cluster(dask_cluster):
    """One real LocalCluster of 2 single-threaded worker processes: the run's shared one (tests/conftest.py)."""
    return dask_cluster


@pytest.fixture(params=["in-process", "dask"])
def ex(request):
    return InProcess() if request.param == "in-process" else request.getfixturevalue("cluster")


def drawn_ahead(executor, fn, n, window, in_order):
    """The most items drawn from the input beyond those handed back, over the whole run."""
    state = {"drawn": 0, "out": 0, "ahead": 0}

    def items():
        for i in range(n):
            state["drawn"] += 1
            state["ahead"] = max(state["ahead"], state["drawn"] - state["out"])
            yield i

    stream = executor.map(fn, items(), window=window) if in_order else executor.map_unordered(fn, items(), window=window)
    got = []
    for value in stream:
        got.append(value)
        state["out"] += 1
    return got, state["ahead"]


# -- map / map_unordered --------------------------------------------------------

def test_the_cluster_has_two_workers(cluster):
    assert isinstance(cluster, DaskExecutor) and cluster.workers == 2
    assert cluster.address.startswith("tcp://")


def test_map_keeps_item_order(ex):
    items = [0, 5, 2, 7, 1, 9, 3]
    assert list(ex.map(late_first, items, window=3)) == [square(x) for x in items]


def test_map_unordered_yields_every_item_once(ex):
    items = list(range(12))
    pairs = list(ex.map_unordered(late_first, items, window=4))
    assert sorted(pairs) == [(i, square(x)) for i, x in enumerate(items)]


def test_duplicate_items_each_get_their_result(ex):
    items = [3, 1, 3, 2, 3, 3]
    assert list(ex.map(square, items)) == [9, 1, 9, 4, 9, 9]
    assert sorted(ex.map_unordered(square, items, window=2)) == [(i, square(x)) for i, x in enumerate(items)]


def test_empty_input(ex):
    assert list(ex.map(square, [])) == [] and list(ex.map_unordered(square, [])) == []


def test_a_task_exception_reaches_the_caller(ex):
    with pytest.raises(ArithmeticError, match="task 3 failed"):
        list(ex.map(fail_on_three, range(6)))
    with pytest.raises(ArithmeticError, match="task 3 failed"):
        list(ex.map_unordered(fail_on_three, range(6), window=2))


def test_map_raises_the_first_failing_items_exception(ex):
    """In order, the error is the one the in-process loop meets first (item 3), not the first to finish."""
    got = []
    with pytest.raises(ArithmeticError, match="task 3 failed"):
        for value in ex.map(fail_from_three, range(6), window=6):
            got.append(value)
    assert got == [0, 1, 2]


@pytest.mark.parametrize("in_order", [True, False])
@pytest.mark.parametrize("window", [1, 3])
def test_window_bounds_the_items_drawn_ahead(ex, window, in_order):
    # in order, item 0 is the slowest: a reorder buffer without a bound would draw all 10
    got, ahead = drawn_ahead(ex, late_first, 10, window, in_order)
    expect = [square(i) for i in range(10)]
    assert (got if in_order else sorted(v for _, v in got)) == expect
    bound = 1 if isinstance(ex, InProcess) else window
    assert 1 <= ahead <= bound


def test_ordered_restores_index_order():
    assert list(ordered([(2, "c"), (0, "a"), (1, "b"), (3, "d")])) == ["a", "b", "c", "d"]


def test_a_lost_worker_does_not_lose_tasks():
    """A worker killed while it holds tasks: the scheduler reruns them on the other one.

    On a cluster of its own, so that the module's cluster never sees a kill."""
    with get_executor("local", workers=2) as own:
        out, killed = lost_worker_run(own)
    assert killed  # a worker holding tasks was killed
    assert out == [square(i) for i in range(10)]


def lost_worker_run(cluster):
    client = cluster.client
    pids = client.run(os.getpid)
    out, killed = [], []
    for value in cluster.map(nap, range(10), window=4):
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        if not killed and busy:
            os.kill(pids[busy[0]], 9)
            killed.append(busy[0])
        out.append(value)
    return out, killed


# -- schedulers -----------------------------------------------------------------

@pytest.mark.parametrize("name", [None, "", "none", "in-process"])
def test_no_scheduler_is_in_process(name):
    assert check_scheduler(name) is None and isinstance(get_executor(name), InProcess)


@pytest.mark.parametrize("name", ["local", "tcp://10.0.0.1:8786", " local "])
def test_valid_scheduler_names(name):
    assert check_scheduler(name) == name.strip()


@pytest.mark.parametrize("name", ["loca", "10.0.0.1:8786", "http://host:8786", "LOCAL2"])
def test_a_bad_scheduler_is_a_one_line_error_naming_it(name):
    with pytest.raises(SchedulerError) as info:
        check_scheduler(name)
    msg = str(info.value)
    assert isinstance(info.value, GGoptError) and isinstance(info.value, ValueError)
    assert f"'{name}'" in msg and "\n" not in msg and "tcp://" in msg


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:{port}", "tcp://127.0.0.1:notaport", "tcp://"])
def test_nothing_listening_is_a_one_line_scheduler_error(address):
    address = address.format(port=free_port())
    with pytest.raises(SchedulerError) as info:
        DaskExecutor(address, timeout=0.5)
    msg = str(info.value)
    assert msg.startswith(f"scheduler '{address}': cannot connect") and "\n" not in msg


def test_the_connect_timeout_is_the_module_default(monkeypatch):
    """get_executor (the CLI's path) waits CONNECT_TIMEOUT for the address to answer (a plain
    socket probe first, so a refused connection leaves no half-made Client behind)."""
    seen = []
    real = exe._probe
    monkeypatch.setattr(exe, "CONNECT_TIMEOUT", 0.5)
    monkeypatch.setattr(exe, "_probe", lambda address, timeout: (seen.append(timeout), real(address, timeout)))
    address = f"tcp://127.0.0.1:{free_port()}"
    with pytest.raises(SchedulerError, match="cannot connect") as info:
        get_executor(address)
    assert seen == [0.5] and "\n" not in str(info.value) and address in str(info.value)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True, "2"])
def test_bad_worker_counts_are_refused(workers):
    with pytest.raises(SchedulerError, match="workers"):
        DaskExecutor("local", workers)


def test_in_process_never_imports_dask():
    code = ("import sys; from ggopt.execution import get_executor; "
            "assert list(get_executor(None).map(abs, [-1, 2])) == [1, 2]; print('distributed' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False"


# -- keys and the journal -------------------------------------------------------

def test_task_key_is_stable_and_discriminating():
    assert task_key("start", 3, {"b": 1, "a": 2}) == task_key("start", 3, {"a": 2, "b": 1})
    assert task_key("start", 3) != task_key("start", 4) != task_key("starts", 4)
    assert len(task_key(1)) == 32 and int(task_key(1), 16) >= 0


def test_journal_records_and_loads(tmp_path):
    j = TaskJournal(tmp_path, {"method": "m", "seed": 1})
    assert not j.done("k")
    j.record("k", {"x": [1.5, float("inf")]})
    assert j.done("k") and j.load("k") == {"x": [1.5, float("inf")]}
    head, records, _ = read_journal(journal_path(tmp_path), "tasks")  # the one journal format (docs/scale.md)
    assert head["digest"] == task_key({"method": "m", "seed": 1}) and head["identity"] == {"method": "m", "seed": 1}
    assert [r["task"] for r in records] == ["k"] and records[0]["file"] == "k.pkl"


def test_journal_run_resumes_without_recomputing(tmp_path):
    items = [2, 5, 7, 11]
    keys = [task_key("item", x) for x in items]
    first = Counting()

    def interrupt_after_two(i, result):
        if len(first.calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        TaskJournal(tmp_path, {"run": 1}).run(InProcess(), first, items, keys, on_result=interrupt_after_two)
    again, seen = Counting(), []
    out = TaskJournal(tmp_path, {"run": 1}, resume=True).run(InProcess(), again, items, keys,
                                                              on_result=lambda i, r: seen.append(i))
    assert out == [square(x) for x in items]
    assert again.calls == items[2:]  # the two finished ones are loaded, not rerun
    assert sorted(seen) == [0, 1, 2, 3]


def test_journal_run_on_the_cluster(tmp_path, cluster):
    items = [4, 1, 4, 9]
    keys = [task_key("c", i) for i in range(len(items))]
    j = TaskJournal(tmp_path, {"run": "dask"})
    assert j.run(cluster, square, items, keys) == [square(x) for x in items]
    assert all(j.done(k) for k in keys) and [j.load(k) for k in keys] == [square(x) for x in items]


def test_journal_refuses_another_runs_folder(tmp_path):
    TaskJournal(tmp_path, {"seed": 1}).record("k", 1)
    for resume in (False, True):
        with pytest.raises(SchedulerError, match="different run"):
            TaskJournal(tmp_path, {"seed": 2}, resume=resume)
    assert TaskJournal(tmp_path, {"seed": 1}, resume=True).load("k") == 1  # still intact


def test_journal_refuses_resume_without_state(tmp_path):
    with pytest.raises(SchedulerError, match="no interrupted run") as info:
        TaskJournal(tmp_path / "new", {"seed": 1}, resume=True)
    assert "\n" not in str(info.value)


def test_journal_without_resume_refuses_to_clobber_finished_tasks(tmp_path):
    # docs/scale.md, "Checkpoints and resume": an interrupted run's tasks are never clobbered
    TaskJournal(tmp_path, {"seed": 1}).record("k", 1)
    with pytest.raises(SchedulerError, match="--resume") as info:
        TaskJournal(tmp_path, {"seed": 1})
    assert "\n" not in str(info.value)
    assert TaskJournal(tmp_path, {"seed": 1}, resume=True).load("k") == 1


def test_journal_clear_removes_the_folder(tmp_path):
    j = TaskJournal(tmp_path, {"seed": 1})
    j.record("k", 1)
    j.clear()
    assert list(tmp_path.iterdir()) == []


def test_journal_files_honour_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        j = TaskJournal(tmp_path, {"seed": 1})
        j.record("k", 1)
    finally:
        os.umask(old)
    for p in (journal_path(tmp_path), journal_path(tmp_path).with_name("k.pkl")):
        assert p.stat().st_mode & 0o777 == 0o640
    assert not [p for p in (tmp_path / ".tasks").iterdir() if p.name.endswith(".tmp")]
    assert pickle.loads((tmp_path / ".tasks" / "k.pkl").read_bytes()) == 1


def test_sweeps_and_task_runs_share_one_journal_format_and_both_resume(tmp_path):
    """docs/scale.md: an interrupted sweep's OUT.sweep-state and an interrupted task run's journal are the
    same format (read_journal reads both: header of kind sweep / tasks, one record per finished chunk /
    task); a torn last line (a kill mid-write) is dropped, and both resume to the uninterrupted result."""
    from ggopt.studies import Grid, GridAxis, SweepSpec, run_sweep, state_paths

    # a task run stopped after two of four tasks, a torn line appended: it resumes
    items = [2, 5, 7, 11]
    keys = [task_key("item", x) for x in items]

    def stop_after_two(i, result):
        if i == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        TaskJournal(tmp_path / "tasks", {"run": 1}).run(InProcess(), square, items, keys, on_result=stop_after_two)
    with open(journal_path(tmp_path / "tasks"), "ab") as f:
        f.write(b'{"task": "torn')
    head, records, _ = read_journal(journal_path(tmp_path / "tasks"), "tasks")
    assert head["ggopt_journal"] == 1 and len(records) == 2
    out = TaskJournal(tmp_path / "tasks", {"run": 1}, resume=True).run(InProcess(), square, items, keys)
    assert out == [square(x) for x in items]

    # a sweep stopped after its first chunk, a torn line appended: it resumes to the same bytes
    spec = SweepSpec(group="lateral", sampling=Grid([GridAxis("b_a", 2.0, 4.0, 4)]), start="A")
    ref = tmp_path / "ref.csv"
    run_sweep(spec, ref, chunk_size=2)
    out_csv = tmp_path / "s.csv"

    def stop(done, n):
        if 0 < done < n:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out_csv, chunk_size=2, progress=stop)
    state = state_paths(out_csv)[1]
    with open(state, "ab") as f:
        f.write(b'{"chunk": 1, "lo"')
    head, records, _ = read_journal(state, "sweep")
    assert head["ggopt_journal"] == 1 and [r["chunk"] for r in records] == [0]
    run_sweep(spec, out_csv, resume=True)
    assert out_csv.read_bytes() == ref.read_bytes()
