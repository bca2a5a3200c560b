"""The two vector products of the kinematics, written once (multibody, linear, simulate and solar use them)."""

from __future__ import annotations

import numpy as np

__all__ = ["skew", "cross"]


def skew(u: np.ndarray) -> np.ndarray:
    """[u x], the matrix with [u x] v = u x v, for u of shape (..., 3): shape (..., 3, 3).

    Parameters
    ----------
    u : ndarray, shape (..., 3)
    """
    u = np.asarray(u)
    z = np.zeros_like(u[..., 0])
    return np.stack(
        [
            np.stack([z, -u[..., 2], u[..., 1]], -1),
            np.stack([u[..., 2], z, -u[..., 0]], -1),
            np.stack([-u[..., 1], u[..., 0], z], -1),
        ],
        -2,
    )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis, broadcasting (numpy.cross without its axis bookkeeping; faster for small batches).

    Parameters
    ----------
    a, b : ndarray, shape (..., 3)
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)
