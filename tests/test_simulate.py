"""Nonlinear simulation (docs/simulate.md; docs/model.md sections 3 and 8).

Sources: the rigid body's analytic libration frequency sqrt(3 sigma_p) and
forced amplitude 2e/(3 sigma_p - 1) (docs/model.md section 8); the paper's
linear equations (docs/model.md section 3) as an independent formulation of
the three-axis rigid body linearized; the Jacobi integral (an invariant at
e = 0; it can only decrease with dampers); the energy separatrix of the
pendulum (tumbling).
"""

from __future__ import annotations

import numpy as np
import pytest

from .paper import PAPER, evaluate, systems, as_batch, validate
from ggopt.core.analysis.simulate import (
    LinearEquations, RigidBodyEquations, SimulationError, group_equations, measure_decay, mode_state,
    named_state,
    rigid_params, simulate, state_jacobian, steady_amplitude,
)

from .conftest import COMPILED, design
from .oracles import linearize

SIGMA = np.array([0.5, 0.8, 1.0])


def _pitch(sigma):
    """A rigid body with sigma_p = (A - C)/B = sigma (B = C = 1)."""
    return RigidBodyEquations("pitch"), rigid_params(1.0 + np.asarray(sigma), 1.0, 1.0)


def test_rigid_libration_is_sqrt_3_sigma():
    """docs/model.md section 8: small pitch libration at sqrt(3 sigma_p) per rad, i.e. a period of
    1/sqrt(3 sigma_p) orbits. At 0.1 deg the nonlinear shift is ~ (0.0035)^2/16 = 8e-7: assert 1e-5."""
    eq, p = _pitch(SIGMA)
    lin = linearize(eq, p)
    sim = simulate(eq, p, mode_state(lin, 0, np.radians(0.1)), orbits=3)
    d = measure_decay(sim, lin)
    np.testing.assert_allclose(d.period, 1.0 / np.sqrt(3 * SIGMA), rtol=1e-5)
    assert np.all(np.isinf(d.t_half))  # undamped: no decay
    np.testing.assert_allclose(lin.eigenvalues[:, 0].imag, np.sqrt(3 * SIGMA), rtol=1e-9)


def test_rigid_forced_amplitude_small_e():
    """docs/model.md section 8: at small e the forced pitch amplitude is 2e/(3 sigma_p - 1). Started on the
    linear steady state e Im(Q e^{i gamma}), the exact-orbit run stays near it: amplitude/e within 2 %
    at e = 0.001 (no damping, so the start's error persists as a small free libration)."""
    eq, p = _pitch(SIGMA)
    lin = linearize(eq, p)
    e = 1e-3
    Q = lin.forced()
    x0 = np.concatenate([e * Q.imag, e * Q.real], axis=1)  # q = e Im(Q), q' = e Re(Q) at gamma = 0
    sim = simulate(eq, p, x0, orbits=3, e=e)
    np.testing.assert_allclose(steady_amplitude(sim, last_orbits=3) / e, 2 / (3 * SIGMA - 1), rtol=0.02)
    # and the linearization's own forcing is the first-order one, -2 e sin(gamma) B (section 3)
    np.testing.assert_allclose(lin.F, -2.0 * p["B"][:, None] + 0j, atol=1e-8)


def test_three_axis_rigid_body_linearizes_to_the_papers_equations():
    """docs/model.md section 3 with no rods (A1 = A2 = A3 = 0): pitch B theta'' + 3 (A - C) theta = -2 e sin
    gamma B; roll A phi'' - E psi' + 4 (A - E) phi = 0; yaw C psi'' + E phi' + (C - E) psi = 0 with
    E = A - B + C. Independent of the hand-derived Euler equations (differenced, the oracle, to 1e-7) and of
    the multibody derivation (the exact linearization of rigid_spacecraft, used by `simulate --model rigid`, 1e-12)."""
    from ggopt.core.analysis.simulate import rigid_spacecraft
    from ggopt.core.spacecraft.linear import linearize as exact

    A, B, C = np.array([0.5, 0.7]), np.array([0.6, 0.9]), np.array([0.3, 0.4])
    lin = linearize(RigidBodyEquations("three-axis"), rigid_params(A, B, C))
    ex = exact(rigid_spacecraft(), rigid_params(A, B, C))
    E = A - B + C
    z = np.zeros_like(A)
    K = np.stack([np.stack([4 * (A - E), z, z], -1), np.stack([z, 3 * (A - C), z], -1), np.stack([z, z, C - E], -1)], 1)
    D = np.stack([np.stack([z, z, -E], -1), np.stack([z, z, z], -1), np.stack([E, z, z], -1)], 1)
    M = np.stack([np.stack([A, z, z], -1), np.stack([z, B, z], -1), np.stack([z, z, C], -1)], 1)
    for L, tol in ((lin, 1e-7), (ex, 1e-12)):
        np.testing.assert_allclose(L.M, M, atol=1e-12)
        np.testing.assert_allclose(L.K, K, atol=tol)
        np.testing.assert_allclose(L.D + L.G, D, atol=tol)  # no damper: D = 0, the gyroscopic G
        np.testing.assert_allclose(L.F, np.stack([z, -2 * B, z], -1) + 0j, atol=tol)


def test_jacobi_integral_conserved_without_damping():
    """The Jacobi integral is a constant of the motion at e = 0 without damping (docs/model.md section 8):
    a 20 deg three-axis rigid libration (B > A > C, the stable Lagrange ordering) at
    rtol 1e-10 drifts by less than 1e-8 of its value (3 orbits)."""
    eq = RigidBodyEquations("three-axis")
    p = rigid_params(0.5, 0.6, 0.3)
    x0 = named_state(eq.coordinates, {"phi": np.radians(20), "theta": np.radians(-15), "psi": np.radians(10),
                                      "psi'": 0.05})
    sim = simulate(eq, p, x0, orbits=3)
    assert not sim.tumbled[0]
    assert sim.jacobi_drift[0] < 1e-8
    assert abs(sim.jacobi[0, 0]) > 0.01  # a real motion, not rest


def test_jacobi_only_decreases_with_damping():
    """With hinge dampers dJ/dgamma = -q'.D_sym.q' <= 0 (the gyroscopic part does no work,
    docs/model.md section 3). The paper's pitch equations (b_a 7, gamma1 1.0): J never rises by more
    than the integration error (1e-9 of J0), and over 3 orbits (about 1.5 of the mode's t_half) it
    falls below J0/4 (energy goes as amplitude^2: 2^(-2 * 1.5) = 1/8)."""
    d = design("etkin-longitudinal", b_a=7.0, gamma1=1.0)
    params, _ = as_batch(d)
    validate(params)
    eq = LinearEquations(systems("longitudinal", params))
    lin = linearize(eq, {"n": np.zeros(1)})
    sim = simulate(eq, {"n": np.zeros(1)}, mode_state(lin, 0, np.radians(5)), orbits=3)
    J = sim.jacobi[0]
    assert np.max(np.diff(J)) <= 1e-9 * J[0]
    assert J[-1] < J[0] / 4


@pytest.mark.parametrize("group,preset,over", [
    ("longitudinal", "etkin-longitudinal", dict(b_a=5.0, gamma1=0.4)),
    ("longitudinal", "etkin-longitudinal", dict(b_a=7.0, gamma1=1.0)),
    ("lateral", "etkin-lateral", dict(b_a=3.0, bp_a=2.5, gamma2=0.73, i_hat=0.185)),
])
def test_decay_measurement_gives_the_eigenvalue(group, preset, over):
    """The measured t_half and period (a time integration and a least-squares fit of the projection on
    the least-damped mode) against the modal solver's (docs/model.md section 7: point A is 0.4680,
    b_a 5 gamma1 0.4 is 0.3408): an independent formulation, to 1 % as the issue asks."""
    d = design(preset, **over)
    ev = evaluate(group, d)
    params, _ = as_batch(d)
    eq = LinearEquations(systems(group, params))
    p = {"n": np.zeros(1)}
    lin = linearize(eq, p)
    sim = simulate(eq, p, mode_state(lin, 0, np.radians(1)), orbits=4)
    m = measure_decay(sim, lin)
    np.testing.assert_allclose(m.t_half, ev.t_half(), rtol=0.01)
    np.testing.assert_allclose(m.period, ev.period(), rtol=0.01)


def test_tumbling_is_a_result_with_its_time():
    """A rigid pendulum in pitch goes over the top when (1/2) B theta'^2 > (3/2)(A - C), i.e. theta'(0) >
    sqrt(3 sigma_p) from theta = 0 (the energy separatrix): at 1.05 times that it tumbles (crossing
    85 deg within the first orbit), at 0.95 (at most 71.8 deg) it does not."""
    eq, p = _pitch([1.0, 1.0])
    w = np.sqrt(3.0)
    x0 = np.array([[0.0, 1.05 * w], [0.0, 0.95 * w]])
    sim = simulate(eq, p, x0, orbits=2)
    assert sim.tumbled.tolist() == [True, False]
    assert 0 < sim.tumble_orbit[0] < 1.0
    assert np.isnan(sim.tumble_orbit[1])
    assert np.isnan(sim.x[0, -1]).all() and np.isfinite(sim.x[1, -1]).all()


def test_batch_equals_one_by_one():
    """Invariant: a stacked batch integrates each design as alone (tolerances scaled by 1/sqrt(N))."""
    eq, p = _pitch(SIGMA)
    x0 = np.array([[0.2, 0.0], [0.1, 0.3], [-0.3, 0.1]])
    both = simulate(eq, p, x0, orbits=1, e=0.05)
    for i in range(3):
        one = simulate(eq, {k: v[i:i + 1] for k, v in p.items()}, x0[i:i + 1], orbits=1, e=0.05)
        np.testing.assert_allclose(both.x[i], one.x[0], atol=1e-8)


@pytest.mark.parametrize("method", ["complex", "central"])
def test_jacobian_methods_agree_with_the_analytic_one(method):
    """The variational equations' Jacobian: complex step to 1e-12, central differences to 1e-8
    (relative), against the pitch equation's analytic derivative (docs/model.md section 8)."""
    eq, p = _pitch(SIGMA)
    X = np.array([[0.4, -0.2], [1.0, 0.5], [-0.7, 0.1]])
    Ja, used = state_jacobian(eq, p, 0.3, "auto")
    assert used == "analytic"
    J, _ = state_jacobian(eq, p, 0.3, method)
    tol = 1e-12 if method == "complex" else 1e-8
    np.testing.assert_allclose(J(1.1, X), Ja(1.1, X), atol=tol * 3)
    eq3 = RigidBodyEquations("three-axis")
    p3 = rigid_params(0.5, 0.6, 0.3)
    X3 = np.array([[0.3, -0.2, 0.4, 0.1, 0.2, -0.1]])
    Jc, auto = state_jacobian(eq3, p3, 0.2, "auto")
    assert auto == "complex"
    Jd, _ = state_jacobian(eq3, p3, 0.2, "central")
    np.testing.assert_allclose(Jd(0.5, X3), Jc(0.5, X3), atol=1e-8)


@pytest.mark.parametrize("kw,word", [
    (dict(orbits=-1.0), "orbits"), (dict(orbits=float("nan")), "orbits"), (dict(orbits=float("inf")), "orbits"),
    (dict(orbits=1.0, e=1.0), "eccentricity"), (dict(orbits=1.0, e=-0.1), "eccentricity"),
    (dict(orbits=1.0, method="RK4"), "method"), (dict(orbits=1.0, rtol=0.5), "rtol"),
])
def test_bad_input_names_the_parameter(kw, word):
    """Bad input: a one-line SimulationError (a ValueError) naming the parameter and its valid range."""
    eq, p = _pitch([0.5])
    with pytest.raises(SimulationError, match=word) as info:
        simulate(eq, p, np.zeros((1, 2)), **kw)
    assert isinstance(info.value, ValueError) and "valid" in str(info.value)


def test_unknown_coordinate_and_mode_out_of_range():
    """Bad input: an unknown coordinate in an initial state, a mode number out of range."""
    eq, p = _pitch([0.5])
    with pytest.raises(SimulationError, match="'thetaa'.*did you mean 'theta'"):
        named_state(eq.coordinates, {"thetaa": 0.1})
    with pytest.raises(SimulationError, match="mode = 2 is out of range; valid: 1 to 1"):
        mode_state(linearize(eq, p), 1, 0.1)


def _batch(designs):
    d = {k: np.array([x[k] for x in designs]) for k in designs[0]}
    params, _ = as_batch(d)
    validate(params)
    return d, params


@pytest.mark.parametrize("group,designs", [
    ("longitudinal", [design("etkin-longitudinal", b_a=5.0, gamma1=0.4), design("etkin-longitudinal", b_a=7.0, gamma1=1.0),
                      design("etkin-longitudinal", b_a=3.0, gamma1=0.2)]),
    ("lateral", [design("etkin-lateral", b_a=3.0, bp_a=2.5, gamma2=0.73, i_hat=0.185),
                 design("etkin-lateral", b_a=3.0, bp_a=2.5, gamma2=0.734, i_hat=0.0)]),
])
@COMPILED
def test_nonlinear_small_amplitude_decay_is_the_linear_one(group, designs):
    """The issue's check: a 1 deg free decay of the paper's spacecraft in a circular orbit, simulated with
    the multibody nonlinear equations, gives the linear t_half and period (the modal solver; docs/model.md
    section 7: point A 0.4680, Fig. 10's i_hat 0 design 1.353) to 1 %. Several designs in one batch."""
    d, params = _batch(designs)
    eq, p = group_equations(group, params, spacecraft=PAPER)
    lin = linearize(eq, p)
    sim = simulate(eq, p, mode_state(lin, 0, np.radians(1)), orbits=1, rtol=1e-8)
    m = measure_decay(sim, lin)
    ev = evaluate(group, d)
    np.testing.assert_allclose(m.t_half, ev.t_half(), rtol=0.01)
    np.testing.assert_allclose(m.period, ev.period(), rtol=0.01)


def test_start_outside_the_well_is_a_tumble_at_once():
    """A start with a hub angle beyond the tumbling limit (85 deg) is reported tumbled at orbit 0."""
    eq, p = _pitch([1.0])
    sim = simulate(eq, p, np.array([[np.radians(100), 0.0]]), orbits=1)
    assert sim.tumbled[0] and sim.tumble_orbit[0] == 0.0


@pytest.mark.parametrize("name, group, model", [
    ("etkin-lateral", "lateral", "nonlinear"), ("three-axis", "three-axis", "nonlinear"),
    ("etkin-longitudinal", "longitudinal", "rigid"), ("three-axis", "lateral", "rigid"),
    ("damped-boom", "three-axis", "linear"), ("skewed-hinges", "three-axis", "nonlinear"),
])
@COMPILED
def test_the_exact_linearization_of_the_simulated_equations_matches_the_difference_oracle(name, group, model):
    """eqs.linearize (the exact linearization of the simulated equations, restricted to their coordinates) equals
    the finite-difference linearization of the very equations simulated (tests/oracles.py: complex step for
    M^-1 K and M^-1 (D + G), O(h^2) differences in e): M to 1e-12, K, D + G to 1e-7 relative, the forcing
    to 1e-7; the eigenvalues (what mode_state, measure_decay and linear_prediction use) to 1e-7."""
    from ggopt.configs.spacecraft import load_spacecraft
    from ggopt.core.analysis.simulate import design_params

    sc = load_spacecraft(name)
    p = design_params(sc.defaults, sc)
    eqs, ep = group_equations(group, p, model, spacecraft=sc)
    lin = eqs.linearize(ep)
    oracle = linearize(eqs, ep)
    assert lin.coordinates == oracle.coordinates == tuple(eqs.coordinates)
    scale = np.abs(lin.M).max()
    np.testing.assert_allclose(lin.M, oracle.M, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(lin.K, oracle.K, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(lin.D + lin.G, oracle.D + oracle.G, rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(lin.F, oracle.F, rtol=0, atol=1e-7 * max(1.0, np.abs(lin.F).max()))
    np.testing.assert_allclose(lin.eigenvalues, oracle.eigenvalues, rtol=0, atol=1e-7)
