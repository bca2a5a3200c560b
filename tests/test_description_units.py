"""Descriptions without a [parameters] table, and SI values with units (docs/spacecraft.md, "Units").

A description whose values are all numbers is the same spacecraft as a parametrized one at its
defaults: its eigenvalues must agree to rounding (an invariant: the same expressions evaluated at the
same numbers). Commands that need design keys refuse it with "no [parameters] table".
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.spacecraft import load_spacecraft
from ggopt.core.analysis.evaluate import evaluate
from .conftest import COMPILED

#: configs/descriptions/damped-boom.toml at its defaults, every value a number (no [parameters]).
PLAIN_BOOM = '''
description = "damped-boom at its defaults, numbers only"
[[body]]
name  = "body"
parts = [ { solid = { at = [0, 0, 0], mass = 1, inertia = [0.4, 0.6, 0.3] } } ]
[[body]]
name   = "boom"
parent = "body"
hinge  = [0, 0, -1]
joint  = "universal"
axes   = ["y", "x"]
coordinates = ["alpha", "kappa"]
damping   = [0.3, 0.3]
stiffness = [0.5, 0.5]
parts  = [ { rod = { from = [0, 0, 0], to = [0, 0, -6], mass_per_length = 0.005 } },
           { point = { at = [0, 0, -6], mass = 0.05 } } ]
'''


def _eigenvalues(sc, design):
    ev = evaluate("three-axis", {k: np.array([v]) for k, v in design.items()}, spacecraft=sc)
    s = np.asarray(ev.eigenvalues())[0]
    return s[np.lexsort((s.imag, s.real))]


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    f = tmp_path_factory.mktemp("plain") / "plain.toml"
    f.write_text(PLAIN_BOOM)
    return f


def test_a_description_without_parameters_is_its_twin_at_the_defaults(plain):
    sc = load_spacecraft(str(plain))
    assert sc.keys == ()
    boom = load_spacecraft("damped-boom")
    np.testing.assert_allclose(_eigenvalues(sc, {}), _eigenvalues(boom, boom.defaults), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("args", [["modes"], ["linearize"], ["simulate", "--orbits", "0.1", "--rtol", "1e-6"]], ids=lambda a: a[0])
@COMPILED
def test_modes_linearize_simulate_run_without_parameters(plain, args):
    r = CliRunner().invoke(cli, [*args, "three-axis", "--preset", str(plain)])
    assert r.exit_code == 0, r.output
    assert "no [parameters] table" in r.output or args[0] == "linearize"  # the design line says why it is empty


@pytest.mark.parametrize("args", [["optimize"], ["modes", "--set", "L=2"], ["sweep", "--grid", "L=1:2:2", "-o", "-"]],
                         ids=lambda a: a[0])
def test_commands_that_need_keys_say_no_parameters_table(plain, args):
    r = CliRunner().invoke(cli, [args[0], "three-axis", "--preset", str(plain), *args[1:]])
    assert r.exit_code == 2, r.output
    assert r.output.startswith("Error: ") and "no [parameters] table" in r.output and "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1


# -- values with units (docs/spacecraft.md, "Units") ---------------------------------------------

#: docs/model.md section 8: the Earth's mu (km^3/s^2) and equatorial radius (km).
MU_EARTH, R_EARTH = 398600.4418, 6378.137
#: configs/descriptions/damped-boom-si.toml: m_b 100 kg, a 2 m, a 700 km circular orbit.
M_B, A_M, ALT_KM = 100.0, 2.0, 700.0


def _omega0(alt_km):
    """Orbit rate, rad/s, by Kepler's third law: T = 2 pi sqrt(r^3/mu) (docs/model.md section 8)."""
    r = R_EARTH + alt_km
    return 2 * np.pi / (2 * np.pi * np.sqrt(r**3 / MU_EARTH))


def _hand_twin():
    """damped-boom-si's SI values made nondimensional by hand (docs/model.md sections 1 and 4)."""
    w = _omega0(ALT_KM)
    inertia = M_B * A_M**2
    return {"L": 12.0 / A_M, "mu": 0.25 * A_M / M_B, "m_tip": 5.0 / M_B, "c_hinge": 0.127 / (inertia * w),
            "k_hinge": 2.25e-4 / (inertia * w * w), "A": 160.0 / inertia, "B": 240.0 / inertia, "C": 120.0 / inertia}


def test_si_description_reproduces_its_nondimensional_twin():
    """The SI file and damped-boom.toml at the hand-converted values: the same eigenvalues to 1e-12."""
    si = load_spacecraft("damped-boom-si")
    twin = load_spacecraft("damped-boom")
    hand = _hand_twin()
    for k, v in hand.items():
        assert si.defaults[k] == pytest.approx(v, rel=1e-14), k
    np.testing.assert_allclose(_eigenvalues(si, si.defaults), _eigenvalues(twin, hand), rtol=1e-12, atol=1e-15)


def test_other_units_of_the_same_quantities_give_the_same_spacecraft(tmp_path):
    """cm, g, deg, km and min are the same values as m, kg, rad and km (1 deg = pi/180 rad)."""
    from ggopt.configs import config_path

    text = config_path("descriptions", "damped-boom-si.toml").read_text()
    w = _omega0(ALT_KM)
    period_min = 2 * np.pi / w / 60.0
    alt = (text.replace('"12 m"', '"1200 cm"').replace('"5 kg"', '"5000 g"').replace('"2 m"', '"2000 mm"')
           .replace('"2.25e-4 N m/rad"', f'"{2.25e-4 * np.pi / 180:.17g} N m/deg"')
           .replace('altitude  = "700 km"', f'orbit_period = "{period_min:.17g} min"'))
    assert alt.count("cm") == 1 and "N m/deg" in alt and "orbit_period" in alt
    f = tmp_path / "alt.toml"
    f.write_text(alt)
    a, b = load_spacecraft(str(f)), load_spacecraft("damped-boom-si")
    for k in b.keys:
        assert a.defaults[k] == pytest.approx(b.defaults[k], rel=1e-13), k
    np.testing.assert_allclose(_eigenvalues(a, a.defaults), _eigenvalues(b, b.defaults), rtol=1e-12)


def test_modes_and_linearize_print_both(tmp_path):
    import json

    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", "damped-boom-si"])
    assert r.exit_code == 0, r.output
    assert "SI      L=12 m  mu=0.25 kg/m  m_tip=5 kg  c_hinge=0.127 N m s/rad" in r.output
    assert "altitude 700 km" in r.output and "t_half [min]" in r.output  # the [physical] orbit
    lin = CliRunner().invoke(cli, ["linearize", "three-axis", "--preset", "damped-boom-si", "--format", "json"])
    doc = json.loads(lin.output)
    w, inertia = _omega0(ALT_KM), M_B * A_M**2
    for name, f in (("M", inertia), ("D", inertia * w), ("G", inertia * w), ("K", inertia * w * w)):
        np.testing.assert_allclose(doc["si"][name], np.array(doc[name]) * f, rtol=1e-12, atol=0, err_msg=name)
    D = np.array(doc["si"]["D"])
    assert D[3, 3] == pytest.approx(0.127, rel=1e-12)  # the hinge damper as written, N m s/rad
    text = CliRunner().invoke(cli, ["linearize", "three-axis", "--preset", "damped-boom-si"]).output
    assert "K [N m/rad]:" in text and "SI      L=12 m" in text


_SI = "configs/descriptions/damped-boom-si.toml"
UNIT_ERRORS = {
    "parameter unit against its use": (('"12 m"', '"12 kg"'), ["to[2]", "'-L'", "L in kg", "not a length",
                                                                "valid: m, cm, mm, km"]),
    "field unit": (('"-2 m"', '"-2 kg"'), ["hinge[2]", '"-2 kg"', "'kg' is a mass", "valid: m, cm, mm, km"]),
    "unknown unit": (('"12 m"', '"12 ft"'), ["parameter 'L'", "unknown unit 'ft'", "valid: kg, g, m"]),
    "sum of a length and a mass": (('to = [0, 0, "-L"]', 'to = [0, 0, "-L - m_tip"]'),
                                   ["to[2]", "adds a length and a mass", "m_tip in kg", "valid: a length"]),
    "no orbit for a damping": (('altitude  = "700 km"', ''), ["parameter 'c_hinge'", "N m s/rad",
                                                              "needs the orbit rate", "valid: [physical] altitude"]),
    "bound in another quantity": (('min = 0, min_open = true, description = "boom length"', 'min = "1 kg"'),
                                  ["parameter 'L'", 'min = "1 kg"', "valid: min in the value's units (m)"]),
}


@pytest.mark.parametrize("case", list(UNIT_ERRORS), ids=list(UNIT_ERRORS))
def test_a_unit_that_does_not_fit_is_one_line(case, tmp_path):
    from ggopt.configs import config_path

    (old, new), needles = UNIT_ERRORS[case]
    text = config_path("descriptions", "damped-boom-si.toml").read_text()
    assert text.count(old) == 1
    f = tmp_path / "bad.toml"
    f.write_text(text.replace(old, new))
    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", str(f)])
    assert r.exit_code == 2, r.output
    line = r.output.strip()
    assert line.startswith(f"Error: {f}: ") and "\n" not in line and "Traceback" not in line, line
    for needle in needles:
        assert needle in line, (needle, line)


def test_values_with_units_need_the_physical_scale(tmp_path):
    f = tmp_path / "noscale.toml"
    f.write_text(PLAIN_BOOM.replace("to = [0, 0, -6]", 'to = [0, 0, "-12 m"]'))
    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", str(f)])
    assert r.exit_code == 2 and "to[2]" in r.output and "needs the physical scale" in r.output, r.output


def test_start_file_and_set_with_units(tmp_path):
    """A start's [design] and --set take values with units; 14 m = 7 a, 0.2 N m s/rad by the hand formula."""
    start = tmp_path / "s.toml"
    start.write_text('[design]\nL = "14 m"\nc_hinge = "0.2 N m s/rad"\n')
    from ggopt.configs import resolve_design

    r = resolve_design("three-axis", "damped-boom-si", str(start), ["m_tip=6 kg"])
    assert r.design["L"] == pytest.approx(7.0, rel=1e-15)
    assert r.design["c_hinge"] == pytest.approx(0.2 / (M_B * A_M**2 * _omega0(ALT_KM)), rel=1e-13)
    assert r.design["m_tip"] == pytest.approx(0.06, rel=1e-15)
    start.write_text('[design]\nL = "14 kg"\n')
    out = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", "damped-boom-si", "--start", str(start)])
    assert out.exit_code == 2 and "L = \"14 kg\"" in out.output and "valid: m, cm, mm, km" in out.output


def test_start_units_table_applies_or_refuses_on_a_description(tmp_path):
    """A start's [units] (the paper's SI keys) was silently ignored with a description (exit 0, unchanged)."""
    start = tmp_path / "u.toml"
    start.write_text("[units]\nbody_mass_kg = 33.98\na_m = 5.083\nb_m = 12.0\n")
    from ggopt.configs import resolve_design

    r = resolve_design("three-axis", "typical-rod", str(start), ())
    assert r.design["b_a"] == pytest.approx(12.0 / 5.083, rel=1e-15)  # b / a (docs/model.md section 4)
    assert any("b_m = 12" in line for line in r.conversions)
    out = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", "damped-boom", "--start", str(start)])
    assert out.exit_code == 2 and "[units] b_m sets the paper's key b_a" in out.output, out.output
    assert len(out.output.strip().splitlines()) == 1
    start.write_text("[units]\nbody_mass_kg = 30\na_m = 5.083\nb_m = 12.0\n")
    out = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", "typical-rod", "--start", str(start)])
    assert out.exit_code == 2 and "differs from typical-rod's [physical] body_mass = 33.98" in out.output
    start.write_text("[design]\nb_a = 3.0\n[unit]\nb_m = 1\n")
    out = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", "typical-rod", "--start", str(start)])
    assert out.exit_code == 2 and "unknown key 'unit'" in out.output, out.output


def test_physical_is_parsed_once_at_load():
    """The loaded description carries its parsed [physical]; the radiation code reads it, never re-parses."""
    from ggopt.configs.solar import parse_physical
    from ggopt.core.environment.solar import Physical

    sc = load_spacecraft("typical-rod")
    assert isinstance(sc.physical, Physical) and parse_physical(sc) is sc.physical
    assert (sc.physical.body_mass, sc.physical.length) == (33.98, 5.083)
    si = load_spacecraft("damped-boom-si")  # a scale without rod diameters loads; the radiation commands refuse
    assert si.physical.missing and si.scale.orbit.altitude_km == 700.0
    r = CliRunner().invoke(cli, ["solar", "trim", "--preset", "damped-boom-si", "--altitude", "700"])
    assert r.exit_code == 2 and "missing field 'diameter'" in r.output, r.output


def test_linearize_altitude_puts_typical_rod_in_si():
    """typical-rod has m_b and a but no orbit: --altitude gives D, K in SI by the hand omega_0 (docs/model.md 8)."""
    import json

    r = CliRunner().invoke(cli, ["linearize", "longitudinal", "--preset", "typical-rod", "--altitude", "6437",
                                 "--format", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    w, inertia = _omega0(6437.0), 33.98 * 5.083**2
    np.testing.assert_allclose(doc["si"]["K"], np.array(doc["K"]) * inertia * w * w, rtol=1e-12, atol=0)
    np.testing.assert_allclose(doc["si"]["M"], np.array(doc["M"]) * inertia, rtol=1e-12, atol=0)
    bad = CliRunner().invoke(cli, ["linearize", "--preset", "damped-boom", "--altitude", "700"])
    assert bad.exit_code == 2 and "no [physical] scale" in bad.output and len(bad.output.strip().splitlines()) == 1
