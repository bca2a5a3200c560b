"""Rendering for people (aligned tables) and scripts (JSON, CSV)."""

from __future__ import annotations

import csv
import io
import math
from typing import Any, Iterable, Sequence

import click
import numpy as np

from ggopt.configs.files import dumps_json, jsonable  # noqa: F401  (re-exported for the commands)

FORMATS = ("table", "json", "csv")


def format_option(choices: Sequence[str] = FORMATS, default: str = "table"):
    """The shared ``--format`` option."""
    return click.option(
        "--format", "fmt", type=click.Choice(list(choices), case_sensitive=False), default=default,
        show_default=True, help=_format_help(choices),
    )


def _format_help(choices: Sequence[str]) -> str:
    machine = [c.upper() for c in choices if c != "table"]
    return "Output format: an aligned table for people" + (
        f", {' or '.join(machine)} for scripts." if machine else ".")


def fmt_num(x: Any, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, 'inf', 'nan', or '-' for None.

    Fixed notation for 1e-3 <= |x| < 1e6, exponent form otherwise, so that
    a small growth rate (Re s = +3e-7) never prints as ``0.00000``; a signed
    zero prints as ``0`` (docs/conventions.md, "Numbers").
    """
    if x is None:
        return "-"
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    e = math.floor(math.log10(abs(x)))
    if -3 <= e < 6:
        e = math.floor(math.log10(abs(float(f"{x:.{digits - 1}e}"))))  # after rounding: 0.99999 is 1.00, not 1.000
        text = f"{x:.{max(digits - 1 - e, 0)}f}"
    else:
        text = f"{x:.{digits - 1}e}"
    return text


def table(headers: Sequence[str], rows: Iterable[Sequence[str]], right: Sequence[bool] | None = None) -> str:
    """An aligned plain-text table; numeric columns right-aligned."""
    rows = [list(map(str, r)) for r in rows]
    widths = [max([len(h)] + [len(r[i]) for r in rows]) for i, h in enumerate(headers)]
    right = right or [False] * len(headers)

    def line(cells):
        return "  ".join(c.rjust(w) if r else c.ljust(w) for c, w, r in zip(cells, widths, right)).rstrip()

    return "\n".join([line(headers), line(["-" * w for w in widths])] + [line(r) for r in rows])


def csv_text(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """CSV with full-precision floats (repr round-trips), empty for None."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(headers)
    for r in rows:
        w.writerow(["" if v is None else (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for v in r])
    return buf.getvalue()


def design_line(design: dict[str, float]) -> str:
    """``b_a=3  bp_a=2.5 ...`` with shortest round-trip numbers."""
    if not design:
        return "(no design keys: the description has no [parameters] table)"
    return "  ".join(f"{k}={float(v) + 0.0!r}" for k, v in design.items())
