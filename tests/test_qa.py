"""QA as a user who scripts ggopt in CI: bad input of every kind gives ONE line on
stderr naming the parameter, the value and the valid range, with exit 2 and no
traceback; Ctrl-C and a closed stdout are clean; outputs appear complete or not at all.

Each test pins an exact message or exit code that the CLI got wrong before.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from click.testing import CliRunner

import ggopt.configs.files
from ggopt.cli.main import cli
from ggopt.studies import Grid, GridAxis, SweepSpec, run_sweep, state_paths


def run(*args, **kw):
    return CliRunner().invoke(cli, [str(a) for a in args], **kw)


def one_line_error(r, code=2):
    """The result failed with ``code`` and exactly one ``Error:`` line on stderr."""
    assert r.exit_code == code, (r.exit_code, r.stdout, r.stderr)
    assert r.stdout == ""
    assert r.stderr.startswith("Error: ") and r.stderr.count("\n") == 1, r.stderr
    assert "Traceback" not in r.stderr
    return r.stderr.rstrip("\n")


# -- strict options: what click would silently accept ---------------------------

def test_a_single_valued_option_given_twice_is_an_error():
    # click keeps the last one: a duplicated line in a CI script would go unnoticed.
    assert one_line_error(run("modes", "lateral", "--start", "A", "--start", "fig5")) == (
        "Error: --start is given twice; valid: at most once")
    assert one_line_error(run("sweep", "lateral", "--grid", "b_a=1:2:2", "-o", "a.csv", "--output", "b.csv")) == (
        "Error: --out and --output are both given; valid: one of them (--output is the old name)")
    # --help still works, whatever else is on the line
    assert run("modes", "lateral", "--start", "A", "--start", "B", "--help").exit_code == 0


def test_set_given_a_key_twice_is_an_error():
    assert one_line_error(run("modes", "lateral", "--set", "b_a=3", "--set", "b_a=4")) == (
        "Error: --set b_a is given twice (b_a=3 and b_a=4); valid: each key at most once")
    # different keys are the normal case (README: b_a 7, gamma1 1 gives 2.0058, docs/model.md section 7)
    r = run("forced", "--set", "b_a=7", "--set", "gamma1=1.0", "--format", "json")
    assert r.exit_code == 0 and json.loads(r.stdout)["amplitude_over_e"]["theta"] == pytest.approx(2.0058, abs=5e-5)


def test_an_empty_value_is_an_error_not_a_default(tmp_path):
    # --out "$UNSET" used to write into the current folder, --start "" to use no start point.
    assert one_line_error(run("modes", "lateral", "--start", "")) == (
        "Error: --start is empty (''); valid: NAME|FILE.toml")
    assert one_line_error(run("batch", "ci", "--out", "")) == "Error: --out is empty (''); valid: DIR"
    assert one_line_error(run("batch", "")) == "Error: argument FILE is empty (''); valid: FILE.toml|ci"


def test_group_and_shipped_names_are_case_insensitive():
    """docs/model.md section 7: A (reconstructed) has t_half 0.4680, however it is spelt."""
    r = run("modes", "LATERAL", "--start", "a", "--preset", "ETKIN-Lateral", "--format", "json")
    assert r.exit_code == 0, r.stderr
    doc = json.loads(r.stdout)
    assert (doc["group"], doc["preset"], doc["start"]) == ("lateral", "etkin-lateral", "A (reconstructed)")
    assert doc["t_half_orbits"] == pytest.approx(0.4680, abs=5e-5)


# -- values the model cannot evaluate -------------------------------------------

def test_an_extreme_design_is_a_one_line_error_naming_the_key():
    # b_a = 1e200 is "> 0 and finite" but overflows the rods' inertias: was a LinAlgError traceback.
    msg = one_line_error(run("modes", "lateral", "--set", "b_a=1e200"))
    assert msg == ("Error: b_a = 1e+200 cannot be evaluated: the model's terms overflow or vanish in float64; "
                   "valid: > 0 and finite, of a size for which the model stays finite")
    assert one_line_error(run("forced", "--set", "mu=1e300")).startswith("Error: mu = 1e+300 cannot be evaluated")


def test_a_sweep_through_an_extreme_design_names_its_row_and_leaves_nothing(tmp_path):
    out = tmp_path / "e.csv"
    # row 1 of linspace(1, 1e308, 3) is 5e307; chunks of 1 put it in the second chunk (row offset 1)
    msg = one_line_error(run("sweep", "lateral", "--grid", "b_a=1:1e308:3", "--chunk-size", "1", "-o", out))
    assert msg.startswith("Error: b_a = 5e+307 (design 1) cannot be evaluated")
    assert msg.endswith("(no output written)")
    # a rerun fails the same way, so no state is kept to block the next (fixed) run
    assert sorted(os.listdir(tmp_path)) == []
    assert run("sweep", "lateral", "--grid", "b_a=1:3:3", "-o", out).exit_code == 0


# -- huge sweeps -----------------------------------------------------------------

def test_grid_axis_values_are_linspace_bit_for_bit_without_building_the_axis():
    rng = np.random.default_rng(7)
    for _ in range(200):
        lo = float(rng.uniform(0.01, 10))
        hi = lo + float(rng.uniform(1e-12, 10))
        n = int(rng.integers(2, 300))
        ax = GridAxis("i_hat", lo, hi, n)
        j = np.arange(n)
        assert np.array_equal(ax.take(j).view(np.int64), np.linspace(lo, hi, n).view(np.int64))
    big = GridAxis("b_a", 1.0, 2.0, 10**12)  # 7 TiB as an array: rows are computed by index
    assert big.take(np.array([0, 10**12 - 1])).tolist() == [1.0, 2.0]
    cols = Grid((big,)).columns(10**12 - 2, 10**12)
    assert cols["b_a"][-1] == 2.0 and 1.0 < cols["b_a"][0] < 2.0


def test_a_sweep_too_large_to_index_is_refused(tmp_path):
    assert one_line_error(run("sweep", "lateral", "--grid", "b_a=1:2:99999999999999999999999", "-o",
                              tmp_path / "a.csv")) == (
        "Error: the grid 99999999999999999999999 has 1e+23 designs; valid: at most 9223372036854775807 (2**63 - 1)")
    assert one_line_error(run("sweep", "lateral", "--random", "10000000000000000000000", "--seed", "1",
                              "--bounds", "b_a=1:2", "-o", tmp_path / "a.csv")) == (
        "Error: --random N = 10000000000000000000000 is too large; valid: 1 to 10000000 (the hypercube is drawn whole; "
        "a larger study is a --grid or several seeds)")
    assert os.listdir(tmp_path) == []


def test_summary_line_says_design_for_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = run("sweep", "lateral", "--grid", "b_a=3:3:1", "-o", "one.csv")
    assert r.exit_code == 0 and r.stdout.startswith("wrote 1 design x 13 columns to one.csv (csv; ")


# -- batch in a CI workspace -----------------------------------------------------

def test_batch_ci_by_name_with_a_ci_folder_in_the_workspace(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ci").mkdir()  # a CI workspace often has one; it used to hide the shipped batch
    r = run("batch", "ci", "--out", "out")
    assert r.exit_code == 0, r.stdout + r.stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["ok"] is True


def test_batch_file_that_is_a_folder(tmp_path):
    (tmp_path / "b.toml").mkdir()
    assert one_line_error(run("batch", tmp_path / "b.toml")) == (
        f"Error: batch file '{tmp_path / 'b.toml'}' is a directory; valid: a FILE.toml, or a shipped name (ci)")
    # was "file not found: ...", without what would have been valid
    assert one_line_error(run("batch", tmp_path / "none.toml")) == (
        f"Error: batch file not found: {tmp_path / 'none.toml'}; valid: a FILE.toml, or a shipped name (ci)")


BATCH = """
[[study]]
name = "coupler"
kind = "sweep"
group = "lateral"
start = "A"
grid = ["i_hat=0:0.25:51"]
expect = ["min(t_half) <= 0.5", "rows == 51"]
"""


def _interrupted_sweep(spec, path, after_rows):
    class Stop(BaseException):
        pass

    def progress(done, total):
        if done >= after_rows:
            raise Stop

    with pytest.raises(Stop):
        run_sweep(spec, path, chunk_size=10, progress=progress)
    assert all(p.exists() for p in state_paths(path))


def test_batch_continues_a_killed_sweep_and_replaces_a_stale_one(tmp_path):
    """Fig. 10 (docs/model.md section 7): the minimum over i_hat is below 0.5 (0.468 at A)."""
    f = tmp_path / "b.toml"
    f.write_text(BATCH)
    out = tmp_path / "out"
    sweep_csv = out / "coupler" / "sweep.csv"
    sweep_csv.parent.mkdir(parents=True)
    spec = SweepSpec("lateral", Grid.parse(["i_hat=0:0.25:51"]), start="A")
    _interrupted_sweep(spec, sweep_csv, 20)  # a batch killed mid-sweep (CI timeout)
    r = run("batch", f, "--out", out)  # was: ERROR "an interrupted sweep ... exists", exit 1
    assert r.exit_code == 0, r.stdout
    assert "PASS   coupler" in r.stdout
    fresh = tmp_path / "fresh.csv"
    run_sweep(spec, fresh)
    assert sweep_csv.read_bytes() == fresh.read_bytes()
    # a state from another spec (the file was edited since) is discarded, not an error
    other = SweepSpec("lateral", Grid.parse(["i_hat=0:0.2:51"]), start="A")
    _interrupted_sweep(other, sweep_csv, 20)
    r = run("batch", f, "--out", out)
    assert r.exit_code == 0, r.stdout
    assert sweep_csv.read_bytes() == fresh.read_bytes()
    assert not any(p.exists() for p in state_paths(sweep_csv))


def test_an_unwritable_output_folder_fails_before_any_work(tmp_path, monkeypatch):
    def read_only(*a, **k):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(ggopt.configs.files.tempfile, "mkstemp", read_only)
    r = run("batch", "ci", "--out", tmp_path)
    # was: every study ERROR, then a traceback writing summary.json
    assert one_line_error(r) == f"Error: --out {tmp_path} is not writable: Read-only file system; valid: a folder you can write to"


# -- help -------------------------------------------------------------------------

def test_help_texts():
    top = run("--help").stdout
    assert "reproduce   Reproduce the paper's Figs. 4-10, the optimization and a report." in top  # was cut at "Figs."
    assert "141 stdout closed early" in top
    obj = " ".join(run("objectives", "--help").stdout.split())
    assert "--format [table|json|csv]" in obj and "JSON or CSV for scripts" in obj
    sweep = " ".join(run("sweep", "--help").stdout.split())
    assert "START and STOP are in the key's unit" in sweep
    modes = " ".join(run("modes", "--help").stdout.split())
    assert "inertias A_b0, B_b0, C_b0 in m_b a^2" in modes


# -- failures that are not usage errors --------------------------------------------

def test_an_unexpected_exception_is_one_line_with_exit_70(monkeypatch):
    import ggopt.cli.modes as modes

    def boom(*a, **k):
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(modes, "evaluate", boom)
    monkeypatch.delenv("GGOPT_TRACEBACK", raising=False)
    r = run("modes", "lateral")
    assert r.exit_code == 70
    assert r.stderr == "Error: internal error, RuntimeError: boom second line (set GGOPT_TRACEBACK=1 for the traceback)\n"

    def denied(*a, **k):
        raise PermissionError(errno.EACCES, "Permission denied", "/srv/out/.history.csv.tmp")

    monkeypatch.setattr(modes, "evaluate", denied)
    assert one_line_error(run("modes", "lateral")) == "Error: /srv/out/.history.csv.tmp: Permission denied"

    def full(*a, **k):  # a full disk is not a usage error (docs/conventions.md, "Exit codes")
        raise OSError(errno.ENOSPC, "No space left on device", "/srv/out/result.json")

    monkeypatch.setattr(modes, "evaluate", full)
    assert one_line_error(run("modes", "lateral"), 70) == "Error: /srv/out/result.json: No space left on device"


# -- real processes: a closed stdout, Ctrl-C ----------------------------------------

def _ggopt(*args):
    return [sys.executable, "-m", "ggopt", *map(str, args)]


def test_stdout_closed_by_its_reader_exits_141_without_a_traceback():
    r, w = os.pipe()
    os.close(r)  # `ggopt modes lateral | head -0`: the reader is gone before the first write
    try:
        p = subprocess.run(_ggopt("modes", "lateral"), stdout=w, stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(w)
    assert p.returncode == 141, p.stderr  # was 1, which means "a batch check failed"
    assert p.stderr == ""


def test_ctrl_c_during_a_sweep_is_clean_and_resumable(tmp_path):
    out = tmp_path / "big.csv"
    # 50,000 designs in 25 chunks: the run is still going when the first chunk's journal line is seen (24 chunks,
    # about 0.6 s of CPU, are left against the 20 ms poll), at half the CPU of the 100,000 it had
    args = ("sweep", "lateral", "--grid", "b_a=1:10:200", "--grid", "gamma2=0.05:2:250", "--chunk-size", "2000",
            "-o", out)
    part, state = state_paths(out)
    p = subprocess.Popen(_ggopt(*args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while (not state.exists() or state.read_text().count("\n") < 2) and time.monotonic() - t0 < 60:
        time.sleep(0.02)  # until the first chunk is journaled
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stderr and stdout == ""
    assert "designs are kept beside" in stderr and "rerun the same command with --resume to continue" in stderr
    # defect 12 (interrupts alike everywhere; tests/test_interface.py checks SIGTERM the same way): one line
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("Interrupted (SIGINT): ") and "kept beside" in lines[0], stderr
    assert "Aborted" not in stderr
    assert not out.exists() and part.exists() and state.exists()  # nothing half-written
    r = run(*args, "--resume", "-q")
    assert r.exit_code == 0, r.stderr
    ref = tmp_path / "ref.csv"
    assert run(*args[:-1], ref, "-q").exit_code == 0
    assert out.read_bytes() == ref.read_bytes()  # byte-identical to an uninterrupted run


def test_start_file_that_is_a_folder_or_missing_names_the_option(tmp_path):
    (tmp_path / "s.toml").mkdir()
    valid = "valid: A, fig5, paper-optimum, or a FILE.toml"
    # was: "cannot read s.toml: [Errno 21] Is a directory: '...'" (no option, no valid values)
    assert one_line_error(run("modes", "lateral", "--start", tmp_path / "s.toml")) == (
        f"Error: --start {tmp_path / 's.toml'} is a directory; {valid}")
    assert one_line_error(run("modes", "lateral", "--start", tmp_path / "none.toml")) == (
        f"Error: --start {tmp_path / 'none.toml'}: file not found; {valid}")


def test_bare_ggopt_shows_the_help_unfolded():
    r = CliRunner().invoke(cli, [], prog_name="ggopt")
    assert r.exit_code == 2
    # was one 1500-character line "Error: Usage: ggopt [OPTIONS] ..."
    assert r.stderr.startswith("Usage: ggopt [OPTIONS] COMMAND [ARGS]...\n\n") and "\nCommands:\n" in r.stderr


def test_command_list_is_not_cut_off():
    top = run("--help").stdout
    for line in ("forced      Steady pitch forced by orbit eccentricity, per unit e.",
                 "modes       Eigenvalues, t_half, period and shapes of one design's modes.",
                 "sweep       Many designs, one row each, to CSV or Parquet (resumable)."):
        assert f"  {line}\n" in top


def test_ctrl_c_during_an_optimize_study_stops_the_batch(tmp_path, monkeypatch):
    """The optimizers turn Ctrl-C into status 4 "interrupted" with the best point so far.
    A batch used to report that study as a normal PASS and carry on (exit 0)."""
    import ggopt.optimizers as opt

    real = opt.minimize

    def interrupted(*a, **k):
        r = real(*a, **k)
        r.status = 4  # as after SIGINT (optimizers/base.py)
        return r

    monkeypatch.setattr(opt, "minimize", interrupted)
    f = tmp_path / "b.toml"
    f.write_text('[[study]]\nname = "opt"\nkind = "optimize"\ngroup = "lateral"\nstart = "A"\nmax_iter = 1\n'
                 '[[study]]\nname = "after"\nkind = "modes"\ngroup = "lateral"\n')
    r = run("batch", f, "--out", tmp_path / "out")
    assert r.exit_code == 130 and r.stderr.endswith("Interrupted (SIGINT): study opt was cut short; its files are complete\n")
    assert (tmp_path / "out" / "opt" / "result.json").is_file()  # what was done is complete
    assert not (tmp_path / "out" / "after").exists() and not (tmp_path / "out" / "summary.json").exists()


def test_unicode_in_study_names_and_paths(tmp_path):
    """docs/model.md section 7: A (reconstructed) has t_half 0.4680."""
    f = tmp_path / "études.toml"
    f.write_text('[[study]]\nname = "poutre-à-ressort"\nkind = "modes"\ngroup = "lateral"\nstart = "A"\n'
                 'expect = ["t_half == 0.4680 +- 5e-5"]\n', encoding="utf-8")
    out = tmp_path / "sortie ü"
    r = run("batch", f, "--out", out)  # the name used to be refused: "valid: letters" meant ASCII only
    assert r.exit_code == 0, r.stdout + r.stderr
    assert (out / "poutre-à-ressort" / "modes.json").is_file()
    r = run("sweep", "lateral", "--start", "A", "--grid", "i_hat=0.185:0.185:1", "-o", out / "résultat.csv", "-q")
    assert r.exit_code == 0 and r.stdout == ""
    t_half = float((out / "résultat.csv").read_text().splitlines()[1].split(",")[9])
    assert t_half == pytest.approx(0.4680, abs=5e-5)


def test_objectives_and_presets_have_csv_like_every_listing():
    """Was: "'csv' is not one of 'table', 'json'" (exit 2), though the help promised CSV."""
    import csv
    import io

    from ggopt.core import OBJECTIVES

    r = run("objectives", "--format", "csv")
    assert r.exit_code == 0
    rows = list(csv.reader(io.StringIO(r.stdout)))
    assert rows[0] == ["name", "unit", "sense", "groups", "parameter", "description"]
    assert [x[0] for x in rows[1:]] == list(OBJECTIVES)
    assert rows[1][:3] == ["t_half", "orbits", "min"]
    r = run("presets", "--format", "csv")
    assert r.exit_code == 0
    rows = {(x["type"], x["name"]): x for x in csv.DictReader(io.StringIO(r.stdout))}
    a = rows[("start", "A")]  # docs/model.md section 7: A is b_a 3.0, bp_a 2.5, gamma2 0.73, i_hat 0.185 (reconstructed)
    assert (a["reconstructed"], a["b_a"], a["bp_a"], a["gamma2"], a["i_hat"], a["mu"]) == (
        "true", "3.0", "2.5", "0.73", "0.185", "")
    assert rows[("preset", "etkin-longitudinal")]["B_b0"] == "0.6"  # docs/model.md section 5: body 0.6 m_b a^2


def test_table_numbers_stay_readable():
    from ggopt.cli.output import fmt_num

    # was "289063100111170.1250" (a t_half near the marginal limit) and a 60-digit Re s
    # significant digits (docs/conventions.md, "Numbers")
    assert fmt_num(289063100111170.125) == "2.891e+14"
    assert fmt_num(-4.38e61, 5) == "-4.3800e+61"
    assert fmt_num(0.46802152437999084) == "0.4680" and fmt_num(999999.0) == "999999"
    # a value that rounds up to the next decade keeps its significant digits: 1 - 1e-12 is 1.00, as 1.0 is
    assert fmt_num(1 - 1e-12, 3) == fmt_num(1.0, 3) == "1.00" and fmt_num(-0.099999999, 3) == "-0.100"
    assert (fmt_num(None), fmt_num(float("inf")), fmt_num(float("nan"))) == ("-", "inf", "nan")


def test_a_key_set_twice_in_a_study_or_batch_file_is_an_error(tmp_path):
    study = tmp_path / "s.toml"
    study.write_text('group = "lateral"\ngrid = ["b_a=1:2:2"]\nset = ["i_hat=0.1", "i_hat=0.2"]\n')
    assert one_line_error(run("sweep", "--study", study, "-o", tmp_path / "s.csv")) == (
        "Error: study s.toml: set i_hat is given twice (i_hat=0.1 and i_hat=0.2); valid: each key at most once")
    batch = tmp_path / "b.toml"
    batch.write_text('[[study]]\nname = "x"\nkind = "modes"\ngroup = "lateral"\nset = ["b_a=3", "b_a=4"]\n')
    assert one_line_error(run("batch", batch, "--out", tmp_path / "o")) == (
        f"Error: {batch}: study 'x': set b_a is given twice (b_a=3 and b_a=4); valid: each key at most once")
    # the command line still overrides a study's own value (README: --set adds to the study's list)
    study.write_text('group = "lateral"\ngrid = ["i_hat=0:0.25:51"]\nset = ["b_a=3", "bp_a=2.5", "gamma2=0.73"]\n')
    r = run("sweep", "--study", study, "--set", "gamma2=0.73", "-o", tmp_path / "s.csv", "-q")
    assert r.exit_code == 0, r.stderr


def test_sweep_output_path_messages(tmp_path):
    (tmp_path / "afile").write_text("x")
    # was "output directory '.../afile' does not exist", though it exists (as a file)
    assert one_line_error(run("sweep", "lateral", "--grid", "b_a=1:2:2", "-o", tmp_path / "afile" / "x.csv")) == (
        f"Error: --out {tmp_path / 'afile' / 'x.csv'}: {tmp_path / 'afile'} is not a folder; valid: a file in a folder")
    # a bare ".csv" was "must end in .csv, .parquet or .pq"
    r = run("sweep", "lateral", "--grid", "b_a=1:2:2", "-o", tmp_path / ".csv", "-q")
    assert r.exit_code == 0 and (tmp_path / ".csv").read_text().startswith('"b_a"')
