"""The Floquet search's budget per design (docs/simulate.md, "Budget") and a signal inside an evaluation.

Sources: invariants. The budget stops the search and never changes a number it lets through (a design
solved within the budget has bit-identical multipliers to one solved without a budget); a design past it is
"untrusted", its figures NaN (no value, not a verdict) and its continuous forms the infeasible penalty; an
optimizer counts such evaluations and reports them. A SIGTERM during a long evaluation ends the run there
with the best point of the evaluations before it.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from ggopt.core.analysis import floquet as fq
from ggopt.core.analysis.floquet import FloquetError, floquet
from ggopt.core.analysis.simulate import RigidBodyEquations, rigid_params

from .conftest import COMPILED


def _pitch(sigma=(0.9, 1.0)):
    return RigidBodyEquations("pitch"), rigid_params(1 + np.asarray(sigma), 1.0, 1.0)


def test_budget_does_not_move_a_solved_design():
    """Invariant: with the default budget and with none, a design solved within it has the same multipliers."""
    eq, p = _pitch((1.0,))
    a = floquet(eq, p, 0.1)
    b = floquet(eq, p, 0.1, max_orbits=None, max_nfev=None)
    assert a.periodic.converged.all() and not a.periodic.untrusted.any()
    np.testing.assert_array_equal(a.multipliers, b.multipliers)
    assert (a.periodic.orbits > 0).all() and (a.periodic.orbits <= fq.MAX_ORBITS).all()


def test_a_design_past_the_budget_is_untrusted_not_a_verdict():
    """max_orbits = 1: the first shot is the budget, so no design converges; each is "untrusted" (no
    multipliers, not "none" = no periodic solution), and strict mode names the budget."""
    eq, p = _pitch()
    fl = floquet(eq, p, 0.1, max_orbits=1)
    assert list(fl.stability) == ["untrusted", "untrusted"]
    assert fl.periodic.untrusted.all() and not fl.periodic.converged.any()
    assert np.isnan(fl.t_half).all() and (fl.periodic.orbits == 1).all()
    np.testing.assert_array_equal(fl.periodic.failed_at_e, [0.1, 0.1])
    with pytest.raises(FloquetError, match=r"not found within the budget .*untrusted, not a verdict"):
        floquet(eq, p, 0.1, max_orbits=1, strict=True)


@COMPILED
def test_the_budget_is_per_design():
    """Invariant: a batch's budget is each design's own (the compiled path integrates design by design):
    with 1 orbit, the design at e = 0.05 is untrusted (its first shot is the budget), while the design beside
    it at e = 0 (rest: one final orbit) is solved as alone, bit for bit."""
    from ggopt.configs.spacecraft import load_spacecraft
    from ggopt.core.spacecraft.multibody import nonlinear_equations

    sc = load_spacecraft("rigid-body")
    eq = nonlinear_equations(sc)
    one = {k: np.array([v]) for k, v in sc.defaults.items()}
    two = {k: np.array([v, v]) for k, v in sc.defaults.items()}
    both = floquet(eq, two, np.array([0.05, 0.0]), max_orbits=1)
    alone = floquet(eq, one, 0.0, max_orbits=1)
    assert list(both.stability[:1]) == ["untrusted"] and both.periodic.converged[1]
    assert both.periodic.orbits.tolist() == [1, 1] and alone.periodic.orbits.tolist() == [1]
    np.testing.assert_array_equal(both.multipliers[1], alone.multipliers[0])


@COMPILED
def test_untrusted_objectives_are_nan_and_their_forms_infeasible(monkeypatch):
    """t_half_elliptic and pitch_amplitude give NaN where the search ran out of its budget (MAX_ORBITS
    patched to 1: every design), and their continuous forms the penalties of "no periodic motion"
    (rate 1.0, pitch NO_PERIODIC_DEG), so an optimizer counts them infeasible."""
    from ggopt.core import get_objective
    from ggopt.core.objectives.elliptic import NO_PERIODIC_DEG

    from .paper import evaluate
    from .conftest import design

    monkeypatch.setattr(fq, "MAX_ORBITS", 1)
    ev = evaluate("longitudinal", design("etkin-longitudinal", b_a=5.0, gamma1=0.4))
    th = get_objective("t_half_elliptic@0.05", "longitudinal")
    pa = get_objective("pitch_amplitude@0.05", "longitudinal")
    assert np.isnan(th(ev)).all() and np.isnan(pa(ev)).all()
    assert (th.surrogate(ev) == 1.0).all()
    assert (pa.constraint(ev, "<=", 5.0) == NO_PERIODIC_DEG - 5.0).all()


def test_sigterm_inside_an_evaluation_stops_there_with_the_best_so_far():
    """A SIGTERM while a batch is evaluated ends that evaluation at once (it would otherwise run to its end):
    the run returns status 4 with the best point of the earlier evaluations, the batch not counted."""
    from ggopt.optimizers import Problem, minimize

    pr = Problem("lateral", start="A")
    evaluate = pr.evaluate
    calls = {"n": 0, "finished_after_signal": False}

    def slow(x):
        calls["n"] += 1
        if calls["n"] == 4:
            os.kill(os.getpid(), signal.SIGTERM)
            for _ in range(200):  # a long evaluation: the signal must end it here
                os.sched_yield()
            calls["finished_after_signal"] = True
        return evaluate(x)

    pr.evaluate = slow
    r = minimize(pr, "steepest-descent", max_iter=50)
    assert r.status == 4 and "SIGTERM" in r.message
    assert not calls["finished_after_signal"]
    assert r.evaluations == sum(1 for _ in r.log.rows()) and calls["n"] == 4


def test_progress_counts_the_orbits_integrated():
    """Invariant: the progress callback sees the running total of orbits integrated, ending at the sum of
    the per-design counts the solution reports."""
    eq, p = _pitch()
    seen: list[int] = []
    fl = floquet(eq, p, 0.1, progress=seen.append)
    assert seen and seen == sorted(seen) and seen[-1] == int(fl.periodic.orbits.sum())


def test_modes_e_shows_the_orbits_on_a_terminal(monkeypatch):
    """``ggopt modes -e`` on a TTY: the Floquet stage with the orbits integrated so far (stderr), erased
    before the result; the result is the same as in a pipe."""
    import io

    from click.testing import CliRunner

    import ggopt.cli.progress as progress
    from ggopt.cli.main import cli

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    args = ["modes", "longitudinal", "--set", "b_a=5", "--set", "gamma1=0.4", "-e", "0.05"]
    plain = CliRunner().invoke(cli, args)
    tty = Terminal()
    real_init = progress.Ticker.__init__
    monkeypatch.setattr(progress.Ticker, "__init__",
                        lambda self, label, interval=0.2, stream=None: real_init(self, label, 0.0, tty))
    shown = CliRunner().invoke(cli, args)
    assert plain.exit_code == shown.exit_code == 0 and shown.stdout == plain.stdout
    assert "orbits integrated" in tty.getvalue() and tty.getvalue().endswith("\r")
