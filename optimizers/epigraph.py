"""``epigraph``: minimize t subject to Re s_i <= t for every mode (SLSQP in a trust region)."""

from __future__ import annotations

import nlopt
import numpy as np

from .base import Algorithm, Capabilities, Run, Stop, register, row_merit as _key
from .nlopt_methods import nlopt_guard
from .sensitivity import constraint_gradients, mode_gradients, mode_values

__all__ = ["Epigraph"]


@register
class Epigraph(Algorithm):
    """The epigraph form, one constraint per mode, solved by SLSQP in a moving trust region.

    Variables are the scaled coordinates u and t: minimize t subject to
    Re s_i(u) <= t for every mode i, and the user's constraints. Where modes
    cross, max Re s is kinked but each Re s_i is smooth, so SLSQP (NLopt
    LD_SLSQP) can converge onto the crossing. The mode constraints have
    analytic gradients (eigenvalue sensitivities from left and right
    eigenvectors); the user's constraints use central finite differences
    (one batch of 2n evaluations, phase ``gradient``). Each SLSQP solve is
    confined to a box of half-width ``radius`` (scaled units, 0.1) around
    the current centre, which then moves to the best point found, until a
    solve no longer improves it: this keeps the method in the start's basin.
    An iteration is one objective call. With a tolerance there is one
    constraint per mode per point of the box (the modes of
    :func:`~ggopt.optimizers.sensitivity.mode_gradients`), so t bounds the
    worst case. Options: ``radius`` (0.1; None for
    the whole box), ``xtol_rel`` (1e-10), ``ftol_abs`` (1e-14), ``max_moves`` (200).
    """

    name = "epigraph"
    capabilities = Capabilities(bounds=True, constraints=True, gradient=True, scope="local",
                                stochastic=False, objectives="eigen")
    defaults = {"radius": 0.1, "xtol_rel": 1e-10, "ftol_abs": 1e-14, "max_moves": 200}
    default_budget = (10000, None)
    #: Called with the new centre (scaled coordinates) after each move of the trust region; it may
    #: raise to end the polish there (the global search's restarts hand over: global_tasks._handover).
    after_move = None

    def solve(self, run: Run, u0, b0, phase: str | None = None):
        phase = phase or self.name
        u, best = np.asarray(u0, dtype=float).copy(), b0
        status, message = 0, "epigraph: converged"
        for _ in range(int(self.options["max_moves"])):
            status, message, b = self._solve_box(run, u, best, phase)
            if b is None or _key(b) >= _key(best):
                break
            improved = _key(best)[0] != _key(b)[0] or abs(_key(b)[1] - _key(best)[1]) > 1e-13 * max(1.0, abs(_key(best)[1]))
            best, u = b, run.problem.to_unit(b.x[0])
            if self.after_move is not None:
                self.after_move(u)
            if not improved:
                break
        return status, message

    def _solve_box(self, run: Run, u0, b0, phase):
        """One SLSQP solve in the trust region around u0; returns (status, message, best batch row)."""
        problem = run.problem
        m = problem.n_constraints
        grp, sym = problem.objective.modes or (None, None)
        n_modes = len(mode_values(problem, u0, grp, sym))
        pending: list = []
        found = [None]
        fobj, modes, user = _box_callbacks(run, phase, (grp, sym), n_modes, pending, found)
        f0 = float(b0.surrogate[0])
        opt = self._box(run, u0, f0)
        opt.set_min_objective(fobj)
        opt.add_inequality_mconstraint(modes, np.full(n_modes, 1e-12))
        if m:
            opt.add_inequality_mconstraint(user, np.full(m, 1e-12))
        failure = None
        try:
            opt.optimize(np.concatenate([np.clip(u0, 0.0, 1.0), [f0]]))
        except nlopt.RoundoffLimited:
            failure = "roundoff limited"
        except nlopt.ForcedStop:
            failure = "forced stop"
        except (nlopt.exception, ValueError, RuntimeError, SystemError) as exc:
            failure = f"failure ({type(exc).__name__})"
        if pending:
            raise pending[0]
        if failure == "roundoff limited" or failure is None:
            return 0, "epigraph SLSQP: converged (no trust-region move improves)", found[0]
        return 6, f"epigraph SLSQP: {failure}; best point seen", found[0]

    def _box(self, run: Run, u0, f0: float):
        """LD_SLSQP over (u, t): u in the trust region around u0 (within the unit box), t near f0."""
        n = run.problem.n
        opt = nlopt.opt(nlopt.LD_SLSQP, n + 1)
        radius = self.options["radius"]
        lo, hi = np.zeros(n), np.ones(n)
        if radius:
            lo, hi = np.maximum(0.0, u0 - float(radius)), np.minimum(1.0, u0 + float(radius))
        opt.set_lower_bounds(np.concatenate([lo, [f0 - 10.0]]))
        opt.set_upper_bounds(np.concatenate([hi, [f0 + 10.0]]))
        opt.set_xtol_rel(float(self.options["xtol_rel"]))
        opt.set_ftol_abs(float(self.options["ftol_abs"]))
        left = run.remaining()
        if np.isfinite(left):
            opt.set_maxeval(max(1, int(left)))
        return opt


def _box_callbacks(run: Run, phase, selector, n_modes: int, pending: list, found: list):
    """The epigraph's callbacks: minimize t subject to Re s_i - t <= 0 per mode and the user's g <= 0.

    One evaluation (and its mode and constraint gradients) per point is
    shared by the three; the best batch row seen is kept in ``found[0]``; a
    budget stop is kept in ``pending`` and NLopt stopped with ForcedStop.
    """
    problem = run.problem
    n, m = problem.n, problem.n_constraints
    grp, sym = selector
    cache: dict = {}

    def at(u, grad: bool):
        """[batch row, Re s_i (largest first), their gradients, the user's constraint gradients] at u: the
        gradients only once asked for (SLSQP's line-search points need values alone, :func:`mode_values`,
        the same numbers as :func:`mode_gradients`'), each computed once per point."""
        key = u.tobytes()
        hit = cache.get(key)
        if hit is None:
            b = run.evaluate(u[None, :], phase=phase)
            if found[0] is None or _key(b) < _key(found[0]):
                found[0] = b
            cache.clear()
            hit = cache[key] = [b, None, None, None]
        if grad and hit[2] is None:
            s, dS = mode_gradients(problem, u, grp, sym)
            run.njev += 1
            re, G = np.real(s), np.real(dS)
            order = np.argsort(-re)[:n_modes]
            hit[1], hit[2] = re[order], G[order]
            if m:
                hit[3] = constraint_gradients(run, u)
        elif hit[1] is None:
            re = np.real(mode_values(problem, u, grp, sym, b=hit[0]))
            hit[1] = re[np.argsort(-re)[:n_modes]]
        return hit

    def fobj(z, grad):
        if grad.size:
            grad[:] = 0.0
            grad[-1] = 1.0
        run.iteration(None)
        if run.max_iter_reached():
            raise Stop(2, f"max_iter {run.max_iter} reached")
        return float(z[-1])

    def modes(result, z, grad):
        _, re, G, _ = at(np.clip(z[:n], 0.0, 1.0), grad.size > 0)
        k = len(re)
        result[:k] = re - z[-1]
        result[k:] = -1.0  # fewer modes than at the centre: inactive padding
        if grad.size:
            grad[:] = 0.0
            grad[:k, :n] = G
            grad[:k, -1] = -1.0

    def user(result, z, grad):
        b, _, _, Gc = at(np.clip(z[:n], 0.0, 1.0), grad.size > 0)
        result[:] = b.g[0]
        if grad.size:
            grad[:] = 0.0
            grad[:, :n] = Gc

    return nlopt_guard(fobj, pending), nlopt_guard(modes, pending), nlopt_guard(user, pending)
