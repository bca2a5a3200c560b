"""Slow commands on a terminal and after Ctrl-C (issue 18's user experience; docs/conventions.md, "Progress").

``solar ceiling`` ran for minutes with no sign of life, lost everything on Ctrl-C and could not use
a cluster. Now each spring is a task of the shared executor (``--scheduler``), finished springs are
kept in ``--out DIR/.tasks`` (execution/journal.py's TaskJournal), Ctrl-C prints the springs done
and says how to ``--resume``, and a resumed run gives the uninterrupted run's table. The search
itself is replaced here by a stand-in with a known answer (the real one takes minutes; its physics
is tested in test_solar_ceiling.py).
"""

from __future__ import annotations

import io

import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.core.environment import solar as core_solar



def _fake_ceiling(calls, interrupt_at=None):
    def fake(eqs, design, ph, budget, *, spring_si=None, progress=None, **kw):
        calls.append(spring_si)
        if interrupt_at is not None and len(calls) == interrupt_at:
            raise KeyboardInterrupt
        if progress is not None:
            progress(8, 0)
            progress(14, 1)
        top = 5000.0 + 1e8 * (spring_si or 0.0)  # a stiffer spring, a higher ceiling
        return core_solar.Ceiling(ceiling_km=top, bracket=(0.9 * top, 1.1 * top), crossings=[(top, "up")], windows=[],
                                  altitudes=[500.0, 40000.0], errors=[0.01, 0.2], periodicity=[1e-6, 1e-6],
                                  budget=budget)
    return fake


def _ticker_to_terminal(monkeypatch, interval=None):
    """Route ggopt.cli.progress.Ticker to a fake terminal (``interval`` None: the command's own)."""
    import ggopt.cli.progress as progress

    tty = _Terminal()
    real_init = progress.Ticker.__init__
    monkeypatch.setattr(progress.Ticker, "__init__",
                        lambda self, label, interval_=0.2, stream=None:
                        real_init(self, label, interval_ if interval is None else interval, tty))
    return tty


ARGS = ["solar", "ceiling", "--budget", "5", "--spring", "0", "--spring", "3e-5", "--spring", "1e-4"]


def test_ctrl_c_prints_the_finished_springs_and_resume_finishes_the_same_table(monkeypatch, tmp_path):
    calls: list = []
    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", _fake_ceiling(calls, interrupt_at=2))
    out = tmp_path / "run"
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(out)])
    assert r.exit_code == 130, r.output
    assert "ceiling km" in r.stdout and "5000" in r.stdout and "8000" not in r.stdout  # spring 0 only
    assert r.stderr.strip() == (f"Interrupted (SIGINT): 1 of 3 springs done; the finished springs are kept in {out}: "
                                "run the same command with --resume")
    assert len(list((out / ".tasks").glob("*.pkl"))) == 1

    calls.clear()
    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", _fake_ceiling(calls))
    resumed = CliRunner().invoke(cli, [*ARGS, "--out", str(out), "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert calls == [3e-5, 1e-4]  # the finished spring is loaded, not recomputed
    assert not (out / ".tasks").exists() and (out / "ceiling.json").exists()

    calls.clear()
    fresh = CliRunner().invoke(cli, ARGS)
    assert fresh.exit_code == 0 and resumed.stdout == fresh.stdout and len(calls) == 3


def test_resume_without_a_journal_is_refused_before_searching(monkeypatch, tmp_path):
    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", _fake_ceiling([], interrupt_at=1))
    r = CliRunner().invoke(cli, [*ARGS, "--out", str(tmp_path), "--resume"])
    assert r.exit_code == 2 and "--resume: no interrupted run in" in r.stderr
    r = CliRunner().invoke(cli, [*ARGS, "--resume"])
    assert r.exit_code == 2 and "--resume needs --out DIR" in r.stderr


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_on_a_terminal_only(monkeypatch):
    """On a TTY: springs done and the altitudes of the current search, on stderr; in a pipe: nothing."""
    calls: list = []
    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", _fake_ceiling(calls))
    r = CliRunner().invoke(cli, ARGS)
    assert r.exit_code == 0 and r.stderr == ""

    tty = _ticker_to_terminal(monkeypatch)
    r = CliRunner().invoke(cli, ARGS)
    assert r.exit_code == 0, r.output
    text = tty.getvalue()
    assert "solar ceiling  0 of 3 springs done; this one: 14 altitudes simulated (refinement 1 of 2)" in text
    assert "solar ceiling  3 of 3 springs done" in text
    assert text.endswith("\r")  # the line is erased before the table


def test_ticker_heartbeat_redraws_while_a_call_runs():
    import time

    from ggopt.cli.progress import Ticker

    tty = _Terminal()
    t = Ticker("modes", stream=tty).heartbeat(every=0.01)
    t.update("Floquet at e = 0.1", force=True)
    deadline = time.monotonic() + 5.0
    while tty.getvalue().count("Floquet") < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    t.close()
    assert tty.getvalue().count("modes  Floquet at e = 0.1") >= 3
    assert Ticker("x", stream=io.StringIO()).heartbeat()._stop is None  # not a terminal: no thread


def test_ceiling_tasks_pickle_for_a_cluster():
    """--scheduler sends (preset, start, sets, spring, search) to a worker, which loads the description."""
    import pickle

    from ggopt.cli.solar import _ceiling_task

    item = ("typical-rod", None, ("k_h=0.0",), 3e-5, {"budget": 5.0})
    assert pickle.loads(pickle.dumps((_ceiling_task, item)))[1] == item


# -- solar pointing and solar trim: one task per altitude ------------------------------------------------

def _fake_per_altitude(command, calls, interrupt_at=None):
    """A stand-in for the library call of ``command`` (one altitude per call) whose answer is known."""
    import numpy as np

    def answer(p):
        h = (float(p[core_solar.RADIUS_KEY][0]) - 1.0) * core_solar.R_EARTH / 1e3  # the altitude, km
        calls.append(h)
        if interrupt_at is not None and len(calls) == interrupt_at:
            raise KeyboardInterrupt
        return h / 100.0

    if command == "pointing":
        def fake(eqs, p, **kw):
            k = answer(p)
            return core_solar.Pointing(np.array([[0.0, 0.01 * k, 0.0]]), np.array([0.01 * k]), np.array([1e-7]),
                                       np.array([False]), 3.0, 0.0, np.zeros(1))
        return "ggopt.cli.solar.pointing_error", fake

    class _Trim:
        def __init__(self, k):
            self.angle = np.array([0.001 * k])

    def fake_trim(eqs, p, **kw):
        return _Trim(answer(p))
    return "ggopt.cli.solar.solar_trim", fake_trim


@pytest.mark.parametrize("command", ["pointing", "trim"])
def test_per_altitude_ctrl_c_prints_the_altitudes_done_and_resume_finishes_the_same(command, monkeypatch, tmp_path):
    """Each altitude a task: Ctrl-C at the second prints the first, keeps it in DIR/.tasks; --resume computes
    only the other two and prints what an uninterrupted run prints; DIR/NAME.json written, the journal gone."""
    args = ["solar", command, "--altitude", "500:1500:3"]
    out = tmp_path / "run"
    calls: list = []
    monkeypatch.setattr(*_fake_per_altitude(command, calls, interrupt_at=2))
    r = CliRunner().invoke(cli, [*args, "--out", str(out)])
    assert r.exit_code == 130, r.output
    assert "altitude km" in r.stdout and "   500 " in r.stdout + " " and "1000" not in r.stdout
    assert r.stderr.strip() == (f"Interrupted (SIGINT): 1 of 3 altitudes done; the finished altitudes are kept in "
                                f"{out}: run the same command with --resume")

    calls.clear()
    monkeypatch.setattr(*_fake_per_altitude(command, calls))
    resumed = CliRunner().invoke(cli, [*args, "--out", str(out), "--resume"])
    assert resumed.exit_code == 0, resumed.output
    assert len(calls) == 2  # the finished altitude is loaded, not recomputed
    assert not (out / ".tasks").exists() and (out / f"{command}.json").exists()

    calls.clear()
    fresh = CliRunner().invoke(cli, args)
    assert fresh.exit_code == 0 and len(calls) == 3 and resumed.stdout == fresh.stdout
    assert [round(h, 6) for h in calls] == [500.0, 1000.0, 1500.0]  # one altitude per call, in order


# -- yield --optimize: every candidate journaled, the search replayed on --resume ---------------------------

_YIELD = ["yield", "lateral", "--spread", "b_a=1%", "--spread", "gamma2=1%", "--require", "t_half<=0.5",
          "--samples", "32", "--optimize", "--free", "b_a,gamma2", "--max-evals", "10"]


def _count_evaluations(monkeypatch, interrupt_at=None):
    """Count the candidates really evaluated (not loaded from a journal); Ctrl-C at the ``interrupt_at``-th."""
    from ggopt.optimizers import yield_opt

    calls: list = []
    real = yield_opt._Candidates._evaluate

    def counted(self, x):
        calls.append(tuple(x))
        if interrupt_at is not None and len(calls) == interrupt_at:
            raise KeyboardInterrupt
        return real(self, x)

    monkeypatch.setattr(yield_opt._Candidates, "_evaluate", counted)
    return calls


def test_yield_optimize_ctrl_c_prints_the_best_so_far_and_resume_gives_the_uninterrupted_result(monkeypatch,
                                                                                                tmp_path):
    """Nelder-Mead is deterministic: resumed, it asks the same candidates, the journaled ones are loaded
    (with the start's margin scales), and the result document is the uninterrupted run's, bit for bit."""
    import json

    out = tmp_path / "run"
    calls = _count_evaluations(monkeypatch, interrupt_at=6)
    r = CliRunner().invoke(cli, [*_YIELD, "--out", str(out)])
    assert r.exit_code == 130, r.output
    assert r.stdout.startswith("yield --optimize interrupted after 5 candidates: the best so far, on the common "
                               "samples (not re-checked): yield ") and "design  b_a=" in r.stdout
    assert r.stderr.strip() == (f"Interrupted (SIGINT): 5 candidates evaluated; they are kept in {out}: run the "
                                "same command with --resume")

    calls = _count_evaluations(monkeypatch)
    resumed = CliRunner().invoke(cli, [*_YIELD, "--out", str(out), "--resume", "--format", "json"])
    assert resumed.exit_code == 0, resumed.output
    resumed_calls = len(calls)
    assert not (out / ".tasks").exists() and json.loads((out / "yield.json").read_text()) == json.loads(resumed.stdout)

    calls = _count_evaluations(monkeypatch)
    fresh = CliRunner().invoke(cli, [*_YIELD, "--format", "json"])
    assert fresh.exit_code == 0 and resumed.stdout == fresh.stdout
    assert resumed_calls == len(calls) - 5  # the 5 journaled candidates were loaded, not evaluated


def test_yield_resume_needs_an_optimize_journal(tmp_path):
    r = CliRunner().invoke(cli, [*_YIELD, "--resume"])
    assert r.exit_code == 2 and r.stderr.strip() == "Error: --resume needs --out DIR (the folder of the interrupted run)"
    r = CliRunner().invoke(cli, [*_YIELD, "--out", str(tmp_path), "--resume"])
    assert r.exit_code == 2 and "--resume: no interrupted run in" in r.stderr
    r = CliRunner().invoke(cli, [*_YIELD[:8], "--resume"])  # no --optimize
    assert r.exit_code == 2 and "--resume is given without --optimize" in r.stderr


def test_yield_optimize_progress_on_a_terminal_only(monkeypatch):
    plain = CliRunner().invoke(cli, _YIELD)
    assert plain.exit_code == 0 and plain.stderr == ""
    tty = _ticker_to_terminal(monkeypatch, interval=0.0)
    r = CliRunner().invoke(cli, _YIELD)
    assert r.exit_code == 0 and r.stdout == plain.stdout  # the same result on stdout
    assert "yield  optimizing the yield: 1 candidate on 32 common samples, best yield " in tty.getvalue()


def test_per_altitude_progress_on_a_terminal_only(monkeypatch):
    """On a TTY: the altitudes done, on stderr, erased before the table; in a pipe nothing; stdout the same."""
    args = ["solar", "pointing", "--altitude", "500:1500:3"]
    monkeypatch.setattr(*_fake_per_altitude("pointing", []))
    plain = CliRunner().invoke(cli, args)
    assert plain.exit_code == 0 and plain.stderr == ""
    tty = _ticker_to_terminal(monkeypatch)
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0 and r.stdout == plain.stdout
    text = tty.getvalue()
    assert "solar pointing  0 of 3 altitudes done" in text and "solar pointing  3 of 3 altitudes done" in text
    assert text.endswith("\r")


def test_an_altitude_task_is_what_a_worker_computes():
    """What --scheduler sends (task function and item) pickles, and the task without this process's setup
    (a Dask worker loads the description again) gives the in-process row exactly. A real cluster run of
    trim and pointing took 6-11 s per command on the shared test cluster, too slow for the suite."""
    import pickle

    from ggopt.cli.solar import _setup, _trim_task

    item = ("typical-rod", None, (), 500.0, {"sun": "across", "beta": 0.0, "spring": None, "body_shadow": False})
    fn, again = pickle.loads(pickle.dumps((_trim_task, item)))
    assert again == item
    row = fn(item)
    assert row == _trim_task(item, setup=_setup("typical-rod", None, (), None))
    assert round(row["trim_deg"], 2) == 2.05  # docs/solar.md: 2.05 deg at 500 km


def test_sweep_bar_redraws_the_elapsed_time_while_a_chunk_runs(monkeypatch):
    """A chunk of an expensive objective takes seconds: the bar (designs done, rate, elapsed) is redrawn by
    its heartbeat meanwhile, and stops with it."""
    import sys
    import time

    from ggopt.cli.sweep import _Progress

    tty = _Terminal()
    monkeypatch.setattr(sys, "stderr", tty)
    bar = _Progress(every=0.01)
    bar(0, 10)
    deadline = time.monotonic() + 5.0
    while tty.getvalue().count("elapsed") < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    bar(5, 10)
    bar.close()
    text = tty.getvalue()
    assert text.count("elapsed") >= 3 and "0/10" in text and "5/10" in text
    time.sleep(0.05)
    assert tty.getvalue() == text  # closed: no more redraws


def test_yield_out_writes_the_printed_document(tmp_path):
    """Without --optimize, --out DIR writes DIR/yield.json: the document printed with --format json."""
    import json

    r = CliRunner().invoke(cli, [*_YIELD[:8], "--out", str(tmp_path / "y"), "--format", "json"])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "y" / "yield.json").read_text()) == json.loads(r.stdout)
    assert not (tmp_path / "y" / ".tasks").exists()


def test_ctrl_c_prints_the_finished_springs_in_the_format_asked(monkeypatch):
    """--format json: what an interrupted ceiling has is printed as the JSON document of the springs done."""
    import json

    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", _fake_ceiling([], interrupt_at=2))
    r = CliRunner().invoke(cli, [*ARGS, "--format", "json"])
    assert r.exit_code == 130, r.output
    doc = json.loads(r.stdout)
    assert [c["spring_N_m_per_rad"] for c in doc["ceilings"]] == [0.0] and doc["ceilings"][0]["ceiling_km"] == 5000.0


def test_sigterm_during_an_altitude_exits_143_with_the_altitudes_done(monkeypatch, tmp_path):
    """SIGTERM is raised as Interrupted(15) (cli/main.py's handler): the same path as Ctrl-C, exit 143."""
    from ggopt.core.errors import Interrupted

    calls: list = []
    target, fake = _fake_per_altitude("trim", calls)

    def terminated(eqs, p, **kw):
        if len(calls) == 1:
            raise Interrupted(15)
        return fake(eqs, p, **kw)

    monkeypatch.setattr(target, terminated)
    r = CliRunner().invoke(cli, ["solar", "trim", "--altitude", "500:1500:3", "--out", str(tmp_path)])
    assert r.exit_code == 143, r.output
    assert r.stderr.startswith("Interrupted (SIGTERM): 1 of 3 altitudes done; the finished altitudes are kept in")
    assert len(list((tmp_path / ".tasks").glob("*.pkl"))) == 1 and not (tmp_path / "trim.json").exists()
