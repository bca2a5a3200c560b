"""Every row of docs/model.md section 7's reference table.

Tolerances: the table quotes the model to the digits shown; we assert to one
unit of the last quoted digit (the table's -0.33853 is -0.3385250 rounded up).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from ggopt.core import inertias
from .paper import evaluate, as_batch
from ggopt.core.analysis.modal import t_half_orbits

from .conftest import design


def _modes(group, d, symmetry=None):
    ms = evaluate(group, d, vectors=True).modes(0)
    return [m for m in ms if symmetry is None or m.symmetry == symmetry]


def test_row1_longitudinal_antisymmetric_pair(longitudinal_fig5):
    """Row 1: s = -0.32368 + 1.70323i (t_half 0.3408, period 0.5871) and
    s = -0.33853 + 1.25378i (t_half 0.3259, period 0.7976)."""
    osc = [m for m in _modes("longitudinal", longitudinal_fig5, "antisymmetric") if m.oscillatory]
    assert len(osc) == 2
    a, b = osc
    assert a.eigenvalue == pytest.approx(-0.32368 + 1.70323j, abs=1e-5)
    assert b.eigenvalue == pytest.approx(-0.33853 + 1.25378j, abs=1e-5)
    assert a.t_half_orbits == pytest.approx(0.3408, abs=1e-4)
    assert a.period_orbits == pytest.approx(0.5871, abs=1e-4)
    assert b.t_half_orbits == pytest.approx(0.3259, abs=1e-4)
    assert b.period_orbits == pytest.approx(0.7976, abs=1e-4)


def test_row1_dampings_cross_at_gamma1_0_4():
    """Row 1 (paper): the two periodic antisymmetric dampings cross at gamma1 = 0.4,
    hence the period jump in Fig. 6. The least-damped one's period jumps there."""
    g = np.array([0.35, 0.45])
    ev = evaluate("longitudinal", design("etkin-longitudinal", b_a=5.0, gamma1=g))
    period = ev.period(symmetry="antisymmetric")
    # Below the crossing the slow (0.80-orbit) mode is least damped, above it the fast one.
    assert period[0] > 0.7 and period[1] < 0.65


def test_row2_least_damped_antisymmetric_is_a_third_orbit(longitudinal_fig5):
    """Row 2: "as little as 1/3 orbit"; model 0.3408."""
    ev = evaluate("longitudinal", longitudinal_fig5)
    assert ev.t_half(symmetry="antisymmetric")[0] == pytest.approx(0.3408, abs=1e-4)


def test_row3_modal_ratio(longitudinal_fig5):
    """Row 3: abs(theta0/alpha0) of the least-damped antisymmetric mode, paper 0.645, model 0.6437."""
    m = _modes("longitudinal", longitudinal_fig5, "antisymmetric")[0]
    assert abs(m.shape["theta"] / m.shape["alpha"]) == pytest.approx(0.6437, abs=1e-4)
    assert m.shape["alpha"] == pytest.approx(m.shape["beta"], abs=1e-12)  # antisymmetric: alpha = beta


def test_row4_symmetric_mode(longitudinal_fig5):
    """Row 4: s = -0.14933 + 1.88560i, t_half 0.7387, and docs/model.md section 6's quadratic
    (B2 - B3) s^2 + G1 s + 3 B1 = 0 in closed form."""
    (m,) = [m for m in _modes("longitudinal", longitudinal_fig5, "symmetric")]
    assert m.eigenvalue == pytest.approx(-0.14933 + 1.88560j, abs=1e-5)
    assert m.t_half_orbits == pytest.approx(0.7387, abs=1e-4)
    assert m.shape["theta"] == 0 and m.shape["alpha"] == -m.shape["beta"]
    p, _ = as_batch(longitudinal_fig5)
    c = inertias(p)
    roots = np.roots([(c.B2 - c.B3)[0], c.G1[0], 3 * c.B1[0]])
    assert m.eigenvalue == pytest.approx(roots[np.argmax(roots.imag)], rel=1e-12)


@pytest.mark.parametrize(
    "b_a, gamma1, expected, tol",
    [
        (5.0, 0.4, 4.2115, 5e-5),  # row 5
        (4.0, 0.1, 15.600, 5e-4),  # row 6: resonance (Fig. 7)
        (7.0, 1.0, 2.0058, 5e-5),  # row 7: the paper's best "about 2"
    ],
)
def test_rows5_7_forced_pitch(b_a, gamma1, expected, tol):
    ev = evaluate("longitudinal", design("etkin-longitudinal", b_a=b_a, gamma1=gamma1))
    assert ev.forced_pitch()[0] == pytest.approx(expected, abs=tol)


def test_row8_best_gamma2_without_coupler():
    """Row 8: etkin-lateral, i_hat 0, b_a 3, bp_a 2.5: t_half 1.3530 at gamma2 = 0.734, period 1.71
    (paper: about 1.35 orbits, period 1.5 to 2 orbits)."""
    def th(g2):
        return evaluate("lateral", design("etkin-lateral", i_hat=0.0, gamma2=g2)).t_half()[0]

    res = minimize_scalar(th, bounds=(0.3, 1.5), method="bounded", options={"xatol": 1e-6})
    assert res.x == pytest.approx(0.734, abs=5e-4)
    assert res.fun == pytest.approx(1.3530, abs=1e-4)
    ev = evaluate("lateral", design("etkin-lateral", i_hat=0.0, gamma2=res.x))
    assert ev.period()[0] == pytest.approx(1.71, abs=5e-3)


def test_row9_fig10_coupler_lowers_t_half():
    """Row 9: b_a 3, bp_a 2.5, gamma2 0.73: 1.353 at i_hat 0, falling to 0.468 at i_hat 0.185."""
    i_hat = np.linspace(0.0, 0.185, 38)
    th = evaluate("lateral", design("etkin-lateral", gamma2=0.73, i_hat=i_hat)).t_half()
    assert th[0] == pytest.approx(1.353, abs=5e-4)
    assert th[-1] == pytest.approx(0.468, abs=5e-4)
    assert np.all(np.diff(th) < 0)  # "falling"
    assert th[-1] < 0.5  # the paper: "to less than 0.5"


def test_row10_point_a(point_a):
    """Row 10: start point A (reconstructed): t_half 0.4680."""
    assert evaluate("lateral", point_a).t_half()[0] == pytest.approx(0.4680, abs=1e-4)


def test_row11_paper_optimum():
    """Row 11: the paper's optimum b_a 3.32, bp_a 3.09, gamma2 0.637, i_hat 0.218 evaluates to 0.3099."""
    d = design("etkin-lateral", b_a=3.32, bp_a=3.09, gamma2=0.637, i_hat=0.218)
    assert evaluate("lateral", d).t_half()[0] == pytest.approx(0.3099, abs=1e-4)


def test_row12_three_axis_pitch_diverges():
    """Row 12: three-axis b_a 4, bp_a 2, gamma1 0.3, gamma2 1.5, i_hat 0.3: pitch diverges,
    s = +0.07035; the lateral group alone has t_half 0.9490."""
    d = design("three-axis", b_a=4.0, bp_a=2.0, gamma1=0.3, gamma2=1.5, i_hat=0.3)
    ev = evaluate("three-axis", d)
    s = ev.least_damped(group="longitudinal")[0]
    assert s == pytest.approx(0.07035, abs=1e-5)
    assert s.imag == 0.0
    assert not ev.stable()[0] and ev.t_half()[0] == np.inf
    assert ev.t_half(group="lateral")[0] == pytest.approx(0.9490, abs=1e-4)
    # docs/model.md: the yaw stabilizers lower B4 below 2 B1, so K is not positive definite.
    c = inertias(as_batch(d)[0])
    assert c.B4[0] < 2 * c.B1[0]


def test_t_half_definition():
    """docs/model.md section 1: t_half = ln 2 / (2 pi sigma); inf for sigma <= 0."""
    s = np.array([-0.1 + 1j, -1.0, 0.0 + 2j, 0.5])
    expected = [np.log(2) / (2 * np.pi * 0.1), np.log(2) / (2 * np.pi), np.inf, np.inf]
    assert t_half_orbits(s) == pytest.approx(expected, rel=1e-15)
