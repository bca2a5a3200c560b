"""Every output path is checked before the computation (issue 20 item 5; docs/conventions.md, "Output files").

Before: ``ggopt solar ceiling ... --figure /proc/c.png`` ran the whole search (minutes), then failed
naming a temporary file (``/proc/.c.png.g01il70j.tmp``) and lost the table. Now each command with an
output option refuses an unwritable target in one line naming the option and the target, before it
computes anything (each command's computation is replaced by a sentinel that fails the test if
called), and a result is printed before a failing write.

/proc is used as the unwritable place: no file can be created there, even by root (the tests may
run as root, for whom a chmod'ed folder is writable).
"""

from __future__ import annotations

from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from ggopt.cli.main import COMMANDS, cli


def _computed(*args, **kwargs):
    raise AssertionError("the command computed before checking its output path")


#: (command line, output option, module attribute that does the work) of every command that writes files.
CASES = [
    (["solar", "ceiling", "--budget", "5", "--figure", "/proc/c.png"], "--figure", "ggopt.cli.solar.solar_ceiling"),
    (["simulate", "lateral", "--out", "/proc/sim"], "--out", "ggopt.cli.simulate.run_simulation"),
    (["optimize", "lateral", "--start", "A", "--out", "/proc/opt"], "--out", "ggopt.optimizers.minimize"),
    (["sweep", "lateral", "--grid", "b_a=1:2:3", "--out", "/proc/s.csv"], "/proc/s.csv",
     "ggopt.studies.run._write_chunks"),
    (["pareto", "longitudinal", "--out", "/proc/pa"], "--out", "ggopt.cli.pareto._solve"),
    (["plot", "{sweep}", "--out", "/proc/p.png"], "-o", "ggopt.cli.plot._read"),
    (["reproduce", "--out", "/proc/rep"], "--out", "ggopt.reproduce.reproduce"),
    (["batch", "ci", "--out", "/proc/bat"], "--out", "ggopt.cli.batch.run_batch"),
    (["report", "lateral", "--out", "/proc/rep"], "--out", "ggopt.reproduce.design_report.build_report"),
]


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "s.csv"
    r = CliRunner().invoke(cli, ["sweep", "longitudinal", "--grid", "b_a=3:5:3", "--out", str(path)])
    assert r.exit_code == 0, r.output
    return path


@pytest.mark.parametrize("args,option,work", CASES, ids=[c[0][0] for c in CASES])
def test_an_unwritable_output_is_refused_before_computing(args, option, work, monkeypatch, sweep_file):
    monkeypatch.setattr(work, _computed)
    r = CliRunner().invoke(cli, [a.replace("{sweep}", str(sweep_file)) for a in args])
    assert r.exit_code == 2, (r.exit_code, r.output)
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    target = next(a for a in args if a.startswith("/proc/"))
    assert len(lines) == 1 and lines[0].startswith("Error: ") and option in lines[0] and target in lines[0], lines
    assert ".tmp" not in lines[0] and r.stdout == ""


def test_the_cases_cover_every_command_with_an_output_option():
    """A command with -o/--out or --figure is in CASES (a new one must be added there)."""
    ctx = click.Context(cli)
    writers = set()
    for _, name, _ in COMMANDS:
        cmd = cli.get_command(ctx, name)
        subs = cmd.commands.items() if isinstance(cmd, click.Group) else [(None, cmd)]
        for sub, c in subs:
            if any(set(p.opts) & {"-o", "--out", "--figure"} for p in c.params if isinstance(p, click.Option)):
                writers.add(name if sub is None else f"{name} {sub}")
    assert writers == {" ".join(c[0][:2]) if c[0][0] == "solar" else c[0][0] for c in CASES}


def test_a_write_error_names_the_target_not_the_temporary_file(tmp_path):
    from ggopt.configs.files import write_bytes_atomic

    with pytest.raises(OSError) as info:
        write_bytes_atomic("/proc/c.png", b"x")
    assert info.value.filename == "/proc/c.png"


def test_the_ceiling_table_is_printed_before_a_failing_figure(monkeypatch, tmp_path):
    """The figure is written after the table: a write that fails late (a full disk) loses no result."""
    from ggopt.core.environment import solar as core_solar

    def fake_ceiling(eqs, design, ph, budget, **kw):
        return core_solar.Ceiling(ceiling_km=5000.0, bracket=(4000.0, 6000.0), crossings=[(5000.0, "up")], windows=[],
                                  altitudes=[500.0, 40000.0], errors=[0.01, 0.2], periodicity=[1e-6, 1e-6], budget=0.1)

    def full_disk(path, rows, budget):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr("ggopt.cli.solar.solar_ceiling", fake_ceiling)
    monkeypatch.setattr("ggopt.cli.solar._figure", full_disk)
    r = CliRunner().invoke(cli, ["solar", "ceiling", "--budget", "5", "--figure", str(tmp_path / "c.png")])
    assert r.exit_code == 70, r.output
    assert "ceiling km" in r.stdout and "5000" in r.stdout
    assert r.stderr.strip() == f"Error: {tmp_path / 'c.png'}: No space left on device"


def test_simulate_prints_its_summary_before_writing(monkeypatch, tmp_path):
    def full_disk(res, outdir, series, doc, *rest):
        raise OSError(28, "No space left on device", str(Path(outdir) / "series.csv"))

    monkeypatch.setattr("ggopt.cli.simulate.write_outputs", full_disk)
    r = CliRunner().invoke(cli, ["simulate", "lateral", "--orbits", "0.2", "--model", "linear", "--out", str(tmp_path)])
    assert r.exit_code == 70, r.output
    assert "t_half [orbits]" in r.stdout and "No space left on device" in r.stderr
