"""Steady response to the first-order eccentricity forcing (docs/model.md section 3).

With f = e Im(F e^{i gamma}) the steady solution is q = e Im(Q e^{i gamma}),

    (K - M + i D) Q = F,

so each coordinate oscillates as |Q_j| e sin(gamma + arg Q_j). For the pitch
equations F = -2 (B, B1, B1) and |Q_theta| is the forced pitch amplitude per
unit eccentricity, theta0/e (Eq. 26; about 2 at best).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..spacecraft.system import SecondOrderSystem

__all__ = ["ForcedResponse", "forced_response"]


@dataclass(frozen=True)
class ForcedResponse:
    """Steady forced oscillation per unit eccentricity, for N designs.

    Attributes
    ----------
    coords : tuple of str
    amplitude : ndarray, shape (N, n)
        |Q_j|, rad per unit e; inf where K - M + iD is singular (undamped resonance).
    phase_deg : ndarray, shape (N, n)
        arg Q_j in degrees: q_j = amplitude e sin(gamma + phase).
    """

    coords: tuple[str, ...]
    amplitude: np.ndarray
    phase_deg: np.ndarray


def forced_response(system: SecondOrderSystem) -> ForcedResponse:
    """Solve ``(K - M + i D) Q = F`` for every design of the batch.

    Parameters
    ----------
    system : SecondOrderSystem
        Must have a forcing (the longitudinal group).

    Returns
    -------
    ForcedResponse
        The particular solution. It is the steady state only where the
        design is asymptotically stable; callers check that.
    """
    if system.forcing is None:
        raise ValueError(f"the {system.group} group has no first-order eccentricity forcing")
    Z = system.K - system.M + 1j * system.D
    F = system.forcing[..., None]
    try:
        Q = np.linalg.solve(Z, F)[..., 0]
    except np.linalg.LinAlgError:
        # An exactly undamped resonance somewhere in the batch: solve one by one.
        Q = np.full(system.forcing.shape, np.inf + 0j)
        for i in range(Z.shape[0]):
            try:
                Q[i] = np.linalg.solve(Z[i], F[i])[:, 0]
            except np.linalg.LinAlgError:
                pass
    amp = np.abs(Q)
    phase = np.where(np.isfinite(amp), np.degrees(np.angle(Q)), np.nan)
    return ForcedResponse(system.coords, amp, phase)
