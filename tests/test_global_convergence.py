"""The global search's own convergence tests (docs/optimize-global.md, "Convergence").

Invariants, not values: a polish or restart that stops on its own test has
evaluated exactly the designs the same method evaluates without the test, up to
the stop (the test only ends it earlier), and it ends before its budget with
status 0 and a message naming the test. Cheap cases: the lateral problem started
at its shallow optimum (tests/test_global_invariance.py), where every polish
stays in its basin.
"""

from __future__ import annotations

import numpy as np

from ggopt.optimizers import Problem, minimize
from ggopt.optimizers.global_ import GlobalStrategy
from ggopt.optimizers.global_tasks import LocalTask, run_task

from .test_global_invariance import SHALLOW


def _shallow():
    return Problem("lateral", start="A", design=list(SHALLOW.items()))


def _designs(history) -> list:
    return [tuple(row[3:3 + len(history.keys)]) for row in history.rows()]


def test_minimax_patience_stops_on_its_own_test_inside_the_full_polish():
    p = _shallow()
    full = minimize(p, "minimax", max_evals=6000)
    stop = minimize(p, "minimax", max_evals=6000, options={"patience": 2})
    assert "converged (2 restarts in a row improved by no more than ftol_rel 1e-09" in stop.message, stop.message
    assert stop.success and stop.nfev < full.nfev < 6000
    # the same Nelder-Mead searches in the same order, cut where the test passed: a prefix of the full polish
    a, b = _designs(stop.log), _designs(full.log)
    assert a == b[: len(a)]
    # what the skipped restarts (from simplexes 16x and more smaller) found on this case: below 1e-9 relative,
    # the test's own tolerance, so the result is the full polish's to that tolerance
    assert stop.fun >= full.fun and stop.fun - full.fun <= 1e-9 * abs(full.fun)


def test_a_restart_in_an_earlier_restarts_basin_hands_over_before_its_budget():
    p = _shallow()
    u = p.to_unit(p.x0)
    options = dict(GlobalStrategy.defaults)
    # the earlier restart's start: the shallow optimum itself; this restart starts 0.01 away (scaled units)
    start = np.clip(u + 0.01 / np.sqrt(p.n), 0.0, 1.0)
    budget = 1200  # (NLopt's SLSQP takes its budget as maxeval, and its path depends on it: the same for both)
    handed = run_task(LocalTask(p, start, budget, 0, "restart", 1, options, others=(tuple(u),)))
    assert handed.status == 0, handed.message
    assert "converged into the basin of restart-1 (after a move of the epigraph's trust region" in handed.message, \
        handed.message
    assert handed.nfev < budget
    assert np.linalg.norm(p.to_unit(handed.best.x[0]) - u) < options["basin"]
    # without the hand-over point the same restart runs on to its budget: the same evaluations first
    on = run_task(LocalTask(p, start, budget, 0, "restart", 1, options))
    assert on.status == 1 and on.nfev == budget
    pa = [(ph, len(b)) for ph, _, b in handed.chunks]
    pb = [(ph, len(b)) for ph, _, b in on.chunks]
    assert pa == pb[: len(pa)]
    for (_, _, x), (_, _, y) in zip(handed.chunks, on.chunks):
        assert np.array_equal(x.x, y.x)



def test_a_coalescence_solve_that_stalls_stops_inside_the_full_solve():
    from ggopt.optimizers.base import Run
    from ggopt.optimizers.coalesce import CoalescePolish

    class Labelled(CoalescePolish):  # each cluster's evaluations under a phase of their own
        def _solve_cluster(self, run, u0, cluster, phase):
            return super()._solve_cluster(run, u0, cluster, f"m={len(cluster)}")

    p = _shallow()
    u = p.to_unit(p.x0)

    def polish(stall):
        run = Run(p, "global", max_evals=5000)
        b = run.evaluate(u[None, :], phase="start")
        Labelled(stall=stall).solve(run, u, b)
        return run, {ph: [tuple(r[3:3 + len(run.history.keys)]) for r in run.history.rows() if r[1] == ph]
                     for ph in ("m=2", "m=3")}

    (full, f), (stop, s) = polish(None), polish(10)
    # at the shallow optimum neither cluster (m = 2, 3) improves it; without the test the pair's solve (m = 2)
    # runs to its 40-iteration limit, with it it stops after 10 iterations; the triple's (m = 3) ends on
    # SLSQP's own test within 10 either way: each solve's first designs, fewer in all
    assert stop.nfev < full.nfev < 5000
    assert 0 < len(s["m=2"]) < len(f["m=2"]) and len(s["m=3"]) <= len(f["m=3"])
    for ph in ("m=2", "m=3"):
        assert s[ph] == f[ph][: len(s[ph])], ph
    assert float(stop.best.surrogate[0]) == float(full.best.surrogate[0])
