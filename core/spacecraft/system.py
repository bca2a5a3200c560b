"""The seam between a model and the modal evaluator.

A model turns N designs into a batched linear second-order system

    M q'' + D q' + K q = e * Im(F exp(i gamma)),                 (docs/model.md eq. 26, 27)

with primes d/d(gamma), the orbit angle. Anything that produces such a system
(the Etkin model of :mod:`ggopt.core.spacecraft.model`, or a general multibody
linearizer later) is evaluated by :func:`ggopt.core.analysis.modal.solve_modes`.

An optional exact symmetry split names the invariant subspaces: for each
block a constant matrix T (n, n_block) whose columns span a subspace that
M, D and K all leave invariant. The block matrices are T^T X T, and the union
of the blocks' spectra is the full spectrum (docs/model.md section 6).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Block", "SecondOrderSystem"]


@dataclass(frozen=True)
class Block:
    """One invariant subspace of a symmetry split.

    Attributes
    ----------
    symmetry : str
        Its name, e.g. ``"antisymmetric"`` or ``"symmetric"``.
    T : ndarray, shape (n, n_block)
        Columns spanning the subspace, in the system's coordinates.
    """

    symmetry: str
    T: np.ndarray


@dataclass(frozen=True)
class SecondOrderSystem:
    """A batch of N linear systems ``M q'' + D q' + K q = e Im(F e^{i gamma})``.

    Attributes
    ----------
    group : str
        ``"longitudinal"`` or ``"lateral"``.
    coords : tuple of str
        Names of the n generalized coordinates q (radians).
    M, D, K : ndarray, shape (N, n, n)
        Inertia, damping (with gyroscopic terms) and stiffness, in units of
        m_b a^2 (docs/model.md section 1): nondimensional with omega_0 = 1.
    forcing : ndarray, shape (N, n), complex, or None
        Complex amplitude F of the forcing per unit eccentricity e at
        frequency 1 per radian of orbit angle; None when the group has none.
    blocks : tuple of Block
        The exact symmetry split; empty when there is none.
    """

    group: str
    coords: tuple[str, ...]
    M: np.ndarray
    D: np.ndarray
    K: np.ndarray
    forcing: np.ndarray | None = None
    blocks: tuple[Block, ...] = field(default_factory=tuple)

    @property
    def n_designs(self) -> int:
        """The batch size N."""
        return self.M.shape[0]

    def block_matrices(self, block: Block) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The block's (M, D, K), each shape (N, n_block, n_block): T^T X T.

        Computed as one matrix product per matrix: vec(T^T X T) = vec(X) (T kron T).
        """
        T = block.T
        nb = T.shape[1]
        L = np.kron(T, T)  # (n*n, nb*nb)
        return tuple((X.reshape(X.shape[0], -1) @ L).reshape(-1, nb, nb) for X in (self.M, self.D, self.K))
