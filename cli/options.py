"""Shared click options and the design resolution they feed."""

from __future__ import annotations

import click


def design_options(f):
    """``--preset``, ``--start`` and repeatable ``--set KEY=VALUE``; flags win over files."""
    f = click.option(
        "--set", "sets", multiple=True, metavar="KEY=VALUE",
        help="Override one design key (repeatable), e.g. --set b_a=3.2. Applied last.",
    )(f)
    f = click.option(
        "--start", metavar="NAME|FILE.toml",
        help="A start point laid over the preset: A (reconstructed), paper-optimum, fig5, or a TOML file.",
    )(f)
    f = click.option(
        "--preset", metavar="NAME",
        help="The spacecraft: etkin-longitudinal, etkin-lateral or three-axis "
        "(default: the group's own). See 'ggopt presets'.",
    )(f)
    return f
