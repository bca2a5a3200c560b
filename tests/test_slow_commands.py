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
    import ggopt.cli.progress as progress

    calls: list = []
    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", _fake_ceiling(calls))
    r = CliRunner().invoke(cli, ARGS)
    assert r.exit_code == 0 and r.stderr == ""

    tty = _Terminal()
    real_init = progress.Ticker.__init__
    monkeypatch.setattr(progress.Ticker, "__init__",
                        lambda self, label, interval=0.2, stream=None: real_init(self, label, interval, tty))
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
