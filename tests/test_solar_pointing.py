"""The pointing error under the turning sun (``core.environment.solar.pointing_error``, the objective ``pointing_error@ALT``)
against an independent formulation: the linear model driven by the radiation's generalized forces.

docs/solar.md section 6 says what is first and what is second order in the radiation pressure P. On the
undeflected spacecraft the light gives generalized forces Q1(gamma) proportional to P. With two equal rods up and
down their moments about the mass centre cancel, so the hub's part of Q1 vanishes and the body's motion is second
order (P^2). With unequal rods it does not vanish: the body's motion is first order, and the linear model
(``core.spacecraft.linear.linearize``: M q'' + (D + G) q' + K q = Q1(gamma)) gives its steady periodic response by harmonic
balance, one complex solve per harmonic of the sun turning once per orbit (Eq. (5.2)). The nonlinear periodic
motion (trim, simulation, shooting, peak over the orbit) must approach P times that response as P -> 0, with a
relative difference of order P (the second-order effects).

Here Q1 is built by hand from the rods' midpoints and the force law per unit length (``core.environment.radiation``, Eq. (2.2),
itself tested against a facet mesh in tests/test_radiation.py), not by ``SolarEquations``: the generalized force of
a point force F at p is F . (dp/dq - dc/dq) (Eq. (6.1)), with dp/dq = e x (p - pivot) for a rotation about e.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ggopt.configs.solar import parse_physical
from ggopt.configs.spacecraft import spacecraft_from_dict
from ggopt.core.spacecraft.linear import linearize
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.radiation import SOLAR_PRESSURE, cylinder_force_per_length
from ggopt.core.environment.solar import SolarEquations, orbit_rate, pointing_error, solar_params, sun_direction

from .conftest import COMPILED

#: Every test here integrates the compiled equations: one worker, where they compile (tests/conftest.py).
pytestmark = COMPILED

HALF = 6.0  # rod length, a (the rods run from the hinges at z = -1 and +1 out to z = -7 and +7)
MU = 0.0025  # rod mass per length, m_b / a
ALTITUDE = 6437.0
BODY_MASS = 34.0
JOINTS = {"alpha": "upper", "kappa": "upper", "beta": "lower", "lam": "lower"}
HINGE = {"upper": np.array([0.0, 0.0, -1.0]), "lower": np.array([0.0, 0.0, 1.0])}


def two_rods(d_upper: float, d_lower: float):
    """A body (inertia 0.4, 0.5, 0.3) with two rods of length 6 on universal hinges, up and down, black rods."""
    bodies = [{"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [0.4, 0.5, 0.3]}}]}]
    for name, sgn, cs in (("upper", -1, ["alpha", "kappa"]), ("lower", 1, ["beta", "lam"])):
        bodies.append({"name": name, "parent": "body", "hinge": [0, 0, sgn], "joint": "universal", "axes": ["y", "x"],
                       "coordinates": cs, "damping": [0.3, 0.3], "stiffness": [0, 0],
                       "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, HALF * sgn], "mass_per_length": "mu"}}]})
    data = {"parameters": {"mu": {"value": MU}},
            "physical": {"body_mass": BODY_MASS, "length": 5.0, "rod": {"diameter": d_lower},
                         "bodies": {"upper": {"diameter": d_upper}}},
            "body": bodies}
    return spacecraft_from_dict(data, f"two-rods-{d_upper:g}-{d_lower:g}")


def generalized_forces(lin, gamma, beta, lambda0, d_upper, d_lower):
    """Q1(gamma), shape (K, n), per unit pressure_scale: Eq. (6.1) on the undeflected rods, nondimensional (Eq. (5.1))."""
    eps = SOLAR_PRESSURE / (BODY_MASS * orbit_rate(ALTITUDE)[0] ** 2)  # 1/m, Eq. (5.1)
    u = -sun_direction(gamma, beta, lambda0)  # (K, 3): the photons' direction
    axes = lin.axes[0]  # (n, 3): each coordinate's axis at q = 0
    mid = {r: h + np.sign(h[2]) * np.array([0.0, 0.0, HALF / 2]) for r, h in HINGE.items()}
    diam = {"upper": d_upper, "lower": d_lower}
    # Force on each rod, nondimensional: eps d L f(u, t) (f: Eq. (2.2) per unit P and d).
    F = {r: eps * HALF * cylinder_force_per_length(u, [0.0, 0.0, 1.0], diam[r], pressure=1.0) for r in HINGE}
    total = F["upper"] + F["lower"]
    m_total = 1.0 + 2.0 * MU * HALF  # the mass centre is at the origin at q = 0 (the rods are equal in mass)
    Q = np.zeros((gamma.size, len(lin.coordinates)))
    for j, name in enumerate(lin.coordinates):
        e = axes[j]
        if name in JOINTS:
            r = JOINTS[name]
            arm = np.cross(e, mid[r] - HINGE[r])
            dc = MU * HALF / m_total * arm  # the rod's mass centre is its midpoint
            Q[:, j] = F[r] @ arm - total @ dc
        else:  # a hub rotation about the origin moves every point by e x p; dc/dq = e x c = 0
            Q[:, j] = sum(F[r] @ np.cross(e, mid[r]) for r in HINGE)
    return Q


#: pointing_error's samples per orbit (its default); the linear response is sampled at the same anomalies.
SAMPLES = 180


def linear_periodic_response(sc, beta, lambda0, d_upper, d_lower, harmonics=64):
    """The steady response of the linear model to Q1 by harmonic balance: peak |phi|, |theta|, |psi| and the hub's
    largest forcing harmonic; (K - k^2 M + i k (D + G)) X_k = Q_k for k = 0 .. harmonics / 2."""
    lin = linearize(sc, {k: np.atleast_1d(v) for k, v in sc.defaults.items()})
    assert np.abs(lin.trim).max() == 0.0  # q = 0 is the unloaded equilibrium
    M, D, G, K = lin.M[0], lin.D[0], lin.G[0], lin.K[0]
    g = 2.0 * math.pi * np.arange(harmonics) / harmonics
    C = np.fft.rfft(generalized_forces(lin, g, beta, lambda0, d_upper, d_lower), axis=0) / harmonics
    X = np.stack([np.linalg.solve(K - k * k * M + 1j * k * (D + G), C[k]) for k in range(C.shape[0])])
    k = np.arange(C.shape[0])
    weight = np.where((k == 0) | (k == harmonics // 2), 1.0, 2.0)
    fine = np.linspace(0.0, 2.0 * math.pi, SAMPLES + 1)  # where pointing_error samples its last orbit
    x = np.real(np.exp(1j * np.outer(fine, k)) @ (weight[:, None] * X))
    return np.abs(x[:, :3]).max(axis=0), np.abs(C[:, :3]).max(), np.abs(x).max()


def nonlinear(sc, scales, beta, lambda0, **kw):
    """pointing_error of the nonlinear equations, one case per pressure scale, no shadow (the harmonics' forcing)."""
    ph = parse_physical(sc)
    eqs = SolarEquations(nonlinear_equations(sc), ph)
    n = len(scales)
    p = solar_params({k: np.full(n, v) for k, v in sc.defaults.items()}, ph, np.full(n, ALTITUDE), beta=beta,
                     lambda0=lambda0, shadow=False)
    p["srp_eps"] = p["srp_eps"] * np.asarray(scales, float)
    return pointing_error(eqs, p, **kw)


D0 = 0.0127


def test_unequal_rods_first_order_response_is_the_linear_one():
    """Unequal rods (the upper one twice as thick), the sun in general position (beta 0.3, lam0 0.8): the shot
    periodic motion over P is the linear response, to 2 % at pressure_scale 0.01 in each of roll, pitch and yaw, and
    the difference is of order P: it (about) halves from scale 0.02 to 0.01."""
    beta, lam0 = 0.3, 0.8
    sc = two_rods(2 * D0, D0)
    lin_peak, hub_forcing, _ = linear_periodic_response(sc, beta, lam0, 2 * D0, D0)
    assert hub_forcing > 0 and np.all(lin_peak > 0)
    scales = np.array([0.02, 0.01])
    pe = nonlinear(sc, scales, beta, lam0, orbits=2, shoot=2)
    assert pe.periodicity.max() < 1e-10  # the periodic motion itself, not a transient
    ratio = pe.peak / (scales[:, None] * lin_peak)  # (2 scales, 3 axes)
    np.testing.assert_allclose(ratio[1], 1.0, rtol=0.02)
    np.testing.assert_allclose(pe.error / scales, np.max(lin_peak), rtol=0.01)
    # Of order P (the second-order terms over the first-order response): halving P at least nearly halves the
    # difference (measured: by 0.51 in roll, 0.54 in pitch, 0.41 in yaw), down to the integration's 1e-4.
    assert np.all(np.abs(ratio[1] - 1.0) <= 0.6 * np.abs(ratio[0] - 1.0) + 1e-4), ratio
    # First order: halving P halves the peaks (to the same order-P difference).
    np.testing.assert_allclose(pe.peak[0] / pe.peak[1], 2.0, rtol=0.02)


def test_the_objectives_settings_match_the_linear_response_in_pitch():
    """The objective's settings (6 simulated orbits, no shooting, beta = 0: docs/solar.md "Objectives"): unequal rods,
    the light across the rods at gamma = 0. Roll and yaw stay zero (the orbit plane is a mirror plane) and the peak
    pitch over P is the linear response to 2 % at scale 0.01 (measured: +0.85 %, the start's transient left after 6
    orbits, periodicity 5.5e-5 rad against a peak of 2.1e-3 rad, and the order-P terms)."""
    sc = two_rods(2 * D0, D0)
    lin_peak, _, _ = linear_periodic_response(sc, 0.0, 0.0, 2 * D0, D0)
    assert lin_peak[0] < 1e-12 * lin_peak[1] and lin_peak[2] < 1e-12 * lin_peak[1]
    pe = nonlinear(sc, [0.01], 0.0, 0.0)
    assert pe.peak[0, 0] < 1e-9 and pe.peak[0, 2] < 1e-9
    assert pe.error[0] / 0.01 == pytest.approx(lin_peak[1], rel=0.02)


def test_equal_rods_have_no_first_order_body_motion():
    """docs/solar.md section 6: with equal rods the hub's part of Q1 vanishes at every anomaly, so the linear model
    leaves the body still while the rods swing (first order); the body's motion is second order."""
    sc = two_rods(D0, D0)
    lin_peak, hub_forcing, all_peak = linear_periodic_response(sc, 0.3, 0.8, D0, D0)
    assert all_peak > 0  # the rods move
    assert hub_forcing < 1e-14 * all_peak and np.max(lin_peak) < 1e-12 * all_peak


def test_zero_pressure_zero_error_and_halving_quarters_it_on_equal_rods():
    """Invariants: no light, no motion from the unloaded equilibrium (docs/model.md section 8); equal rods, the
    objective's settings (6 orbits, no shooting): halving P divides the peak pitch by 4 (second order, docs/solar.md
    section 6), to 1 % (the transient left after 6 orbits is also proportional to P^2, being started from the trim)."""
    sc = two_rods(D0, D0)
    assert nonlinear(sc, [0.0], 0.3, 0.8, orbits=2).error[0] == 0.0
    pe = nonlinear(sc, [0.02, 0.01], 0.0, 0.0)
    assert pe.error[1] > 0
    assert pe.error[0] / pe.error[1] == pytest.approx(4.0, rel=0.01)


def second_order_response(sc, beta, lambda0, harmonics=64):
    """Peak |phi|, |theta|, |psi| of the first- and second-order periodic responses, per s and per s^2.

    x = s x1 + s^2 x2 + O(s^3) for the radiation scaled by s. Order s: L[x1] = Q(gamma, 0), L the linear model's
    operator M q'' + (D + G) q' + K q. Order s^2: L[x2] = dQ/dq(gamma, 0) x1 - R2(x1), R2 the quadratic part of the
    mechanical equations M(q) q'' - F(q, q') (central differences about q = 0, which leave only the even terms).
    Q and the mechanical equations are the code's (SolarEquations, NonlinearEquations); the expansion and harmonic
    balance replace its trim, simulation, shooting and peak search."""
    ph = parse_physical(sc)
    base = nonlinear_equations(sc)
    eqs = SolarEquations(base, ph)
    H = harmonics
    d = {k: np.full(H, v) for k, v in sc.defaults.items()}
    lin = linearize(sc, {k: np.atleast_1d(v) for k, v in sc.defaults.items()})
    M, D, G, K = lin.M[0], lin.D[0], lin.G[0], lin.K[0]
    g = 2.0 * math.pi * np.arange(H) / H
    p = solar_params(d, ph, np.full(H, ALTITUDE), beta=beta, lambda0=lambda0, shadow=False)
    k = np.arange(H // 2 + 1)
    weight = np.where((k == 0) | (k == H // 2), 1.0, 2.0)

    def solve(F):
        C = np.fft.rfft(F, axis=0) / H
        return np.stack([np.linalg.solve(K - j * j * M + 1j * j * (D + G), C[j]) for j in k])

    def series(X, at, order=0):  # the periodic function and its derivatives in gamma
        return np.real(np.exp(1j * np.outer(at, k)) @ (weight[:, None] * (1j * k[:, None]) ** order * X))

    X1 = solve(eqs.radiation_forces(g, np.zeros((H, lin.M.shape[1])), p))
    q1, v1, a1 = (series(X1, g, o) for o in (0, 1, 2))
    h = 1e-3 / np.abs(q1).max()  # 1e-3 rad: the differences' truncation 1e-6, rounding 1e-10 (relative)

    def mech(sign):
        q, v, a = sign * h * q1, sign * h * v1, sign * h * a1
        return np.einsum("nij,nj->ni", base.mass_matrix(q, d), a) - base.forces(g, q, v, d)

    R2 = (mech(1.0) + mech(-1.0)) / (2.0 * h * h)
    dQ = (eqs.radiation_forces(g, h * q1, p) - eqs.radiation_forces(g, -h * q1, p)) / (2.0 * h)
    X2 = solve(dQ - R2)
    at = np.linspace(0.0, 2.0 * math.pi, SAMPLES + 1)
    return np.abs(series(X1, at)[:, :3]).max(axis=0), np.abs(series(X2, at)[:, :3]).max(axis=0)


def test_equal_rods_second_order_response_is_the_perturbation_one():
    """Equal rods, the sun in general position (beta 0.3, lam0 0.8, so the light never runs along a rod and the
    forcing is smooth): the first-order body motion is zero and the shot periodic motion over P^2 is the
    second-order perturbation's, to 0.1 % at scale 0.01 in roll, pitch and yaw (measured: 2e-5 or less)."""
    sc = two_rods(D0, D0)
    first, second = second_order_response(sc, 0.3, 0.8)
    assert np.all(second > 0) and np.max(first) < 1e-12 * np.max(second)
    scales = np.array([0.02, 0.01])
    pe = nonlinear(sc, scales, 0.3, 0.8, orbits=2, shoot=2)
    assert pe.periodicity.max() < 1e-10
    np.testing.assert_allclose(pe.peak / (scales[:, None] ** 2 * second), 1.0, rtol=1e-3)
