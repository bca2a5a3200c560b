"""Floquet stability of the periodic motion (docs/simulate.md; docs/model.md sections 1, 3 and 8).

Sources: at e = 0 the multipliers are exp(2 pi s) of the modal solver's
eigenvalues (an independent formulation); Liouville's formula with the trace
known in closed form; the first-order forced response (K - M + iD) Q = F
(docs/model.md section 3); Beletsky's equation at sigma_p = 1 (stable to
about e = 0.35, where tr crosses -2, then unstable to about 0.43,
docs/model.md section 8); the rigid body's 2e/(3 sigma_p - 1).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from .paper import as_batch, evaluate, systems, validate
from ggopt.core.analysis.floquet import FloquetError, floquet, periodic_solution, stability_chart
from ggopt.core.analysis.simulate import LinearEquations, RigidBodyEquations, rigid_params

from .conftest import design


def _linear(group, d):
    params, _ = as_batch(d)
    validate(params)
    return LinearEquations(systems(group, params)), {"n": np.zeros(1)}


def _match(rho, target):
    """max over rho of the distance to the nearest of target (as multisets, both (m,))."""
    return max(np.min(np.abs(target - r)) for r in rho)


@pytest.mark.parametrize("group,preset,over", [
    ("longitudinal", "etkin-longitudinal", dict(b_a=5.0, gamma1=0.4)),
    ("lateral", "etkin-lateral", dict(b_a=3.0, bp_a=2.5, gamma2=0.73, i_hat=0.185)),
])
def test_floquet_at_e0_equals_the_eigenvalues(group, preset, over):
    """docs/model.md section 8: at e = 0, rho = exp(2 pi s) for every eigenvalue s of the circular orbit
    (the modal solver, docs/model.md section 1), to 1e-8; t_half from |rho|max equals the modal t_half."""
    eq, p = _linear(group, design(preset, **over))
    ev = evaluate(group, design(preset, **over))
    fl = floquet(eq, p, 0.0)
    target = np.exp(2 * np.pi * ev.eigenvalues()[0])
    assert _match(fl.multipliers[0], target) < 1e-8
    assert _match(target, fl.multipliers[0]) < 1e-8
    assert fl.t_half[0] == pytest.approx(ev.t_half()[0], rel=1e-7)
    assert fl.stability[0] == "stable"


def test_floquet_at_e0_rigid_pitch():
    """The rigid pendulum: rho = exp(+-2 pi i sqrt(3 sigma_p)) on the unit circle (marginal), docs/model.md
    section 8, to 1e-9."""
    sigma = np.array([0.5, 0.9])
    fl = floquet(RigidBodyEquations("pitch"), rigid_params(1 + sigma, 1.0, 1.0), 0.0)
    for i, s in enumerate(sigma):
        w = np.sqrt(3 * s)
        assert _match(fl.multipliers[i], np.exp(2j * np.pi * np.array([w, -w]))) < 1e-9
    assert list(fl.stability) == ["marginal", "marginal"]


def test_liouville_damped_linear():
    """Liouville: det Phi = exp(int tr J) and, for the paper's pitch equations, tr J = -tr(M^-1 D) is
    constant, so det Phi = exp(-2 pi tr(M^-1 D)) in closed form; both to 1e-8 relative, at e = 0.05."""
    d = design("etkin-longitudinal", b_a=7.0, gamma1=1.0)
    eq, p = _linear("longitudinal", d)
    fl = floquet(eq, p, 0.05)
    exact = np.exp(-2 * np.pi * np.trace(np.linalg.solve(eq.M[0], eq.D[0])))
    assert fl.det[0] == pytest.approx(exact, rel=1e-8)
    assert fl.liouville[0] == pytest.approx(exact, rel=1e-8)
    # and the first-order periodic solution is the forced response (K - M + iD) Q = F (section 3)
    assert fl.pitch_amplitude[0] / 0.05 == pytest.approx(evaluate("longitudinal", d).forced_pitch()[0], rel=1e-5)


def test_liouville_exact_orbit():
    """Beletsky's equation: tr J = 2 e sin(gamma) / (1 + e cos gamma) integrates to 0 over an orbit, so the
    monodromy is area-preserving, det Phi = 1, at e = 0.3 (docs/model.md section 8); to 1e-8."""
    fl = floquet(RigidBodyEquations("pitch"), rigid_params(2.0, 1.0, 1.0), 0.3, step=0.05)
    assert fl.det[0] == pytest.approx(1.0, abs=1e-8)
    assert fl.liouville[0] == pytest.approx(1.0, abs=1e-8)


def test_periodic_amplitude_tends_to_first_order_like_e():
    """At small e the periodic pitch amplitude over e tends to 2/(3 sigma_p - 1) (docs/model.md section 8),
    and the difference shrinks at least like e. In fact like e^2: e -> -e is the shift gamma -> gamma + pi
    of the equations, so theta(gamma; e) = e theta1 + e^2 theta2 + ... with theta2 of even harmonics only,
    which cancel in the peak-to-peak; halving e quarters the difference (ratio 4 within 5 %)."""
    sigma = np.array([0.6, 1.0])
    eq, p = RigidBodyEquations("pitch"), rigid_params(1 + sigma, 1.0, 1.0)
    lin = 2 / (3 * sigma - 1)
    d1 = floquet(eq, p, 0.01).pitch_amplitude / 0.01 - lin
    d2 = floquet(eq, p, 0.005).pitch_amplitude / 0.005 - lin
    assert np.all(np.abs(d1) < 0.02 * lin)
    np.testing.assert_allclose(d1 / d2, 4.0, rtol=0.05)


def test_beletsky_sigma1_boundaries():
    """docs/model.md section 8: at sigma_p = 1 the odd periodic solution is stable up to about e = 0.35
    (tr Phi crosses -2) and unstable to about 0.43. Assert the sign of tr + 2 on either side of both."""
    e = np.array([0.0, 0.1, 0.2, 0.3, 0.33, 0.37, 0.40, 0.42, 0.44])
    ch = stability_chart([1.0], e)
    tr = ch.trace[0]
    assert tr[0] == pytest.approx(2 * np.cos(2 * np.pi * np.sqrt(3)), abs=1e-8)  # e = 0: rho = exp(2 pi i sqrt 3)
    assert ch.stable[0].tolist() == [True, True, True, True, True, False, False, False, True]


def test_newton_failure_names_the_eccentricity():
    """Bad input (issue): near the 3 sigma_p = 1 resonance the continuation fails; strict mode says at which e
    and from which e it was continued; non-strict returns converged False (a result).

    The target is e = 0.05, one continuation step (0.05): the default start's Newton at the target from the
    linear forced motion fails there as at e = 0.2, then the continuation from e = 0 halves its step to
    0.0125 and fails there, as from 0.2 (the same two paths; measured: failed at 0.0125, reached 0, for
    both targets). Each Newton shot near the resonance integrates a large motion, so the shot at 0.2 cost
    3x the one at 0.05."""
    eq, p = RigidBodyEquations("pitch"), rigid_params(1 + 0.34, 1.0, 1.0)
    ps = periodic_solution(eq, p, 0.05, step=0.05, max_iter=5, min_step=0.01)
    assert not ps.converged[0] and 0 < ps.failed_at_e[0] <= 0.05 and ps.reached_e[0] < ps.failed_at_e[0]
    # Strict, from the continuation directly: the default start first tries Newton at the target from the
    # linear forced motion (most of this test's cost, near the resonance), fails as above, then runs the same
    # continuation from e = 0 that start="continuation" runs; the error names the same eccentricities.
    failed, reached = (re.escape(f"{v:.6g}") for v in (ps.failed_at_e[0], ps.reached_e[0]))
    with pytest.raises(FloquetError, match=rf"Newton failed at e = {failed}, continued from e = 0 to e = {reached};"):
        periodic_solution(eq, p, 0.05, step=0.05, max_iter=5, min_step=0.01, strict=True, start="continuation")


def test_elliptic_objectives_are_registered_and_not_in_every_objective(monkeypatch):
    """The registry holds t_half_elliptic and pitch_amplitude (docs/simulate.md) by name, out of "every
    objective" (they integrate the equations). Through the linear equations (monkeypatched, for speed) the
    pitch amplitude is docs/model.md section 3's forced response |theta0|/e times e, in degrees (1e-5), and
    t_half_elliptic the circular orbit's t_half (the first-order equations' monodromy does not depend on e)."""
    import ggopt.core.analysis.simulate as sim_mod
    from ggopt.core import get_objective, objectives_for
    from .paper import evaluate

    names = [o.name for o in objectives_for("longitudinal")]
    assert "pitch_amplitude" not in names and "t_half_elliptic" not in names
    assert "pitch_amplitude" in [o.name for o in objectives_for("longitudinal", expensive=True)]
    real = sim_mod.group_equations
    monkeypatch.setattr(sim_mod, "group_equations", lambda g, p, model="nonlinear", **kw: real(g, p, "linear", spacecraft=kw["spacecraft"], damped=kw.get("damped", True)))
    ev = evaluate("longitudinal", design("etkin-longitudinal", b_a=np.array([7.0, 5.0]), gamma1=np.array([1.0, 0.4])))
    amp = get_objective("pitch_amplitude", "longitudinal")(ev)
    np.testing.assert_allclose(amp, np.degrees(ev.forced_pitch() * 0.012), rtol=1e-5)
    np.testing.assert_allclose(get_objective("t_half_elliptic", "longitudinal")(ev), ev.t_half(), rtol=1e-7)
