"""``ggopt report``: one design's report, HTML and Markdown (a thin layer over
:mod:`ggopt.reproduce.design_report`)."""

from __future__ import annotations

import click

from ggopt.core import GROUPS

from .errors import UsageError
from .options import FiniteFloat, OutputPath, design_options, unique_sets


@click.command(short_help="One design's report: HTML (self-contained) and Markdown, figures and commands.")
@click.argument("group", required=False, type=click.Choice(GROUPS, case_sensitive=False),
                metavar="[" + "|".join(GROUPS) + "]")
@design_options
@click.option("-o", "--out", "out", required=True, metavar="DIR", type=OutputPath(),
              help="Write DIR/report.html, DIR/report.md and DIR/figures/*.svg (created if missing), atomically.")
@click.option("--sections", metavar="LIST", default=None,
              help="Comma-separated sections, or all (default: all but ceiling): drawing, design, modes, forced, "
              "margins, sensitivity, simulation, floquet, solar, ceiling.")
@click.option("--no-floquet", is_flag=True, help="Leave out the Floquet section (the slowest by default).")
@click.option("--eccentricity", "-e", "ecc", type=FiniteFloat(0, 1, lo_open=True, hi_open=True, metavar="E"),
              default=0.01, show_default=True, metavar="E", help="Eccentricity of the Floquet section, 0 < E < 1.")
@click.option("--orbits", type=FiniteFloat(0, 20, lo_open=True, metavar="N"), default=2.0, show_default=True,
              metavar="N", help="Length of the simulated free decay, orbits (at most 20).")
@click.option("--budget", type=FiniteFloat(0, 45, lo_open=True, hi_open=True, metavar="DEG"), default=5.0,
              show_default=True, metavar="DEG", help="Pointing budget of the ceiling section, deg.")
@click.option("--compare", metavar="NAME|FILE.toml", default=None,
              help="A second spacecraft (preset or description) drawn beside the first, same group.")
@click.option("--compare-start", metavar="NAME|FILE.toml", default=None, help="A start point for --compare.")
@click.option("--compare-set", "compare_sets", multiple=True, metavar="KEY=VALUE", callback=unique_sets,
              help="Override a key of the --compare design (repeatable).")
def report(group, preset, start, sets, out, sections, no_floquet, ecc, orbits, budget, compare, compare_start,
           compare_sets):
    """Write one design's report: a self-contained HTML page and its Markdown twin.

    The spacecraft drawn to scale from its description (side and top views),
    the design table, the modes with damping ratios and t_half, the forced
    pitch, the stability margins, the sensitivity of t_half to each key, a
    short free decay simulated beside the linear prediction, t_half in an
    elliptic orbit (Floquet) and, for a description with a [physical] table,
    the solar trim (and with --sections ...,ceiling the altitude ceiling).
    Each section names the command that reproduces its numbers. GROUP
    defaults to the description's own. The folder is checked before any
    computation; each file is written atomically, the page last.
    """
    from ggopt.configs.files import ensure_dir
    from ggopt.reproduce.design_report import build_report, parse_sections, write_report

    from .progress import Ticker

    chosen = [s for s in parse_sections(sections) if not (no_floquet and s == "floquet")]
    if no_floquet and sections and "floquet" in sections.split(","):
        raise UsageError("--no-floquet and --sections floquet contradict; valid: one of them")
    if (compare_start or compare_sets) and compare is None:
        raise UsageError("--compare-start/--compare-set need --compare NAME|FILE.toml")
    if group is None:
        group = _own_group(preset)
    outdir = ensure_dir(out, UsageError)
    ticker = Ticker("report")
    try:
        rep = build_report(group, preset, start, sets, sections=chosen, eccentricity=ecc, orbits=orbits,
                           budget=budget, compare=None if compare is None else
                           {"preset": compare, "start": compare_start, "sets": compare_sets},
                           progress=ticker.update)
    finally:
        ticker.close()
    from ggopt import __version__

    files = write_report(rep, outdir, __version__)
    click.echo(f"wrote {files[-1]} and {files[-2]} ({len(rep.figures)} figures, {len(rep.pages[0].sections)} sections) "
               f"in {rep.seconds:.1f} s")


def _own_group(preset) -> str:
    """The group of the description named by --preset (its ``group =``)."""
    if preset is None:
        raise UsageError("GROUP or --preset is needed; valid: longitudinal, lateral, three-axis or a --preset "
                         "whose description names its group")
    from ggopt.configs.spacecraft import load_spacecraft

    return load_spacecraft(preset).group
