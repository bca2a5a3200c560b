"""Shared click options and the design resolution they feed."""

from __future__ import annotations

import click

from .completion import complete_key_value, complete_preset, complete_start


def unique_sets(ctx, param, values):
    """Click callback: refuse a key given twice (``--set b_a=3 --set b_a=4`` is a mistake)."""
    from ggopt.configs import check_unique_sets

    check_unique_sets(values, "--set")
    return values


def seed_option(help_text: str):
    """The shared ``--seed N`` (an integer >= 0). Without it a stochastic run draws one, prints it and
    records it in its result file (docs/conventions.md, "Reproducibility and seeds")."""
    return click.option("--seed", type=click.IntRange(min=0), metavar="N", help=help_text)


def out_option(what: str, metavar: str = "DIR", default=None, show_default: bool = False):
    """The shared ``-o/--out PATH``: where a command writes its files (docs/conventions.md, "Commands")."""
    return click.option("-o", "--out", "out", metavar=metavar, default=default, show_default=show_default,
                        help=what)


def yes_option(f):
    """``--yes``: run a large job without asking (docs/conventions.md, "Large runs")."""
    return click.option("--yes", "-y", "yes", is_flag=True,
                        help="Run a large job without asking (required above the size limit when not on a terminal).")(f)


_PRESET_HELP = ("The spacecraft: etkin-longitudinal, etkin-lateral or three-axis "
                "(default: the group's own), a shipped description or a description FILE.toml "
                "(docs/spacecraft.md). See 'ggopt presets'.")
_START_HELP = "A start point laid over the preset: A (reconstructed), paper-optimum, fig5, or a TOML file."


def design_options(f=None, *, preset_help: str = _PRESET_HELP, start_help: str = _START_HELP):
    """``--preset``, ``--start`` and repeatable ``--set KEY=VALUE``; flags win over files.

    Used bare (``@design_options``) or with the help texts of a command whose presets differ
    (``@design_options(preset_help=..., start_help=...)``)."""
    if f is None:
        return lambda g: design_options(g, preset_help=preset_help, start_help=start_help)
    f = click.option(
        "--set", "sets", multiple=True, metavar="KEY=VALUE", callback=unique_sets, shell_complete=complete_key_value,
        help="Override one design key (repeatable, each key once), e.g. --set b_a=3.2. Applied last. "
        "Units: lengths b_a, bp_a in a; inertias A_b0, B_b0, C_b0 in m_b a^2; mu in m_b/a; "
        "gamma1, gamma2, i_hat nondimensional (see README).",
    )(f)
    f = click.option(
        "--start", metavar="NAME|FILE.toml", shell_complete=complete_start,
        help=start_help,
    )(f)
    f = click.option(
        "--preset", metavar="NAME|FILE.toml", shell_complete=complete_preset,
        help=preset_help,
    )(f)
    return f


class FiniteFloat(click.ParamType):
    """A finite float, optionally in [lo, hi] (an open end with ``lo_open``/``hi_open``).

    click's FloatRange lets ``nan`` through (every comparison with nan is
    false); this type refuses nan and +-inf with the one-line message
    ``--eccentricity 'nan' is not a finite number; valid: 0 <= E < 1``.
    """

    name = "number"

    def __init__(self, lo=None, hi=None, lo_open=False, hi_open=False, metavar="X"):
        self.lo, self.hi, self.lo_open, self.hi_open, self.metavar = lo, hi, lo_open, hi_open, metavar

    def range_text(self) -> str:
        parts = []
        if self.lo is not None:
            parts.append(f"{self.lo:g} {'<' if self.lo_open else '<='} ")
        parts.append(self.metavar)
        if self.hi is not None:
            parts.append(f" {'<' if self.hi_open else '<='} {self.hi:g}")
        return "".join(parts) if (self.lo is not None or self.hi is not None) else f"a finite number {self.metavar}"

    def convert(self, value, param, ctx):
        import math

        if isinstance(value, float):
            x = value
        else:
            try:
                x = float(str(value).strip())
            except ValueError:
                self.fail(f"'{value}' is not a number; valid: {self.range_text()}", param, ctx)
        if not math.isfinite(x):
            self.fail(f"'{value}' is not a finite number; valid: {self.range_text()}", param, ctx)
        low = self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo)
        high = self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi)
        if low or high:
            self.fail(f"{value} is out of range; valid: {self.range_text()}", param, ctx)
        return x + 0.0  # -0.0 -> 0.0


def scheduler_option(f):
    """The shared ``--scheduler local|ADDRESS``: where independent tasks run (docs/scale.md).
    Without it, in this process and without Dask."""
    f = click.option("--workers", type=click.IntRange(min=1), default=None, metavar="N",
                     help="Worker processes of a --scheduler local cluster (default: one per core).")(f)
    return click.option(
        "--scheduler", metavar="local|ADDRESS", default=None,
        help="Run the independent tasks on Dask: 'local' starts a LocalCluster on this machine, an address "
        "(tcp://HOST:8786) uses a running cluster. Default: in this process, without Dask. "
        "Needs pip install \"ggopt[dask]\".")(f)
