"""Test oracles: independent formulations the production code is checked against.

:func:`linearize` is the finite-difference linearization of *any* equations behind the
nonlinear-equations contract (ggopt.core.analysis.simulate: ``mass_matrix``, ``forces``): the
Jacobian of the state equations at rest (complex step where the equations allow, else central
differences; :func:`ggopt.core.analysis.simulate.state_jacobian`) and a one-sided second-order
difference in e for the forcing. Production code uses the exact linearization
(:func:`ggopt.core.spacecraft.linear.linearize`, each equations' own ``linearize(params)``);
this one checks it (tests/test_simulate.py) and linearizes equations that have no description
(a hand-written rigid body, a test's toy equations). It returns the one ``Linearization`` type.
"""

from __future__ import annotations

import numpy as np

from ggopt.core.analysis.simulate import state_jacobian
from ggopt.core.spacecraft.multibody import Linearization


def linearize(eqs, params, h: float = 1e-5) -> Linearization:
    """Linearize nonlinear equations about rest at q = 0 (e = 0), with the e-forcing, by differences.

    M = M(0); D + G = -dF/dq' and K = -dF/dq from the state Jacobian (D its symmetric part, G its
    skew part: the damping is symmetric and the gyroscopic matrix skew); the forcing from
    (4 f(h) - f(2h) - 3 f(0)) / 2h in e (one-sided: e >= 0; error O(h^2)).

    Parameters
    ----------
    eqs : NonlinearEquations
    params : mapping of str to ndarray (N,)
    h : float
        Step in e of the forcing's difference.
    """
    n = eqs.n
    N = len(np.atleast_1d(next(iter(params.values()), 0.0)))  # no keys: one design
    jac, _ = state_jacobian(eqs, params, 0.0)
    X0 = np.zeros((N, 2 * n))
    A = jac(0.0, X0)
    M = np.asarray(eqs.mass_matrix(X0[:, :n], params), float)
    K = -M @ A[:, n:, :n]
    DG = -M @ A[:, n:, n:]
    q0 = np.zeros((N, n))

    def dfde(g):
        f = [np.asarray(eqs.forces(g, q0, q0, params, x), float) for x in (0.0, h, 2 * h)]
        return (4 * f[1] - f[2] - 3 * f[0]) / (2 * h)

    D = 0.5 * (DG + np.swapaxes(DG, 1, 2))
    return Linearization(tuple(eqs.coordinates), q0, M, D, DG - D, K, dfde(np.pi / 2), dfde(0.0),
                         np.zeros((N, n, 3)))
