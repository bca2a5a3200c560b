"""``ggopt pareto``: a thin click layer over :func:`ggopt.optimizers.pareto.pareto_front`."""

from __future__ import annotations

from pathlib import Path

import click

from ggopt.configs import resolve_design
from ggopt.configs.files import write_bytes_atomic, write_json, write_text_atomic
from ggopt.core import evaluate
from ggopt.core.errors import GGoptError, Interrupted
from ggopt.core.objectives import compute
from ggopt.optimizers.pareto import DEFAULT_LEVEL_EVALS, DEFAULT_POINTS, DEFAULT_RESOLUTION, pareto_front

from .errors import UsageError
from .options import FiniteFloat, Integer, OutputPath, scheduler_option, unique_sets
from .output import dumps_json, fmt_num, table
from .tasks import check_resume

#: The paper's named designs marked on the plot, where they apply to the group and are stable.
_MARKED = ("A", "paper-optimum", "fig5")


@click.command(short_help="The Pareto front of two objectives (t_half against forced_pitch).")
@click.argument("group", type=click.Choice(["longitudinal", "lateral", "three-axis"], case_sensitive=False),
                metavar="{longitudinal|lateral|three-axis}")
@click.option("--objectives", default="t_half,forced_pitch", show_default=True, metavar="F1,F2",
              help="Two registry objectives, both minimized (NAME@VALUE for a parametric one, e.g. "
              "t_half_elliptic@0.1,pitch_amplitude@0.1); F1 is optimized under levels of F2.")
@click.option("--start", metavar="NAME|FILE.toml",
              help="The base design [default: A; a description's own defaults with --preset FILE.toml].")
@click.option("--preset", metavar="NAME|FILE.toml", help="The spacecraft or its description (default: the group's own).")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", callback=unique_sets,
              help="Override a design key (repeatable, each key once).")
@click.option("--constraint", "constraints", multiple=True, metavar="EXPR",
              help="NAME<=VALUE or NAME>=VALUE on every point (repeatable).")
@click.option("--free", metavar="KEY,...", help="Free keys (default: the group's, as in optimize).")
@click.option("--bounds", "bounds", multiple=True, metavar="KEY=LO:HI", help="Bounds of a free key.")
@click.option("--points", type=Integer(2), default=DEFAULT_POINTS, show_default=True, metavar="N",
              help="At most this many designs (the two single-objective optima included).")
@click.option("--resolution", type=FiniteFloat(0, lo_open=True, metavar="D"), default=DEFAULT_RESOLUTION,
              show_default=True, metavar="D",
              help="Levels are added until no gap between neighbouring points is longer than D in the "
              "normalized objective space (each objective scaled to [0, 1], log scale over a decade).")
@click.option("--seed", type=Integer(0), default=0, show_default=True, metavar="N",
              help="Seed of the global searches and of every level's tasks.")
@click.option("--evals-per-point", type=Integer(10), default=DEFAULT_LEVEL_EVALS, show_default=True,
              metavar="N", help="Evaluation budget of each level (its solve usually converges well before).")
@click.option("--anchor-evals", type=Integer(10), default=None, metavar="N",
              help="Evaluation budget of each single-objective optimum [default: the global search's, 40000].")
@click.option("--out", "out", type=OutputPath(), metavar="DIR",
              help="Write DIR/front.csv, front.parquet, front.json and front.png, atomically; finished points "
              "are kept in DIR/.tasks until then (a checkpoint for --resume).")
@click.option("--resume", is_flag=True,
              help="Continue the interrupted run in --out DIR (the same arguments): finished points are not solved again.")
@scheduler_option
@click.option("--format", "fmt", type=click.Choice(["table", "json", "csv"], case_sensitive=False), default="table",
              show_default=True, help="An aligned table, JSON or CSV on stdout.")
def pareto(group, objectives, start, preset, sets, constraints, free, bounds, points, resolution, seed,
           evals_per_point, anchor_evals, out, resume, scheduler, workers, fmt):
    """The non-dominated front of two objectives by epsilon-constraint, each level solved to its optimum.

    The two ends are the single-objective optima of the global search.
    Each level (F1 minimized with F2 held at a level) is solved by the
    global search's polishes, warm started from the points on both sides,
    until its convergence test passes (a level stopped by its budget is
    flagged "budget"); the levels go to the longest gaps of the front.
    Every point is verified afresh and checked against every other; a
    dominated one is solved again from the point that dominates it, and a
    level that adds no point is listed with the reason. Every design is
    stable (stable>=1). The hypervolume is against the stated reference
    point (1.1 x the worst of each objective on the front). See
    docs/pareto.md.
    """
    names = [s.strip() for s in objectives.split(",")]
    if len(names) != 2:
        raise UsageError(f"--objectives '{objectives}' is invalid; valid: two names, e.g. t_half,forced_pitch")
    check_resume(out, resume)  # before the search
    try:
        front = _solve(group, names, start, preset, sets, constraints, free, bounds, points, resolution, seed,
                       evals_per_point, anchor_evals, out, resume, scheduler, workers)
    except KeyboardInterrupt as exc:
        if out is None:
            raise
        raise Interrupted(getattr(exc, "signum", 2), f"the finished points are kept in {out}; run the same "
                          "command with --resume to continue") from None
    import pandas as pd

    df = pd.DataFrame(front.rows())
    doc = front.document()
    if out is not None:
        d = Path(out)
        write_text_atomic(d / "front.csv", df.to_csv(index=False))
        write_bytes_atomic(d / "front.parquet", lambda tmp: df.to_parquet(tmp, index=False))
        write_json(d / "front.json", doc)
        _plot(front, group, preset, d / "front.png")
        if front.journal is not None:  # every output written: the checkpoint is no longer needed
            front.journal.clear()
    if fmt == "json":
        click.echo(dumps_json(doc))
    elif fmt == "csv":
        click.echo(df.to_csv(index=False), nl=False)
    else:
        click.echo(front_text(front))
    return 0


def _solve(group, names, start, preset, sets, constraints, free, bounds, points, resolution, seed, evals_per_point,
           anchor_evals, out, resume, scheduler, workers):
    """The front, its tasks journaled in OUT/.tasks when --out is given (options parsed, one-line errors)."""
    from ggopt.optimizers.text import parse_bounds, parse_constraint, parse_free

    bnds = {}
    for text in bounds:
        key, lo, hi = parse_bounds(text, "--bounds")
        bnds[key] = (lo, hi)
    from .progress import Ticker

    ticker, done = Ticker("pareto"), {"anchor": 0, "level": 0}

    def on_task(kind, result):  # progress on a terminal only (docs/conventions.md, "Progress")
        done[kind] = done.get(kind, 0) + 1
        ticker.update(f"{done['anchor']} of 2 anchors, {done['level']} level solves (at most {points - 2} levels)")

    try:
        return pareto_front(group, objectives=names, points=points, resolution=resolution, start=start,
                            preset=preset, sets=sets,
                            constraints=[parse_constraint(c, "--constraint") for c in constraints],
                            free=parse_free(free, "--free") if free is not None else None, bounds=bnds or None,
                            seed=seed, evals_per_point=evals_per_point, anchor_evals=anchor_evals,
                            scheduler=scheduler, workers=workers, checkpoint=out, resume=resume, on_task=on_task)
    finally:
        ticker.close()


def _unit(name: str) -> str:
    from ggopt.core.objectives import get_objective

    try:
        return get_objective(name).unit
    except GGoptError:
        return "-"


def _header(name: str) -> str:
    """An objective's column: its name once, with its unit (``t_half [orbits]``)."""
    u = _unit(name)
    return name if u in ("", "-") else f"{name} [{u}]"


def round_column(values, digits: int = 5) -> list[str]:
    """A design column at the precision of its own scale: ``digits`` significant digits of its largest value,
    the same decimals on every row, so a value 1e-15 times smaller (an optimizer's 9.502e-20 at a zero
    bound) prints as 0."""
    import math

    finite = [abs(float(v)) for v in values if v is not None and math.isfinite(float(v))]
    scale = max(finite, default=0.0)
    if scale == 0.0:
        return ["0" if v is not None and math.isfinite(float(v)) else fmt_num(v) for v in values]
    decimals = max(0, digits - 1 - math.floor(math.log10(scale)))
    out = []
    for v in values:
        if v is None or not math.isfinite(float(v)):
            out.append(fmt_num(v))
            continue
        text = f"{round(float(v), decimals):.{decimals}f}"
        out.append("0" if float(text) == 0.0 else text)
    return out


def front_text(front) -> str:
    """The table of ``ggopt pareto``: each objective once with its unit, then t_half unless it is one of them,
    the free keys at the precision of their column."""
    f1, f2 = front.objectives
    cols = [[p.kind for p in front.points], ["-" if p.epsilon is None else fmt_num(p.epsilon) for p in front.points],
            [fmt_num(p.values[0]) for p in front.points], [fmt_num(p.values[1]) for p in front.points]]
    headers = ["point", "level", _header(f1), _header(f2)]
    if "t_half" not in (f1, f2):
        cols.append([fmt_num(p.t_half) for p in front.points])
        headers.append("t_half [orbits]")
    cols.append(["yes" if p.converged else "budget" for p in front.points])
    headers.append("converged")
    for k in front.free:
        cols.append(round_column([p.design[k] for p in front.points]))
        headers.append(k)
    rows = [list(r) for r in zip(*cols)] if front.points else []
    budget = sum(not p.converged for p in front.points)
    unsolved = sum(bool(d.get("anchor")) for d in front.dropped)
    lines = [f"pareto {front.group}   {f1} against {f2}   {len(front.points)} points "
             f"({len(front.dropped) - unsolved} levels dropped, "
             + (f"{unsolved} anchor{'s' if unsolved > 1 else ''} unsolved, " if unsolved else "")
             + f"{budget} stopped on their budget), "
             f"{front.evaluations} evaluations",
             f"hypervolume {front.hypervolume:.6g} against the reference "
             f"({front.reference[0]:.6g}, {front.reference[1]:.6g})",
             table(headers, rows, right=[False] + [True] * (len(headers) - 2 - len(front.free)) + [False]
                   + [True] * len(front.free))]
    for d in front.dropped:  # no silent drop: each level that added no point, with its reason
        lines.append(f"dropped: {d['reason']}" if d.get("anchor") else
                     f"dropped: level {'-' if d['epsilon'] is None else fmt_num(d['epsilon'])}: {d['reason']}")
    return "\n".join(lines)


#: front.png: one column of a two-column page is about 3.5 in; this is 1.5 columns, at 300 dpi.
FRONT_SIZE = (5.2, 3.8)


def _plot(front, group, preset, path: Path, compare=None) -> Path:
    """The front, the single-objective optima and the paper's designs, at publication size (300 dpi);
    labels in words with units, the hypervolume in the caption below the axes (no title).
    ``compare`` = (label, F (N, 2)) adds another front (the benchmark's NSGA-II) and its hypervolume
    against the same reference to the caption."""
    import numpy as np

    from ggopt.reproduce.style import COLORS, LABELS, new_figure, save_figure

    fig = new_figure(FRONT_SIZE)
    ax = fig.add_subplot()
    f1, f2 = front.objectives
    x = [p.values[0] for p in front.points]
    y = [p.values[1] for p in front.points]
    ax.plot(x, y, "o-", color=COLORS[0], ms=3.5, lw=1.2, label="front (verified designs)", zorder=3)
    caption = (f"{group}: hypervolume {front.hypervolume:.4g} against the reference "
               f"({front.reference[0]:.3g}, {front.reference[1]:.3g})")
    if compare is not None:
        from ggopt.optimizers.pareto import hypervolume_2d

        name, other = compare[0], np.asarray(compare[1]).reshape(-1, 2)
        other = other[np.all(other < np.asarray(front.reference), axis=1)]  # the points that count
        other = other[np.argsort(other[:, 0])]
        ax.plot(other[:, 0], other[:, 1], "x", color="0.45", ms=4, label=name, zorder=2)
        caption += f"; {name} {hypervolume_2d(other, front.reference):.4g}"
    anchors = [p.values for p in front.points if p.kind == "anchor"]
    if anchors:
        ax.plot(*np.asarray(anchors).T, "*", ms=11, mfc="none", mec=COLORS[1], mew=1.3, zorder=4,
                label="single-objective optima")
    marks = ("s", "D", "^")
    for k, name in enumerate(_MARKED):
        try:
            r = resolve_design(group, preset, name, [])
            v = compute(evaluate(group, r.design, spacecraft=r.spacecraft), list(front.objectives))
        except GGoptError:  # a start that does not apply to this group is simply not marked
            continue
        a, b = float(v[f1][0]), float(v[f2][0])
        if a == a and b == b and abs(a) < float("inf") and abs(b) < float("inf"):
            ax.plot(a, b, marks[k], color=COLORS[2 + k], ms=5, zorder=5, label=f"{name} (paper)")
    if len(x) and min(x) > 0 and max(x) / min(x) > 20:
        ax.set_xscale("log")  # one end of the front can be nearly undamped: thousands of orbits
    ax.set_xlabel(LABELS[f1] if f1 in _LABELLED else _header(f1), fontsize=9)
    ax.set_ylabel(LABELS[f2] if f2 in _LABELLED else _header(f2), fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.9)
    fig.supxlabel(caption, fontsize=7, color="0.25")
    return save_figure(fig, path)


#: Objectives whose axis label is the style's words and unit (the others: name [unit]).
_LABELLED = ("t_half", "t_half_symmetric", "t_half_antisymmetric", "t_half_longitudinal", "t_half_lateral",
             "period", "forced_pitch", "decay_rate")
