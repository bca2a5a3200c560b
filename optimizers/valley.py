"""A walk along the valley of coalesced roots, out of a shallow local optimum.

At an optimum of max Re s the least-damped modes coalesce (docs/model.md
section 6), and neighbouring optima are joined by a narrow curved valley on
which the coalescence persists: lateral case, start A, the basin at 0.2212
orbits is joined to the one at 0.2195 by a valley whose pass is only 0.16 %
above the first (docs/optimize-global.md). Across the valley max Re s rises
like a root of the distance, so every local method (steepest descent,
epigraph SLSQP, Nelder-Mead, pattern search) stalls on its floor, at a point
that depends on rounding. This walk follows the valley instead, as a profile:

1. The valley's direction at the incumbent is the direction of least rise:
   one batch of ``n_dirs`` points on a sphere of radius ``step`` (scaled
   units) around it; the best point and the best one at least 90 degrees
   from it give the two directions to walk.
2. Along a direction v, point k of the profile minimizes max Re s over the
   affine slice {u_best + k step v + W y} (W an orthonormal basis of the
   complement of v) by Nelder-Mead in y, warm-started from point k - 1; v
   is then updated to the secant through the last two profile minima, so
   the walk bends with the valley.
3. The walk stops at ``max_steps`` points, at the box's edge, when the
   profile rises ``rise`` (2 %) above the incumbent, or when it falls below
   it: that point is returned for a full polish. A walk that finds nothing
   is repeated with half the step, then a quarter (``halvings``, 2: a
   valley that bends sharply needs shorter steps).

Every evaluation is counted by the run (phase ``valley``); the random
directions come from ``run.rng`` (seeded).
"""

from __future__ import annotations

import nlopt
import numpy as np

from .base import LocalStop, Run, Stop, row_merit as _merit

__all__ = ["valley_walk"]


def _penalized(b, rho: float) -> np.ndarray:
    v = np.asarray(b.surrogate, dtype=float).copy()
    if b.g.shape[1]:
        v = v + rho * np.sum(np.maximum(b.g, 0.0), axis=1)
    return v


def _complement(v: np.ndarray) -> np.ndarray:
    """An orthonormal basis (n, n-1) of the complement of unit vector v."""
    q, _ = np.linalg.qr(np.column_stack([v, np.eye(len(v))]))
    return q[:, 1:len(v)]


def _slice_min(run: Run, centre, v, y0, size, phase, rho, max_evals):
    """Minimize the penalized form over {centre + W y}; returns (y, value, best row)."""
    n = len(centre)
    W = _complement(v)
    pending: list = []
    found = [None, None, np.inf]

    def f(y, grad):
        if pending:
            raise nlopt.ForcedStop()
        try:
            u = np.clip(centre + W @ y, 0.0, 1.0)
            b = run.evaluate(u[None, :], phase=phase)
        except (Stop, LocalStop, KeyboardInterrupt) as exc:
            pending.append(exc)
            raise nlopt.ForcedStop() from None
        val = float(_penalized(b, rho)[0])
        if val < found[2]:
            found[0], found[1], found[2] = np.asarray(y, dtype=float).copy(), b, val
        return val

    opt = nlopt.opt(nlopt.LN_NELDERMEAD, n - 1)
    opt.set_initial_step(np.full(n - 1, size))
    opt.set_xtol_abs(1e-9)
    opt.set_ftol_rel(1e-12)
    opt.set_maxeval(int(max_evals))
    opt.set_min_objective(f)
    try:
        opt.optimize(np.asarray(y0, dtype=float))
    except (nlopt.RoundoffLimited, nlopt.ForcedStop, nlopt.exception, ValueError, RuntimeError):
        pass
    if pending:
        raise pending[0]
    return found[0], found[2], found[1]


def valley_walk(run: Run, u_best: np.ndarray, b_best, *, step: float = 0.02, max_steps: int = 6,
                n_dirs: int = 1000, rise: float = 0.02, rho: float = 10.0, slice_evals: int = 250,
                phase: str = "valley", halvings: int = 2):
    """Walk the valley of coalesced roots from ``u_best``; return points better than it.

    Parameters
    ----------
    run : Run
        The run (every evaluation counted, phase ``phase``).
    u_best : ndarray, shape (n,)
        The polished incumbent, scaled coordinates [0, 1]^n.
    b_best : Evaluated
        Its evaluation (one row).
    step : float
        Profile step and sphere radius, scaled units.
    max_steps : int
        Profile points per direction.
    n_dirs : int
        Points of the direction-finding sphere (one batch).
    rise : float
        Stop a direction when the profile is this fraction above the incumbent's objective form.
    rho : float
        Exact-penalty weight of the user's constraints (continuous forms).
    slice_evals : int
        Nelder-Mead evaluations per profile point.
    phase : str
        History label.
    halvings : int
        A walk that finds nothing is repeated with half the step, at most this many times.

    Returns
    -------
    list of ndarray
        Scaled points where the profile fell below the incumbent (to be polished), best first.
    """
    n = len(u_best)
    if n < 2:
        return []
    f_best = float(_penalized(b_best, rho)[0])
    for size in step / 2.0 ** np.arange(int(halvings) + 1):
        better = _walk(run, u_best, b_best, f_best, size, max_steps, n_dirs, rise, rho, slice_evals, phase)
        if better:
            return better
    return []


def _walk(run, u_best, b_best, f_best, step, max_steps, n_dirs, rise, rho, slice_evals, phase):
    """One walk with profile step ``step``, both directions (see :func:`valley_walk`)."""
    n = len(u_best)
    D = run.rng.normal(size=(n_dirs, n))
    D /= np.linalg.norm(D, axis=1)[:, None]
    ring = run.evaluate(np.clip(u_best[None, :] + step * D, 0.0, 1.0), phase=phase)
    val = _penalized(ring, rho)
    order = np.argsort(val, kind="stable")
    v1 = D[order[0]]
    dirs = [v1]
    for i in order[1:]:
        if D[i] @ v1 <= 0.0:
            dirs.append(D[i])
            break
    scale = max(abs(f_best), 1e-12)
    better: list[tuple] = []
    for v in dirs:
        prev = u_best.copy()
        for _ in range(int(max_steps)):
            centre = prev + step * v
            if np.any(centre < 0.0) or np.any(centre > 1.0):
                break
            y, fy, b = _slice_min(run, centre, v, np.zeros(n - 1), step / 2, phase, rho, slice_evals)
            if b is None:
                break
            u = np.clip(centre + _complement(v) @ y, 0.0, 1.0)
            if _merit(b) < _merit(b_best):
                better.append((_merit(b), u))
                break
            if fy > f_best + rise * scale:
                break
            d = u - prev
            if np.linalg.norm(d) > 0:
                v = d / np.linalg.norm(d)
            prev = u
    better.sort(key=lambda t: t[0])
    return [u for _, u in better]
