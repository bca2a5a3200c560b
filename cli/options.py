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
    return click.option("--seed", type=Integer(0), metavar="N", help=help_text)


class OutputPath(click.ParamType):
    """An output path (``--out DIR``, ``--figure FILE.png``...) checked when the command line is parsed,
    so before any work: a folder that can be made or written, or a file of an accepted suffix in an
    existing folder that can be written (docs/conventions.md, "Output paths"). Nothing is created;
    the value is returned as typed (a str). A bad path is a one-line usage error (exit 2) naming the
    option, the value and what is valid.

    Parameters
    ----------
    kind : {"dir", "file"}
    suffixes : sequence of str, optional
        A file's accepted endings (``(".png", ".svg", ".pdf")``); ``"figure"`` for a figure's formats.
    stdout : bool
        Whether ``-`` (stdout) is accepted as is.
    """

    name = "path"

    def __init__(self, kind: str = "dir", suffixes=None, stdout: bool = False):
        if kind not in ("dir", "file"):
            raise ValueError(f"kind = {kind!r}; valid: 'dir' or 'file'")
        self.kind, self.suffixes, self.stdout = kind, suffixes, stdout

    def convert(self, value, param, ctx):
        if value is None or (self.stdout and value == "-"):
            return value
        from ggopt.configs.files import check_output_dir, check_output_file

        from .errors import UsageError

        label = option_label(param)
        if self.kind == "dir":
            check_output_dir(value, UsageError, label)
        else:
            suffixes = self.suffixes
            if suffixes == "figure":
                from ggopt.reproduce.style import FORMATS

                suffixes = tuple(FORMATS)
            check_output_file(value, UsageError, label, suffixes=tuple(suffixes) if suffixes else None)
        return str(value)


def out_option(what: str, metavar: str = "DIR", default=None, show_default: bool = False,
               kind: str = "dir", suffixes=None, stdout: bool = False):
    """The shared ``-o/--out PATH``: where a command writes its files (docs/conventions.md, "Commands"),
    checked when parsed (:class:`OutputPath`)."""
    return click.option("-o", "--out", "out", metavar=metavar, default=default, show_default=show_default,
                        type=OutputPath(kind, suffixes, stdout), help=what)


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
        "gamma1, gamma2, i_hat nondimensional (see README); a description's key that it gives with a unit "
        "also takes a value with a unit, e.g. --set \"L=14 m\" (docs/spacecraft.md, Units).",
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


def option_label(param, fallback: str = "value") -> str:
    """How an error names a parameter: its long flag (``--eccentricity``), else its name."""
    if param is None:
        return fallback
    opts = getattr(param, "opts", None) or []
    longs = [o for o in opts if o.startswith("--")]
    if longs or opts:
        return (longs or opts)[0]
    return str(getattr(param, "name", fallback) or fallback).upper()


def range_text(lo=None, hi=None, lo_open=False, hi_open=False, metavar="X", integer=False) -> str:
    """``0 <= E < 1``, ``N >= 1`` or ``a finite number X``: the valid range as every message states it."""
    if lo is None and hi is None:
        return f"an integer {metavar}" if integer else f"a finite number {metavar}"
    if hi is None:
        return f"{metavar} {'>' if lo_open else '>='} {lo:g}"
    if lo is None:
        return f"{metavar} {'<' if hi_open else '<='} {hi:g}"
    return f"{lo:g} {'<' if lo_open else '<='} {metavar} {'<' if hi_open else '<='} {hi:g}"


def check_number(value, label: str, lo=None, hi=None, lo_open=False, hi_open=False, metavar="X",
                 integer=False, error=None):
    """The one validator of a number typed on the command line (every option, every command).

    Returns the float (or int); raises ``error`` (default :class:`UsageError`, exit 2) with one of
    the three wordings (docs/conventions.md, "Numbers")::

        --eccentricity 'abc' is not a number; valid: 0 <= E < 1
        --eccentricity 'nan' is not a finite number; valid: 0 <= E < 1
        --eccentricity '1.5' is out of range; valid: 0 <= E < 1

    (``is not an integer`` for an integer option). The value is quoted as typed; a numpy scalar
    never shows its repr.
    """
    import math

    from .errors import UsageError

    error = error or UsageError
    valid = range_text(lo, hi, lo_open, hi_open, metavar, integer)
    shown = _typed(value)
    if integer:
        if isinstance(value, bool):
            raise error(f"{label} '{shown}' is not an integer; valid: {valid}")
        try:
            x = int(value) if isinstance(value, int) else int(str(value).strip(), 10)
        except ValueError:
            try:
                f = float(str(value).strip())
            except ValueError:
                raise error(f"{label} '{shown}' is not an integer; valid: {valid}") from None
            if not math.isfinite(f):
                raise error(f"{label} '{shown}' is not a finite number; valid: {valid}") from None
            raise error(f"{label} '{shown}' is not an integer; valid: {valid}") from None
    else:
        try:
            x = float(value) if isinstance(value, (int, float)) else float(str(value).strip())
        except (ValueError, TypeError):
            raise error(f"{label} '{shown}' is not a number; valid: {valid}") from None
        if not math.isfinite(x):
            raise error(f"{label} '{shown}' is not a finite number; valid: {valid}")
    low = lo is not None and (x <= lo if lo_open else x < lo)
    high = hi is not None and (x >= hi if hi_open else x > hi)
    if low or high:
        raise error(f"{label} '{shown}' is out of range; valid: {valid}")
    return x if integer else x + 0.0  # -0.0 -> 0.0


def _typed(value) -> str:
    """A value as the user typed it (a string stays as is; a number in its shortest form)."""
    if isinstance(value, str):
        return value.strip()
    try:
        import numbers

        if isinstance(value, numbers.Integral):
            return str(int(value))
        if isinstance(value, numbers.Real):
            return repr(float(value))
    except Exception:  # pragma: no cover - a value of an unknown type
        pass
    return str(value)


class FiniteFloat(click.ParamType):
    """A finite float, optionally in [lo, hi] (an open end with ``lo_open``/``hi_open``).

    click's FloatRange lets ``nan`` through (every comparison with nan is
    false); this type refuses nan and +-inf, with the one wording of
    :func:`check_number`: ``--eccentricity 'nan' is not a finite number; valid: 0 <= E < 1``.
    """

    name = "number"

    def __init__(self, lo=None, hi=None, lo_open=False, hi_open=False, metavar="X"):
        self.lo, self.hi, self.lo_open, self.hi_open, self.metavar = lo, hi, lo_open, hi_open, metavar

    def range_text(self) -> str:
        return range_text(self.lo, self.hi, self.lo_open, self.hi_open, self.metavar)

    def convert(self, value, param, ctx):
        return check_number(value, option_label(param), self.lo, self.hi, self.lo_open, self.hi_open, self.metavar)


class Integer(click.ParamType):
    """An integer, optionally in [lo, hi]: click's IntRange with the wording of :func:`check_number`
    (``--points 'nan' is not a finite number; valid: 3 <= N <= 64``)."""

    name = "integer"

    def __init__(self, lo=None, hi=None, metavar="N"):
        self.lo, self.hi, self.metavar = lo, hi, metavar

    def convert(self, value, param, ctx):
        return check_number(value, option_label(param), self.lo, self.hi, metavar=self.metavar, integer=True)


def scheduler_option(f):
    """The shared ``--scheduler local|ADDRESS``: where independent tasks run (docs/scale.md).
    Without it, in this process and without Dask."""
    f = click.option("--workers", type=Integer(1), default=None, metavar="N",
                     help="Worker processes of a --scheduler local cluster (default: one per core).")(f)
    return click.option(
        "--scheduler", metavar="local|ADDRESS", default=None,
        help="Run the independent tasks on Dask: 'local' starts a LocalCluster on this machine, an address "
        "(tcp://HOST:8786) uses a running cluster. Default: in this process, without Dask. "
        "Needs pip install \"ggopt[dask]\".")(f)
