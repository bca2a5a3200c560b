"""Batched modal analysis of a :class:`~ggopt.core.spacecraft.system.SecondOrderSystem`.

For each block of the symmetry split (or the whole system when split=False)
the eigenvalues s of ``(M s^2 + D s + K) q = 0`` are found at once for all N
designs: a 1-degree-of-freedom block by the closed-form roots of its
quadratic, a larger one by LAPACK on the stacked first-order state matrices

    S = [[0, I], [-M^-1 K, -M^-1 D]]   (2n x 2n).

Splitting the 8x8 lateral problem into 6x6 + closed form, and the 6x6 pitch
problem into 4x4 + closed form, halves the work and names every mode
(docs/model.md section 6). s is per radian of orbit angle (omega_0 = 1).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..spacecraft.system import SecondOrderSystem

__all__ = ["BlockModes", "GroupModes", "solve_modes", "t_half_orbits", "period_orbits", "marginal_tolerance", "LN2",
           "accuracy_check", "inaccurate_designs", "ACCURACY_ATOL"]

LN2 = float(np.log(2.0))

#: A root whose real part is within MARGINAL_RTOL |s| + MARGINAL_ATOL of zero
#: counts as on the imaginary axis: the eigen solver's rounding of a
#: conservative root is about 1e-16 |s|. Relative to each root, not to the
#: largest, so that stiff designs (huge hinge damping) keep their slow modes.
MARGINAL_RTOL = 1e-10
MARGINAL_ATOL = 1e-14


@dataclass(frozen=True)
class BlockModes:
    """Eigenvalues (and optionally mode shapes) of one block for N designs.

    Attributes
    ----------
    group : str
    symmetry : str
        ``"antisymmetric"``, ``"symmetric"``, or ``"full"`` without a split.
    eigenvalues : ndarray, shape (N, 2 n_block), complex
        Every root, per radian of orbit angle. Complex roots come in exact
        conjugate pairs; real roots have an imaginary part of exactly 0.
    shapes : ndarray, shape (N, 2 n_block, n), complex, or None
        Mode shape of each root in the group's full coordinates, scaled so
        that its largest component is exactly 1.
    """

    group: str
    symmetry: str
    eigenvalues: np.ndarray
    shapes: np.ndarray | None


@dataclass(frozen=True)
class GroupModes:
    """The modes of one group of equations for N designs."""

    group: str
    coords: tuple[str, ...]
    blocks: tuple[BlockModes, ...]


def t_half_orbits(s: np.ndarray) -> np.ndarray:
    """Orbits to half amplitude, ``ln 2 / (2 pi sigma)`` with sigma = -Re s (docs/model.md 1).

    Infinite where sigma <= 0 (undamped or growing).
    """
    sigma = -np.real(s)
    with np.errstate(divide="ignore"):
        return np.where(sigma > 0, LN2 / (2.0 * np.pi * np.where(sigma > 0, sigma, 1.0)), np.inf)


def marginal_tolerance(s: np.ndarray) -> np.ndarray:
    """Per-root tolerance under which |Re s| counts as zero (see MARGINAL_RTOL)."""
    return MARGINAL_RTOL * np.abs(s) + MARGINAL_ATOL


def period_orbits(s: np.ndarray) -> np.ndarray:
    """Period in orbits, ``1 / |Im s|`` (docs/model.md 1); infinite for a real root."""
    w = np.abs(np.imag(s))
    with np.errstate(divide="ignore"):
        return np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), np.inf)


def _quadratic_roots(m: np.ndarray, d: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Both roots of ``m s^2 + d s + k = 0`` for arrays of coefficients (m > 0).

    Complex roots are returned as an exact conjugate pair (+ first); real
    roots by the cancellation-free form q = -(d + sign(d) sqrt(disc)) / 2,
    s = q/m and k/q.
    """
    disc = d * d - 4.0 * m * k
    out = np.empty(m.shape + (2,), dtype=complex)
    osc = disc < 0
    re = -d / (2.0 * m)
    im = np.sqrt(np.where(osc, -disc, 0.0)) / (2.0 * m)
    root = np.sqrt(np.where(osc, 0.0, disc))
    q = -0.5 * (d + np.where(d >= 0, root, -root))
    qsafe = np.where(q == 0, 1.0, q)
    r1 = np.where(q == 0, 0.0, q / m)
    r2 = np.where(q == 0, 0.0, k / qsafe)
    out[..., 0] = np.where(osc, re + 1j * im, r1)
    out[..., 1] = np.where(osc, re - 1j * im, r2)
    return out


def _inverse(M: np.ndarray) -> np.ndarray:
    """Batched inverse of (N, n, n) symmetric positive definite inertia matrices.

    n = 2 and 3 by the adjugate (cofactors), vectorized over N, which is
    several times faster than LAPACK's per-matrix calls at this size; the
    mass matrices are well conditioned, so the accuracy is the same.
    """
    n = M.shape[-1]
    if n == 2:
        a, b, c, d = M[:, 0, 0], M[:, 0, 1], M[:, 1, 0], M[:, 1, 1]
        adj = np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2)
        return adj / (a * d - b * c)[:, None, None]
    if n == 3:
        m = [[M[:, i, j] for j in range(3)] for i in range(3)]
        cof = [[m[(i + 1) % 3][(j + 1) % 3] * m[(i + 2) % 3][(j + 2) % 3]
                - m[(i + 1) % 3][(j + 2) % 3] * m[(i + 2) % 3][(j + 1) % 3] for j in range(3)] for i in range(3)]
        det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2]
        adj = np.stack([np.stack([cof[j][i] for j in range(3)], -1) for i in range(3)], -2)
        return adj / det[:, None, None]
    return np.linalg.inv(M)


def _state_matrices(M: np.ndarray, D: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Stacked first-order state matrices S, shape (N, 2n, 2n)."""
    n_designs, n, _ = M.shape
    S = np.zeros((n_designs, 2 * n, 2 * n))
    S[:, :n, n:] = np.eye(n)
    S[:, n:, :] = -(_inverse(M) @ np.concatenate([K, D], axis=2))
    return S


#: Batches at least this large are split across threads (LAPACK releases the GIL).
THREAD_MIN_BATCH = 8192


def default_threads() -> int:
    """The CPUs this process may use (the threads of a large batched eig)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _eig(S: np.ndarray, vectors: bool, threads: int | None):
    """np.linalg.eig(vals) on a stack, in parallel chunks for a large batch."""
    fn = np.linalg.eig if vectors else np.linalg.eigvals
    threads = default_threads() if threads is None else max(1, int(threads))
    if threads == 1 or S.shape[0] < THREAD_MIN_BATCH:
        return fn(S)
    chunks = np.array_split(S, threads)
    with ThreadPoolExecutor(threads) as pool:
        parts = list(pool.map(fn, chunks))
    if vectors:
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    return np.concatenate(parts)


def _normalize(shapes: np.ndarray) -> np.ndarray:
    """Scale each mode shape (last axis) so that its largest component is 1."""
    idx = np.argmax(np.abs(shapes), axis=-1)[..., None]
    pivot = np.take_along_axis(shapes, idx, axis=-1)
    return shapes / np.where(pivot == 0, 1.0, pivot)


#: The Newton step is a first-order estimate of the error: a verdict must hold over this many of them
#: (a hinge damper of 1e12: the step 4.88e-4 from Re s = 4.88e-4 lands just short of the axis).
ERROR_SAFETY = 2.0
#: An error under this (per rad of orbit angle: a growth or decay over more than 1e10 orbits) is
#: the eigen solver's rounding near s = 0, not a verdict that could be wrong in any way that matters.
ACCURACY_ATOL = 1e-11
#: The inertia matrix is singular to working precision where |det M| <= MASS_SINGULAR x eps (tr M)^n:
#: det's rounding error is about eps (tr M)^n, so its sign (and the fast roots' signs) is noise there.
MASS_SINGULAR = 64.0


def _det_adj(P: np.ndarray):
    """det and adjugate of a stack of 2x2 or 3x3 (complex) matrices, by cofactors (never singular)."""
    n = P.shape[-1]
    if n == 2:
        a, b, c, d = P[:, 0, 0], P[:, 0, 1], P[:, 1, 0], P[:, 1, 1]
        adj = np.stack([np.stack([d, -b], -1), np.stack([-c, a], -1)], -2)
        return a * d - b * c, adj
    m = [[P[:, i, j] for j in range(3)] for i in range(3)]
    cof = [[m[(i + 1) % 3][(j + 1) % 3] * m[(i + 2) % 3][(j + 2) % 3]
            - m[(i + 1) % 3][(j + 2) % 3] * m[(i + 2) % 3][(j + 1) % 3] for j in range(3)] for i in range(3)]
    det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2]
    adj = np.stack([np.stack([cof[j][i] for j in range(3)], -1) for i in range(3)], -2)
    return det, adj


#: The check runs only where the block's roots spread by more than this in size (max |s| over
#: min |s|): below it the rounding error is about eps x spread relative, too small to move a verdict.
SPREAD_SCREEN = 1e6
#: From this batch size on, a 2x2 or 3x3 block's Newton step uses cofactors (vectorized arithmetic);
#: below it one batched LAPACK solve, whose per-call overhead is smaller (bench_accuracy.py).
COFACTOR_MIN_BATCH = 256


def _verdict_class(re: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """-1 decaying, 0 on the axis (within the marginal tolerance), 1 growing: the verdict of a root."""
    return np.where(re < -tol, -1, np.where(re > tol, 1, 0))


def _newton_steps(M: np.ndarray, D: np.ndarray, K: np.ndarray, s: np.ndarray) -> np.ndarray:
    """One Newton step on det P(s), P = M s^2 + D s + K, at the roots s (N,): -det P / (d det P / ds).

    d det P/ds = tr(adj P P') (Jacobi's formula), P' = 2 M s + D. An exact root (det P = 0) has step 0;
    a root where det P and its derivative both vanish (an exact multiple root) too.
    """
    ss = s[:, None, None]
    P = M * (ss * ss) + D * ss + K
    dP = 2.0 * M * ss + D
    n = M.shape[-1]
    if n <= 3 and len(s) >= COFACTOR_MIN_BATCH:  # cofactors: fewer flops, more numpy calls
        det, adj = _det_adj(P)
        ddet = np.einsum("nij,nji->n", adj, dP)
        step = -det / np.where(ddet == 0, 1.0, ddet)
        return np.where(det == 0, 0.0, np.where(ddet == 0, np.inf, step))
    out = np.empty(len(s), dtype=complex)
    try:  # -1 / tr(P^-1 P')
        out[:] = -1.0 / np.trace(np.linalg.solve(P, dP), axis1=1, axis2=2)
    except np.linalg.LinAlgError:  # an exactly singular P in the batch: that root is exact
        for i in range(len(s)):
            try:
                out[i] = -1.0 / np.trace(np.linalg.solve(P[i], dP[i]))
            except np.linalg.LinAlgError:
                out[i] = 0.0
    return out


def accuracy_check(M: np.ndarray, D: np.ndarray, K: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether a block's stability verdict and least-damped root can be trusted in float64.

    The eigen solver is backward stable: it finds the roots of a nearby problem, but a root's
    forward error is that perturbation times its condition number, which is huge where the terms
    of M s^2 + D s + K differ by many orders of magnitude (a hinge damper of 1e12: the slow roots
    are 1e-13 off the axis, under the rounding of the fast root near -3e12). Two cheap, vectorized
    checks (docs/model.md section 6):

    - one Newton step on det(M s^2 + D s + K) from the least-damped root estimates its error; the
      verdict is trusted where it is the same at Re s -/+ twice the error (decaying, on the
      axis within the marginal tolerance, or growing), or where the error is under ACCURACY_ATOL
      (the rounding of a root at s = 0: a rate of 1e-11 per rad means nothing);
    - the inertia matrix must not be singular to working precision (a massless rod of length
      1e-9: the rounding of M decides the sign of its fast root, +7e26 or -7e26).

    Parameters
    ----------
    M, D, K : ndarray, shape (N, n, n)
        The block's matrices, n >= 2.
    s : ndarray, shape (N, 2n)
        Its roots.

    Returns
    -------
    inaccurate : ndarray of bool, shape (N,)
    error : ndarray, shape (N,)
        The Newton step's size (inf where M is singular to working precision).
    """
    n_designs, n, _ = M.shape
    top = s[np.arange(n_designs), np.argmax(np.real(s), axis=1)]
    inaccurate, error = np.zeros(n_designs, dtype=bool), np.zeros(n_designs)
    with np.errstate(all="ignore"):
        idx = _screen(s)
        if idx.size == 0:
            return inaccurate, error
        M, D, K, top = M[idx], D[idx], K[idx], top[idx]
        step = np.abs(_newton_steps(M, D, K, top))
        trace = np.einsum("nii->n", M)
        det = _det_adj(M)[0] if n <= 3 and len(idx) >= COFACTOR_MIN_BATCH else np.linalg.det(M)
        singular = ~(np.abs(det) > MASS_SINGULAR * np.finfo(float).eps * np.abs(trace) ** n)
    err = np.where(singular, np.inf, step)
    re, tol = np.real(top), marginal_tolerance(top)
    band = ERROR_SAFETY * err  # the verdict must hold over Re s -/+ twice the Newton step
    same = _verdict_class(re - band, tol) == _verdict_class(re + band, tol)
    ok = same | (err <= ACCURACY_ATOL)
    inaccurate[idx], error[idx] = ~ok, err
    return inaccurate, error


_ONE, _NONE = np.array([0]), np.array([], dtype=int)


def _screen(s: np.ndarray) -> np.ndarray:
    """The designs whose roots spread in size by more than SPREAD_SCREEN (max |s| over min |s|): only
    these need :func:`accuracy_check` (below it the forward error is about eps x spread relative, far
    too small to move a verdict; every design of the optimizers' default bounds is below it)."""
    if s.shape[0] == 1:  # one design (the optimizers' line searches): Python floats, no numpy call
        mag = [abs(z) for z in s[0].tolist()]
        lo = min(mag)
        return _ONE if not (lo > 0 and max(mag) <= SPREAD_SCREEN * lo) else _NONE
    with np.errstate(all="ignore"):
        mag = np.abs(s)
        spread = np.max(mag, axis=1) / np.maximum(np.min(mag, axis=1), 1e-300)
    return np.flatnonzero(~(spread <= SPREAD_SCREEN))


def inaccurate_designs(systems, modes):
    """The designs whose stability verdict float64 cannot resolve, over every eigen-solved block.

    Cheap for ordinary designs: the roots' spread screens them out (no block matrix is formed);
    the others get :func:`accuracy_check`.

    Parameters
    ----------
    systems : sequence of SecondOrderSystem
    modes : sequence of GroupModes
        Their modes, in the same order (:func:`solve_modes`, or the generated modal code).

    Returns
    -------
    bad : ndarray of bool, shape (N,), or None
        None when every design is resolved.
    errors : dict of int to (complex, float)
        Per bad design, the least-damped root and its estimated error (inf: M singular).
    """
    bad, errors = None, {}
    for system, g in zip(systems, modes):
        by_name = {blk.symmetry: blk for blk in system.blocks}
        for b in g.blocks:
            s = b.eigenvalues
            if s.shape[1] <= 2:  # a 1-dof block: the closed-form quadratic is exact to rounding
                continue
            idx = _screen(s)
            if idx.size == 0:
                continue
            blk = by_name.get(b.symmetry)
            if blk is None:
                M, D, K = system.M[idx], system.D[idx], system.K[idx]
            else:
                M, D, K = (X[idx] for X in system.block_matrices(blk))
            flag, err = accuracy_check(M, D, K, s[idx])
            for j in np.flatnonzero(flag):
                i = int(idx[j])
                if bad is None:
                    bad = np.zeros(len(s), dtype=bool)
                bad[i] = True
                top = s[i][np.argmax(np.real(s[i]))]
                if i not in errors or err[j] > errors[i][1]:
                    errors[i] = (complex(top), float(err[j]))
    return bad, errors


def _solve_block(
    M: np.ndarray, D: np.ndarray, K: np.ndarray, T: np.ndarray, vectors: bool, threads: int | None
) -> tuple[np.ndarray, np.ndarray | None]:
    n = M.shape[-1]
    if n == 1:
        s = _quadratic_roots(M[:, 0, 0], D[:, 0, 0], K[:, 0, 0])
        shapes = None
        if vectors:
            shapes = np.broadcast_to(_normalize(T[:, 0].astype(complex)), s.shape + (T.shape[0],))
            shapes = shapes.copy()
        return s, shapes
    S = _state_matrices(M, D, K)
    if not vectors:
        return _eig(S, False, threads), None
    s, v = _eig(S, True, threads)
    q = np.einsum("ij,njk->nki", T, v[:, :n, :])  # (N, 2n modes, n_full coords)
    return s, _normalize(q)


def solve_modes(
    system: SecondOrderSystem, *, vectors: bool = False, split: bool = True, threads: int | None = None
) -> GroupModes:
    """Eigenvalues (and mode shapes) of every design in a batch.

    Parameters
    ----------
    system : SecondOrderSystem
        N designs, n coordinates.
    vectors : bool
        Also compute the mode shapes (costs about twice the time).
    split : bool
        Use the system's exact symmetry split (default). With False, the full
        2n x 2n problem is solved; the spectra are the same.
    threads : int, optional
        Threads for a batch of at least THREAD_MIN_BATCH designs (default:
        every CPU this process may use; 1 for none).

    Returns
    -------
    GroupModes
    """
    n_full = len(system.coords)
    if split and system.blocks:
        pieces = [(b.symmetry, *system.block_matrices(b), b.T) for b in system.blocks]
    else:
        pieces = [("full", system.M, system.D, system.K, np.eye(n_full))]
    blocks = []
    for symmetry, M, D, K, T in pieces:
        s, shapes = _solve_block(M, D, K, T, vectors, threads)
        blocks.append(BlockModes(system.group, symmetry, s, shapes))
    return GroupModes(system.group, system.coords, tuple(blocks))
