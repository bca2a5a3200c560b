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

__all__ = ["BlockModes", "GroupModes", "solve_modes", "t_half_orbits", "period_orbits", "marginal_tolerance", "LN2"]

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
