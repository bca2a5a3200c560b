"""``ggopt plot FILE``: a sweep result as a figure (PNG, SVG or PDF), so a user can look rather than read."""

from __future__ import annotations

import json
from pathlib import Path

import click

from .completion import complete_objective
from .errors import UsageError
from .options import out_option, Integer

#: At most this many panels when a third swept key is faceted.
MAX_FACETS = 6


def _meta(path: Path, table) -> dict:
    """The sweep's spec (preset, objectives, sampling): Parquet schema metadata, else the FILE.json sidecar."""
    try:
        if table is not None and table.schema.metadata and b"ggopt.studies" in table.schema.metadata:
            return json.loads(table.schema.metadata[b"ggopt.studies"]).get("spec", {})
        side = path.with_name(path.name + ".json")
        if side.is_file():
            doc = json.loads(side.read_text())
            return doc.get("spec", doc) if isinstance(doc, dict) else {}
    except (OSError, ValueError, AttributeError):
        pass
    return {}


def _read(path: Path) -> tuple[dict, dict]:
    """Columns of a sweep's CSV or Parquet output as numpy arrays, and the sweep's spec (may be {})."""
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
    meta = _meta(path, table if raw[:4] == b"PAR1" else None)
    if not design_columns(cols, meta):
        raise UsageError(f"FILE {path}: no design-key column; valid: a sweep's output (design keys, then objectives)")
    return cols, meta


def _is_objective(name: str) -> bool:
    from ggopt.core.objectives import OBJECTIVES

    return name.split("@")[0] in OBJECTIVES


def design_columns(cols: dict, meta: dict | None = None) -> list[str]:
    """The design keys of a sweep: every column that is not an objective (the sweep's own list, else the
    registry's names: a description's parameter may not be named like an objective)."""
    objectives = set((meta or {}).get("objectives") or ())
    return [c for c in cols if c not in objectives and not _is_objective(c)]


def swept_keys(cols: dict, meta: dict | None = None) -> list[str]:
    """The design keys that take more than one value, the one with most values first."""
    import numpy as np

    keys = [k for k in design_columns(cols, meta) if np.unique(cols[k][np.isfinite(cols[k])]).size > 1]
    return sorted(keys, key=lambda k: -np.unique(cols[k]).size)  # the finest axis first: the curves' x


def _labeller(meta: dict):
    """key -> axis label: the paper's symbols, or the description's own words and unit."""
    from ggopt.configs import spacecraft_of
    from ggopt.core.spacecraft.params import GROUPS
    from ggopt.reproduce.style import label

    group = meta.get("group") if meta.get("group") in GROUPS else "three-axis"
    try:  # the spacecraft the file's metadata names; without one (or moved since), the group's paper preset
        spacecraft = spacecraft_of(meta.get("preset") or None, group)
    except Exception:  # noqa: BLE001 - a label is not worth an error
        spacecraft = spacecraft_of(None, group)
    return lambda key: label(key, spacecraft)


def _select(cols: dict, where: tuple) -> dict:
    """Rows where every KEY=VALUE of --where holds (to 1e-9 relative)."""
    import numpy as np

    from ggopt.configs import parse_set

    mask = np.ones(len(next(iter(cols.values()))), bool)
    for item in where:
        key, value = parse_set(item)
        if key not in cols:
            raise UsageError(f"--where {item}: {key} is not a column; valid: {', '.join(cols)}")
        hit = np.isclose(cols[key], value, rtol=1e-9, atol=1e-12)
        if not hit.any():
            vals = np.unique(cols[key])
            raise UsageError(f"--where {item}: no row has {key} = {value:g}; valid: "
                             + ", ".join(f"{v:g}" for v in vals[:12]) + (" ..." if vals.size > 12 else ""))
        mask &= hit
    return {k: v[mask] for k, v in cols.items()}


def draw(cols: dict, x: str, y: str, by: str | None, path: Path, log: bool, title: str | None, *,
         facet: str | None = None, contour: bool = False, label=None, dpi: int | None = None,
         size: tuple | None = None) -> Path:
    """Draw ``y`` against ``x`` (one curve per value of ``by``, a colour map or a contour map over (x, by)),
    one panel per value of ``facet``, and write the figure in the format of ``path``'s extension."""
    import numpy as np

    from ggopt.reproduce.style import label as default_label, new_figure, save_figure

    label = label or (lambda k: default_label(k))
    levels = [None] if facet is None else list(np.unique(cols[facet]))
    n = len(levels)
    ncols = min(3, n)
    nrows = -(-n // ncols)
    fig = new_figure(size or (6.4 if n == 1 else 3.6 * ncols, 4.4 if n == 1 else 3.2 * nrows + 0.6))
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, sharey=True, squeeze=False)).ravel()
    for ax in axes[n:]:
        ax.set_visible(False)
    mappable = None
    for ax, lev in zip(axes, levels):
        sub = cols if lev is None else {k: v[cols[facet] == lev] for k, v in cols.items()}
        mappable = _panel(fig, ax, sub, x, y, by, log, contour, label) or mappable
        if lev is not None:
            ax.set_title(f"{_symbol(facet, label)} = {lev:.4g}", fontsize=9)
    if mappable is not None:
        bar = fig.colorbar(mappable, ax=list(axes[:n]), label=label(y))
        if log:
            from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

            bar.ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
            bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda t, _: f"{t:.0f}" if t >= 10 else f"{t:.3g}"))
            bar.ax.yaxis.set_minor_formatter(NullFormatter())
    for i, ax in enumerate(axes[:n]):
        if i // ncols == nrows - 1 or i + ncols >= n:
            ax.set_xlabel(label(x))
        if i % ncols == 0:
            ax.set_ylabel(label(by) if (mappable is not None or contour) else label(y))
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi)


def _symbol(key: str, label) -> str:
    from ggopt.reproduce.style import SYMBOLS

    return SYMBOLS.get(key, key)


def _panel(fig, ax, cols, x, y, by, log, contour, label):
    """One panel; returns the colour mappable of a map (for one shared colour bar), else None."""
    import numpy as np

    from ggopt.reproduce.style import SYMBOLS, dedupe_legend, log_axis, style

    v = np.where(np.isfinite(cols[y]), cols[y], np.nan)
    unstable = ~np.isfinite(cols[y]) if y.startswith("t_half") or y == "forced_pitch" else np.zeros(len(v), bool)
    if "stable" in cols and (y.startswith("t_half") or y == "forced_pitch"):
        unstable = unstable | (cols["stable"] < 0.5)
    mappable = None
    if contour:
        mappable = _contour(ax, cols, x, y, by, v, unstable, log, label)
    elif by is None:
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
            mappable = ax.scatter(cols[x], cols[by], c=v, s=12, cmap="viridis", norm=_lognorm(v) if log else None)
            if unstable.any():
                ax.scatter(cols[x][unstable], cols[by][unstable], s=12, marker="x", color="0.3",
                           label=f"{_name(y)} infinite (not stable)")
    if mappable is None and not contour and log and np.nanmin(v) > 0:
        log_axis(ax, "y")
    ax.grid(True, which="both", alpha=0.3)
    dedupe_legend(ax)
    return mappable


def _contour(ax, cols, x, y, by, v, unstable, log, label):
    """Filled contours of y over a full (x, by) grid, the region that is not stable hatched, its boundary drawn.

    The boundary is the zero contour of ``decay_rate`` (-max Re s, smooth across it) when the sweep has
    that column, else the edge of the stable cells; t_half grows without bound towards it, so the
    colours saturate there.
    """
    import numpy as np
    from matplotlib.patches import Patch

    xs, ys = np.unique(cols[x]), np.unique(cols[by])
    if xs.size * ys.size != len(v) or xs.size < 2 or ys.size < 2:
        raise UsageError(f"--contour needs a full grid over --x {x} and --by {by} (each pair once); this file has "
                         f"{len(v)} rows for {xs.size} x {ys.size} values (fix other keys with --where KEY=VALUE)")
    ix, iy = np.searchsorted(xs, cols[x]), np.searchsorted(ys, cols[by])
    Z = np.full((ys.size, xs.size), np.nan)
    S = np.zeros((ys.size, xs.size))
    Z[iy, ix] = np.where(unstable, np.nan, v)
    if "decay_rate" in cols and (y.startswith("t_half") or y == "forced_pitch"):
        S[iy, ix] = cols["decay_rate"]  # > 0 stable
        level = 0.0
    else:
        S[iy, ix] = np.where(unstable, -1.0, 1.0)
        level = 0.0
    fin = Z[np.isfinite(Z)]
    mappable = None
    if fin.size:
        Z = np.where(np.isfinite(Z), Z, fin.max())  # towards the boundary t_half grows: the top colour
        if log and fin.min() > 0 and fin.max() > fin.min():
            from matplotlib.colors import LogNorm

            mappable = ax.contourf(xs, ys, Z, levels=np.geomspace(fin.min(), fin.max(), 16), cmap="viridis",
                                   norm=LogNorm(fin.min(), fin.max()))
        else:
            mappable = ax.contourf(xs, ys, Z, levels=15, cmap="viridis")
    if (S < level).any():
        ax.contourf(xs, ys, S, levels=[-np.inf, level], colors="white", hatches=["////"])
        ax.contour(xs, ys, S, levels=[level], colors="k", linewidths=1.4)
        ax.legend(handles=[Patch(facecolor="white", edgecolor="k", hatch="////", label="not asymptotically stable"),
                           Patch(facecolor="none", edgecolor="k", label="stability boundary (black line)")],
                  fontsize=8, loc="best", framealpha=0.9)
    return mappable


def _name(y: str) -> str:
    """A column's symbol for a legend: t_half as $t_{1/2}$."""
    return r"$t_{1/2}$" + y[6:].replace("_", " ") if y.startswith("t_half") else y.replace("_", " ")


def _lognorm(v):
    import numpy as np
    from matplotlib.colors import LogNorm

    finite = v[np.isfinite(v) & (v > 0)]
    return LogNorm(finite.min(), finite.max()) if finite.size else None


@click.command(short_help="Plot a sweep result (CSV or Parquet) as a PNG, SVG or PDF.")
@click.argument("file", type=click.Path(path_type=Path), metavar="FILE.csv|FILE.parquet")
@click.option("--x", "x", metavar="KEY", help="The horizontal axis (default: the first swept key).")
@click.option("--by", "by", metavar="KEY",
              help="A second key: one curve per value (up to 8 values), else a colour map (default: the second "
              "swept key, if any).")
@click.option("--facet", metavar="KEY", help=f"A third key: one panel per value, up to {MAX_FACETS} (default: the "
              "third swept key, if any).")
@click.option("--where", "where", multiple=True, metavar="KEY=VALUE",
              help="Keep the rows with this value of a key (repeatable): fixes a swept key instead of plotting it.")
@click.option("--contour", is_flag=True, help="A contour map of the objective over (--x, --by), the region that is "
              "not stable hatched; needs a full grid.")
@click.option("--objective", "y", metavar="NAME", shell_complete=complete_objective,
              help="The column plotted (default t_half).")
@click.option("--log/--linear", default=None, help="Log or linear scale for the objective (default: log for t_half "
              "and forced_pitch).")
@click.option("--title", metavar="TEXT", help="A title (default none).")
@click.option("--dpi", type=Integer(50, 1200), default=300, show_default=True, metavar="N",
              help="Resolution of a PNG, dots per inch (SVG and PDF are vector).")
@click.option("--size", metavar="WxH", help="Figure size in inches, e.g. 3.5x2.6 (default 6.4x4.4, wider "
              "with facets).")
@out_option("The figure to write, atomically; its format follows the extension: .png, .svg or .pdf "
            "(default: FILE with .png).", metavar="OUT.png|svg|pdf", kind="file", suffixes="figure")
def plot(file, x, by, facet, where, contour, y, log, title, dpi, size, out):
    """Draw a sweep result: an objective against one, two or three design keys.

    FILE is the output of 'ggopt sweep' (CSV or Parquet). One swept key
    gives a curve; two give one curve per value of the second (--by), or a
    colour map when it has more than 8 values (--contour: a contour map,
    the unstable region hatched); a third is one panel per value (--facet),
    or fixed with --where KEY=VALUE. Infinite values (t_half of an unstable
    design) are left out of the curve and marked. Axis labels are the keys'
    meanings and units (a description's own, from the sweep's spec).
    """
    from ggopt.reproduce.style import figure_format, parse_size

    out = Path(out) if out else file.with_suffix(".png")
    figure_format(out, "-o")
    fig_size = parse_size(size)
    if not out.resolve().parent.is_dir():
        raise UsageError(f"-o {out}: the folder {out.parent} does not exist; valid: a file in an existing folder")
    from ggopt.configs.files import check_output_file

    check_output_file(out, UsageError, "-o")  # before reading: an unwritable folder is found first
    cols, meta = _read(file)
    cols = _select(cols, where)
    swept = [k for k in swept_keys(cols, meta)]
    y = y or "t_half"
    if y not in cols:
        raise UsageError(f"--objective {y} is not a column of {file}; valid: "
                         f"{', '.join(c for c in cols if c not in design_columns(cols, meta))}")
    x = x or (swept[0] if swept else None)
    if x is None:
        raise UsageError(f"FILE {file}: no design key varies; valid: a sweep over one to three keys (or --x KEY)")
    if x not in cols:
        raise UsageError(f"--x {x} is not a column of {file}; valid: {', '.join(swept) or ', '.join(cols)}")
    rest = [k for k in swept if k != x]
    if by is None:
        by = rest[0] if rest else None
    elif by not in cols:
        raise UsageError(f"--by {by} is not a column of {file}; valid: {', '.join(rest)}")
    if by == x:
        raise UsageError(f"--by {by} is the same as --x; valid: another swept key ({', '.join(swept)})")
    rest = [k for k in rest if k != by]
    if facet is None:
        facet = rest[0] if rest else None
    elif facet not in cols or facet in (x, by):
        raise UsageError(f"--facet {facet} is not another swept key; valid: {', '.join(rest) or 'none'}")
    rest = [k for k in rest if k != facet]
    if rest:
        raise UsageError(f"FILE {file}: {', '.join([x, by, facet] + rest)} all vary; valid: at most three "
                         f"(x, --by, --facet): fix {', '.join(rest)} with --where KEY=VALUE")
    if contour and by is None:
        raise UsageError("--contour needs two swept keys (--x and --by)")
    if facet is not None:
        import numpy as np

        nf = np.unique(cols[facet]).size
        if nf > MAX_FACETS:
            raise UsageError(f"--facet {facet} has {nf} values; valid: at most {MAX_FACETS} panels "
                             f"(or fix it with --where {facet}=VALUE)")
    if log is None:
        log = y.startswith("t_half") or y == "forced_pitch"
    draw(cols, x, y, by, out, log, title, facet=facet, contour=contour, label=_labeller(meta), dpi=dpi,
         size=fig_size)
    click.echo(f"wrote {out} ({y} against {x}" + (f", by {by}" if by else "") + (f", a panel per {facet}" if facet else "")
               + (", contour map" if contour else "") + ")")
