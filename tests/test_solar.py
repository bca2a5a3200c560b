"""Solar radiation on whole spacecraft descriptions (docs/solar.md sections 5-8)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.solar import parse_physical
from ggopt.configs.spacecraft import load_spacecraft, spacecraft_from_dict
from ggopt.core.errors import ConfigError, GGoptError
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.radiation import SOLAR_PRESSURE, in_cylindrical_shadow, rod_trim, rod_trim_closed_form
from ggopt.core.environment.solar import (LAMBDA_KEY, R_EARTH, SolarEquations, SolarError, in_earth_shadow, orbit_rate,
                              pointing_error, solar_params, sun_direction, trim)

from .conftest import COMPILED

RNG = np.random.default_rng(13)


def one_rod(hinge=1.0, L=6.0, mu=1e-9, k=0.0, joint="revolute", body_mass=30.0, length=5.0, diameter=0.0127,
            optics=None):
    """A massive body (inertia 1) with one rod hanging towards the Earth from z = hinge (a)."""
    rod = {"diameter": diameter, **(optics or {})}
    axes = {"revolute": ["y"], "universal": ["y", "x"], "fixed": []}[joint]
    coords = ["alpha", "kappa"][:len(axes)]
    data = {
        "parameters": {"L": {"value": L}, "mu": {"value": mu}, "k": {"value": k}},
        "physical": {"body_mass": body_mass, "length": length, "spring": "k", "rod": rod},
        "body": [
            {"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [1, 1, 1]}}]},
            {"name": "rod", "parent": "body", "hinge": [0, 0, hinge], "joint": joint, "axes": axes,
             "coordinates": coords, "damping": [0.5] * len(axes), "stiffness": ["k"] * len(axes),
             "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, "L"], "mass_per_length": "mu"}}]},
        ],
    }
    return spacecraft_from_dict(data, "one-rod")


def symmetric(mu=0.0025, fixed=False, k=0.0):
    """Two equal rods up and down on universal hinges (the paper's pitch-roll pair), no yaw rods."""
    joint = {"joint": "fixed"} if fixed else {"joint": "universal", "axes": ["y", "x"], "damping": [0.3, 0.3],
                                              "stiffness": ["k", "k"]}
    bodies = [{"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [0.4, 0.5, 0.3]}}]}]
    for name, sgn, cs in (("upper", -1, ["alpha", "kappa"]), ("lower", 1, ["beta", "lam"])):
        b = {"name": name, "parent": "body", "hinge": [0, 0, sgn], **joint,
             "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, 6 * sgn], "mass_per_length": "mu"}}]}
        if not fixed:
            b["coordinates"] = cs
        bodies.append(b)
    data = {"parameters": {"mu": {"value": mu}, "k": {"value": k}},
            "physical": {"body_mass": 34.0, "length": 5.0, "spring": "k",
                         "rod": {"diameter": 0.0127, "absorbed": 0.6, "specular": 0.3, "diffuse": 0.1}},
            "body": bodies}
    return spacecraft_from_dict(data, "symmetric" + ("-rigid" if fixed else ""))


def equations(sc):
    return SolarEquations(nonlinear_equations(sc), parse_physical(sc))


# -- the physical scale, units and geometry ---------------------------------------

def test_orbit_rate_is_keplerian():
    """docs/solar.md section 1: omega_0^2 = mu / (R_E + h)^3; the synchronous altitude gives one turn per sidereal day."""
    w = orbit_rate([35786.0])[0]
    assert 2 * math.pi / w == pytest.approx(86164.1, rel=2e-5)


@pytest.mark.parametrize("hinge", [0.0, 1.0])
def test_trim_of_one_rod_matches_the_si_rod_formula(hinge):
    """Independent formulation and units: the multibody trim (nondimensional, docs/solar.md Eq. (5.1)) of a rod on a
    massive body equals core.environment.radiation.rod_trim (SI, Eqs. (4.1)-(4.3)); with the hinge at the mass centre, the closed
    form (4.4). The rod's mass fraction 6e-9 bounds the difference (the mass centre's motion)."""
    sc = one_rod(hinge=hinge, body_mass=0.0167 * 5.0 / 1e-9)  # mu = 0.0167 kg/m on a body of 8e7 kg
    ph = parse_physical(sc)
    eqs = equations(sc)
    h = np.array([500.0, 6437.0, 20000.0])
    p = solar_params(sc.defaults, ph, h)
    t = trim(eqs, p)
    assert t.exists.all()
    mu_si = 1e-9 * ph.body_mass / ph.length
    for i, alt in enumerate(h):
        w = orbit_rate(alt)[0]
        kw = dict(length=6.0 * ph.length, mass_per_length=mu_si, diameter=0.0127, omega0=w)
        ref = rod_trim(hinge_offset=hinge * ph.length, **kw)
        assert ref.exists
        assert abs(t.q[i, 3]) == pytest.approx(ref.angle, rel=1e-7, abs=1e-9)
        assert t.angle[i] == pytest.approx(ref.angle, rel=1e-7, abs=1e-9)
        if hinge == 0.0:
            assert t.angle[i] == pytest.approx(rod_trim_closed_form(**kw), rel=1e-7)


def test_same_nondimensional_strength_same_numbers():
    """Units (docs/solar.md Eq. (5.1)): doubling m_b and the diameter together leaves eps d, hence everything, unchanged."""
    h = np.array([1000.0, 9000.0])
    out = []
    for mb, d in ((30.0, 0.0127), (60.0, 0.0254)):
        sc = one_rod(body_mass=mb, diameter=d, joint="universal")
        out.append(trim(equations(sc), solar_params(sc.defaults, parse_physical(sc), h, lambda0=0.7)).q)
    np.testing.assert_allclose(out[0], out[1], rtol=1e-10, atol=1e-13)


def test_shadow_is_the_cylinder_of_section_3():
    """docs/solar.md section 3 two ways: in_earth_shadow against radiation.in_cylindrical_shadow at -r z, and the
    eclipse's share of a beta = 0 orbit, asin(R_E / r) / pi."""
    r = 1.2
    s = RNG.normal(size=(2000, 3))
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    ref = in_cylindrical_shadow(np.array([0.0, 0.0, -r]), s, 1.0)
    np.testing.assert_array_equal(in_earth_shadow(s, np.full(2000, r)), ref)
    g = np.linspace(0, 2 * math.pi, 200001)[:-1]
    frac = in_earth_shadow(sun_direction(g, 0.0, 0.3), np.full(g.size, r)).mean()
    assert frac == pytest.approx(math.asin(1 / r) / math.pi, abs=1e-4)


def test_sun_turns_once_per_orbit_against_the_frame():
    """Eq. (5.2): a direction fixed in inertial space obeys ds/dgamma = -Omega x s with Omega = -y (docs/model.md 8)."""
    g = np.linspace(0, 6, 7)
    s = sun_direction(g, 0.4, 1.1)
    h = 1e-6
    ds = (sun_direction(g + h, 0.4, 1.1) - sun_direction(g - h, 0.4, 1.1)) / (2 * h)
    np.testing.assert_allclose(ds, np.cross(np.array([0.0, 1.0, 0.0]), s), atol=1e-9)
    np.testing.assert_allclose(sun_direction(g + 2 * math.pi, 0.4, 1.1), s, atol=1e-12)


# -- trim ------------------------------------------------------------------------------

@COMPILED
def test_no_radiation_no_trim_and_no_pointing_error():
    """No radiation: q = 0 is the equilibrium (docs/model.md section 8) and the circular orbit's motion from it is zero."""
    sc = symmetric()
    eqs = equations(sc)
    p = solar_params(sc.defaults, parse_physical(sc), [2000.0, 30000.0], pressure_scale=0.0)
    t = trim(eqs, p)
    assert t.exists.all() and np.abs(t.q).max() == 0.0
    pe = pointing_error(eqs, p, orbits=2, samples_per_orbit=20)
    assert np.abs(pe.peak).max() < 1e-12


def test_body_torque_is_second_order_in_the_radiation():
    """The paper's Section IV (docs/solar.md section 6): on a symmetric spacecraft in weak uniform light the rods' trim is
    first order in the pressure but the torque on the body second order: halving P halves the trim, quarters the
    hub's generalized forces (to 1%)."""
    sc = symmetric()
    eqs = equations(sc)
    ph = parse_physical(sc)
    res = []
    for scale in (0.02, 0.01):
        p = solar_params(sc.defaults, ph, [6437.0], pressure_scale=scale, lambda0=0.8, beta=0.3, shadow=False)
        t = trim(eqs, p)
        F = eqs.forces(0.0, t.q, np.zeros_like(t.q), p)
        res.append((t.angle[0], np.abs(F[0, :3]).max()))
    (a1, f1), (a2, f2) = res
    assert a1 / a2 == pytest.approx(2.0, rel=0.01)
    assert f1 > 0 and f1 / f2 == pytest.approx(4.0, rel=0.01)


@COMPILED
def test_pointing_error_is_second_order_in_the_radiation():
    """The paper's Section IV dynamically (docs/solar.md sections 6 and 8): the periodic motion of the symmetric
    spacecraft under the turning sun (beta = 0.3) in weak light; halving P quarters the peak roll, pitch and yaw (to 0.5%)."""
    sc = symmetric()
    eqs = equations(sc)
    p = solar_params({k: np.array([v, v]) for k, v in sc.defaults.items()}, parse_physical(sc), [6437.0, 6437.0],
                     beta=0.3, shadow=False)
    p["srp_eps"] = p["srp_eps"] * np.array([0.02, 0.01])
    pe = pointing_error(eqs, p, orbits=3, shoot=2)
    assert pe.periodicity.max() < 1e-10
    assert np.all(pe.peak[1] > 0)
    np.testing.assert_allclose(pe.peak[0] / pe.peak[1], 4.0, rtol=5e-3)


def test_springs_reduce_the_trim_monotonically_and_an_infinite_one_is_rigid():
    """docs/solar.md section 7: the trim falls with the hinge spring (N m/rad, Eq. (5.3)); a very stiff hinge leaves
    the rods at rest, and the hub's radiation force is then that of the rigid spacecraft (joints fixed)."""
    sc = symmetric()
    ph = parse_physical(sc)
    eqs = equations(sc)
    angles = []
    for k in (0.0, 1e-5, 1e-4, 1e-3, 1e-2):
        p = solar_params(sc.defaults, ph, [8000.0], spring_si=k, lambda0=0.3)
        angles.append(trim(eqs, p).angle[0])
    assert all(b < a for a, b in zip(angles, angles[1:]))
    p = solar_params(sc.defaults, ph, [8000.0], spring_si=1e9, lambda0=0.3)
    t = trim(eqs, p)
    assert t.angle[0] < 1e-9
    # a spacecraft with a radiation torque on its hub: one rod, hinged below the mass centre
    sc1, rigid = one_rod(joint="universal", mu=0.01), one_rod(joint="fixed", mu=0.01)
    p1 = solar_params(sc1.defaults, parse_physical(sc1), [8000.0], spring_si=1e9, lambda0=0.3, beta=0.2)
    t1 = trim(equations(sc1), p1)
    assert t1.angle[0] < 1e-9
    pr = solar_params(rigid.defaults, parse_physical(rigid), [8000.0], lambda0=0.3, beta=0.2)
    hub = equations(sc1).radiation_forces(0.0, t1.q, p1)[0, :3]
    ref = equations(rigid).radiation_forces(0.0, np.zeros((1, 3)), pr)[0]
    assert np.abs(ref).max() > 0
    np.testing.assert_allclose(hub, ref, rtol=1e-7, atol=1e-9 * np.abs(ref).max())


def test_typical_rod_reproduces_the_paper_statement():
    """The paper's Section IV: under 20 deg below about 6,437 km (4000 miles), near 80 deg at 35,786 km
    (the light across the undeflected rods, docs/solar.md section 9)."""
    sc = load_spacecraft("typical-rod")
    t = trim(equations(sc), solar_params(sc.defaults, parse_physical(sc), [6437.0, 35786.0]))
    deg = np.degrees(t.angle)
    assert deg[0] < 20.0
    assert 70.0 < deg[1] < 90.0


def test_worst_direction_blows_the_rods_over_at_high_altitude():
    """docs/solar.md section 4.1 on the whole spacecraft: some in-plane sun direction leaves no equilibrium at GEO."""
    from ggopt.core.environment.solar import worst_trim

    sc = load_spacecraft("typical-rod")
    _, worst = worst_trim(equations(sc), solar_params(sc.defaults, parse_physical(sc), [500.0, 35786.0]), 8)
    assert np.isfinite(worst[0]) and np.isnan(worst[1])


# -- bad input ---------------------------------------------------------------------------

def run(*args):
    return CliRunner().invoke(cli, list(args))


@pytest.mark.parametrize("args,needle", [
    (["--altitude", "50"], "--altitude '50' is out of range; valid: 100 <= KM < 1e+06"),
    (["--altitude", "nan"], "--altitude 'nan' is not a finite number"),
    (["--altitude", "500:100:3"], "--altitude '500:100:3'"),
    (["--preset", "three-axis", "--altitude", "500"], "no [physical] table"),
    (["--preset", "damped-boom", "--altitude", "500"], "no [physical] table"),
    (["--altitude", "500", "--spring", "-1"], "--spring '-1' is out of range"),
    (["--altitude", "500", "--spring", "nan"], "--spring 'nan' is not a finite number"),
    (["--altitude", "500", "--beta", "inf"], "--beta 'inf' is not a finite number"),
])
@pytest.mark.parametrize("command", ["trim", "pointing"])
def test_cli_bad_input_is_one_line_exit_2(args, needle, command):
    """Bad input (docs/conventions.md): one line naming the parameter, the value and the valid range; exit 2."""
    r = run("solar", command, *args)
    assert r.exit_code == 2, r.output
    msg = r.output.strip()
    assert "\n" not in msg and needle in msg and "valid" in msg


@pytest.mark.parametrize("physical,needle", [
    ({"body_mass": 30.0, "length": 5.0, "rod": {"diameter": -0.01}}, "rod.diameter = -0.01"),
    ({"body_mass": 30.0, "length": 5.0, "rod": {"diameter": 0.01, "absorbed": -0.2, "specular": 1.2}}, "absorbed = -0.2"),
    ({"body_mass": 30.0, "length": 5.0, "rod": {"diameter": 0.01, "absorbed": 0.5, "specular": 0.2}}, "sum to 1"),
    ({"body_mass": 0.0, "length": 5.0, "rod": {"diameter": 0.01}}, "body_mass = 0.0"),
    ({"length": 5.0, "rod": {"diameter": 0.01}}, "missing field 'body_mass'"),
    ({"body_mass": 30.0, "length": 5.0}, "missing field 'diameter'"),
    ({"body_mass": 30.0, "length": 5.0, "rod": {"diameter": 0.01}, "colour": 1}, "unknown field 'colour'"),
])
def test_physical_table_errors(physical, needle):
    """docs/solar.md section 5: each malformed [physical] table is one GGoptError/ValueError naming field and range."""
    sc = one_rod()
    data = {"parameters": {"L": {"value": 6.0}, "mu": {"value": 0.01}},
            "body": [{"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [1, 1, 1]}}]},
                     {"name": "rod", "parent": "body", "hinge": [0, 0, 1], "joint": "revolute", "axes": ["y"],
                      "coordinates": ["alpha"], "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, "L"],
                                                                   "mass_per_length": "mu"}}]}],
            "physical": physical}
    with pytest.raises(GGoptError) as exc:  # a missing diameter when a radiation command reads the table
        parse_physical(spacecraft_from_dict(data, "bad"))
    assert isinstance(exc.value, ValueError)
    assert needle in str(exc.value) and "\n" not in str(exc.value)
    assert sc is not None


def test_ceiling_cli_bad_input():
    """--budget and --range out of range: one line, exit 2, before any simulation."""
    for args, needle in ((["--budget", "0"], "--budget '0' is out of range; valid: 0 < DEG"),
                         (["--budget", "5", "--spring", "-1"], "--spring '-1' is out of range; valid: NM_PER_RAD >= 0"),
                         (["--budget", "5", "--range", "90:1000"], "--range '90:1000'")):
        r = run("solar", "ceiling", *args)
        assert r.exit_code == 2 and needle in r.output and "valid" in r.output and "\n" not in r.output.strip()


def test_library_altitude_error_names_the_parameter():
    """Library errors name the parameter, not a CLI flag (brief): altitude below 100 km, non-finite."""
    for bad in (99.0, math.inf):
        with pytest.raises(SolarError, match=r"altitude = .* valid: 100 <= KM < 1e\+06"):
            orbit_rate(bad)


def test_ceiling_search_finds_the_crossing_of_a_known_error_law(monkeypatch):
    """docs/solar.md section 8's search on an error law with a closed-form crossing: error = c r^3 (the radiation to
    gravity-gradient ratio, eps ~ r^3) crosses the budget at r = (budget / c)^(1/3); found to 0.3% in altitude."""
    import ggopt.core.environment.solar as solar
    from ggopt.core.environment.solar import Pointing, ceiling

    c = 1e-3 / (R_EARTH + 1e6) ** 3  # 1 mrad at 1000 km

    def fake(eqs, params, **kw):
        r = params["srp_radius"] * R_EARTH
        err = c * r**3
        n = err.size
        return Pointing(np.zeros((n, 3)), err, np.zeros(n), np.zeros(n, bool), 6.0)

    monkeypatch.setattr(solar, "pointing_error", fake)
    sc = one_rod()
    budget = math.radians(5.0)
    res = ceiling(None, sc.defaults, parse_physical(sc), budget)
    exact = ((budget / c) ** (1 / 3) - R_EARTH) / 1e3
    assert res.bracket[0] < exact < res.bracket[1]
    assert res.ceiling_km == pytest.approx(exact, rel=3e-3)
    assert math.isinf(ceiling(None, sc.defaults, parse_physical(sc), 10.0).ceiling_km)  # never over budget
