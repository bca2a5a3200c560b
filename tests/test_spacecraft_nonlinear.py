"""The nonlinear equations of core/spacecraft/multibody.py (docs/spacecraft.md, docs/model.md section 8).

Independent checks: the Jacobi integral is conserved along an undamped
trajectory integrated by scipy (an invariant of the exact equations); the
linearization (closed-form second-order kinematics) equals the complex-step
Jacobian of the nonlinear forces (Kane's equations), an independent formulation;
and the paper's Eqs. (26)-(27) (docs/model.md section 3) for the mass matrix.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ggopt.core.spacecraft import model
from ggopt.core.spacecraft.multibody import linearize, nonlinear_equations
from .etkin_tree import etkin_spacecraft
from ggopt.core.spacecraft.description import Spacecraft


def paper_spacecraft() -> Spacecraft:
    """The paper's three-axis spacecraft (docs/model.md section 2), with the coupler (i_hat 0.185)."""
    return etkin_spacecraft(defaults=dict(b_a=3.0, bp_a=2.5, gamma1=0.4, gamma2=0.73, i_hat=0.185, mu=0.0025,
                                          A_b0=0.4, B_b0=0.4, C_b0=0.4))


def _params(sc, n=1, seed=None):
    d = {k: np.full(n, v) for k, v in sc.defaults.items()}
    if seed is not None:
        rng = np.random.default_rng(seed)
        d["b_a"] = rng.uniform(0.5, 8.0, n)
        d["bp_a"] = rng.uniform(0.0, 4.0, n)
        d["i_hat"] = rng.uniform(0.0, 0.4, n)
        d["gamma1"] = rng.uniform(0.0, 2.0, n)
        d["gamma2"] = rng.uniform(0.0, 2.0, n)
    return d


def test_contract_shapes_and_hub_first():
    eq = nonlinear_equations(paper_spacecraft())
    assert eq.coordinates == ("phi", "theta", "psi", "alpha", "kappa", "beta", "lambda")
    assert eq.n == 7
    p = _params(eq.spacecraft, 5, seed=1)
    q = np.random.default_rng(2).normal(0, 0.2, (5, 7))
    assert eq.mass_matrix(q, p).shape == (5, 7, 7)
    assert eq.forces(np.linspace(0, 1, 5), q, q, p, e=0.1).shape == (5, 7)
    assert eq.jacobi(q, q, p).shape == (5,)


def test_mass_matrix_at_rest_is_the_papers():
    """M(0) restricted to each group equals Eqs. (26)-(27) (docs/model.md section 3) to 1e-12."""
    sc = paper_spacecraft()
    eq = nonlinear_equations(sc)
    p = _params(sc, 20, seed=3)
    M = eq.mass_matrix(np.zeros((20, 7)), p)
    lon, lat = model.longitudinal_system(p), model.lateral_system(p)
    il, ia = [1, 3, 5], [0, 2, 4, 6]
    np.testing.assert_allclose(M[:, il][:, :, il], lon.M, rtol=0, atol=1e-12)
    np.testing.assert_allclose(M[:, ia][:, :, ia], lat.M, rtol=0, atol=1e-12)


def test_mass_matrix_spd_away_from_rest():
    sc = paper_spacecraft()
    eq = nonlinear_equations(sc)
    p = _params(sc, 50, seed=4)
    q = np.random.default_rng(5).normal(0, 0.5, (50, 7))
    M = eq.mass_matrix(q, p)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("seed", [0])
def test_jacobi_integral_conserved_without_damping(seed):
    """Invariant: h = q'^T M q'/2 + U is constant along an undamped motion in a circular orbit."""
    sc = paper_spacecraft()
    eq = nonlinear_equations(sc)
    p = _params(sc, 1, seed=seed)
    p["gamma1"][:] = 0.0
    p["gamma2"][:] = 0.0
    n = eq.n

    def rhs(g, y):
        q, qd = y[:n][None], y[n:][None]
        return np.concatenate([qd[0], np.linalg.solve(eq.mass_matrix(q, p)[0], eq.forces(g, q, qd, p)[0])])

    rng = np.random.default_rng(10 + seed)
    y0 = np.concatenate([rng.normal(0, 0.3, n), rng.normal(0, 0.3, n)])
    sol = solve_ivp(rhs, (0.0, 1.5), y0, method="DOP853", rtol=1e-10, atol=1e-12)
    h0 = eq.jacobi(y0[None, :n], y0[None, n:], p)[0]
    h1 = eq.jacobi(sol.y[None, :n, -1], sol.y[None, n:, -1], p)[0]
    assert np.max(np.abs(sol.y[:n])) > 0.3  # a large-amplitude, nonlinear motion
    assert abs(h1 - h0) < 1e-8 * abs(h0)


def test_damping_dissipates_jacobi_integral():
    """With hinge damping, dh/dgamma = -q'^T D q' <= 0 (e = 0): checked pointwise."""
    sc = paper_spacecraft()
    eq = nonlinear_equations(sc)
    p = _params(sc, 8, seed=6)
    rng = np.random.default_rng(7)
    q, qd = rng.normal(0, 0.3, (8, 7)), rng.normal(0, 0.3, (8, 7))
    qdd = np.linalg.solve(eq.mass_matrix(q, p), eq.forces(0.0, q, qd, p)[..., None])[..., 0]
    h = 1e-30
    dh = eq.jacobi(q + 1j * h * qd, qd + 1j * h * qdd, p).imag / h  # complex-step d/dgamma
    c1 = p["gamma1"] * p["B_b0"]
    c2 = p["gamma2"] * p["A_b0"]
    expected = -(c1 * (qd[:, 3] ** 2 + qd[:, 5] ** 2) + c2 * (qd[:, 4] ** 2 + qd[:, 6] ** 2))
    np.testing.assert_allclose(dh, expected, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("gamma", [0.0, 0.7, 2.5])
def test_linearization_is_the_jacobian_of_the_nonlinear_forces(gamma):
    """K = -dF/dq, D + G = -dF/dq' at rest (complex step, e = 0), f = dF/de at e = 0."""
    sc = paper_spacecraft()
    eq = nonlinear_equations(sc)
    p = _params(sc, 4, seed=8)
    lin = linearize(sc, p)
    n, h = eq.n, 1e-30
    z = np.zeros((4, n))
    for j in range(n):
        dq = np.zeros((4, n), complex)
        dq[:, j] = 1j * h
        np.testing.assert_allclose(-eq.forces(gamma, dq, z, p).imag / h, lin.K[:, :, j], rtol=0, atol=1e-13)
        np.testing.assert_allclose(-eq.forces(gamma, z, dq, p).imag / h, (lin.D + lin.G)[:, :, j], rtol=0, atol=1e-13)
    e = 1e-7  # the forcing is first order in e: the remainder is O(e)
    fe = eq.forces(gamma, z, z, p, e=e) / e
    np.testing.assert_allclose(fe, lin.forcing_sin * np.sin(gamma) + lin.forcing_cos * np.cos(gamma), rtol=0, atol=1e-5)


def test_elliptic_orbit_pitch_is_beletskys_equation():
    """docs/model.md section 8: a rigid body in planar pitch obeys Beletsky's equation, with delta = -2 theta
    (theta right-handed about y, so that the first-order forcing is -2 e sin(gamma) B, Eq. 26):
    (1 + e cos g) delta'' - 2 e sin(g) delta' + 3 sigma_p sin(delta) = 4 e sin(g)."""
    from ggopt.configs.spacecraft import load_spacecraft

    sc = load_spacecraft("rigid-body")
    eq = nonlinear_equations(sc)
    rng = np.random.default_rng(11)
    n = 40
    p = {"A": rng.uniform(0.6, 1.0, n), "B": rng.uniform(1.0, 1.2, n), "C": rng.uniform(0.2, 0.5, n)}
    theta, rate = rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n)
    g, e = rng.uniform(0, 2 * np.pi, n), rng.uniform(0.0, 0.9, n)
    q = np.zeros((n, 3))
    qd = np.zeros((n, 3))
    q[:, 1], qd[:, 1] = theta, rate
    acc = np.stack([np.linalg.solve(eq.mass_matrix(q[i:i + 1], {k: v[i:i + 1] for k, v in p.items()})[0],
                                    eq.forces(g[i], q[i:i + 1], qd[i:i + 1], {k: v[i:i + 1] for k, v in p.items()},
                                              e=e[i])[0]) for i in range(n)])
    np.testing.assert_allclose(acc[:, [0, 2]], 0.0, atol=1e-12)  # planar pitch stays planar
    sigma = (p["A"] - p["C"]) / p["B"]
    d, dd = -2 * theta, -2 * rate
    ddd = (4 * e * np.sin(g) + 2 * e * np.sin(g) * dd - 3 * sigma * np.sin(d)) / (1 + e * np.cos(g))
    np.testing.assert_allclose(-2 * acc[:, 1], ddd, rtol=1e-12, atol=1e-12)
