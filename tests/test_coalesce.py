"""The coalescence polish (ggopt.optimizers.coalesce): a Jacobian SLSQP asks for twice at one point is
evaluated once and counted as often as it is asked for, so the polish is the one that evaluated it each
time (invariant: the same budget, history and best point, to the last bit)."""

from __future__ import annotations

import numpy as np

from ggopt.optimizers import base
from ggopt.optimizers.base import Run, Stop
from ggopt.optimizers.coalesce import CoalescePolish
from ggopt.optimizers.pareto import STABLE, _bound, _problem, _spec

# the three-axis front's design at the level forced_pitch <= 2.4981 (benchmarks/data/pareto_reference_three-axis.json),
# polished at the tighter level 2.3453: its least-damped roots near coalescence, the level's constraint active
DESIGN = {"b_a": 3.0104513634109358, "bp_a": 1.583934753350028, "gamma1": 0.13233733096317218,
          "gamma2": 1.4181128016380486, "i_hat": 0.20992960927223284}


def _polish(problem, max_evals):
    run = Run(problem, "coalesce", max_evals=max_evals)
    u0 = problem.to_unit(np.array([DESIGN[k] for k in problem.free]))
    try:
        CoalescePolish(max_iter=6).solve(run, u0, run.evaluate(u0[None, :]))
    except Stop:  # the budget
        pass
    return run


def test_a_repeated_jacobian_is_counted_not_evaluated_again(monkeypatch):
    spec = _spec("three-axis", ("t_half", "forced_pitch"), None, None, {}, (), None, None)
    problem = _problem(spec, "t_half", [STABLE, _bound(spec, 1, 2.3453)], DESIGN)
    calls = []
    evaluate = type(problem).evaluate
    monkeypatch.setattr(type(problem), "evaluate", lambda self, x: calls.append(len(x)) or evaluate(self, x))
    for max_evals in (None, 150):  # to its end, and cut by the budget inside a polish
        once = _polish(problem, max_evals)
        n_once, calls[:] = sum(calls), []
        with monkeypatch.context() as m:  # every Jacobian evaluated again, as before the cache
            m.setattr(base.Run, "evaluate_again", lambda self, u, b, phase=None: self.evaluate(u, phase=phase))
            each = _polish(problem, max_evals)
        n_each, calls[:] = sum(calls), []
        assert once.nfev == each.nfev == n_each and n_once < n_each
        assert max_evals is None or once.nfev == max_evals
        assert len(once.history._chunks) == len(each.history._chunks)
        for (p1, i1, b1), (p2, i2, b2) in zip(once.history._chunks, each.history._chunks):
            assert (p1, i1) == (p2, i2) and np.array_equal(b1.x, b2.x)
            assert b1.surrogate.tobytes() == b2.surrogate.tobytes() and b1.g.tobytes() == b2.g.tobytes()
        assert once.best.x.tobytes() == each.best.x.tobytes()
