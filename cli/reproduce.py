"""``ggopt reproduce``: a thin click layer over :mod:`ggopt.reproduce`."""

from __future__ import annotations

import click

from .options import out_option, seed_option
from .output import csv_text, dumps_json, format_option, table
from .progress import Ticker

_FIELDS = ("key", "quantity", "paper", "computed", "difference")


@click.command(short_help="Reproduce the paper's Figs. 4-10, the optimization and a report.")
@out_option("Folder for the figures, their CSV data and report.md (created if missing); filled only when the "
            "whole run is done.", default="reproduce", show_default=True)
@click.option("--quick", is_flag=True, help="Coarse grids and a small global-search budget (for tests).")
@seed_option("Seed of the global optimization in optimization.png (default 0: the report is a fixed reference).")
@format_option()
def reproduce(out, quick, seed, fmt):
    """Reproduce the paper's Figs. 4-10, the optimization and a report.

    Writes fig4.png ... fig10.png, optimization.png and solar_trim.png (Section
    IV: the typical rod's trim against altitude), each with its data as CSV
    beside it, solar_sensitivity.csv (that trim against the rod's data), and
    report.md: every number the paper quotes against the model's value, with
    the difference discussed, and the versions and seed that made it. Times are in orbits. Point A is reconstructed (the paper
    does not print it). Ctrl-C or SIGTERM stops with no file changed (exit
    130 or 143).
    """
    from ggopt.reproduce import reproduce as run_reproduce  # here: ggopt --help need not import scipy.optimize

    from ggopt.configs.files import check_output_dir

    from .errors import UsageError

    check_output_dir(out, UsageError)  # before the figures: an unwritable --out is found first
    seed = 0 if seed is None else seed
    ticker = Ticker("reproduce")
    done = []

    def progress(path: str) -> None:
        done.append(path)
        ticker.update(f"{len(done)} files made, last {path.rsplit('/', 1)[-1]}", force=True)

    ticker.update("computing fig4", force=True)
    try:
        result = run_reproduce(out, quick=quick, seed=seed, progress=progress)
    finally:
        ticker.close()
    rows = [[r.key, r.quantity, r.paper, r.computed, r.difference] for r in result.rows]
    if fmt == "json":
        click.echo(dumps_json({"out": str(result.out), "files": [str(p) for p in result.files], "seed": seed,
                               "quick": quick, "elapsed_s": result.elapsed,
                               "rows": [dict(zip(_FIELDS, r)) for r in rows]}))
        return
    if fmt == "csv":
        click.echo(csv_text(list(_FIELDS), rows), nl=False)
        return
    click.echo(f"reproduce: {len(result.files)} files in {result.out} ({result.elapsed:.1f} s, seed {seed})")
    click.echo(table(["key", "paper", "computed"], [[r.key, r.paper, r.computed_text] for r in result.rows]))
    click.echo(f"report: {result.out / 'report.md'}")
