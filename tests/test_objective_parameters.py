"""Objectives that take a parameter: ``NAME@VALUE`` (docs/guide/objectives.md, docs/simulate.md "Objectives").

Sources: at e = 0 the Floquet multipliers are exp(2 pi s) of the circular orbit's eigenvalues
(docs/simulate.md, "Floquet analysis"), so ``t_half_elliptic@0`` is the modal ``t_half``; the
periodic pitch amplitude is the nonlinear counterpart of ``forced_pitch`` times e (docs/simulate.md,
"Objectives"; docs/model.md section 3), the difference being of order e^2 (tests/test_floquet.py's
e -> -e symmetry); the documented syntax and messages (docs/guide/objectives.md); an undamped rigid
body's multipliers lie on the unit circle (marginal: "inf unless asymptotically stable").
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.core import get_objective
from .paper import evaluate
from ggopt.core.errors import GGoptError, ObjectiveError
from ggopt.core.analysis.floquet import ELLIPTIC_E
from ggopt.core.objectives import OBJECTIVES
from ggopt.optimizers.text import parse_constraint

from .conftest import COMPILED, design


@pytest.fixture(scope="module")
def fig5():
    """etkin-longitudinal at b_a 5, gamma1 0.4 (docs/model.md section 7): stable, t_half 0.74 orbits."""
    return evaluate("longitudinal", design("etkin-longitudinal", b_a=5.0, gamma1=0.4))


@COMPILED
def test_t_half_elliptic_at_e0_is_the_circular_t_half(fig5):
    """docs/simulate.md: at e = 0, rho = exp(2 pi s), so t_half from |rho|max is the modal t_half (1e-6 rel)."""
    got = get_objective("t_half_elliptic@0", "longitudinal")(fig5)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, fig5.t_half(), rtol=1e-6)


@COMPILED
def test_pitch_amplitude_over_e_tends_to_forced_pitch(fig5):
    """docs/simulate.md: pitch_amplitude (deg) is the nonlinear counterpart of forced_pitch * e (rad/e);
    the relative difference is O(e^2) (tests/test_floquet.py), below 4 e^2 = 1e-4 at e = 0.005."""
    e = 0.005
    amp = get_objective(f"pitch_amplitude@{e}", "longitudinal")(fig5)
    linear = fig5.forced_pitch() * e * 180.0 / np.pi
    assert np.all(np.isfinite(linear)) and np.all(linear > 1.0)  # degrees; a non-trivial amplitude
    np.testing.assert_allclose(amp, linear, rtol=4 * e**2)


@pytest.mark.parametrize("typed, canonical, e", [
    ("t_half_elliptic@0.1", "t_half_elliptic@0.1", 0.1),
    ("T_Half_Elliptic @ .10", "t_half_elliptic@0.1", 0.1),
    ("pitch_amplitude@5e-2", "pitch_amplitude@0.05", 0.05),
    ("t_half_elliptic@0", "t_half_elliptic@0", 0.0),
    ("t_half_elliptic@0.0", "t_half_elliptic@0", 0.0),
])
def test_parsing_gives_the_canonical_name(typed, canonical, e):
    """docs/guide/objectives.md: NAME@VALUE, case-insensitive, VALUE canonical as the shortest round-trip text."""
    obj = get_objective(typed)
    assert obj.name == canonical
    assert f"e = {e:g}" in obj.description
    assert obj.parameter is OBJECTIVES[canonical.split("@")[0]].parameter
    assert get_objective(canonical) is obj  # built once, cached


def test_plain_name_keeps_the_default():
    """docs/simulate.md: the plain names are at the paper's e = 0.012."""
    plain = get_objective("pitch_amplitude")
    assert plain.parameter.default == ELLIPTIC_E == 0.012
    assert plain.name == "pitch_amplitude" and "e = 0.012" in plain.description
    assert get_objective("pitch_amplitude@0.012").description == plain.description


@pytest.mark.parametrize("typed, message", [
    ("t_half_elliptic@abc",
     "objective 't_half_elliptic': orbit eccentricity e = 'abc' in 't_half_elliptic@abc' is not a number; "
     "valid: 0 <= e < 1"),
    ("t_half_elliptic@1.5",
     "objective 't_half_elliptic': orbit eccentricity e = '1.5' in 't_half_elliptic@1.5' is out of range; "
     "valid: 0 <= e < 1"),
    ("pitch_amplitude@-0.1",
     "objective 'pitch_amplitude': orbit eccentricity e = '-0.1' in 'pitch_amplitude@-0.1' is out of range; "
     "valid: 0 <= e < 1"),
    ("pitch_amplitude@1",
     "objective 'pitch_amplitude': orbit eccentricity e = '1' in 'pitch_amplitude@1' is out of range; "
     "valid: 0 <= e < 1"),
    ("t_half_elliptic@nan",
     "objective 't_half_elliptic': orbit eccentricity e = 'nan' in 't_half_elliptic@nan' is out of range; "
     "valid: 0 <= e < 1"),
    ("t_half@0.1",
     "objective 't_half' takes no parameter, got 't_half@0.1'; valid: t_half "
     "(NAME@VALUE works for: t_half_elliptic, pitch_amplitude, trim_angle, pointing_error, ceiling_km)"),
])
def test_bad_values_are_one_line_errors(typed, message):
    """docs/guide/objectives.md: objective, value and valid range in one line; an ObjectiveError (ValueError)."""
    with pytest.raises(ObjectiveError) as info:
        get_objective(typed)
    assert str(info.value) == message
    assert isinstance(info.value, GGoptError) and isinstance(info.value, ValueError)


def test_group_is_checked_after_the_parameter():
    """docs/simulate.md: pitch_amplitude applies to longitudinal and three-axis only."""
    with pytest.raises(ObjectiveError, match="objective 'pitch_amplitude@0.05' does not apply to the lateral group"):
        get_objective("pitch_amplitude@0.05", "lateral")


def test_constraint_text_takes_the_parameter():
    """docs/guide/objectives.md: --constraint NAME@VALUE<=LIMIT."""
    c = parse_constraint("pitch_amplitude@0.05<=1.5")
    assert (c.name, c.op, c.limit) == ("pitch_amplitude@0.05", "<=", 1.5)
    assert get_objective(c.name).limit_error(c.op, c.limit) is None
    assert get_objective(c.name).limit_error("<=", -1.0) == "pitch_amplitude@0.05<=VALUE needs VALUE > 0, got -1"


@pytest.mark.parametrize("args", [
    ["sweep", "longitudinal", "--grid", "b_a=3:5:2", "--objective", "t_half_elliptic@1.5", "--out", "-"],
    ["optimize", "longitudinal", "--start", "fig5", "--constraint", "pitch_amplitude@abc<=1"],
    ["optimize", "longitudinal", "--start", "fig5", "--objective", "forced_pitch@0.1"],
])
def test_cli_bad_value_is_exit_2(args):
    """The brief's exit codes (docs/conventions.md): a bad value is a usage error, exit 2, one line."""
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2, r.output
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: objective '") and "Traceback" not in r.output


def test_objectives_lists_the_parameter():
    """docs/guide/objectives.md: the parameter column (JSON: a dict, null for an objective without one)."""
    r = CliRunner().invoke(cli, ["objectives", "--format", "json"])
    assert r.exit_code == 0, r.output
    doc = {o["name"]: o["parameter"] for o in json.loads(r.stdout)}
    want = {"name": "e", "unit": "-", "meaning": "orbit eccentricity", "default": 0.012, "min": 0.0, "max": 1.0}
    assert doc["t_half_elliptic"] == want and doc["pitch_amplitude"] == want
    assert doc["t_half"] is None and doc["forced_pitch"] is None
    r = CliRunner().invoke(cli, ["objectives", "--format", "csv"])
    rows = {row["name"]: row for row in csv.DictReader(r.stdout.splitlines())}
    assert rows["t_half_elliptic"]["parameter"] == "e=0.012 (0 <= e < 1)" and rows["stable"]["parameter"] == ""


@pytest.mark.parametrize("suffix, e", [("csv", "0.05"), ("parquet", "0")])
@COMPILED
def test_sweep_writes_the_parameter_column(tmp_path, suffix, e):
    """docs/guide/objectives.md: the column is named NAME@VALUE in CSV and Parquet. An undamped rigid body
    (--preset rigid-body) has |rho| = 1 (marginal), so t_half_elliptic is inf (docs/simulate.md)."""
    out = tmp_path / f"s.{suffix}"
    r = CliRunner().invoke(cli, ["sweep", "longitudinal", "--preset", "rigid-body", "--grid", "A=1.1:1.4:2",
                                 "--objective", f"t_half_elliptic@{e}", "--out", str(out)])
    assert r.exit_code == 0, r.output
    if suffix == "csv":
        with open(out, newline="") as f:
            rows = list(csv.DictReader(f))
        header, col = list(rows[0]), [float(row[f"t_half_elliptic@{e}"]) for row in rows]
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(out)
        header, col = table.column_names, table.column(f"t_half_elliptic@{e}").to_pylist()
    assert header == ["A", "B", "C", f"t_half_elliptic@{e}"]
    assert col == [np.inf, np.inf]


@COMPILED
def test_batch_sweep_expects_on_the_parameter_column(tmp_path):
    """docs/guide/objectives.md: a batch study's objectives and expectations take NAME@VALUE; the undamped
    rigid body is marginal at e = 0 too (|rho| = 1: t_half_elliptic inf, docs/simulate.md)."""
    f = tmp_path / "b.toml"
    f.write_text('[[study]]\nname = "ecc"\nkind = "sweep"\ngroup = "longitudinal"\npreset = "rigid-body"\n'
                 'grid = ["A=1.1:1.4:2"]\nobjectives = ["t_half_elliptic@0"]\n'
                 'expect = ["rows == 2", "min(t_half_elliptic@0) >= 1e300"]\n')
    r = CliRunner().invoke(cli, ["batch", str(f), "--out", str(tmp_path / "out")])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "out" / "summary.json").read_text())
    checks = [e for s in doc["studies"] for e in s["expectations"]]
    assert [c["holds"] for c in checks] == [True, True], checks
