"""Batched modal analysis of a :class:`~ggopt.core.system.SecondOrderSystem`.

For each block of the symmetry split (or the whole system when split=False)
the eigenvalues s of ``(M s^2 + D s + K) q = 0`` are found at once for all N
designs: a 1-degree-of-freedom block by the closed-form roots of its
quadratic, a larger one by LAPACK on the stacked first-order state matrices

    S = [[0, I], [-M^-1 K, -M^-1 D]]   (2n x 2n).

Splitting the 8x8 lateral problem into 6x6 + closed form, and the 6x6 pitch
problem into 4x4 + closed form, halves the work and names every mode
(MODEL.md section 6). s is per radian of orbit angle (omega_0 = 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .system import Block, SecondOrderSystem

__all__ = ["BlockModes", "GroupModes", "solve_modes", "t_half_orbits", "period_orbits", "LN2"]

LN2 = float(np.log(2.0))

#: Real parts within this fraction of |s|max of zero count as zero: the
#: eigen solver's own rounding (backward stable: about 1e-15 |S|).
MARGINAL_RTOL = 1e-10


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
    """Orbits to half amplitude, ``ln 2 / (2 pi sigma)`` with sigma = -Re s (MODEL.md 1).

    Infinite where sigma <= 0 (undamped or growing).
    """
    sigma = -np.real(s)
    with np.errstate(divide="ignore"):
        return np.where(sigma > 0, LN2 / (2.0 * np.pi * np.where(sigma > 0, sigma, 1.0)), np.inf)


def period_orbits(s: np.ndarray) -> np.ndarray:
    """Period in orbits, ``1 / |Im s|`` (MODEL.md 1); infinite for a real root."""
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


def _state_matrices(M: np.ndarray, D: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Stacked first-order state matrices S, shape (N, 2n, 2n)."""
    n_designs, n, _ = M.shape
    MinvKD = np.linalg.solve(M, np.concatenate([K, D], axis=2))
    S = np.zeros((n_designs, 2 * n, 2 * n))
    S[:, :n, n:] = np.eye(n)
    S[:, n:, :] = -MinvKD
    return S


def _normalize(shapes: np.ndarray) -> np.ndarray:
    """Scale each mode shape (last axis) so that its largest component is 1."""
    idx = np.argmax(np.abs(shapes), axis=-1)[..., None]
    pivot = np.take_along_axis(shapes, idx, axis=-1)
    return shapes / np.where(pivot == 0, 1.0, pivot)


def _solve_block(
    M: np.ndarray, D: np.ndarray, K: np.ndarray, T: np.ndarray, vectors: bool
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
        return np.linalg.eigvals(S), None
    s, v = np.linalg.eig(S)
    q = np.einsum("ij,njk->nki", T, v[:, :n, :])  # (N, 2n modes, n_full coords)
    return s, _normalize(q)


def solve_modes(system: SecondOrderSystem, *, vectors: bool = False, split: bool = True) -> GroupModes:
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
        s, shapes = _solve_block(M, D, K, T, vectors)
        blocks.append(BlockModes(system.group, symmetry, s, shapes))
    return GroupModes(system.group, system.coords, tuple(blocks))
