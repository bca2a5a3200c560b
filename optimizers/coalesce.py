"""A polish that solves for the coalesced root itself, exact where max Re s is not Lipschitz.

At an optimum of max Re s the least-damped modes coalesce (docs/model.md
section 6): lateral case, start A, three complex pairs near -0.5026 +
0.94i meet in a triple root (docs/optimize-global.md). There each
eigenvalue is a non-Lipschitz function of the design, but the symmetric
functions of a *cluster* of eigenvalues separated from the others are smooth
(analytic): so is the cluster's mean c, and so are the power sums

    P_k = sum_i (s_i - c)^k,   k = 2 .. m,

of its m roots centred on the mean; all of them vanish exactly when the m
roots coincide (Newton's identities). This polish therefore takes, at the
incumbent, the m least-damped roots of the upper half-plane nearest to the
least-damped one (m = 2, 3, ... while the 2(m - 1) real equations do not
outnumber the free keys) and solves, by SLSQP (scipy) in scaled
coordinates,

    minimize  max(Re c, max Re s over the other roots)
    subject to Re P_k = Im P_k = 0 (scaled by |c|^k), k = 2..m, the user's g <= 0,

with central-difference gradients (one batch of 2n + 1 designs per
gradient, phase ``coalesce``), which are accurate because every function is
smooth. With as many equations as free keys (lateral: m = 3, four keys) the
coalesced point is isolated and the solve is a Newton iteration onto it. Each
cluster size is tried from the incumbent; every evaluation is counted and the
run keeps the best point, so a cluster that is not the optimum's costs only
its evaluations.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize as _scipy_minimize

from .base import Run, row_merit as _merit

__all__ = ["CoalescePolish"]


class CoalescePolish:
    """Solve for the coalesced root of the least-damped cluster (module docstring).

    Parameters
    ----------
    h : float
        Central-difference step, scaled units.
    max_iter : int
        SLSQP iterations per cluster size.
    stall : int or None
        With k: a cluster's solve stops once k SLSQP iterations in a row have not improved the run's
        best point by more than 1e-9 (relative): the cluster is not the optimum's, or the solve has
        reached it (the global search's tasks use 10: docs/optimize-global.md). None: every solve
        runs to SLSQP's own test or ``max_iter``.
    """

    name = "coalesce"

    def __init__(self, h: float = 1e-6, max_iter: int = 40, stall: int | None = None):
        self.h, self.max_iter = float(h), int(max_iter)
        self.stall = None if stall is None else int(stall)

    def solve(self, run: Run, u0, b0, phase: str | None = None):
        """Polish from ``u0`` (evaluated as ``b0``); the run keeps the best point. Returns (status, message).

        Parameters
        ----------
        run : Run
        u0 : ndarray (n,)
            The incumbent, scaled coordinates.
        b0 : Evaluated
            Its evaluation (one row).
        phase : str, optional
            History label.
        """
        problem = run.problem
        if problem.points > 1 or not problem.eigen_objective or problem.n < 2:
            return 0, "coalesce: not applicable"
        phase = phase or self.name
        u0 = np.clip(np.asarray(u0, dtype=float), 0.0, 1.0)
        roots = _roots(problem, run.evaluate(u0[None, :], phase=phase))[0]  # b0 may lack its roots
        upper = roots[np.imag(roots) > 1e-9]
        if len(upper) < 2:
            return 0, "coalesce: no complex cluster"
        lead = upper[np.argmax(np.real(upper))]
        near = upper[np.argsort(np.abs(upper - lead), kind="stable")]
        for m in range(2, len(near) + 1):
            if 2 * (m - 1) > problem.n:
                break
            self._solve_cluster(run, u0, near[:m], phase)
        return 0, "coalesce: clusters solved"

    def _solve_cluster(self, run: Run, u0, cluster, phase):
        problem = run.problem
        funcs = _Funcs(run, cluster, phase, self.h)
        m_user = problem.n_constraints
        cons = [{"type": "eq", "fun": lambda u: funcs.at(u)[1], "jac": lambda u: funcs.jac(u)[1]}]
        if m_user:
            cons.append({"type": "ineq", "fun": lambda u: -funcs.at(u)[2], "jac": lambda u: -funcs.jac(u)[2]})
        try:
            _scipy_minimize(lambda u: funcs.at(u)[0], u0, jac=lambda u: funcs.jac(u)[0], method="SLSQP",
                            bounds=[(0.0, 1.0)] * problem.n, constraints=cons,
                            options={"maxiter": self.max_iter, "ftol": 1e-14},
                            callback=None if self.stall is None else _StallTest(run, self.stall))
        except (ValueError, np.linalg.LinAlgError, FloatingPointError, _Stalled):
            pass


class _Stalled(Exception):
    """A cluster's solve stopped by :class:`_StallTest`."""


class _StallTest:
    """SLSQP's callback: raise _Stalled once ``k`` iterations in a row have not improved the run's best
    point by more than 1e-9 (relative; feasible first)."""

    def __init__(self, run: Run, k: int):
        self.run, self.k, self.idle = run, int(k), 0
        self.best = _merit(run.best)

    def __call__(self, *args) -> None:
        now = _merit(self.run.best)
        if now[0] < self.best[0] or (now[0] == self.best[0]
                                     and self.best[1] - now[1] > 1e-9 * max(1e-300, abs(self.best[1]))):
            self.best, self.idle = now, 0
            return
        self.idle += 1
        if self.idle >= self.k:
            raise _Stalled()


def _roots(problem, b) -> np.ndarray:
    grp, sym = problem.objective.modes or (None, None)
    return np.asarray(b.evaluation.eigenvalues(group=grp, symmetry=sym))


class _Funcs:
    """The objective, the coalescence equations and the user's constraints at a point, and their gradients."""

    def __init__(self, run: Run, cluster, phase, h):
        self.run, self.phase, self.h = run, phase, h
        self.m = len(cluster)
        self.centre = complex(np.mean(cluster))
        self.scale = max(abs(self.centre), 1e-12)
        self._cache: dict = {}
        self._jac: dict = {}  # point -> (its stencil, the stencil's batch, the gradients)

    def _values(self, U: np.ndarray, b=None):
        """(objective, equations, g) for each row of U, from one counted batch (``b``: already evaluated)."""
        run = self.run
        U = np.clip(U, 0.0, 1.0)
        if b is None:
            b = run.evaluate(U, phase=self.phase)
        R = _roots(run.problem, b)
        out = []
        for i in range(len(U)):
            r = R[i]
            up = r[np.imag(r) > 1e-9]
            idx = np.argsort(np.abs(up - self.centre), kind="stable")
            cl, rest = up[idx[: self.m]], np.concatenate([up[idx[self.m:]], r[np.abs(np.imag(r)) <= 1e-9]])
            c = np.mean(cl)
            mu = (cl - c) / self.scale
            P = np.array([np.sum(mu ** k) for k in range(2, self.m + 1)])
            obj = max(float(np.real(c)), float(np.max(np.real(rest))) if len(rest) else -np.inf)
            out.append((obj, np.concatenate([np.real(P), np.imag(P)]), np.asarray(b.g[i], dtype=float)))
        return out

    def at(self, u):
        key = np.asarray(u, dtype=float).tobytes()
        if key not in self._cache:
            self._cache[key] = self._values(np.asarray(u, dtype=float)[None, :])[0]
        return self._cache[key]

    def jac(self, u):
        """The gradients of (objective, equations, g) at ``u`` by central differences. SLSQP asks for them
        once for the objective and once per kind of constraint at the same point: the stencil is
        evaluated once, and counted each time as it was when it was evaluated each time (the same budget,
        history and run, :meth:`~ggopt.optimizers.base.Run.evaluate_again`)."""
        u = np.asarray(u, dtype=float)
        key = u.tobytes()
        hit = self._jac.get(key)
        if hit is not None:
            U, b, out = hit
            self.run.evaluate_again(U, b, phase=self.phase)
            return [a.copy() for a in out]
        n = len(u)
        U = np.repeat(u[None, :], 2 * n, axis=0)
        for j in range(n):
            U[2 * j, j] += self.h
            U[2 * j + 1, j] -= self.h
        U = np.clip(U, 0.0, 1.0)
        b = self.run.evaluate(U, phase=self.phase)
        vals = self._values(U, b)
        out = []
        for part in range(3):
            cols = []
            for j in range(n):
                d = U[2 * j, j] - U[2 * j + 1, j]
                cols.append((np.asarray(vals[2 * j][part]) - np.asarray(vals[2 * j + 1][part])) / max(d, 1e-300))
            out.append(np.array(cols).T)
        self._jac = {key: (U, b, out)}  # SLSQP asks at one point at a time
        return [a.copy() for a in out]
