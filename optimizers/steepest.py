"""``steepest-descent``: the paper's method, made robust at mode crossings."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linprog, nnls

from .base import Algorithm, Capabilities, Run, register
from .sensitivity import constraint_gradients, mode_gradients

__all__ = ["SteepestDescent", "min_norm_hull"]


def min_norm_hull(G: np.ndarray) -> np.ndarray:
    """The minimum-norm element of the convex hull of the rows of ``G`` (m, n).

    Solved as a nonnegative least-squares problem with the simplex equality
    sum(lambda) = 1 appended as a heavily weighted row.
    """
    G = np.atleast_2d(G)
    if len(G) == 1:
        return G[0].copy()
    rho = 1e4 * max(1.0, float(np.abs(G).max()))
    A = np.vstack([G.T, rho * np.ones((1, len(G)))])
    b = np.concatenate([np.zeros(G.shape[1]), [rho]])
    lam, _ = nnls(A, b, maxiter=50 * len(G))
    total = lam.sum()
    lam = lam / total if total > 0 else np.full(len(G), 1.0 / len(G))
    return lam @ G


def _lp_direction(u, G, Gc, g, radius):
    """A step d minimizing the largest linearized Re s (rows of G) within a box of ``radius``,
    keeping the linearized constraints g + Gc d <= 0 and the bounds 0 <= u + d <= 1
    (sequential linear programming; it slides along an active constraint instead of
    zig-zagging off it). None when the LP has no solution."""
    n = len(u)
    c = np.zeros(n + 1)
    c[-1] = 1.0
    A = np.vstack([np.hstack([G, -np.ones((len(G), 1))]), np.hstack([Gc, np.zeros((len(Gc), 1))])])
    b = np.concatenate([np.zeros(len(G)), -g])
    bounds = [(max(-radius, -ui), min(radius, 1.0 - ui)) for ui in u] + [(None, None)]
    try:
        res = linprog(c, A_ub=A, b_ub=b, bounds=bounds, method="highs")
    except ValueError:
        return None
    if res.status != 0 or res.x[-1] >= 0:
        return None
    return res.x[:n]


@register
class SteepestDescent(Algorithm):
    """The paper's steepest descent on the damping of the least-damped mode, kink-aware.

    From the start, each iteration steps along the direction that most
    decreases max Re s (most increases the damping of the least-damped mode)
    in scaled coordinates (each free key mapped to [0, 1] over its bounds).
    The gradients are analytic eigenvalue sensitivities (left and right
    eigenvectors, :mod:`ggopt.optimizers.sensitivity`). Where several modes
    are nearly as little damped as the least-damped one (a crossing or a
    coalescence of roots), the step is along minus the minimum-norm element
    of the convex hull of their gradients, which decreases all of them; for
    robustness a few active-set widths (``active_tol``, fractions of
    abs(max Re s)) are tried at once, each with a batched line search over
    ``line_points`` step lengths halving from 4x the last accepted step. The
    best point of that one batch is the step. One iteration is one accepted
    step. Bounds are handled by clipping (the projected path). With a
    tolerance the modes are those of every point of the box
    (:func:`~ggopt.optimizers.sensitivity.mode_gradients`), so the active set
    is the near-active modes over all perturbed designs and the hull is over
    their gradients: the step decreases the worst case.

    Options: ``step`` (first step length, scaled units, 0.05), ``active_tol``
    (tuple, (0, 0.01, 0.05, 0.2)), ``line_points`` (10), ``min_step`` (1e-9),
    ``ftol`` (relative decrease that counts as progress, 1e-12).
    """

    name = "steepest-descent"
    capabilities = Capabilities(bounds=True, constraints=True, gradient=True, scope="local",
                                stochastic=False, objectives="eigen")
    defaults = {"step": 0.05, "active_tol": (0.0, 0.01, 0.05, 0.2), "line_points": 10, "min_step": 1e-9,
                "ftol": 1e-12, "coalesce": 0.3}
    default_budget = (None, 100)

    def solve(self, run: Run, u0, b0, phase: str | None = None):
        o = self.options
        problem = run.problem
        grp, sym = problem.objective.modes or (None, None)
        phase = phase or self.name
        m = problem.n_constraints
        u = np.asarray(u0, dtype=float).copy()
        cur = b0
        step = float(o["step"])
        grads = None
        k = int(o["line_points"])
        while True:
            if run.max_iter_reached():
                return 2, f"max_iter {run.max_iter} reached"
            f, viol, feasible = float(cur.surrogate[0]), float(cur.violation[0]), bool(cur.feasible[0])
            if grads is None:
                s, dS = mode_gradients(problem, u, grp, sym)
                run.njev += 1
                Gc = constraint_gradients(run, u) if m else None
                grads = (s, dS, Gc)
            s, dS, Gc = grads
            dirs, actives = self._directions(u, s, dS, Gc, cur, step, feasible)
            if not dirs:
                return 0, "converged: the active modes' gradients admit no descent direction (stationary)"
            steps = step * 2.0 ** np.arange(2, 2 - k, -1, dtype=float)
            cand = np.clip(u[None, None, :] + steps[None, :, None] * np.array(dirs)[:, None, :], 0.0, 1.0)
            cand = cand.reshape(-1, problem.n)
            b = run.evaluate(cand, phase=phase)
            i = _best_candidate(b, f, viol, feasible, float(o["ftol"]) * max(1.0, abs(f)))
            if i is not None:
                moved = float(np.linalg.norm(cand[i] - u))
                u = cand[i].copy()
                cur = b.take(slice(i, i + 1))
                step = max(min(steps[i % k], 0.5), 4 * float(o["min_step"]))
                grads = None
                run.iteration(_path_record(problem, u, cur, moved, actives[i // k]))
            else:
                if steps[-1] < float(o["min_step"]):
                    if not feasible:
                        return 0, "stopped: no step decreases the constraint violation (locally infeasible)"
                    return 0, "converged: no step along the descent directions decreases max Re s"
                step = float(steps[-1]) / 2

    def _directions(self, u, s, dS, Gc, cur, step, feasible):
        """Candidate unit descent directions (several active-set widths), and their hull sizes."""
        o = self.options
        re, G = np.real(s), np.real(dS)
        top = float(re.max())
        scale = float(np.abs(G).max()) or 1.0
        con = _constraint_sets(Gc, cur.g[0], step, feasible, scale) if Gc is not None else []
        hulls, lp_dirs = [], []
        if not feasible and con:
            hulls = [con[0]] if len(con[0]) else []
        else:
            for tol in o["active_tol"]:
                act = re >= top - float(tol) * abs(top) - 1e-14
                base = [G[act]]
                # a nearly real complex pair is close to coalescing (a double root): past it one of
                # the two real roots rises steeply. Also keep (Im s)^2 from falling: its negated
                # gradient joins the hull, scaled to the mode's own.
                near = act & (np.imag(s) > 0) & (np.imag(s) < float(o["coalesce"]) * np.abs(re))
                extra = []
                for i in np.flatnonzero(near):
                    gw = -2 * np.imag(s[i]) * np.imag(dS[i])
                    nw = float(np.linalg.norm(gw))
                    if nw > 0:
                        extra.append(gw * float(np.linalg.norm(G[i])) / nw)
                if extra:
                    base.append(np.vstack([G[act]] + extra))
                for H in base:
                    hulls.append(H)
                    for C in con:
                        if len(C):
                            hulls.append(np.vstack([H, C]))
                if Gc is not None:
                    d = _lp_direction(u, base[-1], Gc, cur.g[0], 4 * step)
                    if d is not None:
                        lp_dirs.append(d)
        return _unique_directions(u, lp_dirs, hulls)


def _best_candidate(b, f: float, viol: float, feasible: bool, tol: float) -> int | None:
    """The accepted candidate of a line-search batch: the best improving one, or None.

    From a feasible point a candidate must stay feasible and lower the
    continuous objective by more than ``tol``; from an infeasible one it must
    become feasible or lower the violation. Feasible candidates win.
    """
    if feasible:
        ok = b.feasible & (b.surrogate < f - tol)
    else:
        ok = b.feasible | (b.violation < viol * (1 - 1e-9))
    if not ok.any():
        return None
    idx = np.flatnonzero(ok)
    if b.feasible[idx].any():
        idx = idx[b.feasible[idx]]
        return int(idx[np.argmin(b.surrogate[idx])])
    return int(idx[np.argmin(b.violation[idx])])


def _path_record(problem, u, cur, moved: float, active: int) -> dict:
    """One iteration of the path (``result.path``): the free design, objective, t_half, step."""
    x = problem.from_unit(u)
    return {
        "design": dict(zip(problem.free, map(float, x))),
        "objective": float(cur.objective[0]),
        "t_half_orbits": float(cur.t_half[0]),
        **({"worst_t_half_orbits": float(cur.worst_t_half[0])} if problem.tolerance else {}),
        "max_real": float(cur.surrogate[0]),
        "violation": float(cur.violation[0]),
        "step": moved,
        "active": active,
    }


def _constraint_sets(Gc, g, step: float, feasible: bool, scale: float) -> list:
    """Constraint gradients to join the hulls, scaled to the modes' ``scale``.

    Infeasible: the violated ones (phase 1). Feasible: those one step could
    violate, the tight ones alone and all of them.
    """
    norms = np.linalg.norm(Gc, axis=1)
    if not feasible:
        con_sets = [Gc[g > 0]]
    else:
        near = g + 4 * step * norms >= 0
        con_sets = [Gc[near & (g >= -1e-6)], Gc[near]]
    con = []
    for C in con_sets:
        nC = np.linalg.norm(C, axis=1)
        con.append(C[nC > 0] * (scale / nC[nC > 0])[:, None])
    return con


def _unique_directions(u, lp_dirs, hulls):
    """Distinct unit directions: the LP ones, then each hull's min-norm element negated.

    A direction does not push against a bound the point already sits on.
    Returns the directions and, for each, its hull's size (-1 for an LP direction).
    """
    dirs, actives = [], []
    for d in lp_dirs:
        nd = float(np.linalg.norm(d))
        if nd > 1e-13 and not any(_close(d / nd, e) for e in dirs):
            dirs.append(d / nd)
            actives.append(-1)
    for H in hulls:
        d = -min_norm_hull(H)
        d[(u <= 0.0) & (d < 0)] = 0.0
        d[(u >= 1.0) & (d > 0)] = 0.0
        nd = float(np.linalg.norm(d))
        if nd > 1e-13 and not any(_close(d / nd, e) for e in dirs):
            dirs.append(d / nd)
            actives.append(len(H))
    return dirs, actives


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    """``numpy.allclose(a, b)`` (rtol 1e-5, atol 1e-8) of two finite vectors by its own formula,
    |a - b| <= atol + rtol |b|, without its wrappers (a line search compares every pair of directions);
    a non-finite entry goes to numpy's."""
    diff = np.abs(a - b)
    if not math.isfinite(np.add.reduce(diff)):
        return bool(np.allclose(a, b))
    return bool((diff <= 1e-8 + 1e-5 * np.abs(b)).all())
