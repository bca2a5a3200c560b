"""``ggopt simulate``, ``ggopt check`` and ``ggopt modes --eccentricity`` (docs/simulate.md).

Sources: the rigid body's libration period 1/sqrt(3 sigma_p) orbits (docs/model.md section 8), the
modal solver's t_half (docs/model.md section 7), the paper's first-order forced pitch (section 3),
and the CLI's exit-code contract (usage errors exit 2 with one line naming the option and its range).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.core import inertias
from .paper import evaluate, as_batch

from .conftest import COMPILED, design


def _run(args):
    return CliRunner().invoke(cli, args, catch_exceptions=False)


def test_simulate_rigid_period_and_files(tmp_path):
    """--model rigid: the hinges locked, the libration period is 1/sqrt(3 sigma_p) orbits with the totals
    (sigma_p = B4/B, docs/model.md sections 3 and 8) to 1e-4 at 1 deg; every file written, the series in
    degrees starting at the state in the summary."""
    out = tmp_path / "sim"
    res = _run(["simulate", "longitudinal", "--model", "rigid", "--orbits", "2", "--out", str(out),
                "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    p, _ = as_batch(design("etkin-longitudinal"))
    c = inertias(p)
    period = 1 / math.sqrt(3 * float(c.B4[0] / c.B[0]))
    assert doc["measured"]["period_orbits"] == pytest.approx(period, rel=1e-4)
    assert doc["linear"]["period_orbits"] == pytest.approx(period, rel=1e-9)
    assert sorted(x.name for x in out.iterdir()) == ["series.csv", "simulate.png", "summary.json"]
    lines = (out / "series.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[:4] == ["orbit", "true_anomaly_deg", "theta_deg", "theta_rate_deg"]
    assert float(lines[1].split(",")[2]) == pytest.approx(doc["initial_deg"]["theta"], abs=1e-12)
    assert doc["self_check"]["jacobi_drift"] < 1e-8


def test_simulate_linear_model_t_half_and_parquet(tmp_path):
    """--model linear: the measured t_half is the modal solver's (docs/model.md section 7, b_a 5 gamma1 0.4:
    the symmetric mode is the least damped, 0.7387) to 1 %; --series parquet writes the same columns."""
    pa = pytest.importorskip("pyarrow.parquet")
    res = _run(["simulate", "longitudinal", "--model", "linear", "--orbits", "2", "--out", str(tmp_path),
                "--series", "parquet", "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["measured"]["t_half_orbits"] == pytest.approx(0.7387, rel=0.01)
    tbl = pa.read_table(tmp_path / "series.parquet")
    assert tbl.column_names[:3] == ["orbit", "true_anomaly_deg", "theta_deg"]


def test_simulate_tumbles_is_a_result():
    """An amplitude beyond the well: a result (exit 0) that says it tumbled, and when."""
    res = _run(["simulate", "longitudinal", "--model", "rigid", "--orbits", "1", "--initial", "theta'=200deg"])
    assert res.exit_code == 0
    assert "TUMBLED" in res.output and "at orbit 0." in res.output


def test_simulate_steady_rigid_small_e():
    """--steady at small e: the periodic pitch amplitude over e is 2/(3 sigma_p - 1) (docs/model.md
    section 8), within 1 % at e = 0.005."""
    res = _run(["simulate", "longitudinal", "--model", "rigid", "--orbits", "1", "-e", "0.005", "--steady",
                "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    p, _ = as_batch(design("etkin-longitudinal"))
    c = inertias(p)
    sig = float(c.B4[0] / c.B[0])
    assert doc["measured"]["pitch_over_e"] == pytest.approx(2 / (3 * sig - 1), rel=0.01)


@pytest.mark.parametrize("args,word", [
    (["--orbits", "-1"], "--orbits"), (["--orbits", "nan"], "--orbits"), (["--orbits", "inf"], "--orbits"),
    (["-e", "1"], "eccentricity"), (["-e", "-0.1"], "eccentricity"),
    (["--initial", "thetaa=3deg"], "thetaa"), (["--initial", "theta=abc"], "--initial"),
    (["--mode", "9"], "--mode 9"), (["--mode", "0"], "--mode 0"),
    (["--initial", "theta=3deg", "--steady"], "exclusive"), (["--rtol", "0"], "--rtol"),
    (["--method", "RK4"], "--method"),
])
def test_simulate_bad_input_exits_2_in_one_line(args, word):
    """The issue's bad-input list: exit 2, one line on stderr naming the option and its valid range."""
    res = CliRunner().invoke(cli, ["simulate", "longitudinal", "--model", "rigid", *args])
    assert res.exit_code == 2, res.output
    msg = res.output.strip()
    assert word in msg and len(msg.splitlines()) == 1 and "Traceback" not in msg


@pytest.fixture
def linear_equations(monkeypatch):
    """The CLI's plumbing through the paper's linear equations (fast); the nonlinear equations are
    checked in tests/test_simulate.py and test_floquet.py."""
    import ggopt.core.analysis.simulate as sim_mod

    real = sim_mod.group_equations
    monkeypatch.setattr(sim_mod, "group_equations", lambda g, p, model="nonlinear", **kw: real(g, p, "linear", spacecraft=kw["spacecraft"], damped=kw.get("damped", True)))


def test_modes_eccentricity_zero_is_the_circular_orbit(linear_equations):
    """ggopt modes -e 0 (Floquet): t_half equals the circular-orbit t_half (docs/model.md section 8) to 1e-6;
    lateral point A (reconstructed, docs/model.md section 7: 0.4680)."""
    res = _run(["modes", "lateral", "--start", "A", "-e", "0", "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["t_half_orbits"] == pytest.approx(doc["linear_t_half_orbits"], rel=1e-6)
    assert doc["t_half_orbits"] == pytest.approx(0.4680, abs=1e-4)
    assert doc["stability"] == "stable"
    assert doc["det_monodromy"] == pytest.approx(doc["exp_trace_integral"], rel=1e-7)


def test_modes_eccentricity_pitch(linear_equations):
    """ggopt modes -e 0.05: the first-order periodic pitch amplitude is the forced response |theta0|/e times e
    (docs/model.md section 3; b_a 7, gamma1 1.0: 2.0058), to 1e-5."""
    res = _run(["modes", "longitudinal", "--set", "b_a=7", "--set", "gamma1=1", "-e", "0.05", "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert math.radians(doc["pitch_amplitude_deg"]) / 0.05 == pytest.approx(2.0058, abs=1e-4)


def test_check_passes_and_fails_on_tolerance(linear_equations):
    """ggopt check: a 1 deg decay of point A agrees with the eigenvalue to 1 % (exit 0); asking for 1e-12
    makes the same comparison fail (the fit's own error is ~1e-7: exit 1, a result, not a usage error)."""
    base = ["check", "lateral", "--start", "A", "--orbits", "0.5"]
    ok = _run(base)
    assert ok.exit_code == 0, ok.output
    assert "PASS" in ok.output
    bad = _run(base + ["--tolerance", "1e-12"])
    assert bad.exit_code == 1 and "FAIL" in bad.output


@COMPILED
def test_simulate_a_description_from_named_angles():
    """--preset rigid-body (a spacecraft description, docs/spacecraft.md) with --initial theta=0.5deg: the
    pitch libration alone is excited, at the period 1/sqrt(3 (A - C)/B) orbits of docs/model.md section 8
    (A 0.9, B 1.0, C 0.4: 0.8165), measured to 1e-4; the linear column names the same mode."""
    res = _run(["simulate", "three-axis", "--preset", "rigid-body", "--orbits", "1", "--initial", "theta=0.5deg",
                "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    period = 1 / math.sqrt(3 * (0.9 - 0.4) / 1.0)
    assert doc["measured"]["period_orbits"] == pytest.approx(period, rel=1e-4)
    assert doc["linear"]["period_orbits"] == pytest.approx(period, rel=1e-9)
    assert doc["coordinates"] == ["phi", "theta", "psi"]


@pytest.mark.parametrize("extra", [[], ["--eccentricity", "0"]])
def test_steady_in_a_circular_orbit_is_a_usage_error(extra):
    """issue 20 item 2: --steady at e = 0 was accepted and printed an empty start line and 't_half inf'
    (the circular orbit forces nothing: its periodic motion is the rest state). Now exit 2 and one line
    naming --eccentricity, before anything is simulated."""
    r = CliRunner().invoke(cli, ["simulate", "lateral", "--steady", *extra])
    assert r.exit_code == 2, r.output
    assert r.stderr.strip() == ("Error: --steady needs --eccentricity > 0 (a circular orbit forces no periodic "
                                "motion); valid: --eccentricity E with 0 < E < 1")
    assert r.stdout == ""


def test_check_interrupted_in_the_floquet_stage_prints_the_free_decay(linear_equations, monkeypatch):
    """Ctrl-C during check's second stage: the free decay's rows are printed with no verdict (exit 130), the
    same rows as a finished check prints; one design leaves nothing to resume, and the message says so."""
    import ggopt.core.analysis.floquet as floquet_mod

    base = ["check", "longitudinal", "--set", "b_a=7", "--set", "gamma1=1", "--orbits", "0.5"]
    done = _run(base)
    assert done.exit_code == 0, done.output

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(floquet_mod, "floquet", interrupted)
    r = _run(base)
    assert r.exit_code == 130, r.output
    printed = r.stdout.splitlines()
    assert printed[-1] == "INTERRUPTED before the forced-pitch check: no verdict"
    def cells(lines):  # the table's cells (its widths follow the longest quantity)
        return [x.split() for x in lines if not x.startswith(("pitch amplitude", "---"))]

    assert cells(printed[:-1]) == cells(done.stdout.splitlines()[:-1])
    assert "nothing to resume" in r.stderr


def test_modes_e_interrupted_says_there_is_nothing_to_resume(monkeypatch):
    import ggopt.core.analysis.floquet as floquet_mod

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(floquet_mod, "floquet", interrupted)
    r = _run(["modes", "lateral", "--start", "A", "-e", "0.1"])
    assert r.exit_code == 130 and r.stdout == ""
    assert r.stderr.strip() == ("Interrupted (SIGINT): one design's Floquet analysis is one calculation: nothing "
                                "partial to print or resume")
