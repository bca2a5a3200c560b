"""``minimax``: a derivative-free polish of max Re s that converges onto coalescing roots.

Where the least-damped modes of an optimum coalesce (a double or triple root,
docs/model.md section 6), max Re s is not Lipschitz: near a root of
multiplicity k it changes like the k-th root of the distance, and the
eigenvalue gradients that steepest descent and the epigraph form use
(:mod:`ggopt.optimizers.sensitivity`) grow without bound (y_i v_i -> 0). A
gradient method then stops short of the optimum at a point that depends on
the last bits of rounding (which differ between OpenBLAS kernels). Function
values stay well conditioned there, so this polish uses them only: Nelder-Mead
simplex searches (NLopt LN_NELDERMEAD) on the continuous form of the
objective -- max Re s over *all* selected modes, so every near-active mode
counts -- each restarted from the best point so far with a fresh simplex of
a smaller size, until a restart no longer improves. User constraints enter as
an exact penalty ``rho * sum(max(g, 0))``; the run keeps the best *feasible*
point (feasible first), so the penalty only steers.
"""

from __future__ import annotations

import nlopt
import numpy as np

from .base import Algorithm, Capabilities, LocalStop, Run, Stop, register, row_merit as _key

__all__ = ["MinimaxPolish"]


@register
class MinimaxPolish(Algorithm):
    """Derivative-free polish onto coalescing roots: restarted Nelder-Mead on max Re s of all modes.

    Each restart runs NLopt LN_NELDERMEAD in scaled coordinates from the best
    point so far, with an initial simplex of size ``step`` (scaled units,
    0.02) shrunk by ``shrink`` (0.25) after each restart that does not
    improve the objective by more than ``ftol_rel`` (1e-9, relative); it stops
    after ``restarts`` (8) restarts or when the step falls below ``min_step``
    (1e-7), or, with ``patience`` = k (default None: off), as converged once k
    restarts in a row have improved it by no more than ``ftol_rel`` (each of
    them from a simplex ``shrink`` times smaller than the one before; the
    global search's tasks use k = 2: docs/optimize-global.md). Constraints: exact penalty of weight ``rho`` (10, in units of
    the objective's continuous form per unit of constraint form). An
    iteration is one objective call.
    """

    name = "minimax"
    capabilities = Capabilities(bounds=True, constraints=True, gradient=False, scope="local", stochastic=False)
    defaults = {"step": 0.02, "shrink": 0.25, "restarts": 8, "min_step": 1e-7, "ftol_rel": 1e-9, "rho": 10.0,
                "xtol_rel": 1e-10, "patience": None}
    default_budget = (3000, None)

    def solve(self, run: Run, u0, b0, phase: str | None = None):
        """Polish from ``u0`` (evaluated as ``b0``); returns (status, message).

        Parameters
        ----------
        run : Run
            The run (evaluations counted there, in scaled coordinates [0, 1]^n).
        u0 : ndarray, shape (n,)
            The start, scaled coordinates.
        b0 : Evaluated
            Its evaluation (one row).
        phase : str, optional
            History label of the evaluations.
        """
        phase = phase or self.name
        o = self.options
        best_u, best = np.clip(np.asarray(u0, dtype=float), 0.0, 1.0), b0
        step = float(o["step"])
        patience = None if o["patience"] is None else int(o["patience"])
        done = idle = 0  # restarts run; consecutive ones that did not improve by more than ftol_rel
        for _ in range(int(o["restarts"])):
            if step < float(o["min_step"]):
                break
            u, b = self._simplex(run, best_u, step, phase)
            done += 1
            improved = b is not None and _key(b) < _key(best)
            gain = 0.0
            if improved:
                if _key(b)[0] == _key(best)[0]:
                    gain = abs(_key(best)[1] - _key(b)[1]) / max(1e-300, abs(_key(best)[1]))
                else:
                    gain = np.inf
                best_u, best = u, b
            if not improved or gain <= float(o["ftol_rel"]):
                step *= float(o["shrink"])
                idle += 1
            else:
                idle = 0
            if patience is not None and idle >= patience:
                return 0, (f"minimax: converged ({idle} restarts in a row improved by no more than "
                           f"ftol_rel {float(o['ftol_rel']):g}; {done} Nelder-Mead restarts)")
        return 0, f"minimax: {done} Nelder-Mead restarts, last simplex size {step:.3g}"

    def _simplex(self, run: Run, u0, step, phase):
        """One Nelder-Mead search; returns (u, batch row) of its best point, or (u0, None)."""
        problem = run.problem
        n, m = problem.n, problem.n_constraints
        rho = float(self.options["rho"])
        pending: list = []
        found = [None, None]

        def f(u, grad):
            if pending:
                raise nlopt.ForcedStop()
            try:
                uc = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
                b = run.evaluate(uc[None, :], phase=phase)
                if found[1] is None or _key(b) < _key(found[1]):
                    found[0], found[1] = uc.copy(), b
                run.iteration(None)
                if run.max_iter_reached():
                    raise Stop(2, f"max_iter {run.max_iter} reached")
            except (Stop, LocalStop, KeyboardInterrupt) as exc:
                pending.append(exc)
                raise nlopt.ForcedStop() from None
            value = float(b.surrogate[0])
            if m:
                value += rho * float(np.sum(np.maximum(b.g[0], 0.0)))
            return value

        opt = nlopt.opt(nlopt.LN_NELDERMEAD, n)
        opt.set_lower_bounds(np.zeros(n))
        opt.set_upper_bounds(np.ones(n))
        opt.set_initial_step(np.full(n, step))
        opt.set_xtol_rel(float(self.options["xtol_rel"]))
        opt.set_ftol_abs(0.0)
        opt.set_ftol_rel(1e-13)
        opt.set_min_objective(f)
        left = run.remaining()
        if np.isfinite(left):
            opt.set_maxeval(max(1, int(left)))
        try:
            opt.optimize(u0.copy())
        except (nlopt.RoundoffLimited, nlopt.ForcedStop):
            pass
        except (nlopt.exception, ValueError, RuntimeError, SystemError):
            pass
        if pending:
            raise pending[0]
        if found[1] is None:
            return u0, None
        return found[0], found[1]
