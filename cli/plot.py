"""``ggopt plot FILE``: a sweep result as a PNG, so a user can look rather than read."""

from __future__ import annotations

from pathlib import Path

import click

from .completion import complete_objective
from .errors import UsageError
from .options import out_option


def _read(path: Path) -> dict:
    """Columns of a sweep's CSV or Parquet output as numpy arrays."""
    import pyarrow as pa

    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise UsageError(f"FILE {path}: file not found; valid: a sweep's CSV or Parquet output") from None
    except IsADirectoryError:
        raise UsageError(f"FILE {path} is a directory; valid: a sweep's CSV or Parquet output") from None
    try:
        if raw[:4] == b"PAR1":
            import pyarrow.parquet as pq

            table = pq.read_table(pa.BufferReader(raw))
        else:
            import pyarrow.csv as pacsv

            table = pacsv.read_csv(pa.BufferReader(raw))
    except (pa.ArrowException, OSError) as exc:
        raise UsageError(f"FILE {path}: not a readable CSV or Parquet file ({' '.join(str(exc).split())[:120]})") from None
    cols = {}
    for name in table.column_names:
        c = table.column(name)
        if pa.types.is_boolean(c.type) or pa.types.is_floating(c.type) or pa.types.is_integer(c.type):
            cols[name] = c.to_numpy(zero_copy_only=False).astype(float)
    if not design_keys(cols):
        raise UsageError(f"FILE {path}: no design-key column; valid: a sweep's output (design keys, then "
                         "objective columns)")
    return cols


def design_keys(cols) -> list[str]:
    """The columns that are design keys: those that name no registry objective (a sweep's keys come first)."""
    from ggopt.core.errors import GGoptError
    from ggopt.core.objectives import get_objective

    out = []
    for name in cols:
        try:
            get_objective(name)
        except GGoptError:
            out.append(name)
    return out


def swept_keys(cols: dict) -> list[str]:
    """The design keys that take more than one value, the one with most values first."""
    import numpy as np

    keys = [k for k in design_keys(cols) if np.unique(cols[k]).size > 1]
    return sorted(keys, key=lambda k: -np.unique(cols[k]).size)  # the finest axis first: the curves' x


def draw(cols: dict, x: str, y: str, by: str | None, path: Path, log: bool, title: str | None) -> Path:
    """Draw ``y`` against ``x`` (one curve per value of ``by``, or a map over (x, by)) and write the PNG."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ggopt.configs.files import write_bytes_atomic
    from ggopt.reproduce.style import SYMBOLS, dedupe_legend, label, log_axis, style

    fig = Figure(figsize=(6.4, 4.4), dpi=150, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    v = np.where(np.isfinite(cols[y]), cols[y], np.nan)
    unstable = ~np.isfinite(cols[y]) if y.startswith("t_half") or y == "forced_pitch" else np.zeros(len(v), bool)
    if by is None:
        order = np.argsort(cols[x], kind="stable")
        ax.plot(cols[x][order], v[order], **dict(style(0), markevery=None if len(v) <= 30 else 0.1))
        if unstable.any():
            for xv in cols[x][unstable]:
                ax.axvspan(xv, xv, color="0.5", alpha=0.3)
            ax.plot([], [], color="0.5", alpha=0.3, lw=6, label=f"{_name(y)} infinite (not stable: no decay or steady state)")
    else:
        levels = np.unique(cols[by])
        if levels.size <= 8:
            for i, lev in enumerate(levels):
                sel = cols[by] == lev
                order = np.argsort(cols[x][sel], kind="stable")
                ax.plot(cols[x][sel][order], v[sel][order],
                        label=f"{SYMBOLS.get(by, by)} = {lev:.4g}", **style(i))
        else:  # a map: colour by y over (x, by)
            sc = ax.scatter(cols[x], cols[by], c=v, s=12, cmap="viridis",
                            norm=_lognorm(v) if log else None)
            bar = fig.colorbar(sc, ax=ax, label=label(y))
            if log:
                from matplotlib.ticker import FuncFormatter

                bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda t, _: f"{t:g}"))
                bar.ax.yaxis.set_minor_formatter(FuncFormatter(lambda t, _: f"{t:g}" if str(t)[0] in "25" else ""))
            if unstable.any():
                ax.scatter(cols[x][unstable], cols[by][unstable], s=12, marker="x", color="0.3",
                           label=f"{_name(y)} infinite (not stable)")
            ax.set_ylabel(label(by))
    ax.set_xlabel(label(x))
    if by is None or np.unique(cols[by]).size <= 8:
        ax.set_ylabel(label(y))
        if log and np.nanmin(v) > 0:
            log_axis(ax, "y")
    ax.grid(True, which="both", alpha=0.3)
    dedupe_legend(ax)
    if title:
        ax.set_title(title, fontsize=10)
    return write_bytes_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=150))


def _name(y: str) -> str:
    """A column's symbol for a legend: t_half as $t_{1/2}$."""
    return r"$t_{1/2}$" + y[6:].replace("_", " ") if y.startswith("t_half") else y.replace("_", " ")


def _lognorm(v):
    import numpy as np
    from matplotlib.colors import LogNorm

    finite = v[np.isfinite(v) & (v > 0)]
    return LogNorm(finite.min(), finite.max()) if finite.size else None


@click.command(short_help="Plot a sweep result (CSV or Parquet) as a PNG.")
@click.argument("file", type=click.Path(path_type=Path), metavar="FILE.csv|FILE.parquet")
@click.option("--x", "x", metavar="KEY", help="The horizontal axis (default: the first swept key).")
@click.option("--by", "by", metavar="KEY",
              help="A second key: one curve per value (up to 8 values), else a colour map (default: the second "
              "swept key, if any).")
@click.option("--objective", "y", metavar="NAME", shell_complete=complete_objective,
              help="The column plotted (default t_half).")
@click.option("--log/--linear", default=None, help="Log or linear scale for the objective (default: log for t_half "
              "and forced_pitch).")
@click.option("--title", metavar="TEXT", help="A title (default none).")
@out_option("The PNG to write (default: FILE with .png), atomically.", metavar="OUT.png")
def plot(file, x, by, y, log, title, out):
    """Draw a sweep result as a PNG: an objective against one or two design keys.

    FILE is the output of 'ggopt sweep' (CSV or Parquet). One swept key
    gives a curve; two give one curve per value of the second (--by), or a
    colour map when it has more than 8 values. Infinite values (t_half of an
    unstable design) are left out of the curve and marked.
    """
    cols = _read(file)
    swept = swept_keys(cols)
    y = y or "t_half"
    if y not in cols:
        raise UsageError(f"--objective {y} is not a column of {file}; valid: "
                         f"{', '.join(c for c in cols if c not in swept)}")
    x = x or (swept[0] if swept else None)
    if x is None:
        raise UsageError(f"FILE {file}: no design key varies; valid: a sweep over one or two keys (or --x KEY)")
    if x not in cols:
        raise UsageError(f"--x {x} is not a column of {file}; valid: {', '.join(swept) or ', '.join(cols)}")
    if by is None:
        rest = [k for k in swept if k != x]
        by = rest[0] if rest else None
    elif by not in cols:
        raise UsageError(f"--by {by} is not a column of {file}; valid: {', '.join(k for k in swept if k != x)}")
    if by == x:
        raise UsageError(f"--by {by} is the same as --x; valid: another swept key ({', '.join(swept)})")
    if log is None:
        log = y.startswith("t_half") or y == "forced_pitch"
    out = Path(out) if out else file.with_suffix(".png")
    draw(cols, x, y, by, out, log, title)
    click.echo(f"wrote {out} ({y} against {x}" + (f", by {by}" if by else "") + ")")
