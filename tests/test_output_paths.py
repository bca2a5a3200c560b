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

from ggopt.cli.main import cli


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


# -- every output option, checked by the parser (issue 18 item 4) --------------------------------------
# A meta-test over the CLI: every option that names where a command writes (its name says out, figure,
# journal...) must be an OutputPath and have a row in PARSED, so a new output option cannot skip the
# check. Each row is run with bad paths while the command's body is replaced by a stand-in that records
# the call: the usage error (exit 2, one line naming the option, the value and what is valid) comes from
# the parser, so no body ran; a good path reaches the body and creates nothing.

import os  # noqa: E402

from ggopt.cli.options import OutputPath  # noqa: E402

#: A parameter name with one of these words names a path the command writes.
_OUTPUT_WORDS = ("out", "figure", "journal", "save", "dest", "report_file")

_FIGURE = (".png", ".svg", ".pdf")
_SWEEP = (".csv", ".parquet", ".pq")

#: (command, option) -> (the arguments before it, "dir" or the file suffixes accepted).
PARSED = {
    ("optimize", "--out"): (["optimize", "lateral"], "dir"),
    ("sweep", "--out"): (["sweep", "lateral", "--grid", "b_a=2:3:2"], _SWEEP),
    ("sweep", "--output"): (["sweep", "lateral", "--grid", "b_a=2:3:2"], _SWEEP),
    ("reproduce", "--out"): (["reproduce", "--quick"], "dir"),
    ("batch", "--out"): (["batch", "ci"], "dir"),
    ("plot", "--out"): (["plot", "sweep.csv"], _FIGURE),
    ("simulate", "--out"): (["simulate", "lateral"], "dir"),
    ("pareto", "--out"): (["pareto", "lateral"], "dir"),
    ("report", "--out"): (["report", "lateral"], "dir"),
    ("solar ceiling", "--figure"): (["solar", "ceiling", "--budget", "5"], _FIGURE),
    ("solar ceiling", "--out"): (["solar", "ceiling", "--budget", "5"], "dir"),
    ("solar pointing", "--out"): (["solar", "pointing", "--altitude", "6437"], "dir"),
    ("solar trim", "--out"): (["solar", "trim", "--altitude", "6437"], "dir"),
    ("yield", "--out"): (["yield", "lateral", "--require", "t_half<=1", "--optimize"], "dir"),
}


def _commands(cmd=cli, path=()):
    if isinstance(cmd, click.Group):
        ctx = click.Context(cmd)
        for name in cmd.list_commands(ctx):
            yield from _commands(cmd.get_command(ctx, name), path + (name,))
    else:
        yield " ".join(path), cmd


def _long(p: click.Option) -> str:
    return next((o for o in p.opts if o.startswith("--")), p.opts[0])


def _output_options():
    for name, cmd in _commands():
        for p in cmd.params:
            if isinstance(p, click.Option) and (isinstance(p.type, OutputPath)
                                                or any(w in (p.name or "") for w in _OUTPUT_WORDS)):
                yield name, cmd, p


def test_every_output_option_is_checked_when_parsed():
    found = {(name, _long(p)): p for name, _, p in _output_options()}
    assert set(found) == set(PARSED), "an output option without a row in PARSED (or a row without its option)"
    for key, p in found.items():
        assert isinstance(p.type, OutputPath), f"{key}: not an OutputPath, so not checked before the work"
        kind = PARSED[key][1]
        assert p.type.kind == ("dir" if kind == "dir" else "file"), key


def _bad_values(tmp_path, kind):
    """(value, what the message says) of paths no command can write."""
    afile = tmp_path / "afile"
    afile.write_text("")
    if kind == "dir":
        bad = [(str(afile), "is a file"), (str(afile / "sub"), "is not a folder")]
        probe = "/proc/ggopt-output-test"
    else:
        folder = tmp_path / f"folder{kind[0]}"
        folder.mkdir()
        bad = [(str(tmp_path / "missing" / f"x{kind[0]}"), "does not exist"),
               (str(tmp_path / "x.bad"), "is not a"), (str(folder), "is a folder")]
        probe = f"/proc/ggopt-output-test{kind[0]}"
    if os.path.isdir("/proc/self"):  # Linux: a folder that even root cannot write (a read-only mode does not stop root)
        bad.append((probe, "not writable"))
    return bad


@pytest.mark.parametrize("key", sorted(PARSED), ids=lambda k: f"{k[0]} {k[1]}".replace(" ", "-"))
def test_a_bad_output_path_is_a_usage_error_before_any_work(key, tmp_path, monkeypatch):
    prefix, kind = PARSED[key]
    cmd = dict((n, c) for n, c in _commands())[key[0]]
    calls = []
    monkeypatch.setattr(cmd, "callback", lambda *a, **kw: calls.append(kw))
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    for value, says in _bad_values(tmp_path, kind):
        r = runner.invoke(cli, [*prefix, key[1], value])
        assert r.exit_code == 2, (key, value, r.output)
        err = r.stderr.strip()
        assert len(err.splitlines()) == 1 and f"{key[1]} {value}" in err and says in err and "valid:" in err, err
    assert calls == []  # the command's body never ran
    good = str(tmp_path / ("new" if kind == "dir" else f"good{kind[0]}"))
    r = runner.invoke(cli, [*prefix, key[1], good])
    assert r.exit_code == 0 and len(calls) == 1, r.output
    assert not os.path.exists(good)  # checking creates nothing
