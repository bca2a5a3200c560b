"""The body's shadow on the rods (docs/solar.md section 6): a sphere of hub_radius casting a cylindrical shadow."""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.solar import parse_physical
from ggopt.configs.spacecraft import spacecraft_from_dict
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.solar import SolarEquations, body_shadow_interval, solar_params, trim

LENGTH, HUB = 5.0, 2.0  # a = 5 m and a hub sphere of 2 m: R = 0.4 a
R = HUB / LENGTH


def beam(x0, x1, diameter=0.0127, hub_radius=HUB):
    """A body (the hub sphere) with one rod fixed along x at z = 1 (a), from x0 to x1."""
    data = {
        "parameters": {"mu": {"value": 1e-12}},  # light: the beam barely moves the mass centre (Eq. (6.1)'s dc/dq)
        "physical": {"body_mass": 30.0, "length": LENGTH, "hub_radius": hub_radius, "rod": {"diameter": diameter}},
        "body": [{"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [1, 1, 1]}}]},
                 {"name": "rod", "parent": "body", "hinge": [0, 0, 1], "joint": "fixed",
                  "parts": [{"rod": {"from": [x0, 0, 0], "to": [x1, 0, 0], "mass_per_length": "mu"}}]}],
    }
    return spacecraft_from_dict(data, "beam")


def forces(sc, lambda0, body_shadow):
    """The generalized radiation forces on the hub at rest, sun in the pitch plane at lambda0 (Eq. (5.2))."""
    ph = parse_physical(sc)
    eqs = SolarEquations(nonlinear_equations(sc), ph)
    p = solar_params(dict(sc.defaults), ph, 6437.0, lambda0=lambda0, shadow=False, body_shadow=body_shadow)
    return eqs.radiation_forces(0.0, np.zeros((1, eqs.n)), p)


SUN_BELOW = -math.pi / 2  # s = (0, 0, -1): photons travel along +z, so the shadow lies at z > 0 (the beam's side)


def test_interval_is_the_chord_of_the_shadow_cylinder():
    """Analytic geometry: a segment across the shadow's axis at distance y has the chord 2 sqrt(R^2 - y^2)."""
    s = np.array([[0.0, 0.0, -1.0]])
    for y in (0.0, 0.3):
        lo, hi = body_shadow_interval(np.array([[-1.0, y, 1.0]]), np.array([[2.0, 0.0, 0.0]]), np.zeros((1, 3)), R, s)
        half = math.sqrt(R**2 - y**2) / 2.0  # in the segment's parameter (length 2)
        assert lo[0] == pytest.approx(0.5 - half, abs=1e-14) and hi[0] == pytest.approx(0.5 + half, abs=1e-14)
    # in front of the body (towards the sun), beside the cylinder, or along the sun line behind it
    lo, hi = body_shadow_interval(np.array([[-1.0, 0.0, -1.0]]), np.array([[2.0, 0.0, 0.0]]), np.zeros((1, 3)), R, s)
    assert hi[0] <= lo[0]
    lo, hi = body_shadow_interval(np.array([[-1.0, 0.5, 1.0]]), np.array([[2.0, 0.0, 0.0]]), np.zeros((1, 3)), R, s)
    assert hi[0] <= lo[0]
    lo, hi = body_shadow_interval(np.array([[0.0, 0.1, -1.0]]), np.array([[0.0, 0.0, 3.0]]), np.zeros((1, 3)), R, s)
    assert lo[0] == pytest.approx(1.0 / 3.0, abs=1e-14) and hi[0] == 1.0  # shaded from z = 0 on


def test_a_rod_directly_behind_the_body_gets_no_force():
    """The beam lies wholly inside the shadow (0.05 <= x <= 0.35 < R): its forces are those of the hub sphere alone."""
    shaded = forces(beam(0.05, 0.35), SUN_BELOW, True)
    hub_only = forces(beam(0.05, 0.35, diameter=0.0), SUN_BELOW, False)
    lit = forces(beam(0.05, 0.35), SUN_BELOW, False)
    np.testing.assert_allclose(shaded, hub_only, rtol=0, atol=1e-15)
    assert np.max(np.abs(lit - hub_only)) > 1e-6  # the test can fail: lit, the beam is pushed


def test_a_rod_beside_the_body_or_in_front_of_it_gets_the_full_force():
    """Beside the cylinder (x from 0.5 > R) or between the sun and the body: the shadow changes nothing
    (to rounding, 1e-14 relative: the resultant's point is computed as pa + d/2 instead of (pa + pb)/2)."""
    for rod, lam in (((0.5, 1.5), SUN_BELOW), ((0.05, 0.35), -SUN_BELOW)):
        on, off = forces(beam(*rod), lam, True), forces(beam(*rod), lam, False)
        assert np.max(np.abs(off)) > 1e-6
        np.testing.assert_allclose(on, off, rtol=1e-14, atol=0)


def test_a_partly_shaded_rod_is_its_lit_part():
    """An independent formulation: the beam from 0 to 1.2 with the shadow is the beam from R to 1.2 without it
    (the same uniform load on the lit part, acting at its centroid), to 1e-9 relative: the two beams' masses
    (1e-12 m_b/a per a) differ, which moves the mass centre by about 1e-12 a (1.2e-10 relative, measured)."""
    np.testing.assert_allclose(forces(beam(0.0, 1.2), SUN_BELOW, True), forces(beam(R, 1.2), SUN_BELOW, False),
                               rtol=1e-9, atol=1e-15)


def pair(hub_radius):
    """Two rods up and down on universal hinges at z = -+1 (a), with a hub sphere."""
    bodies = [{"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [0.4, 0.5, 0.3]}}]}]
    for name, sgn, cs in (("upper", -1, ["alpha", "kappa"]), ("lower", 1, ["beta", "lam"])):
        bodies.append({"name": name, "parent": "body", "hinge": [0, 0, sgn], "joint": "universal", "axes": ["y", "x"],
                       "coordinates": cs, "damping": [0.3, 0.3],
                       "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, 6 * sgn], "mass_per_length": "mu"}}]})
    data = {"parameters": {"mu": {"value": 0.0025}},
            "physical": {"body_mass": 34.0, "length": 5.0, "hub_radius": hub_radius, "rod": {"diameter": 0.0127}},
            "body": bodies}
    return spacecraft_from_dict(data, "pair")


def test_sun_across_the_rods_the_trim_is_unchanged_when_the_body_does_not_shade():
    """Light across the rods (lam0 = 0, docs/solar.md section 7): the shadow runs along -x from the hub, 0.1 a wide,
    and the rods start 1 a above and below it, so the trim (a large tilt at 20,000 km) is the same to 1e-12 rad."""
    sc = pair(0.5)
    ph = parse_physical(sc)
    eqs = SolarEquations(nonlinear_equations(sc), ph)
    args = (dict(sc.defaults), ph, 20_000.0)
    on = trim(eqs, solar_params(*args, shadow=False, body_shadow=True))
    off = trim(eqs, solar_params(*args, shadow=False))
    assert on.exists.all() and math.degrees(off.angle[0]) > 10.0
    np.testing.assert_allclose(on.q, off.q, rtol=0, atol=1e-12)


def test_cli_body_shadow_flag():
    """--body-shadow reaches the library: on typical-rod (no hub sphere) it changes nothing, and JSON records it."""
    import json

    res = [CliRunner().invoke(cli, ["solar", "trim", "--altitude", "6437", "--format", "json", *flag])
           for flag in ((), ("--body-shadow",))]
    assert all(r.exit_code == 0 for r in res), res[1].output
    off, on = (json.loads(r.output) for r in res)
    assert on["body_shadow"] is True and off["body_shadow"] is False
    assert on["trim"][0]["trim_deg"] == off["trim"][0]["trim_deg"]
    table = CliRunner().invoke(cli, ["solar", "trim", "--altitude", "6437", "--body-shadow"])
    assert table.exit_code == 0, table.output  # the table prints the trim with 2 decimals (13.00, section 9)
    assert f"{on['trim'][0]['trim_deg']:.2f}" in table.output.splitlines()[-1]
