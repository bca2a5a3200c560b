"""``ggopt sweep`` and :mod:`ggopt.studies`: rows, order, studies, errors.

Sources of the asserted values: docs/model.md section 7 (reference rows), and the
invariant that a sweep row is the same evaluation as ``ggopt modes`` /
``ggopt forced`` of the same design (tolerance 1e-9 relative: the batched
eigenvalue-only solver and the single-design eigenvector solver round
differently in the last bits).
"""

from __future__ import annotations

import csv
import itertools
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from ggopt.cli.main import cli
from .paper import KEYS
from ggopt.studies import (DesignList, Grid, GridAxis, LatinHypercube, SweepError, SweepSpec, evaluate_designs,
                         load_study, run_sweep, study_names)


def invoke(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    flag = {"true": 1.0, "false": 0.0}  # stable is a boolean column (docs/conventions.md, "Sweep columns")
    return rows[0], [[flag[x] if x in flag else float(x) for x in r] for r in rows[1:]]


def num(x):
    return math.inf if x is None else x


# -- rows equal ggopt modes / ggopt forced --------------------------------

def test_lateral_rows_equal_modes_json(tmp_path):
    out = tmp_path / "lat.csv"
    r = invoke("sweep", "lateral", "--grid", "gamma2=0.3:1.2:3", "--grid", "i_hat=0:0.4:3", "-o", str(out))
    assert r.exit_code == 0, r.output
    header, rows = read_csv(out)
    assert header == list(KEYS) + ["t_half", "period", "stable", "decay_rate"]
    assert len(rows) == 9
    seen_unstable = False
    for row in rows:
        d = dict(zip(header, row))
        m = invoke("modes", "lateral", "--set", f"gamma2={d['gamma2']!r}", "--set", f"i_hat={d['i_hat']!r}",
                   "--format", "json")
        doc = json.loads(m.stdout)
        assert doc["design"] == {k: d[k] for k in KEYS}
        assert d["t_half"] == pytest.approx(num(doc["t_half_orbits"]), rel=1e-9)
        assert d["period"] == pytest.approx(num(doc["period_orbits"]), rel=1e-9)
        assert d["stable"] == float(doc["stable"])
        # decay_rate = -max Re s, the least-damped mode's (docs/model.md section 1): finite where t_half is inf
        assert d["decay_rate"] == pytest.approx(-doc["modes"][0]["eigenvalue"][0], rel=1e-9)
        seen_unstable |= not doc["stable"]
    assert seen_unstable  # the grid crosses the stability boundary: t_half inf there
    assert any(math.isinf(r[header.index("t_half")]) for r in rows)


def test_longitudinal_rows_equal_forced_and_modes_json(tmp_path):
    out = tmp_path / "lon.csv"
    r = invoke("sweep", "longitudinal", "--grid", "b_a=4:5:2", "--grid", "gamma1=0.1:0.4:2", "-o", str(out))
    assert r.exit_code == 0, r.output
    header, rows = read_csv(out)
    assert header == list(KEYS) + ["t_half", "period", "stable", "decay_rate", "forced_pitch"]
    for row in rows:
        d = dict(zip(header, row))
        sets = ["--set", f"b_a={d['b_a']!r}", "--set", f"gamma1={d['gamma1']!r}", "--format", "json"]
        f = json.loads(invoke("forced", "longitudinal", *sets).stdout)
        m = json.loads(invoke("modes", "longitudinal", *sets).stdout)
        assert d["forced_pitch"] == pytest.approx(f["amplitude_over_e"]["theta"], rel=1e-9)
        assert d["t_half"] == pytest.approx(num(m["t_half_orbits"]), rel=1e-9)
    # docs/model.md section 7: b_a 5, gamma1 0.4 -> forced pitch 4.2115; b_a 4, gamma1 0.1 -> 15.600
    by = {(d[0], round(d[2], 12)): d for d in rows}
    assert by[(5.0, 0.4)][header.index("forced_pitch")] == pytest.approx(4.2115, abs=1e-4)
    assert by[(4.0, 0.1)][header.index("forced_pitch")] == pytest.approx(15.600, abs=1e-3)


# -- order ------------------------------------------------------------------

def test_two_key_grid_order_last_fastest(tmp_path):
    out = tmp_path / "g.csv"
    r = invoke("sweep", "lateral", "--grid", "b_a=2:4:3", "--grid", "gamma2=0.5:1:5", "-o", str(out),
               "--chunk-size", "4")
    assert r.exit_code == 0, r.output
    header, rows = read_csv(out)
    got = [(row[0], row[3]) for row in rows]
    assert got == list(itertools.product(np.linspace(2, 4, 3), np.linspace(0.5, 1, 5)))


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, 5), min_size=1, max_size=3), st.integers(1, 40))
def test_grid_chunks_unravel_to_the_full_product(nums, chunk):
    keys = ["b_a", "bp_a", "gamma2"][: len(nums)]
    grid = Grid(tuple(GridAxis(k, 1.0, 2.0 + i, n) if n > 1 else GridAxis(k, 1.0, 1.0, 1)
                      for i, (k, n) in enumerate(zip(keys, nums))))
    full = list(itertools.product(*(a.values() for a in grid.axes)))
    parts = [grid.columns(lo, min(grid.n, lo + chunk)) for lo in range(0, grid.n, chunk)]
    got = list(zip(*(np.concatenate([p[k] for p in parts]) for k in keys)))
    assert grid.n == len(full) and got == full


def test_chunk_size_does_not_change_csv_bytes(tmp_path):
    spec = SweepSpec("lateral", Grid.parse(["bp_a=2:3:3", "gamma2=0.2:1.5:7"]))
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    run_sweep(spec, a, chunk_size=1)
    run_sweep(spec, b, chunk_size=1000)
    assert a.read_bytes() == b.read_bytes()


def test_list_rows_in_file_order_and_full_precision(tmp_path):
    src = tmp_path / "designs.csv"
    src.write_text("i_hat,gamma2\n0.185,0.73\n0,0.1\n0.1,0.30000000000000004\n")
    out = tmp_path / "o.csv"
    r = invoke("sweep", "lateral", "--list", str(src), "--objective", "T_HALF", "-o", str(out))
    assert r.exit_code == 0, r.output
    header, rows = read_csv(out)
    assert header == list(KEYS) + ["t_half"]
    assert [(x[4], x[3]) for x in rows] == [(0.185, 0.73), (0.0, 0.1), (0.1, 0.30000000000000004)]
    assert rows[0][-1] == pytest.approx(0.4680, abs=1e-4)  # docs/model.md section 7, point A


def test_parquet_equals_csv_values(tmp_path):
    import pyarrow.parquet as pq

    spec = SweepSpec("longitudinal", Grid.parse(["b_a=3:7:3", "gamma1=0:1:4"]))
    run_sweep(spec, tmp_path / "o.csv", chunk_size=5)
    run_sweep(spec, tmp_path / "o.parquet", chunk_size=5)
    header, rows = read_csv(tmp_path / "o.csv")
    t = pq.read_table(tmp_path / "o.parquet")
    assert t.column_names == header
    assert np.array_equal(np.array(rows), np.column_stack([t[c].to_numpy() for c in header]))
    assert pq.ParquetFile(tmp_path / "o.parquet").metadata.num_row_groups == 3


# -- studies: docs/model.md section 7 ------------------------------------------

def test_fig10_study_reproduces_model_reference(tmp_path):
    """docs/model.md 7: b_a 3, bp_a 2.5, gamma2 0.73: t_half 1.353 at i_hat 0, 0.468 at i_hat 0.185."""
    out = tmp_path / "fig10.csv"
    r = invoke("sweep", "--study", "fig10", "-o", str(out))
    assert r.exit_code == 0, r.output
    header, rows = read_csv(out)
    col = {k: i for i, k in enumerate(header)}
    assert all(row[col["b_a"]] == 3.0 and row[col["bp_a"]] == 2.5 and row[col["gamma2"]] == 0.73 for row in rows)
    by = {round(row[col["i_hat"]], 9): row for row in rows}
    assert by[0.0][col["t_half"]] == pytest.approx(1.353, abs=1e-3)
    assert by[0.185][col["t_half"]] == pytest.approx(0.468, abs=1e-3)
    # the curve's minimum is point A (reconstructed there)
    best = min(rows, key=lambda row: row[col["t_half"]])
    assert best[col["i_hat"]] == pytest.approx(0.185, abs=1e-9)


def test_fig9_and_fig5_studies_hit_model_reference(tmp_path):
    s9 = load_study("fig9")
    cols = evaluate_designs(s9.group, s9.design_columns(0, s9.n_designs), s9.objective_names, spacecraft=s9.base.spacecraft)
    sel = (cols["b_a"] == 3) & (cols["bp_a"] == 2.5)
    assert cols["t_half"][sel].min() == pytest.approx(1.3530, abs=1e-3)  # best gamma2 at i_hat 0
    s5 = load_study("fig5")
    cols = evaluate_designs(s5.group, s5.design_columns(0, s5.n_designs), s5.objective_names, spacecraft=s5.base.spacecraft)
    i = np.flatnonzero((cols["b_a"] == 5) & np.isclose(cols["gamma1"], 0.4))[0]
    assert cols["t_half_antisymmetric"][i] == pytest.approx(0.3408, abs=1e-4)


def test_all_figure_studies_load():
    names = study_names()
    assert {f"fig{i}" for i in range(5, 11)} <= set(names)
    groups = {n: load_study(n).group for n in names}
    assert groups["fig5"] == groups["fig7"] == "longitudinal"
    assert groups["fig8"] == groups["fig10"] == "lateral"
    assert load_study("fig8").base.design["i_hat"] == 0.0


def test_study_unknown_key_is_named(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('group = "lateral"\ngrid = ["gamma2=0.1:1:3"]\ngird = 1\n')
    with pytest.raises(SweepError, match="unknown key 'gird'"):
        load_study(p)


# -- Latin hypercube --------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(st.integers(1, 3000), st.integers(0, 2**64 - 1))
def test_latin_hypercube_one_point_per_stratum(n, seed):
    lhs = LatinHypercube(n, seed, (("gamma2", 0.1, 2.0), ("i_hat", 0.0, 0.4)))
    u = np.concatenate([lhs.unit(lo, min(n, lo + 997)) for lo in range(0, n, 997)])
    assert u.shape == (n, 2) and (u >= 0).all() and (u < 1).all()
    for j in range(2):
        assert np.array_equal(np.sort(np.floor(u[:, j] * n)), np.arange(n))


def test_latin_hypercube_reproducible_by_seed(tmp_path):
    args = ["sweep", "lateral", "--random", "50", "--bounds", "i_hat=0:0.4", "--bounds", "gamma2=0.3:1.2"]
    for name, seed in (("a", "7"), ("b", "7"), ("c", "8")):
        assert invoke(*args, "--seed", seed, "-o", str(tmp_path / f"{name}.csv")).exit_code == 0
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert (tmp_path / "a.csv").read_bytes() != (tmp_path / "c.csv").read_bytes()
    header, rows = read_csv(tmp_path / "a.csv")
    ih = np.array([r[header.index("i_hat")] for r in rows])
    assert ih.min() >= 0 and ih.max() < 0.4


# -- stderr and progress ------------------------------------------------------

def test_nothing_on_stderr_when_not_a_terminal(tmp_path):
    r = invoke("sweep", "lateral", "--grid", "gamma2=0.3:1:3", "-o", str(tmp_path / "o.csv"))
    assert r.exit_code == 0 and r.stderr == ""
    assert r.stdout.startswith("wrote 3 designs")
    r = invoke("sweep", "lateral", "--grid", "gamma2=0.3:1:3", "-o", str(tmp_path / "o.csv"), "--quiet")
    assert r.exit_code == 0 and r.stderr == "" and r.stdout == ""


def test_progress_callback_counts_to_total(tmp_path):
    calls = []
    res = run_sweep(SweepSpec("lateral", Grid.parse(["gamma2=0.1:1:10"])), tmp_path / "o.csv", chunk_size=3,
                    progress=lambda done, total: calls.append((done, total)))
    assert calls == [(0, 10), (3, 10), (6, 10), (9, 10), (10, 10)]
    assert (res.rows, res.chunks, res.resumed_rows) == (10, 4, 0)


# -- every error path: exit 2, one line on stderr ------------------------------

BAD = [
    (["lateral", "--grid", "b_a=1:3:0"], "NUM"),
    (["lateral", "--grid", "b_a=3:1:3"], "START 3.0 > STOP 1.0"),
    (["lateral", "--grid", "b_a=1:1:3"], "START = STOP"),
    (["lateral", "--grid", "b_a=1:3"], "malformed --grid"),
    (["lateral", "--grid", "b_a=1:x:3"], "not a number"),
    (["lateral", "--grid", "b_a=1:3:2.5"], "not an integer"),
    (["lateral", "--grid", "b_a=0:3:3"], "b_a = 0.0 is out of range"),
    (["lateral", "--grid", "bogus=1:3:3"], "unknown --grid key 'bogus'"),
    (["lateral", "--grid", "gamma1=0:1:3"], "does not affect the lateral group"),
    (["longitudinal", "--grid", "i_hat=0:1:3"], "does not affect the longitudinal group"),
    (["lateral", "--grid", "b_a=1:3:3", "--grid", "b_a=1:2:2"], "given twice"),
    (["lateral", "--grid", "A_b0=0.1:2:3"], "not physical"),
    (["lateral", "--grid", "b_a=1:3:3", "--objective", "forced_pitch"], "does not apply to the lateral group"),
    (["lateral", "--grid", "b_a=1:3:3", "--objective", "t_halff"], "unknown objective 't_halff'"),
    (["lateral", "--grid", "b_a=1:3:3", "--objective", "t_half", "--objective", "T_half"], "given twice"),
    (["lateral", "--grid", "b_a=1:3:3", "--set", "b_a=-1"], "b_a = -1.0 is out of range"),
    (["lateral", "--grid", "b_a=1:3:3", "--preset", "nope"], "unknown preset"),
    (["lateral", "--random", "5", "--seed", "1", "--bounds", "b_a=3:1"], "LO 3.0 >= HI 1.0"),
    (["lateral", "--random", "5", "--seed", "1", "--bounds", "b_a=3:3"], "LO 3.0 >= HI 3.0"),
    (["lateral", "--random", "0", "--seed", "1", "--bounds", "b_a=1:3"], "--random N = 0"),
    (["lateral", "--random", "5", "--seed", "-1", "--bounds", "b_a=1:3"], "--seed"),
    (["lateral", "--random", "5", "--seed", "1"], "at least one --bounds"),
    (["lateral", "--seed", "1", "--grid", "b_a=1:3:3"], "--seed belongs with --random"),
    (["lateral", "--random", "x", "--seed", "1"], "--random"),
    (["lateral"], "choose one sampling"),
    (["lateral", "--grid", "b_a=1:3:3", "--random", "3"], "got --grid and --random"),
    (["--grid", "b_a=1:3:3"], "missing GROUP"),
    (["planar", "--grid", "b_a=1:3:3"], "planar"),
    (["lateral", "--grid", "b_a=1:3:3", "--chunk-size", "0"], "--chunk-size"),
    (["lateral", "--list", "/nonexistent/designs.csv"], "not found"),
    (["--study", "nope"], "unknown study 'nope'"),
    (["longitudinal", "--study", "fig10"], "differs from the study's group"),
    (["--study", "fig10", "--grid", "b_a=1:3:3"], "choose one sampling"),
]


@pytest.mark.parametrize("args,needle", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_spec_is_one_line_exit_2(tmp_path, args, needle):
    out = tmp_path / "o.csv"
    r = invoke("sweep", *args, "-o", str(out))
    assert r.exit_code == 2
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: ") and needle in lines[0], r.stderr
    assert "Traceback" not in r.output and not out.exists()


@pytest.mark.parametrize("text,needle", [
    ("foo,gama2\n3,1\n", "line 1: no design-key column (found 'foo', 'gama2' (did you mean 'gamma2'?))"),
    ("b_a,gamma2\n3,0.7\n3,abc\n", "line 3, column gamma2: 'abc' is not a number"),
    ("b_a,gamma2\n3,0.7\n\n-3,0.7\n", "line 4, column b_a: b_a = -3 is out of range"),
    ("b_a,gamma2\n3,0.7,1\n", "line 2: 3 values, expected 2"),
    ("b_a,b_a\n3,3\n", "given twice"),
    ("b_a,gamma2\n", "no design rows"),
    ("", "empty file"),
])
def test_bad_list_names_row_and_column(tmp_path, text, needle):
    src = tmp_path / "d.csv"
    src.write_text(text)
    r = invoke("sweep", "lateral", "--list", str(src), "-o", str(tmp_path / "o.csv"))
    assert r.exit_code == 2
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr


def test_bad_output_paths(tmp_path):
    args = ["sweep", "lateral", "--grid", "b_a=1:3:3", "-o"]
    for out, needle in ((tmp_path / "o.txt", "is not a .csv or .parquet or .pq file name; valid: FILE.csv"),
                        (tmp_path / "no" / "o.csv", "does not exist")):
        r = invoke(*args, str(out))
        assert r.exit_code == 2 and needle in r.stderr and len(r.stderr.splitlines()) == 1


def test_changed_list_file_is_refused_on_resume(tmp_path):
    src = tmp_path / "d.csv"
    src.write_text("gamma2\n" + "\n".join(str(0.1 + 0.1 * i) for i in range(10)) + "\n")
    out = tmp_path / "o.csv"

    class Stop(BaseException):
        pass

    def stop(done, total):
        if done >= 4:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(SweepSpec("lateral", DesignList.read(src)), out, chunk_size=4, progress=stop)
    src.write_text(src.read_text().replace("0.5", "0.55"))
    with pytest.raises(SweepError, match=r"spec differs.*sampling"):
        run_sweep(SweepSpec("lateral", DesignList.read(src)), out, resume=True)


def test_csv_numbers_round_trip_exactly(tmp_path):
    """Full precision: parsing the CSV gives back the evaluated float64 values bit for bit."""
    import pyarrow.csv as pacsv

    spec = SweepSpec("lateral", LatinHypercube(200, 3, (("gamma2", 0.1, 2.0), ("i_hat", 0.0, 0.5))))
    run_sweep(spec, tmp_path / "o.csv", chunk_size=64)
    table = pacsv.read_csv(tmp_path / "o.csv")
    cols = evaluate_designs(spec.group, spec.design_columns(0, 200), spec.objective_names, spacecraft=spec.base.spacecraft)
    assert table.column_names == list(cols)
    for k, v in cols.items():
        assert np.array_equal(table[k].to_numpy(), v), k
    assert np.isinf(cols["t_half"]).any() and np.isfinite(cols["t_half"]).any()
