"""`ggopt modes`, `ggopt forced` and friends through click's CliRunner: the JSON
contract, the exit codes and the one-line error text (README "Scripts and exit codes")."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt import __version__
from ggopt.cli.main import cli


def run(*args):
    result = CliRunner().invoke(cli, list(args))
    return result


def ok_json(*args):
    r = run(*args, "--format", "json")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_version_and_help():
    r = run("--version")
    assert r.exit_code == 0 and r.stdout.strip() == f"ggopt, version {__version__}"
    for cmd in ([], ["modes"], ["forced"], ["objectives"], ["presets"]):
        h = run(*cmd, "--help")
        assert h.exit_code == 0 and "Usage:" in h.stdout


def test_modes_json_contract_point_a():
    """docs/model.md section 7: A (reconstructed) has t_half 0.4680."""
    doc = ok_json("modes", "lateral", "--start", "A")
    assert {"group", "preset", "design", "stable", "t_half_orbits", "modes"} <= set(doc)
    assert doc["group"] == "lateral" and doc["preset"] == "etkin-lateral"
    assert doc["start"] == "A (reconstructed)"
    assert doc["design"]["i_hat"] == 0.185 and doc["design"]["b_a"] == 3.0
    assert doc["stable"] is True
    assert doc["t_half_orbits"] == pytest.approx(0.4680, abs=1e-4)
    m0 = doc["modes"][0]
    assert set(m0) >= {"group", "symmetry", "eigenvalue", "t_half_orbits", "period_orbits", "shape"}
    assert m0["t_half_orbits"] == pytest.approx(doc["t_half_orbits"], rel=1e-15)  # least damped first
    assert all(m["eigenvalue"][1] >= 0 for m in doc["modes"])  # one per pair
    # 8 roots: complex pairs count once, real roots each (2 pairs + 2 reals in the antisymmetric block here).
    n_roots = sum(2 if m["eigenvalue"][1] > 0 else 1 for m in doc["modes"])
    assert n_roots == 8
    aperiodic = [m for m in doc["modes"] if m["eigenvalue"][1] == 0]
    assert aperiodic and all(m["period_orbits"] is None for m in aperiodic)
    assert set(m0["shape"]) == {"phi", "psi", "kappa", "lambda"}


def test_modes_json_unstable_three_axis():
    """docs/model.md section 7 row 12: an unstable design is a result: stable false, t_half null."""
    doc = ok_json("modes", "three-axis", "--set", "b_a=4", "--set", "bp_a=2", "--set", "gamma1=0.3",
                  "--set", "gamma2=1.5", "--set", "i_hat=0.3")
    assert doc["stable"] is False and doc["t_half_orbits"] is None
    assert doc["groups"]["lateral"]["t_half_orbits"] == pytest.approx(0.9490, abs=1e-4)
    assert doc["modes"][0]["group"] == "longitudinal"
    assert doc["modes"][0]["eigenvalue"][0] == pytest.approx(0.07035, abs=1e-5)


def test_modes_table_exact_first_rows():
    r = run("modes", "longitudinal", "--start", "fig5")
    assert r.exit_code == 0
    lines = r.stdout.splitlines()
    assert lines[0] == "modes longitudinal   preset etkin-longitudinal   start fig5"
    assert lines[2] == "stable  yes   t_half 0.7387 orbits (least-damped mode)"
    # significant digits; zeta = -Re s/|s| and omega_n = |s| (docs/conventions.md, "Numbers").
    assert lines[4].split() == ["group", "symmetry", "Re", "s", "[1/rad]", "Im", "s", "[1/rad]", "zeta",
                                "omega_n", "[omega_0]", "t_half", "[orbits]", "period", "[orbits]",
                                "|theta|", "|alpha|", "|beta|"]
    # docs/model.md rows 4 and 1: the symmetric mode, then the antisymmetric pair.
    assert lines[6].split() == ["longitudinal", "symmetric", "-0.14933", "1.8856", "0.0789", "1.892", "0.7387",
                                "0.5303", "0", "1.00", "1.00"]
    assert lines[7].split() == ["longitudinal", "antisymmetric", "-0.32368", "1.7032", "0.187", "1.734", "0.3408",
                                "0.5871", "0.644", "1.00", "1.00"]


def test_modes_csv_one_row_per_mode():
    r = run("modes", "lateral", "--start", "paper-optimum", "--format", "csv")
    assert r.exit_code == 0
    rows = r.stdout.splitlines()
    assert rows[0].startswith("group,symmetry,re,im,t_half_orbits,period_orbits,damping_ratio,natural_frequency,"
                              "t_double_orbits,near_real,shape_phi_re")
    assert float(rows[1].split(",")[4]) == pytest.approx(0.3099, abs=1e-4)  # docs/model.md row 11


def test_forced_json_and_table():
    """docs/model.md rows 5 and 7."""
    doc = ok_json("forced")
    assert set(doc) >= {"design", "amplitude_over_e", "phase_deg"}
    assert set(doc["amplitude_over_e"]) == {"theta", "alpha", "beta"}
    assert doc["amplitude_over_e"]["theta"] == pytest.approx(4.2115, abs=1e-4)
    doc = ok_json("forced", "longitudinal", "--set", "b_a=7", "--set", "gamma1=1.0")
    assert doc["amplitude_over_e"]["theta"] == pytest.approx(2.0058, abs=1e-4)
    r = run("forced")
    assert "forced pitch |theta0|/e = 4.2115 rad per unit eccentricity" in r.stdout


def test_forced_unstable_has_no_steady_state():
    doc = ok_json("forced", "three-axis", "--set", "b_a=4", "--set", "bp_a=2", "--set", "gamma1=0.3")
    assert doc["stable"] is False and doc["amplitude_over_e"]["theta"] is None


def test_set_wins_over_start_and_preset():
    doc = ok_json("modes", "lateral", "--start", "A", "--set", "i_hat=0")
    assert doc["design"]["i_hat"] == 0.0
    assert doc["t_half_orbits"] == pytest.approx(1.3530, abs=1e-4)  # docs/model.md row 9, i_hat 0


def test_start_from_file(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('[design]\nb_a = 3.32\nbp_a = 3.09\ngamma2 = 0.637\ni_hat = 0.218\n')
    doc = ok_json("modes", "lateral", "--start", str(f))
    assert doc["t_half_orbits"] == pytest.approx(0.3099, abs=1e-4)  # docs/model.md row 11


def test_objectives_and_presets_list():
    r = run("objectives", "--format", "json")
    names = [o["name"] for o in json.loads(r.stdout)]
    assert names[:2] == ["t_half", "t_half_symmetric"] and "forced_pitch" in names
    r = run("presets")
    assert "etkin-lateral" in r.stdout and "reconstructed" in r.stdout


@pytest.mark.parametrize(
    "args, message",
    [
        (["modes", "lateral", "--set", "b_a=0"], "Error: b_a = 0.0 is out of range; valid: > 0 and finite"),
        (["modes", "lateral", "--set", "b_a=-1"], "Error: b_a = -1.0 is out of range; valid: > 0 and finite"),
        (["modes", "lateral", "--set", "gamma2=-0.1"],
         "Error: gamma2 = -0.1 is out of range; valid: >= 0 and finite"),
        (["modes", "lateral", "--set", "i_hat=-1"], "Error: i_hat = -1.0 is out of range; valid: >= 0 and finite"),
        (["modes", "lateral", "--set", "A_b0=-0.4"],
         "Error: A_b0 = -0.4 is out of range; valid: > 0 and finite"),
        (["modes", "lateral", "--set", "b_a=nan"], "Error: b_a = 'nan' is not a finite number; valid: > 0 and finite"),
        (["modes", "lateral", "--set", "gamma1=inf"],
         "Error: gamma1 = 'inf' is not a finite number; valid: >= 0 and finite"),
        (["modes", "lateral", "--set", "gama2=0.5"], "Error: unknown design key 'gama2' (did you mean 'gamma2'?)"),
        (["modes", "lateral", "--set", "b_a"], "Error: malformed --set 'b_a': expected KEY=VALUE"),
        (["modes", "lateral", "--set", "b_a=three"], "Error: b_a = 'three' is not a number"),
        (["modes", "lateal"], "Error: Invalid value for '{longitudinal|lateral|three-axis}'"),
        (["modes", "lateral", "--preset", "etkin-lateal"],
         "Error: unknown preset 'etkin-lateal' (did you mean 'etkin-lateral'?)"),
        (["modes", "lateral", "--start", "B"], "Error: unknown start point 'B'"),
        (["modes", "lateral", "--set", "A_b0=0.9"], "Error: body inertias A_b0 = 0.9, B_b0 = 0.4, C_b0 = 0.4 are not physical"),
        (["forced", "lateral"], "Error: Invalid value for '[longitudinal|three-axis]'"),
        (["modes", "lateral", "--format", "xml"], "Error: Invalid value for '--format'"),
    ],
)
def test_bad_input_is_one_line_exit_2(args, message):
    r = run(*args)
    assert r.exit_code == 2, r.output
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), r.stderr
    assert "Traceback" not in r.stderr


def test_toml_error_gives_the_line(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[design]\nb_a = 3.0\nbp_a = = 2\n")
    r = run("modes", "lateral", "--start", str(f))
    assert r.exit_code == 2
    assert len(r.stderr.splitlines()) == 1 and "line 3" in r.stderr
    f.write_text("[design]\nb_a = 3.0\nbpa = 2\n")
    r = run("modes", "lateral", "--start", str(f))
    assert r.exit_code == 2 and "unknown design key 'bpa' (did you mean 'bp_a'?)" in r.stderr
    r = run("modes", "lateral", "--start", str(tmp_path / "missing.toml"))
    assert r.exit_code == 2 and "file not found" in r.stderr


def test_forced_in_degrees_for_an_eccentricity():
    """The paper's example: e = 0.012 (100 miles apogee to perigee, low orbit) and theta0 = 2e =
    0.024 rad = 1.37 deg; docs/model.md row 7 gives 2.0058 e at b_a 7, gamma1 1.0, i.e. 1.3791 deg."""
    doc = ok_json("forced", "--set", "b_a=7", "--set", "gamma1=1.0", "-e", "0.012")
    assert doc["eccentricity"] == 0.012
    assert doc["amplitude_deg"]["theta"] == pytest.approx(np.degrees(2.0058 * 0.012), abs=1e-4)
    assert doc["amplitude_deg"]["theta"] == pytest.approx(1.37, abs=0.01)
    r = run("forced", "--set", "b_a=7", "--set", "gamma1=1.0", "--eccentricity", "0.012")
    assert "at e = 0.012: theta0 = 0.0241 rad = 1.379 deg" in r.stdout
    bad = run("forced", "-e", "1.2")
    assert bad.exit_code == 2 and bad.stderr.startswith("Error: --eccentricity '1.2' is out of range; valid: 0 <= E < 1")
