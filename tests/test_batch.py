"""`ggopt batch`: exit codes 0, 1 and 2, the summaries' content, validation of
the whole file before anything runs, and configs/ci.toml (docs/model.md section 7 as a CI gate).
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from ggopt.studies.batch import BatchError, Expectation, load_batch, parse_expectation, run_batch
from ggopt.cli.main import cli
from ggopt.configs import config_path

#: One xdist worker runs this module, so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_batch")


def run(*args):
    return CliRunner().invoke(cli, ["batch", *map(str, args)])


def write(tmp_path: Path, text: str, name: str = "b.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


MODES_A = '''
[[study]]
name = "lateral-from-A"
kind = "modes"
group = "lateral"
start = "A"
expect = ["t_half <= 0.5", "stable == true"]
'''


# -- configs/ci.toml: the headline numbers -----------------------------------------------

@pytest.fixture(scope="module")
def ci(tmp_path_factory):
    out = tmp_path_factory.mktemp("ci")
    r = run(config_path("ci.toml"), "--out", out)
    return r, out


def test_ci_batch_passes(ci):
    r, out = ci
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "summary.json").read_text())
    assert doc["ok"] is True and doc["exit_code"] == 0
    assert doc["counts"]["passed"] == len(doc["studies"]) >= 10
    kinds = {s["kind"] for s in doc["studies"]}
    assert kinds == {"modes", "forced", "sweep", "optimize"}


def test_shipped_batch_runs_by_name(tmp_path, monkeypatch):
    """`ggopt batch ci` from any directory runs the shipped configs/ci.toml."""
    monkeypatch.chdir(tmp_path)
    r = run("ci", "--out", tmp_path / "o")
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["ok"] is True


def test_ci_summary_content(ci):
    _, out = ci
    doc = json.loads((out / "summary.json").read_text())
    by = {s["name"]: s for s in doc["studies"]}
    a = by["A-lateral"]
    assert a["status"] == "passed" and a["kind"] == "modes" and a["group"] == "lateral"
    assert a["start"] == "A (reconstructed)"
    assert a["elapsed_s"] >= 0
    e = a["expectations"][0]
    assert e["expect"] == "t_half == 0.4680 +- 5e-5" and e["holds"] is True
    assert e["measured"] == pytest.approx(0.4680, abs=5e-5)  # docs/model.md 7: point A
    assert by["paper-optimum"]["measured"]["t_half"] == pytest.approx(0.3099, abs=5e-5)  # docs/model.md 7
    assert by["forced-b5-gamma1-0.4"]["measured"]["forced_pitch"] == pytest.approx(4.2115, abs=5e-5)
    assert by["forced-best-b7-gamma1-1"]["measured"]["forced_pitch"] == pytest.approx(2.0058, abs=5e-5)
    # Each study's own outputs, listed relative to the folder, exist.
    for s in doc["studies"]:
        assert s["outputs"], s["name"]
        for p in s["outputs"]:
            assert (out / p).is_file(), p
    assert json.loads((out / "A-lateral" / "modes.json").read_text())["t_half_orbits"] == pytest.approx(
        0.4680, abs=5e-5)
    assert (out / "steepest-descent-from-A" / "history.csv").is_file()
    assert (out / "fig10-coupler" / "sweep.csv").is_file()
    # summary.csv: one row per expectation, with its measured value.
    with open(out / "summary.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == sum(len(s["expectations"]) for s in doc["studies"])
    assert set(rows[0]) >= {"name", "kind", "status", "expectation", "measured", "holds", "elapsed_s"}
    (row,) = [r for r in rows if r["expectation"] == "forced_pitch == 15.600 +- 5e-4"]
    assert float(row["measured"]) == pytest.approx(15.600, abs=5e-4)  # docs/model.md 7: resonance
    assert row["holds"] == "true"


# -- exit 1: an expectation fails ---------------------------------------------------------

def test_failing_expectation_exits_1(tmp_path):
    f = write(tmp_path, MODES_A + '''
[[study]]
name = "too-strict"
kind = "modes"
group = "lateral"
start = "paper-optimum"
expect = ["t_half <= 0.28", "stable == true"]
''')
    r = run(f, "--out", tmp_path / "o")
    assert r.exit_code == 1, r.output
    doc = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert doc["ok"] is False and doc["exit_code"] == 1
    assert [s["status"] for s in doc["studies"]] == ["passed", "failed"]
    strict = doc["studies"][1]["expectations"]
    # The paper's 0.28 does not hold for its own optimum here: it evaluates to 0.3099 (docs/model.md 7).
    assert strict[0]["holds"] is False and strict[0]["measured"] == pytest.approx(0.3099, abs=5e-5)
    assert strict[1]["holds"] is True
    assert "FAIL" in r.stdout and "too-strict" in r.stdout


def test_unstable_design_is_a_result_not_an_error(tmp_path):
    f = write(tmp_path, '''
[[study]]
name = "diverges"
kind = "modes"
group = "three-axis"
set = { b_a = 4.0, bp_a = 2.0, gamma1 = 0.3, gamma2 = 1.5, i_hat = 0.3 }
expect = ["t_half <= 1"]
''')
    r = run(f, "--out", tmp_path / "o")
    assert r.exit_code == 1
    doc = json.loads((tmp_path / "o" / "summary.json").read_text())
    e = doc["studies"][0]["expectations"][0]
    assert e["holds"] is False and e["measured"] is None  # t_half inf -> null in JSON
    with open(tmp_path / "o" / "summary.csv") as fh:
        assert next(csv.DictReader(fh))["measured"] == "inf"


def test_a_study_that_cannot_run_is_status_error(tmp_path, monkeypatch):
    from ggopt.studies import kinds as B
    from ggopt.core.errors import GGoptError

    def boom(study, prepared, folder):
        raise GGoptError("solver exploded")

    monkeypatch.setitem(B.KINDS, "modes", B.Kind("modes", (), B.GROUPS, B._modes_prepare, B._modes_fields,
                                                 boom, "broken"))
    summary = run_batch(load_batch(write(tmp_path, MODES_A)), tmp_path / "o")
    assert summary.exit_code == 1
    (res,) = summary.results
    assert res.status == "error" and res.message == "solver exploded"
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["counts"]["error"] == 1


# -- exit 2: an invalid file, validated before anything runs ------------------------------

def _error(r) -> str:
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1, r.stderr
    return r.stderr


def test_toml_syntax_error_names_its_line(tmp_path):
    f = write(tmp_path, '[[study]]\nname = "x"\nkind = "modes"\ngroup = lateral\n')
    msg = _error(run(f, "--out", tmp_path / "o"))
    assert "line 4" in msg


def test_unknown_key_is_named(tmp_path):
    f = write(tmp_path, MODES_A.replace('start = "A"', 'start = "A"\nexpct = []'))
    msg = _error(run(f))
    assert "unknown key 'expct'" in msg and "did you mean 'expect'" in msg and "lateral-from-A" in msg


def test_unknown_kind_specific_key_is_named(tmp_path):
    f = write(tmp_path, '[[study]]\nname = "s"\nkind = "sweep"\ngroup = "lateral"\ngird = ["b_a=2:4:3"]\n')
    msg = _error(run(f))
    assert "unknown key 'gird'" in msg and "did you mean 'grid'" in msg


@pytest.mark.parametrize("body,words", [
    ('kind = "modes"\ngroup = "lateral"\nset = { b_a = -1.0 }', ["b_a = -1.0", "out of range", "> 0"]),
    ('kind = "modez"\ngroup = "lateral"', ["unknown kind 'modez'", "modes, forced, sweep, optimize"]),
    ('kind = "modes"\ngroup = "lateral"\nexpect = ["t_hlf <= 1"]', ["unknown field 't_hlf'", "t_half"]),
    ('kind = "modes"\ngroup = "lateral"\nexpect = ["t_half < 1"]', ["operator '<'", "<=, >=, =="]),
    ('kind = "modes"\ngroup = "lateral"\nexpect = ["t_half <="]', ["malformed expectation"]),
    ('kind = "forced"\ngroup = "lateral"', ["does not apply to kind forced"]),
    ('kind = "modes"\ngroup = "sideways"', ["unknown group 'sideways'"]),
    ('kind = "modes"', ["'group' is required"]),
    ('kind = "sweep"\ngroup = "lateral"\ngrid = ["i_hat=0:1:0"]', ["NUM = 0"]),
    ('kind = "sweep"\ngroup = "lateral"\ngrid = ["b_a=2:4:3"]\nexpect = ["min(t_hlf) <= 1"]',
     ["unknown field 'min(t_hlf)'"]),
    ('kind = "optimize"\ngroup = "lateral"\nstart = "A"\nmethod = "steepest-ascent"', ["unknown method"]),
    ('kind = "optimize"\ngroup = "lateral"\nstart = "A"\nmax_iter = 0', ["max_iter = 0", ">= 1"]),
])
def test_bad_values_exit_2(tmp_path, body, words):
    f = write(tmp_path, f'[[study]]\nname = "x"\n{body}\n')
    msg = _error(run(f, "--out", tmp_path / "o"))
    for w in words:
        assert w in msg, (w, msg)
    assert not (tmp_path / "o").exists()


def test_whole_file_is_validated_before_running(tmp_path):
    f = write(tmp_path, MODES_A + '\n[[study]]\nname = "bad"\nkind = "modes"\ngroup = "lateral"\n'
              'set = { gamma2 = -0.5 }\n')
    msg = _error(run(f, "--out", tmp_path / "o"))
    assert "study 'bad'" in msg and "gamma2" in msg
    assert not (tmp_path / "o").exists()  # the valid first study did not run


def test_duplicate_names_and_empty_file(tmp_path):
    msg = _error(run(write(tmp_path, MODES_A + MODES_A)))
    assert "'lateral-from-A' is used twice" in msg
    msg = _error(run(write(tmp_path, 'description = "nothing"\n', "e.toml")))
    assert "no studies" in msg
    msg = _error(run(write(tmp_path, 'studies = 1\n', "t.toml")))
    assert "unknown top-level key 'studies'" in msg
    msg = _error(run(write(tmp_path, MODES_A.replace('"lateral-from-A"', '"summary.json"'), "r.toml")))
    assert "reserved" in msg
    msg = _error(run(tmp_path / "missing.toml"))
    assert "file not found" in msg


# -- expectations ---------------------------------------------------------------------------

def test_expectation_semantics():
    e = parse_expectation("t_half == 0.4680 +- 5e-5")
    assert (e.field, e.op, e.value, e.tolerance) == ("t_half", "==", 0.468, 5e-5)
    assert e.check(0.46802) and not e.check(0.4682) and not e.check(math.nan) and not e.check(None)
    assert parse_expectation("T_HALF <= 0.5").field == "t_half"  # case-insensitive
    le = parse_expectation("t_half <= 0.5")
    assert le.check(0.5) and not le.check(math.inf)
    assert parse_expectation("decay_rate >= -0.1").check(-0.07)
    assert parse_expectation("max(t_half) == inf").check(math.inf)
    b = parse_expectation("stable == true")
    assert b.check(True) and b.check(1.0) and not b.check(False)
    w = parse_expectation("stability == unstable")
    assert w.check("unstable") and not w.check("stable")
    assert parse_expectation("t_half == 1 ± 0.1").tolerance == 0.1
    for bad in ("t_half <= 0.5 +- 0.1", "stable <= true", "t_half == nan", "t_half == 1 +- -1", "<= 1"):
        with pytest.raises(BatchError):
            parse_expectation(bad)
    assert isinstance(le, Expectation)


def test_sweep_kind_parquet_and_aggregates(tmp_path):
    f = write(tmp_path, '''
[[study]]
name = "fig10"
kind = "sweep"
group = "lateral"
grid = ["i_hat=0:0.185:38"]
objectives = ["t_half"]
format = "parquet"
expect = ["rows == 38", "min(t_half) == 0.4680 +- 5e-5", "max(t_half) == 1.3530 +- 5e-5"]
''')
    summary = run_batch(load_batch(f), tmp_path / "o")
    assert summary.exit_code == 0, summary.document()
    (res,) = summary.results
    # docs/model.md 7 (Fig. 10): 1.353 at i_hat 0, falling to 0.468 at i_hat 0.185.
    assert res.measured["max(t_half)"] == pytest.approx(1.3530, abs=5e-5)
    assert (tmp_path / "o" / "fig10" / "sweep.parquet").is_file()


def test_summary_records_versions(ci):
    """the batch summary records the versions its results depend on."""
    import importlib.metadata as md

    import ggopt

    _, out = ci
    v = json.loads((out / "summary.json").read_text())["versions"]
    assert v["ggopt"] == ggopt.__version__ and v["numpy"] == md.version("numpy") and v["nlopt"] == md.version("nlopt")
