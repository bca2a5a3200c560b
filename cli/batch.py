"""``ggopt batch``: a thin click layer over :mod:`ggopt.studies.batch`."""

from __future__ import annotations

from pathlib import Path

import click

from ggopt.studies.batch import load_batch, run_batch

from .completion import complete_batch
from .errors import EXIT_FAILED, EXIT_OK
from .options import out_option
from .output import dumps_json, format_option


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _echo(r) -> None:
    mark = {"passed": "PASS", "failed": "FAIL", "error": "ERROR"}[r.status]
    click.echo(f"{mark:5}  {r.study.name}  ({r.study.kind} {r.study.group}, {r.elapsed:.2f} s)")
    if r.message:
        click.echo(f"       {r.message}")
    for e, m, ok in r.checks:
        click.echo(f"       {'ok  ' if ok else 'FAIL'}  {e.text}   (measured {_fmt(m)})")


@click.command(short_help="Run a batch of design studies and check their expectations.")
@click.argument("file", type=click.Path(path_type=Path), metavar="FILE.toml|ci", shell_complete=complete_batch)
@out_option("Output folder (default: out/<FILE stem>): summary.json, summary.csv, one folder per study.")
@format_option()
def batch(file, out, fmt):
    """Run a batch of design studies and check their expectations.

    FILE.toml holds [[study]] tables: name, kind (modes, forced, sweep,
    optimize), group, preset, start, set, the kind's own keys (as the
    command's options), and expect = ["t_half <= 0.5", "stable == true"].
    The whole file is validated before anything runs. 'ggopt batch ci' runs
    the shipped quick check of the paper's headline numbers (configs/ci.toml).

    Kinds: modes writes modes.json; forced writes forced.json; sweep writes
    sweep.csv (or sweep.parquet); optimize writes result.json and history.csv.
    Expectation fields: objectives (ggopt objectives), result fields, design
    keys, and for sweeps min(NAME), max(NAME), mean(NAME) and rows; '==' takes
    a tolerance, "t_half == 0.468 +- 0.001".

    Exit 0 when every expectation holds, 1 when any fails (or a study cannot
    run), 2 for an invalid file or an unwritable DIR, 130 when interrupted. A
    sweep study killed mid-way continues on the next run into the same DIR.
    """
    b = load_batch(file)
    out = Path(out) if out else Path("out") / file.stem.lower()
    from ggopt.configs.files import check_output_dir

    from .errors import UsageError

    check_output_dir(out, UsageError)  # before the first study
    summary = run_batch(b, out, progress=_echo if fmt == "table" else None)
    if fmt == "json":
        click.echo(dumps_json(summary.document()))
        return EXIT_OK if summary.ok else EXIT_FAILED
    if fmt == "csv":
        click.echo(summary.csv_text(), nl=False)
        return EXIT_OK if summary.ok else EXIT_FAILED
    c = summary.counts()
    click.echo(f"batch {file}: {c['passed']} of {len(summary.results)} studies passed"
               + (f", {c['failed']} failed" if c["failed"] else "")
               + (f", {c['error']} could not run" if c["error"] else "")
               + f" ({summary.elapsed:.1f} s); summary in {out / 'summary.json'}")
    return EXIT_OK if summary.ok else EXIT_FAILED

