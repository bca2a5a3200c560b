"""The interface an attitude engineer expects, one test (at least) per numbered defect.

Each test names its defect; the expected values come from docs/conventions.md (the
conventions), docs/model.md (the physics) or an independent formulation.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli


def run(*args, **kw):
    return CliRunner().invoke(cli, [str(a) for a in args], **kw)


def one_line_error(r, code=2):
    """The result is exit ``code`` with exactly one 'Error:' line on stderr and no traceback."""
    assert r.exit_code == code, (r.exit_code, r.output)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: "), r.stderr
    assert "Traceback" not in r.output
    return lines[0]


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda m: os.umask(m)
    os.umask(old)


# -- defect 2: the atomic writer honours the umask -------------------------------------------------
@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_d2_atomic_files_honour_the_umask(tmp_path, umask, mask, mode):
    """docs/conventions.md "Output files": a new file is 0o666 & ~umask, as the shell makes it (was 0600 always)."""
    from ggopt.configs.files import write_bytes_atomic, write_json

    umask(mask)
    p = write_json(tmp_path / "a.json", {"x": 1})
    q = write_bytes_atomic(tmp_path / "b.png", lambda tmp: tmp.write_bytes(b"png"))
    assert stat.S_IMODE(p.stat().st_mode) == mode
    assert stat.S_IMODE(q.stat().st_mode) == mode


def test_d2_optimize_out_files_are_0644_under_umask_022(tmp_path, umask):
    umask(0o022)
    r = run("optimize", "longitudinal", "--start", "fig5", "--max-evals", "5", "--out", tmp_path / "o")
    assert r.exit_code == 0, r.output
    for name in ("history.csv", "result.json"):
        assert stat.S_IMODE((tmp_path / "o" / name).stat().st_mode) == 0o644, name


# -- defect 3: nan and an empty start file are usage errors ---------------------------------------
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "NaN"])
def test_d3_forced_eccentricity_must_be_finite(value):
    line = one_line_error(run("forced", "-e", value))
    assert "--eccentricity" in line and "0 <= E < 1" in line


def test_d3_empty_start_file_is_a_usage_error(tmp_path):
    empty = tmp_path / "empty.toml"
    empty.write_text("")
    line = one_line_error(run("modes", "lateral", "--start", empty))
    assert str(empty) in line and "[design]" in line
    comment_only = tmp_path / "c.toml"
    comment_only.write_text("# nothing\n[design]\n")
    one_line_error(run("modes", "lateral", "--start", comment_only))


# -- defect 11: significant digits, near-real modes, signed zeros ----------------------------------
def test_d11_significant_digits_show_a_small_growth_rate():
    """docs/conventions.md "Numbers": 4 significant digits, exponent form below 1e-3 (was '0.00000')."""
    from ggopt.cli.output import fmt_num

    assert fmt_num(3.2e-7) == "3.200e-07" and fmt_num(-3.2e-7) == "-3.200e-07"
    assert fmt_num(0.0009512) == "9.512e-04"
    assert fmt_num(-0.0) == "0" and fmt_num(0.0) == "0"
    assert fmt_num(1047.4397) == "1047" and fmt_num(0.46802) == "0.4680"


def test_d11_near_real_pair_is_marked():
    """A pair with Im s 0.00095 and Re s -0.1 changes amplitude by exp(0.1 * 2 pi / 0.00095) per period:
    its period (1053 orbits) is not observable and is shown as ~1053 (docs/conventions.md "Numbers")."""
    from ggopt.cli.units import near_real

    assert near_real(complex(-0.1, 0.00095))
    # exp(|Re| 2 pi/|Im|) = 1000 at |Im| = 2 pi |Re| / ln 1000: just either side
    im = 2 * math.pi * 0.1 / math.log(1000.0)
    assert near_real(complex(-0.1, im * 0.999)) and not near_real(complex(-0.1, im * 1.001))
    assert not near_real(complex(-0.2357, 1.496))  # point A's least-damped pair (docs/model.md section 7)
    assert not near_real(complex(-0.5, 0.0))  # a real root has no period at all


def test_d11_signed_zero_is_normalized():
    """bp_a=-0.0 is the design bp_a=0 (docs/conventions.md "Numbers"): echoed and in JSON as 0.0."""
    r = run("modes", "lateral", "--set", "bp_a=-0.0", "--format", "json")
    assert r.exit_code == 0, r.output
    signed_zero = re.compile(r"-0(\.0*)?(?![0-9.e])")
    assert not signed_zero.search(r.stdout) and json.loads(r.stdout)["design"]["bp_a"] == 0.0
    t = run("modes", "lateral", "--set", "bp_a=-0.0")
    assert "bp_a=0.0" in t.stdout and not signed_zero.search(t.stdout)
    from ggopt.configs.files import dumps_json

    assert dumps_json([1.0, -0.0]).split() == ["[", "1.0,", "0.0", "]"]


def test_d11_growing_mode_shows_time_to_double():
    """docs/model.md section 7 row 12's unstable three-axis design: a growing root, t_double = ln2/(2 pi Re s)."""
    doc = json.loads(run("modes", "three-axis", "--set", "b_a=4", "--set", "bp_a=2", "--set", "gamma1=0.3",
                         "--set", "gamma2=1.5", "--set", "i_hat=0.3", "--format", "json").stdout)
    m = doc["modes"][0]
    growth = m["eigenvalue"][0]
    assert growth > 0 and m["t_double_orbits"] == pytest.approx(math.log(2) / (2 * math.pi * growth), rel=1e-12)
    assert all(x["t_double_orbits"] is None for x in doc["modes"] if x["eigenvalue"][0] < 0)
    t = run("modes", "three-axis", "--set", "b_a=4", "--set", "bp_a=2", "--set", "gamma1=0.3",
            "--set", "gamma2=1.5", "--set", "i_hat=0.3")
    assert "t_double [orbits]" in t.stdout


# -- defect 1: Ctrl-C during reproduce stops it, with no half-made report --------------------------
def test_d1_an_interrupted_optimization_is_not_taken_as_the_global_optimum(monkeypatch):
    """minimize turns Ctrl-C into status 4 ("best point so far"); reproduce must not plot that as the
    optimum (it did: exit 0 with a cut-short t_half), but stop (docs/conventions.md, "Signals and interrupts")."""
    import ggopt.optimizers as opt
    from ggopt.core.errors import Interrupted
    from ggopt.reproduce import QUICK, optimization_data

    real = opt.minimize

    def interrupted(problem, method, **kw):
        r = real(problem, method, max_evals=5)
        r["status"], r["signal"] = 4, 2
        return r

    monkeypatch.setattr(opt, "minimize", interrupted)
    with pytest.raises(Interrupted) as info:
        optimization_data(QUICK, seed=0)
    assert info.value.signum == 2 and isinstance(info.value, KeyboardInterrupt)


def test_d1_reproduce_interrupted_leaves_no_file_and_exits_130(tmp_path, monkeypatch):
    import ggopt.reproduce as rep

    def stop(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(rep, "plot_fig5", stop)  # after fig4.png and fig4.csv were written
    out = tmp_path / "r"
    r = run("reproduce", "--quick", "--out", out)
    assert r.exit_code == 130
    assert [ln for ln in r.stderr.splitlines() if ln.strip()] == ["Interrupted (SIGINT)"]
    assert sorted(os.listdir(out)) == []  # no fig4.png, no staging folder, no report.md


# -- defect 4: a full disk -------------------------------------------------------------------------
def test_d4_optimize_on_a_full_disk_prints_the_result_and_names_the_file(tmp_path, monkeypatch):
    import errno

    import ggopt.cli.optimize as cmd

    def full(path, doc):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(cmd, "write_json", full)
    out = tmp_path / "o"
    r = run("optimize", "lateral", "--start", "A", "--max-evals", "20", "--out", out, "--format", "json")
    assert r.exit_code == 70  # not 2: a full disk is not a usage error (docs/conventions.md, "Exit codes")
    assert json.loads(r.stdout)["best"]["t_half_orbits"] > 0  # the result was printed before the write
    assert r.stderr.strip() == f"Error: {out / 'result.json'}: No space left on device"


def test_d4_atomic_writer_names_the_file_on_enospc(tmp_path):
    """An OSError without a file name (a write that fills the disk) gets the final path."""
    import errno

    from ggopt.configs.files import write_bytes_atomic

    def fill(tmp):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError) as info:
        write_bytes_atomic(tmp_path / "a.png", fill)
    assert info.value.errno == errno.ENOSPC and info.value.filename == str(tmp_path / "a.png")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("env", [{}, {"GGOPT_TRACEBACK": "1"}])
def test_d4_stdout_on_a_full_device_exits_70(env):
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "-m", "ggopt", "modes", "lateral"], stdout=full, stderr=subprocess.PIPE,
                           text=True, env={**os.environ, **env}, timeout=60)
    assert p.returncode == 70, p.stderr
    assert p.stderr.splitlines()[-1] == "Error: stdout: No space left on device"
    assert ("Traceback" in p.stderr) == bool(env)


def test_d4_sweep_on_a_full_disk_leaves_no_part_or_tmp_file(tmp_path, monkeypatch):
    import errno

    import ggopt.studies.run as run_mod

    def enospc(fd, data):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(run_mod.os, "write", enospc)
    out = tmp_path / "s.csv"
    r = run("sweep", "lateral", "--grid", "b_a=1:3:5", "--out", out)
    monkeypatch.undo()
    assert r.exit_code == 70, r.output
    assert str(out) in r.stderr and "No space left on device" in r.stderr and "nothing was written" in r.stderr
    assert os.listdir(tmp_path) == []  # no 0-byte .sweep-part, no .sweep-state(.tmp)


# -- defect 5: a huge grid asks first ----------------------------------------------------------------
def test_d5_a_huge_grid_needs_yes_and_says_how_big(tmp_path):
    out = tmp_path / "big.csv"
    r = run("sweep", "lateral", "--grid", "b_a=2:4:100000", "--grid", "bp_a=1:3:100000", "--out", out)
    assert r.exit_code == 2
    lines = r.stderr.splitlines()
    assert lines[0].startswith("sweep: 10,000,000,000 designs x 13 columns, about ") and "TB of CSV" in lines[0]
    assert lines[1].startswith("Error: sweep of 10,000,000,000 designs is large") and "--yes" in lines[1]
    assert os.listdir(tmp_path) == []


def test_d5_yes_runs_a_large_sweep(tmp_path, monkeypatch):
    import ggopt.cli.sweep as cmd

    monkeypatch.setattr(cmd, "SHOW_SIZE_DESIGNS", 10)
    monkeypatch.setattr(cmd, "CONFIRM_DESIGNS", 15)
    out = tmp_path / "s.csv"
    args = ("sweep", "lateral", "--grid", "b_a=1:3:20", "--out", out)
    assert run(*args).exit_code == 2 and not out.exists()
    r = run(*args, "--yes")
    assert r.exit_code == 0 and r.stderr.startswith("sweep: 20 designs x 13 columns")
    est = cmd.estimate(cmd.SweepSpec("lateral", cmd.Grid.parse(["b_a=1:3:20"])), "csv")
    # the estimate of the bytes is the measured bytes per row times the rows: the file less its header line
    body = out.read_bytes().split(b"\n", 1)[1]
    assert est["bytes"] == pytest.approx(len(body), rel=0.05)


# -- defect 6: a sweep's output feeds back ------------------------------------------------------------
def test_d6_list_takes_a_sweep_output_csv_parquet_and_pandas(tmp_path):
    import pandas as pd

    first = tmp_path / "a.csv"
    assert run("sweep", "lateral", "--grid", "b_a=1:3:3", "--grid", "i_hat=0:0.2:2", "--out", first).exit_code == 0
    pq = tmp_path / "a.parquet"
    assert run("sweep", "lateral", "--grid", "b_a=1:3:3", "--grid", "i_hat=0:0.2:2", "--out", pq).exit_code == 0
    pd.read_csv(first).to_csv(tmp_path / "pandas.csv")  # with pandas' unnamed index column
    for src in (first, pq, tmp_path / "pandas.csv"):
        again = tmp_path / f"again-{src.name}.csv"
        r = run("sweep", "lateral", "--list", src, "--out", again)
        assert r.exit_code == 0, r.output
        assert "ignoring" in r.stderr and "t_half" in r.stderr and "decay_rate" in r.stderr
        assert again.read_bytes() == first.read_bytes()  # the same designs, the same rows (an invariant)
    r = run("sweep", "lateral", "--list", tmp_path / "pandas.csv", "--out", tmp_path / "x.csv")
    assert "not design keys: (unnamed index), t_half" in r.stderr  # pandas' index column is named as such


def test_d6_out_dash_writes_csv_to_stdout(tmp_path):
    ref = tmp_path / "ref.csv"
    assert run("sweep", "lateral", "--grid", "b_a=1:3:3", "--out", ref).exit_code == 0
    r = run("sweep", "lateral", "--grid", "b_a=1:3:3", "--out", "-")
    assert r.exit_code == 0 and r.stdout_bytes == ref.read_bytes()
    one_line_error(run("sweep", "lateral", "--grid", "b_a=1:3:3", "--out", "-", "--resume"))


# -- defect 7: one convention for options -------------------------------------------------------------
def _command(name):
    import click

    return cli.get_command(click.Context(cli), name)


PRINTING = ("modes", "forced", "objectives", "presets", "optimize", "sweep", "reproduce", "batch")


@pytest.mark.parametrize("name", PRINTING)
def test_d7_every_printing_command_has_format_table_json_csv(name):
    """docs/conventions.md "Commands": --format table|json|csv everywhere, default table."""
    fmt = {p.name: p for p in _command(name).params}["fmt"]
    assert fmt.opts == ["--format"] and list(fmt.type.choices) == ["table", "json", "csv"] and fmt.default == "table"


@pytest.mark.parametrize("name", ("optimize", "sweep", "reproduce", "batch", "plot"))
def test_d7_every_writing_command_has_dash_o_out(name):
    out = {p.name: p for p in _command(name).params}["out"]
    assert set(out.opts) == {"-o", "--out"}


@pytest.mark.parametrize("name", ("optimize", "sweep", "reproduce"))
def test_d7_one_seed_option(name):
    import click

    from ggopt.cli.options import Integer

    seed = {p.name: p for p in _command(name).params}["seed"]
    assert seed.metavar == "N" and isinstance(seed.type, Integer) and seed.type.lo == 0


def test_d7_sweep_random_draws_and_records_a_seed(tmp_path):
    out = tmp_path / "r.csv"
    r = run("sweep", "lateral", "--random", "4", "--bounds", "b_a=1:3", "--out", out)
    assert r.exit_code == 0, r.output
    meta = json.loads((tmp_path / "r.csv.json").read_text())
    seed = meta["seed"]
    assert meta["seed_drawn"] is True and f"seed {seed} drawn" in r.stderr
    again = tmp_path / "again.csv"
    assert run("sweep", "lateral", "--random", "4", "--bounds", "b_a=1:3", "--seed", seed, "--out", again).exit_code == 0
    assert again.read_bytes() == out.read_bytes()  # the recorded seed repeats the designs


def test_d7_a_repeated_free_key_is_an_error():
    line = one_line_error(run("optimize", "lateral", "--start", "A", "--free", "b_a,b_a"))
    assert line == "Error: --free b_a,b_a: b_a is given twice; valid: each key at most once"


def test_d7_shipped_batch_name_is_case_insensitive(tmp_path, monkeypatch):
    import ggopt.cli.batch as cmd
    from ggopt.studies.batch import load_batch

    assert load_batch("CI").path.name == load_batch("ci").path.name == "ci.toml"
    seen = []

    def record(b, out, progress=None):
        seen.append(b.path.name)
        raise KeyboardInterrupt

    monkeypatch.setattr(cmd, "run_batch", record)
    for name in ("CI", "Ci"):
        assert run("batch", name, "--out", tmp_path / name).exit_code == 130
    assert seen == ["ci.toml", "ci.toml"]


def test_d7_objectives_fields_are_the_same_in_table_csv_and_json():
    table_head = run("objectives").stdout.splitlines()[0].split()
    csv_head = run("objectives", "--format", "csv").stdout.splitlines()[0].split(",")
    json_keys = list(json.loads(run("objectives", "--format", "json").stdout)[0])
    assert table_head == csv_head == json_keys == ["name", "unit", "sense", "groups", "parameter", "description"]


# -- defect 8: presets show their design values ---------------------------------------------------------
def test_d8_presets_table_shows_every_design_value():
    """docs/model.md section 5: etkin-longitudinal's body 0.6, etkin-lateral's 0.4 (m_b a^2)."""
    from ggopt.configs import load_preset, preset_names
    from .paper import KEYS

    lines = run("presets").stdout.splitlines()
    assert lines[0].split() == ["preset", "group", *KEYS]
    rows = {ln.split()[0]: ln.split() for ln in lines[2:5]}
    for name in preset_names():
        p = load_preset(name)
        assert rows[name][2:] == [repr(p.design[k]) for k in KEYS]
    assert rows["etkin-longitudinal"][KEYS.index("B_b0") + 2] == "0.6"
    assert rows["etkin-lateral"][KEYS.index("B_b0") + 2] == "0.4"


# -- defect 9: what optimize calls success ------------------------------------------------------------
def test_d9_a_0_1_objective_is_refused():
    line = one_line_error(run("optimize", "lateral", "--start", "A", "--objective", "stable"))
    assert "'stable' is a 0/1 value and cannot be optimized" in line and "decay_rate" in line


def test_d9_a_budget_stop_is_not_converged():
    """scipy's convention: success means the convergence test passed; a budget stop is status 1."""
    doc = json.loads(run("optimize", "lateral", "--start", "A", "--max-evals", "1", "--format", "json").stdout)
    assert doc["success"] is False and doc["status"] == 1 and doc["message"] == "max_evals 1 reached"
    t = run("optimize", "lateral", "--start", "A", "--max-evals", "1")
    assert t.exit_code == 0 and "result   not converged: max_evals 1 reached" in t.stdout
    assert "success" not in t.stdout.splitlines()[1]


# -- defect 10: progress on a terminal only -------------------------------------------------------------
class _Terminal(__import__("io").StringIO):
    def isatty(self):
        return True


def test_d10_ticker_writes_on_a_terminal_only():
    import io

    from ggopt.cli.progress import Ticker

    tty, pipe = _Terminal(), io.StringIO()
    for stream in (tty, pipe):
        t = Ticker("optimize", interval=0.0, stream=stream)
        t.update("10 evaluations")
        t.close()
    assert "optimize  10 evaluations" in tty.getvalue() and tty.getvalue().endswith("\r")
    assert pipe.getvalue() == ""


def test_d10_optimize_global_reports_progress_on_a_terminal(monkeypatch):
    import ggopt.cli.optimize as cmd
    from ggopt.cli.progress import Ticker

    tty = _Terminal()
    monkeypatch.setattr(cmd, "Ticker", lambda label: Ticker(label, interval=0.0, stream=tty))
    r = run("optimize", "lateral", "--start", "A", "--method", "global", "--seed", "1", "--max-evals", "200")
    assert r.exit_code == 0
    assert "optimize global  " in tty.getvalue() and "evaluations" in tty.getvalue()
    assert "best t_half" in tty.getvalue()
    assert r.stderr == ""  # CliRunner's stderr is not a terminal: quiet


# -- defect 12: interrupts alike everywhere ---------------------------------------------------------------
def _ggopt(*args):
    import sys

    return [sys.executable, "-m", "ggopt", *map(str, args)]


@pytest.mark.parametrize("sig, code, name", [(15, 143, "SIGTERM")])
def test_d12_sweep_interrupt_is_one_line_and_resumable(tmp_path, sig, code, name):
    """SIGTERM: exit 143 and one line. SIGINT, the same sweep command, is checked with these assertions by
    tests/test_qa.py::test_ctrl_c_during_a_sweep_is_clean_and_resumable, which also resumes it (the two
    tests ran the same subprocess sweep, a Python process importing ggopt and computing a chunk, each)."""
    import subprocess
    import time

    from ggopt.studies import state_paths

    out = tmp_path / "big.csv"
    p = subprocess.Popen(_ggopt("sweep", "lateral", "--grid", "b_a=1:10:200", "--grid", "gamma2=0.05:2:500",
                                "--chunk-size", "2000", "--out", out),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    part, state = state_paths(out)
    t0 = time.monotonic()
    while (not state.exists() or state.read_text().count("\n") < 2) and time.monotonic() - t0 < 60:
        time.sleep(0.02)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == code, stderr
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Interrupted ({name}): ") and "kept beside" in lines[0], stderr
    assert "Aborted" not in stderr and stdout == "" and state.exists() and not out.exists()


def test_d12_optimize_stopped_by_sigterm_exits_143(monkeypatch, tmp_path):
    import ggopt.optimizers as cmd  # cli/optimize.py imports it when the command runs

    real = cmd.minimize

    def terminated(problem, method, **kw):
        r = real(problem, method, max_evals=5)
        r["status"], r["signal"], r["message"] = 4, 15, "interrupted (SIGTERM): best point so far"
        return r

    monkeypatch.setattr(cmd, "minimize", terminated)
    r = run("optimize", "lateral", "--start", "A", "--out", tmp_path / "o")
    assert r.exit_code == 143
    assert r.stderr.strip() == f"Interrupted (SIGTERM): the best point so far is printed and written to {tmp_path / 'o'}"
    assert "result   not converged: interrupted (SIGTERM)" in r.stdout and (tmp_path / "o" / "result.json").exists()


# -- defect 13: --resume with nothing to resume -----------------------------------------------------------
def test_d13_resume_without_state_refuses_and_keeps_the_output(tmp_path):
    out = tmp_path / "s.csv"
    assert run("sweep", "lateral", "--grid", "b_a=1:3:3", "--out", out).exit_code == 0
    before = out.read_bytes()
    os.utime(out, (0, 0))
    line = one_line_error(run("sweep", "lateral", "--grid", "b_a=1:3:3", "--out", out, "--resume"))
    assert "nothing to resume" in line and "is complete and is left as it is" in line
    assert out.read_bytes() == before and out.stat().st_mtime == 0


# -- defect 14: column types ------------------------------------------------------------------------------
def test_d14_csv_and_parquet_read_back_with_the_same_types(tmp_path):
    import pandas as pd

    args = ("sweep", "lateral", "--grid", "gamma2=0.3:1.2:3", "--grid", "i_hat=0:0.4:3")
    assert run(*args, "--out", tmp_path / "s.csv").exit_code == 0
    assert run(*args, "--out", tmp_path / "s.parquet").exit_code == 0
    c, p = pd.read_csv(tmp_path / "s.csv"), pd.read_parquet(tmp_path / "s.parquet")
    assert c.dtypes.to_dict() == p.dtypes.to_dict()
    assert str(c["b_a"].dtype) == "float64" and str(c["stable"].dtype) == "bool"
    assert (~c["stable"]).any()  # the grid crosses the stability boundary (docs/model.md section 7)
    assert np.isinf(c["t_half"]).any() and np.isfinite(c["decay_rate"]).all()
    d = c["decay_rate"].describe()  # finite statistics, no warnings
    assert np.isfinite(d.to_numpy()).all()
    assert (c["decay_rate"][~c["stable"]] <= 0).all() and (c["decay_rate"][c["stable"]] > 0).all()
    assert (tmp_path / "s.csv").read_text().splitlines()[1].startswith("3.0,2.5,0.4,0.3,0.0,")


# -- defect 15: start-up and completion -------------------------------------------------------------------
def test_d15_help_and_version_load_no_numerical_library():
    import subprocess
    import sys

    code = ("import sys; from ggopt.cli.main import cli\n"
            "for a in (['--help'], ['--version']):\n"
            "    cli(a, standalone_mode=False)\n"
            "print(sorted(m for m in ('numpy', 'scipy', 'matplotlib', 'pandas', 'pyarrow') if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines()[-1] == "[]"


def test_d15_the_static_command_list_matches_the_commands():
    import click

    from ggopt.cli.main import COMMANDS

    ctx = click.Context(cli)
    for _, name, short in COMMANDS:
        cmd = cli.get_command(ctx, name)
        assert cmd.get_short_help_str(limit=200) == short, name


def _complete(args, incomplete):
    from click.shell_completion import BashComplete

    return [c.value for c in BashComplete(cli, {}, "ggopt", "_GGOPT_COMPLETE").get_completions(args, incomplete)]


def test_d15_completion_knows_ggopt_names():
    assert _complete(["modes", "lateral", "--preset"], "etk") == ["etkin-lateral", "etkin-longitudinal"]
    assert "paper-optimum" in _complete(["modes", "lateral", "--start"], "pa")
    assert _complete(["modes", "lateral", "--set"], "gam") == ["gamma1=", "gamma2="]
    assert _complete(["optimize", "lateral", "--start", "A", "--free"], "b_a,g") == ["b_a,gamma1", "b_a,gamma2"]
    assert _complete(["sweep", "lateral", "--objective"], "t_half_l") == ["t_half_longitudinal", "t_half_lateral"]
    assert _complete(["modes"], "thr") == ["three-axis"]
    assert "ci" in _complete(["batch"], "c")
    assert "global" in _complete(["optimize", "lateral", "--method"], "gl")


# -- beyond: physical units, per-mode figures, sensitivities, versions, plot ---------------------------
def _orbit_period_s(altitude_km):
    """T = 2 pi sqrt(r^3/mu), Earth's mu and radius of docs/model.md section 8."""
    return 2 * math.pi * math.sqrt((6378.137 + altitude_km) ** 3 / 398600.4418)


def test_units_altitude_converts_times_and_rates():
    doc = json.loads(run("modes", "lateral", "--start", "A", "--altitude", "500", "--format", "json").stdout)
    T = _orbit_period_s(500.0)
    assert doc["orbit"]["period_s"] == pytest.approx(T, rel=1e-12)
    assert doc["orbit"]["period_min"] == pytest.approx(94.62, abs=0.01)  # a 500 km circular orbit
    m = doc["modes"][0]
    w0 = 2 * math.pi / T
    assert m["si"]["t_half_s"] == pytest.approx(m["t_half_orbits"] * T, rel=1e-12)
    assert m["si"]["re_per_s"] == pytest.approx(m["eigenvalue"][0] * w0, rel=1e-12)
    assert m["si"]["natural_frequency_rad_s"] == pytest.approx(abs(complex(*m["eigenvalue"])) * w0, rel=1e-12)
    t = run("modes", "lateral", "--start", "A", "--orbit-period", "100")
    assert "t_half [min]" in t.stdout and "omega_n [rad/s]" in t.stdout
    # docs/model.md section 7: A's t_half 0.4680 orbits = 46.80 min in a 100 min orbit
    row = [ln for ln in t.stdout.splitlines() if ln.startswith("lateral")][0].split()
    assert "46.80" in row
    one_line_error(run("modes", "lateral", "--orbit-period", "90", "--altitude", "400"))
    one_line_error(run("modes", "lateral", "--orbit-period", "0"))


def test_units_damping_ratio_and_natural_frequency_per_mode():
    """zeta = -Re s/|s|, omega_n = |s| (docs/conventions.md "Numbers"): for point A's least-damped pair."""
    doc = json.loads(run("modes", "lateral", "--start", "A", "--format", "json").stdout)
    for m in doc["modes"]:
        s = complex(*m["eigenvalue"])
        assert m["natural_frequency"] == pytest.approx(abs(s), rel=1e-12)
        assert m["damping_ratio"] == pytest.approx(-s.real / abs(s), rel=1e-12)
        # t_half = ln2/(2 pi zeta omega_n) (docs/model.md section 1, sigma = zeta omega_n)
        assert m["t_half_orbits"] == pytest.approx(math.log(2) / (2 * math.pi * m["damping_ratio"]
                                                                  * m["natural_frequency"]), rel=1e-9)


def test_units_si_start_file_converts_to_the_design(tmp_path):
    """docs/model.md section 4: b_a = b/a, i_hat = I/(A_b0 m_b a^2), gamma2 = c2/(omega_0 A_b0 m_b a^2)."""
    T = _orbit_period_s(500.0)
    w0 = 2 * math.pi / T
    m_b, a = 100.0, 1.5
    c2 = 0.73 * w0 * 0.4 * m_b * a * a  # point A's gamma2 in N m s/rad
    f = tmp_path / "si.toml"
    f.write_text(f"[units]\nbody_mass_kg = {m_b}\na_m = {a}\naltitude_km = 500\nb_m = 4.5\nbp_m = 3.75\n"
                 f"c2_N_m_s = {c2!r}\nI_kg_m2 = 16.65\n")
    r = run("modes", "lateral", "--start", f, "--format", "json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)["design"]
    assert d["b_a"] == pytest.approx(3.0, rel=1e-12) and d["bp_a"] == pytest.approx(2.5, rel=1e-12)
    assert d["gamma2"] == pytest.approx(0.73, rel=1e-12) and d["i_hat"] == pytest.approx(0.185, rel=1e-12)
    assert "units: I_kg_m2 = 16.65 (roll-yaw coupler inertia, kg m^2) -> i_hat = 0.185" in r.stderr
    # point A again (docs/model.md section 7): t_half 0.4680
    assert json.loads(r.stdout)["t_half_orbits"] == pytest.approx(0.4680, abs=1e-4)
    bad = tmp_path / "bad.toml"
    bad.write_text("[units]\nbody_mass_kg = 100\na_m = 1.5\nc2_N_m_s = 0.1\n")
    assert "needs the orbit" in one_line_error(run("modes", "lateral", "--start", bad))
    both = tmp_path / "both.toml"
    both.write_text("[design]\nb_a = 3\n[units]\nbody_mass_kg = 100\na_m = 1.5\nb_m = 4.5\n")
    assert "b_a is given twice" in one_line_error(run("modes", "lateral", "--start", both))


def test_sensitivity_matches_the_analytic_eigenvalue_derivative():
    """Independent formulation: ds/dp = y (dS/dp) v (ggopt.optimizers.sensitivity.mode_gradients)."""
    from ggopt.optimizers import Problem
    from ggopt.optimizers.sensitivity import mode_gradients

    doc = json.loads(run("modes", "lateral", "--start", "A", "--sensitivity", "--format", "json").stdout)
    sens = doc["sensitivity"]
    p = Problem("lateral", start="A", free=["b_a", "bp_a", "gamma2", "i_hat"])
    s, g = mode_gradients(p, p.to_unit(p.x0))
    top = int(np.argmax(s.real))
    width = p.upper - p.lower
    sigma = -s[top].real
    for j, k in enumerate(p.free):
        d_re = g[top, j].real / width[j]
        assert sens["max_real"][k] == pytest.approx(d_re, rel=1e-5, abs=1e-9)
        assert sens["t_half_orbits"][k] == pytest.approx(math.log(2) / (2 * math.pi * sigma ** 2) * d_re, rel=1e-5)
    t = run("modes", "lateral", "--start", "A", "--sensitivity")
    assert "d t_half / d key [orbits/unit]" in t.stdout


def test_every_result_file_records_versions_and_seed(tmp_path):
    import importlib.metadata as md

    import ggopt

    want = {"ggopt": ggopt.__version__, "numpy": md.version("numpy"), "scipy": md.version("scipy"),
            "nlopt": md.version("nlopt")}
    assert run("optimize", "lateral", "--start", "A", "--method", "global", "--seed", "3", "--max-evals", "50",
               "--out", tmp_path / "o").exit_code == 0
    res = json.loads((tmp_path / "o" / "result.json").read_text())
    assert res["seed"] == 3 and {k: res["versions"][k] for k in want} == want
    assert run("sweep", "lateral", "--random", "3", "--seed", "5", "--bounds", "b_a=1:3",
               "--out", tmp_path / "s.parquet").exit_code == 0
    meta = json.loads((tmp_path / "s.parquet.json").read_text())
    assert meta["seed"] == 5 and {k: meta["versions"][k] for k in want} == want
    import pyarrow.parquet as pq

    embedded = json.loads(pq.read_schema(tmp_path / "s.parquet").metadata[b"ggopt.studies"])
    assert {k: embedded["versions"][k] for k in want} == want


def test_plot_draws_a_png_of_a_sweep(tmp_path):
    src = tmp_path / "s.csv"
    assert run("sweep", "lateral", "--grid", "gamma2=0.1:2:12", "--grid", "b_a=2:4:3", "--out", src).exit_code == 0
    r = run("plot", src)
    assert r.exit_code == 0 and r.stdout.strip() == f"wrote {tmp_path / 's.png'} (t_half against gamma2, by b_a)"
    png = (tmp_path / "s.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert "--objective nope is not a column" in one_line_error(run("plot", src, "--objective", "nope"))
    assert "not found" in one_line_error(run("plot", tmp_path / "none.csv"))


def test_d7_shipped_study_name_is_case_insensitive():
    """docs/conventions.md "Names": FIG10 is the shipped fig10 study, as A is a and CI is ci."""
    from ggopt.studies import load_study

    assert load_study("FIG10").to_dict() == load_study("fig10").to_dict()
