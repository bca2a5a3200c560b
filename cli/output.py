"""Rendering for people (aligned tables) and scripts (JSON, CSV)."""

from __future__ import annotations

import csv
import io
from typing import Any, Iterable, Sequence

import click
import numpy as np

from ggopt.configs.files import dumps_json, fmt_num, jsonable  # noqa: F401  (re-exported for the commands)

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
