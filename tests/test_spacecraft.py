"""Spacecraft description files: the bad-input list of docs/spacecraft.md, each case.

Every error is one line naming the file, the body and the field, exit 2 and no
traceback (docs/spacecraft.md, "Errors").
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.spacecraft import load_spacecraft
from ggopt.core.errors import ConfigError

BASE = '''
description = "test boom"
[parameters]
L = { value = 4.0, min = 0, min_open = true }
m = 0.05
[[body]]
name = "body"
parts = [ { solid = { at = [0, 0, 0], mass = 1, inertia = [0.4, 0.6, 0.3] } } ]
[[body]]
name = "boom"
parent = "body"
hinge = [0, 0, -1]
joint = "universal"
axes = ["y", "x"]
coordinates = ["alpha", "kappa"]
damping = [0.1, 0.1]
stiffness = [0, 0]
parts = [ { rod = { from = [0, 0, 0], to = [0, 0, "-L"], mass_per_length = 0.01 } },
          { point = { at = [0, 0, "-L"], mass = "m" } } ]
'''

_BOOM2 = '''
[[body]]
name = "boom2"
parent = "body"
hinge = [0, 0, 1]
joint = "revolute"
axes = ["y"]
coordinates = ["beta"]
parts = [ { rod = { from = [0, 0, 0], to = [0, 0, 2], mass_per_length = 0.01 } } ]
'''

CASES = {
    "unknown field": (BASE.replace('joint = "universal"', 'joint = "universal"\ncolor = "red"'),
                      ["body 'boom'", "unknown field 'color'"]),
    "unknown part type": (BASE.replace("{ point = {", "{ sphere = {"), ["body 'boom'", "parts[1]", "unknown part type 'sphere'"]),
    "unknown parent": (BASE.replace('parent = "body"', 'parent = "bus"'), ["body 'boom'", "parent", "unknown body 'bus'"]),
    "two roots": (BASE.replace('parent = "body"\n', ''), ["body 'boom'", "parent", "two roots"]),
    "cycle": (BASE + _BOOM2.replace('parent = "body"', 'parent = "boom3"') + _BOOM2.replace('"boom2"', '"boom3"')
              .replace('parent = "body"', 'parent = "boom2"').replace('["beta"]', '["gamma"]'),
              ["body 'boom2'", "parent", "cycle"]),
    "repeated name": (BASE + _BOOM2.replace('"boom2"', '"boom"'), ["body 'boom'", "name", "repeated"]),
    "repeated coordinate": (BASE + _BOOM2.replace('["beta"]', '["alpha"]'), ["body 'boom2'", "coordinates", "'alpha' is repeated"]),
    "body names differ only by case": (BASE + _BOOM2.replace('"boom2"', '"Boom"'),
                                       ["body 'Boom'", "name", "differs from 'boom' only by case", "regardless of case"]),
    "coordinates differ only by case": (BASE + _BOOM2.replace('["beta"]', '["Alpha"]'),
                                        ["body 'boom2'", "coordinates", "'Alpha' differs from 'alpha' only by case"]),
    "hub coordinate by case": (BASE.replace('["alpha", "kappa"]', '["Theta", "kappa"]'),
                               ["body 'boom'", "coordinates", "'Theta' differs from 'theta'"]),
    "parameter named as an objective": (BASE.replace("m = 0.05", "m = 0.05\nPeriod = 1.0"),
                                        ["parameter 'Period'", "objective 'period'", "regardless of case"]),
    "non-ASCII parameter name": (BASE.replace("m = 0.05", 'm = 0.05\n"L\u00e9" = 1.0'),
                                 ["parameter 'L\u00e9'", "ASCII letters"]),
    "hub coordinate reused": (BASE.replace('["alpha", "kappa"]', '["theta", "kappa"]'), ["body 'boom'", "coordinates", "'theta'"]),
    "negative mass": (BASE.replace('mass = "m"', 'mass = "-m"'), ["body 'boom'", "parts[1] (point)", "mass", "negative"]),
    "negative length (mass per length)": (BASE.replace("mass_per_length = 0.01", "mass_per_length = -0.01"),
                                          ["body 'boom'", "parts[0] (rod)", "mass_per_length", "negative"]),
    "triangle inequality": (BASE.replace("inertia = [0.4, 0.6, 0.3]", "inertia = [0.4, 1.0, 0.3]"),
                            ["body 'body'", "parts[0] (solid)", "inertia", "triangle inequality"]),
    "zero axis": (BASE.replace('axes = ["y", "x"]', 'axes = ["y", [0, 0, 0]]'), ["body 'boom'", "axes[1]", "zero or not finite"]),
    "non-finite axis": (BASE.replace('axes = ["y", "x"]', 'axes = ["y", [inf, 0, 0]]'), ["body 'boom'", "axes[1]", "zero or not finite"]),
    "parallel axes": (BASE.replace('axes = ["y", "x"]', 'axes = ["y", [0, -2, 0]]'), ["body 'boom'", "axes", "parallel"]),
    "unknown name": (BASE.replace('to = [0, 0, "-L"]', 'to = [0, 0, "-Length"]'), ["body 'boom'", "to[2]", "unknown name 'Length'"]),
    "call other than sqrt": (BASE.replace('to = [0, 0, "-L"]', 'to = [0, 0, "-exp(L)"]'), ["body 'boom'", "to[2]", "call", "sqrt"]),
    "attribute": (BASE.replace('to = [0, 0, "-L"]', 'to = [0, 0, "-L.real"]'), ["body 'boom'", "to[2]", "attribute"]),
    "non-finite value": (BASE.replace('to = [0, 0, "-L"]', 'to = [0, 0, "-L/(L - 4)"]'), ["body 'boom'", "to[2]", "finite"]),
    "division by zero": (BASE.replace('to = [0, 0, "-L"]', 'to = [0, 0, "1/0"]'), ["body 'boom'", "to[2]", "finite"]),
    "sqrt of a negative": (BASE.replace('to = [0, 0, "-L"]', 'to = [0, 0, "sqrt(-L)"]'), ["body 'boom'", "to[2]", "finite"]),
    "wrong number of damping entries": (BASE.replace("damping = [0.1, 0.1]", "damping = [0.1]"),
                                        ["body 'boom'", "damping", "1 entries", "valid: 2"]),
    "wrong number of stiffness entries": (BASE.replace("stiffness = [0, 0]", "stiffness = [0, 0, 0]"),
                                          ["body 'boom'", "stiffness", "3 entries", "valid: 2"]),
    "wrong number of axes": (BASE.replace('axes = ["y", "x"]', 'axes = ["y"]'), ["body 'boom'", "axes", "valid: 2"]),
    "unknown joint": (BASE.replace('joint = "universal"', 'joint = "hinge"'), ["body 'boom'", "joint", "unknown joint 'hinge'"]),
    "no mass off the hub's centre": (
        BASE.replace("inertia = [0.4, 0.6, 0.3]", "inertia = [0, 0, 0]").replace("mass_per_length = 0.01", "mass_per_length = 0")
        .replace('mass = "m"', "mass = 0"), ["body '", "parts", "M is singular", "no mass off the hub's centre"]),
}


@pytest.mark.parametrize("case", list(CASES), ids=list(CASES))
def test_bad_description_names_file_body_and_field(case, tmp_path):
    text, needles = CASES[case]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_spacecraft(str(f))
    msg = str(err.value)
    assert msg.startswith(f"{f}: "), msg  # the file first
    for needle in needles:
        assert needle in msg, (needle, msg)
    assert "\n" not in msg
    r = CliRunner().invoke(cli, ["linearize", "--preset", str(f)])
    assert r.exit_code == 2, r.output
    assert r.output.startswith("Error: ") and "Traceback" not in r.output and msg in r.output


def test_the_base_case_is_valid(tmp_path):
    """The fixture of the bad cases is itself a valid description (so each case tests one fault)."""
    f = tmp_path / "ok.toml"
    f.write_text(BASE)
    sc = load_spacecraft(str(f))
    assert sc.coordinates == ("phi", "theta", "psi", "alpha", "kappa")
    assert sc.defaults == {"L": 4.0, "m": 0.05}


def test_design_key_errors_name_the_key_and_range(tmp_path):
    f = tmp_path / "ok.toml"
    f.write_text(BASE)
    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", str(f), "--set", "L=0"])
    assert r.exit_code == 2 and "L = 0.0 is out of range; valid: > 0 and finite" in r.output
    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", str(f), "--set", "b_a=3"])
    assert r.exit_code == 2 and "unknown design key 'b_a'" in r.output and "valid: L, m" in r.output
    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", "no-such-craft"])
    assert r.exit_code == 2 and "unknown preset 'no-such-craft'" in r.output


def test_expressions_are_never_evaluated_as_python(tmp_path):
    """Only numbers, names, + - * / **, unary minus and sqrt: a dunder or a lambda is refused, not run."""
    for bad in ("__import__('os')", "(lambda: 1)()", "[1][0]", "L if L else 1"):
        f = tmp_path / "x.toml"
        f.write_text(BASE.replace('to = [0, 0, "-L"]', f'to = [0, 0, "{bad}"]'))
        with pytest.raises(ConfigError, match="to\\[2\\]"):
            load_spacecraft(str(f))


def test_pareto_of_a_description_speaks_its_keys():
    """pareto takes descriptions (docs/spacecraft.md, Limits): a paper key on damped-boom is refused with
    one line naming the description's own keys, exit 2, before any solve."""
    r = CliRunner().invoke(cli, ["pareto", "three-axis", "--preset", "damped-boom", "--free", "b_a"])
    assert r.exit_code == 2 and "unknown design key 'b_a'" in r.output and "k_hinge" in r.output
    assert len(r.output.strip().splitlines()) == 1 and "Traceback" not in r.output


def test_pareto_takes_a_description():
    """pareto runs on a description like on the paper's presets (one model path): a tiny front of damped-boom."""
    r = CliRunner().invoke(cli, ["pareto", "three-axis", "--preset", "damped-boom", "--objectives", "t_half,period",
                                 "--points", "2", "--anchor-evals", "20", "--evals-per-point", "10",
                                 "--format", "json"])
    assert r.exit_code == 0, r.output


def test_sweep_of_a_description_uses_its_keys(tmp_path):
    """etkin-tip-masses with m_tip = 0 is the paper's spacecraft: the sweep's t_half equals the roots of
    Eqs. (26)-(27) (docs/model.md section 3, the oracle), row by row, and the columns are the file's keys."""
    import csv

    import numpy as np

    from ggopt.core.spacecraft import model
    from ggopt.core.analysis.modal import solve_modes, t_half_orbits

    out = tmp_path / "s.csv"
    r = CliRunner().invoke(cli, ["sweep", "lateral", "--preset", "etkin-tip-masses", "--set", "m_tip=0",
                                 "--set", "i_hat=0", "--grid", "b_a=2:5:4", "--grid", "gamma2=0.3:1.2:3",
                                 "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0])[:10] == ["b_a", "bp_a", "gamma1", "gamma2", "i_hat", "mu", "m_tip", "A_b0", "B_b0", "C_b0"]
    assert len(rows) == 12
    p = {k: np.array([float(x[k]) for x in rows]) for k in ("b_a", "bp_a", "gamma1", "gamma2", "i_hat", "mu",
                                                            "A_b0", "B_b0", "C_b0")}
    (lat,) = model.paper_systems("lateral", p)
    s = solve_modes(lat, split=False).blocks[0].eigenvalues
    top = s[np.arange(len(rows)), np.argmax(s.real, axis=1)]
    expect = np.where(s.real.max(axis=1) < 0, t_half_orbits(top), np.inf)
    np.testing.assert_allclose([float(x["t_half"]) for x in rows], expect, rtol=1e-10)
    r = CliRunner().invoke(cli, ["sweep", "lateral", "--preset", "etkin-tip-masses", "--grid", "L=1:2:2", "-o",
                                 str(tmp_path / "t.csv")])
    assert r.exit_code == 2 and "unknown --grid key 'L'" in r.output and "m_tip" in r.output


def test_batch_runs_modes_forced_and_sweep_on_descriptions(tmp_path):
    """docs/model.md section 7 row 5 (forced pitch 4.2115 at b_a 5, gamma1 0.4, body 0.6) through
    etkin-tip-masses with no tip mass; a modes and a sweep study of a description's own keys."""
    import json

    f = tmp_path / "b.toml"
    f.write_text('''
[[study]]
name = "tip-forced"
kind = "forced"
group = "three-axis"
preset = "etkin-tip-masses"
set = ["m_tip=0", "b_a=5", "bp_a=0", "i_hat=0", "gamma1=0.4", "A_b0=0.6", "B_b0=0.6", "C_b0=0.6"]
expect = ["amplitude_theta == 4.2115 +- 5e-5", "m_tip == 0"]

[[study]]
name = "boom-modes"
kind = "modes"
group = "three-axis"
preset = "damped-boom"
set = ["k_hinge=0.6"]
expect = ["l == 6", "k_hinge == 0.6"]

[[study]]
name = "boom-sweep"
kind = "sweep"
group = "lateral"
preset = "damped-boom"
grid = ["c_hinge=0.1:1:4"]
expect = ["rows == 4", "max(c_hinge) == 1", "min(l) == 6"]
''')
    r = CliRunner().invoke(cli, ["batch", str(f), "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["counts"] == {"passed": 3, "failed": 0, "error": 0}


def test_parameter_names_unique_regardless_of_case(tmp_path):
    f = tmp_path / "case.toml"
    f.write_text(BASE.replace("m = 0.05", "m = 0.05\nM = 1.0"))
    with pytest.raises(ConfigError, match="parameter 'M': differs from 'm' only by case"):
        load_spacecraft(str(f))
