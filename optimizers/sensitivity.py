"""Eigenvalue sensitivities of the quadratic eigenproblem, per mode.

For ``(M s^2 + D s + K) q = 0`` written as the first-order state matrix
``S = [[0, I], [-M^-1 K, -M^-1 D]]`` with right eigenvectors V (columns) and
left eigenvectors Y = V^-1 (rows, so that y_i v_i = 1), the derivative of a
simple eigenvalue with respect to a parameter p is

    ds_i/dp = y_i (dS/dp) v_i.

dS/dp comes from the model's closed-form matrices (for a spacecraft
description, the generated matrices of :mod:`ggopt.core.spacecraft.linear`) by a
central difference, across a bound where a key sits on it (the matrices
are analytic there)
(the matrices are smooth rational functions of the design, so the error is
about h^2 ~ 1e-12 relative); the eigenvalue derivative itself is analytic, so
no mode matching between perturbed designs is needed, even where two modes'
dampings cross. At a coalescence (a double root) y_i v_i -> 0 and the
derivative grows without bound: this is the square-root branch point.
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numpy.linalg import _umath_linalg

from ggopt.core.spacecraft.linear import design_batch, systems

__all__ = ["mode_gradients", "mode_values", "state_matrices"]


def state_matrices(M: np.ndarray, D: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Stacked first-order state matrices S, shape (N, 2n, 2n)."""
    n_designs, n, _ = M.shape
    MinvKD = np.linalg.solve(M, np.concatenate([K, D], axis=2))
    S = np.zeros((n_designs, 2 * n, 2 * n))
    S[:, :n, n:] = np.eye(n)
    S[:, n:, :] = -MinvKD
    return S


def mode_gradients(problem, u: np.ndarray, group: str | None = None, symmetry: str | None = None,
                   h: float = 1e-6):
    """Eigenvalues of one design and the gradients of their real parts in scaled coordinates.

    With a tolerance (``problem.tolerance``) the modes of every perturbed
    design of the box (:meth:`Problem.perturb`) are returned, point after
    point (the centre first), each differentiated with respect to the
    *centre* design: the finite-difference stencil is perturbed as a whole,
    so the chain rule through a relative half-width and the physical
    clipping are included.

    Parameters
    ----------
    problem : Problem
    u : ndarray (n,)
        The design in scaled coordinates (0 at each lower bound, 1 at the upper).
    group, symmetry : str, optional
        Restrict to these modes (as :meth:`Evaluation.max_real`).
    h : float
        Step of the central difference of the system matrices, scaled units.

    Returns
    -------
    s : ndarray (m,), complex
        One eigenvalue per mode (Im s >= 0; real roots each), per radian of
        orbit angle; with a tolerance, the modes of all the box's points.
    grad : ndarray (m, n), complex
        ds / du, 1/rad per unit of scaled coordinate (the real part is d Re s / du).
    """
    flat, p, steps = _stencil_designs(problem, u, h)
    generated = problem._design_space().state_matrices(flat)
    if generated is not None:  # the generated state matrices (ggopt.core.analysis.fastmodal), no block products
        return _mode_gradients(generated, p, 1 + 2 * problem.n, steps, group, symmetry)
    return _mode_gradients(_general_state_matrices(problem, flat, group, symmetry), p, 1 + 2 * problem.n, steps,
                           group, symmetry)


def mode_values(problem, u: np.ndarray, group: str | None = None, symmetry: str | None = None,
                h: float = 1e-6, b=None) -> np.ndarray:
    """The eigenvalues ``s`` of :func:`mode_gradients` alone: the same numbers to the last bit, from the
    centre's state matrices (its eigenvectors and their inverse included, so the same failures), without
    the stencil's other 2n designs.

    Where :func:`mode_gradients` would take the general path (a stencil design outside its key's valid
    range, the generated code not applicable or a non-finite centre), so does this (it calls it). Its one
    difference: a centre whose matrices are finite but a neighbour's, 1e-6 away, are not (a singular
    design there) gives the generated centre's values where :func:`mode_gradients` gives the general path's.
    What a line search's trial point needs (:mod:`~ggopt.optimizers.epigraph`: values at every point,
    gradients only where SLSQP asks for them).

    ``b``, optional, is the one-row :class:`~ggopt.optimizers.problem.Evaluated` of ``u`` (what
    ``Run.evaluate`` returned for it): where its core evaluation is of this very design, the centre's
    state matrices are those of its outputs
    (:meth:`~ggopt.core.analysis.fastmodal.DesignSpace.state_matrices_of`), the same numbers without
    running the generated code again (otherwise ``b`` is not used).
    """
    space = problem._design_space()
    if problem.points == 1:  # the stencil's entries are x and x_j +- h width_j: its range checked on those
        x = problem.from_unit(u)
        step = h * (problem.upper - problem.lower)
        if space._in_range(np.stack([x, x + step, x - step])):
            # None unless b is the evaluation of this very design
            generated = None if b is None else space.state_matrices_of(b.evaluation, x.tolist())
            if generated is None:
                generated = space.state_matrices(x[None, :])
            if generated is not None:
                return _mode_gradients(generated, 1, 1, None, group, symmetry, values_only=True)
        return mode_gradients(problem, u, group, symmetry, h)[0]
    flat, p, steps = _stencil_designs(problem, u, h)
    if space._in_range(flat):
        centre = flat.reshape(p, 1 + 2 * problem.n, -1)[:, 0]  # every point's centre design (point-major)
        generated = space.state_matrices(centre)
        if generated is not None:
            return _mode_gradients(generated, p, 1, steps, group, symmetry, values_only=True)
    return mode_gradients(problem, u, group, symmetry, h)[0]


def _stencil_designs(problem, u: np.ndarray, h: float):
    """(the (1 + 2n) x p stencil's designs point-major, p, each key's stencil width in scaled units)."""
    n = problem.n
    width = problem.upper - problem.lower
    x = problem.from_unit(u)
    X = np.repeat(x[None, :], 1 + 2 * n, axis=0)
    steps = np.full(n, 2 * h)  # the stencil's width per key, in scaled units
    keys = np.arange(n)
    step = h * width
    X[1 + 2 * keys, keys] += step  # x_j + h width_j, x_j - h width_j: the same operations key by key
    X[2 + 2 * keys, keys] -= step
    if problem.points == 1:  # no box: the stencil itself
        return X, 1, steps
    P = problem.perturb(X)  # (1 + 2n, p, n)
    return P.transpose(1, 0, 2).reshape(-1, n), P.shape[1], steps  # point-major


def _general_state_matrices(problem, flat: np.ndarray, group, symmetry) -> list:
    """Every selected block's state matrices of the designs ``flat`` by the general path (block products)."""
    designs = problem.designs(flat)
    params, _ = design_batch(problem.spacecraft, designs, check_ranges=False)  # a stencil may cross a bound
    group_systems = systems(problem.spacecraft, problem.group, params)
    mats = []
    for sys in group_systems:
        if group is not None and sys.group != group:
            continue
        blocks = [(b.symmetry, sys.block_matrices(b)) for b in sys.blocks] or [("full", (sys.M, sys.D, sys.K))]
        mats += [(sys.group, sym, state_matrices(M, D, K)) for sym, (M, D, K) in blocks
                 if symmetry is None or sym == symmetry]
    return mats


def _mode_gradients(generated, p: int, k: int, steps, group, symmetry, values_only: bool = False):
    """:func:`mode_gradients` from the state matrices of every block of the k x p stencil (k = 1 + 2n; with
    ``values_only``, k = 1: the centres alone, and only ``s`` is returned)."""
    s_all, g_all = [], []
    for grp, sym, S in generated:
        if (group is not None and grp != group) or (symmetry is not None and sym != symmetry):
            continue
        S = S.reshape((p, k) + S.shape[1:])
        for i in range(p):
            s, V, Y = _eig_inv(S[i, 0])
            keep = s.imag >= 0
            s_all.append(s[keep])
            if values_only:
                continue
            dS = (S[i, 1::2] - S[i, 2::2]) / steps[:, None, None]  # (n, 2nb, 2nb)
            ds = np.einsum("ik,jkl,li->ij", Y, dS, V)  # (2nb, n)
            g_all.append(ds[keep])
    if not s_all:
        raise ValueError(f"no modes of group={group!r}, symmetry={symmetry!r}")
    if values_only:
        return np.concatenate(s_all)
    return np.concatenate(s_all), np.concatenate(g_all, axis=0)


def _eig_inv(A: np.ndarray):
    """(s, V, V^-1) of one real square matrix: :func:`numpy.linalg.eig` then :func:`numpy.linalg.inv`,
    their LAPACK gufuncs called directly (a one-design step pays their wrappers' checks otherwise).

    The same calls on the same arrays, the same choice of real vectors where every root is real, so the
    same bits; a non-finite matrix, an eigen solver that does not converge or a singular V goes through
    numpy's functions, which raise their LinAlgError.
    """
    # finiteness by sums (an overflowing sum of finite entries only sends the matrix to numpy's functions,
    # which give the same numbers)
    if math.isfinite(np.add.reduce(A, axis=None)):
        with np.errstate(all="ignore"):
            s, V = _umath_linalg.eig(A, signature="d->DD")
            if cmath.isfinite(np.add.reduce(s)):
                if not s.imag.any():  # as numpy.linalg.eig: real roots, real vectors
                    s, V = s.real, V.real
                Y = _umath_linalg.inv(V, signature="d->d" if V.dtype.kind == "f" else "D->D")
                if cmath.isfinite(np.add.reduce(Y, axis=None)):
                    return s, V, Y
    s, V = np.linalg.eig(A)
    return s, V, np.linalg.inv(V)


def central_differences(run, u: np.ndarray, values, h: float = 1e-6) -> np.ndarray:
    """Derivatives d values / d u by central differences, all 2n points in one batch.

    Parameters
    ----------
    run : ggopt.optimizers.base.Run
        The run whose problem and history the 2n evaluations go to (phase ``gradient``).
    u : ndarray, shape (n,)
        The point, in scaled coordinates [0, 1]; steps are clipped to the box.
    values : callable
        Evaluated batch -> (2n, k) or (2n,) array of the quantities to differentiate.
    h : float
        The half step.

    Returns
    -------
    ndarray, shape (n, k)
    """
    P, width = _stencil(u, h)
    v = np.asarray(values(run.evaluate(P, phase="gradient")), dtype=float)
    v = v.reshape(len(P), -1)
    return (v[0::2] - v[1::2]) / width[:, None]


def constraint_gradients(run, u: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """d g / d u of every continuous constraint form, shape (m, n), by central differences.

    The 2n points of :func:`central_differences` in one batch, evaluated as the
    eigenvalue sensitivities' stencil is (:func:`mode_gradients`): part of the
    gradient (the caller counts it in ``njev``), not design evaluations of the
    run (not in ``nfev``, its budget or its history). Counted, they cost 2n
    evaluations a point, which starved the constrained polish of its budget
    (docs/optimize-global.md).

    Parameters
    ----------
    run : ggopt.optimizers.base.Run
    u : ndarray, shape (n,)
        The point, in scaled coordinates.
    h : float
        The half step, scaled units (clipped to the box).
    """
    problem = run.problem
    P, width = _stencil(u, h)
    g = problem.evaluate(problem.from_unit(P)).g
    return ((g[0::2] - g[1::2]) / width[:, None]).T


def _stencil(u: np.ndarray, h: float):
    """The 2n points u +- h e_j (clipped to [0, 1]) of a central difference, and each pair's width."""
    P, width = [], []
    for j in range(len(u)):
        up, dn = u.copy(), u.copy()
        up[j] = min(1.0, u[j] + h)
        dn[j] = max(0.0, u[j] - h)
        P += [up, dn]
        width.append(up[j] - dn[j])
    return np.array(P), np.array(width)


def design_sensitivity(group: str, design: dict, keys=None, rel_step: float = 1e-6, *, spacecraft) -> dict:
    """d t_half / d key and d (max Re s) / d key of one design, by a batched central difference.

    max Re s is smooth wherever the least-damped mode is simple; t_half =
    ln 2 / (2 pi sigma), sigma = -max Re s (docs/model.md section 1), so
    d t_half / dx = ln 2 / (2 pi sigma^2) d(max Re s)/dx, None for an
    unstable or marginal design (t_half infinite). The 2K+1 designs are one
    batch. A key whose lower step would leave its valid range (bp_a = 0,
    i_hat = 0) takes a forward difference.

    Parameters
    ----------
    group : str
    design : dict of str to float
        Every design key.
    keys : sequence of str, optional
        Default: the keys that enter the group's equations
        (:meth:`ggopt.core.spacecraft.linear.LinearModel.keys_in`).
    rel_step : float
        Step h = rel_step * max(|x|, 1), in the key's unit.
    spacecraft : Spacecraft
        The description (docs/spacecraft.md) whose keys ``design`` holds; its
        parameters' ranges decide the one-sided steps.

    Returns
    -------
    dict
        ``max_real`` and ``t_half_orbits``: dicts key -> derivative (per unit
        of the key: 1/rad per unit, orbits per unit); ``step``: key -> h.
    """
    from ggopt.core import evaluate
    from ggopt.core.spacecraft.linear import linear_model

    keys = tuple(keys or linear_model(spacecraft).keys_in(group))
    base = {k: float(v) for k, v in design.items()}
    rows = [dict(base)]
    steps, forward = {}, {}
    for k in keys:
        h = rel_step * max(abs(base[k]), 1.0)
        lo_ok = bool(spacecraft.parameters[k].ok(np.asarray([base[k] - h]))[0])
        steps[k], forward[k] = h, not lo_ok
        up, down = dict(base), dict(base)
        up[k] = base[k] + h
        down[k] = base[k] - h if lo_ok else base[k]
        rows += [up, down]
    batch = {k: np.array([r[k] for r in rows]) for k in base}
    ev = evaluate(group, batch, spacecraft=spacecraft)
    mr = ev.max_real()
    stable = bool(ev.stable()[0])
    sigma = -float(mr[0])
    d_re, d_th = {}, {}
    for j, k in enumerate(keys):
        width = steps[k] if forward[k] else 2 * steps[k]
        d = float(mr[1 + 2 * j] - mr[2 + 2 * j]) / width
        d_re[k] = d
        d_th[k] = (np.log(2.0) / (2 * np.pi * sigma ** 2) * d) if stable else None
    return {"max_real": d_re, "t_half_orbits": d_th, "step": steps}
