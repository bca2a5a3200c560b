"""``ggopt pareto``: a thin click layer over :func:`ggopt.optimizers.pareto.pareto_front`."""

from __future__ import annotations

import io
from pathlib import Path

import click

from ggopt.configs import resolve_design
from ggopt.configs.files import ensure_dir, write_bytes_atomic, write_json, write_text_atomic
from ggopt.core import evaluate
from ggopt.core.errors import GGoptError, Interrupted
from ggopt.core.objectives import compute
from ggopt.core.params import GROUPS
from ggopt.optimizers.pareto import pareto_front

from .errors import UsageError
from .options import Integer, scheduler_option, unique_sets
from .output import dumps_json, fmt_num, table

#: The paper's named designs marked on the plot, where they apply to the group and are stable.
_MARKED = ("A", "paper-optimum", "fig5")


@click.command(short_help="The Pareto front of two objectives (t_half against forced_pitch).")
@click.argument("group", type=click.Choice(GROUPS, case_sensitive=False), metavar="{" + "|".join(GROUPS) + "}")
@click.option("--objectives", default="t_half,forced_pitch", show_default=True, metavar="F1,F2",
              help="Two registry objectives, both minimized; F1 is optimized under levels of F2.")
@click.option("--start", metavar="NAME|FILE.toml",
              help="The base design (default: the spacecraft's own start, the paper's A; else its defaults).")
@click.option("--preset", metavar="NAME", help="The spacecraft (default: the group's own).")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", callback=unique_sets,
              help="Override a design key (repeatable, each key once).")
@click.option("--constraint", "constraints", multiple=True, metavar="EXPR",
              help="NAME<=VALUE or NAME>=VALUE on every point (repeatable).")
@click.option("--free", metavar="KEY,...", help="Free keys (default: the group's, as in optimize).")
@click.option("--bounds", "bounds", multiple=True, metavar="KEY=LO:HI", help="Bounds of a free key.")
@click.option("--points", type=Integer(2), default=41, show_default=True, metavar="N",
              help="Points of the front, the two single-objective optima included.")
@click.option("--seed", type=Integer(0), default=0, show_default=True, metavar="N",
              help="Seed of the single-objective global searches.")
@click.option("--evals-per-point", type=Integer(10), default=1000, show_default=True, metavar="N",
              help="Evaluation budget of each epsilon level.")
@click.option("--anchor-evals", type=Integer(10), default=10000, show_default=True, metavar="N",
              help="Evaluation budget of each single-objective optimum.")
@click.option("--out", "out", type=click.Path(file_okay=False), metavar="DIR",
              help="Write DIR/front.csv, front.parquet, front.json and front.png, atomically; finished points "
              "are kept in DIR/.tasks until then (a checkpoint for --resume).")
@click.option("--resume", is_flag=True,
              help="Continue the interrupted run in --out DIR (the same arguments): finished points are not solved again.")
@scheduler_option
@click.option("--format", "fmt", type=click.Choice(["table", "json", "csv"], case_sensitive=False), default="table",
              show_default=True, help="An aligned table, JSON or CSV on stdout.")
def pareto(group, objectives, start, preset, sets, constraints, free, bounds, points, seed, evals_per_point,
           anchor_evals, out, resume, scheduler, workers, fmt):
    """The non-dominated front of two objectives by augmented epsilon-constraint.

    Each point is a design optimized for F1 with F2 held at a level (warm
    started from the neighbouring point), improved in F2 with F1 held,
    and then verified afresh. Every design is stable (stable>=1). The
    hypervolume is against the stated reference point (1.1 x the worst of
    each objective on the front). The anchors and levels are independent
    tasks (--scheduler runs them on Dask); see docs/pareto.md.
    """
    names = [s.strip() for s in objectives.split(",")]
    if len(names) != 2:
        raise UsageError(f"--objectives '{objectives}' is invalid; valid: two names, e.g. t_half,forced_pitch")
    if resume and out is None:
        raise UsageError("--resume needs --out DIR (the folder of the interrupted run)")
    if resume and out is not None and not (Path(out) / ".tasks" / "run.json").exists():
        raise UsageError(f"--resume: no interrupted run in '{out}' (no {Path(out) / '.tasks'}); run without --resume")
    if out is not None:
        ensure_dir(out, UsageError)
    try:
        front = _solve(group, names, start, preset, sets, constraints, free, bounds, points, seed, evals_per_point,
                       anchor_evals, out, resume, scheduler, workers)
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
        f1, f2 = front.objectives
        rows = [[p.kind, fmt_num(p.values[0]), fmt_num(p.values[1]), fmt_num(p.t_half)]
                + [fmt_num(p.design[k]) for k in front.free] for p in front.points]
        click.echo(f"pareto {group}   {f1} against {f2}   {len(front.points)} points "
                   f"({front.dropped} dropped), {front.evaluations} evaluations")
        click.echo(f"hypervolume {front.hypervolume:.6g} against the reference "
                   f"({front.reference[0]:.6g}, {front.reference[1]:.6g})")
        click.echo(table(["point", f1, f2, "t_half [orbits]", *front.free], rows,
                         right=[False] + [True] * (3 + len(front.free))))
    return 0


def _solve(group, names, start, preset, sets, constraints, free, bounds, points, seed, evals_per_point,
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
        ticker.update(f"{done['anchor']} of 2 anchors, {done['level']} of about {points} levels solved")

    try:
        return _front(group, names, start, preset, sets, constraints, free, bnds, points, seed, evals_per_point,
                      anchor_evals, out, resume, scheduler, workers, on_task)
    finally:
        ticker.close()


def _front(group, names, start, preset, sets, constraints, free, bnds, points, seed, evals_per_point,
           anchor_evals, out, resume, scheduler, workers, on_task):
    from ggopt.optimizers.text import parse_constraint, parse_free

    return pareto_front(group, objectives=names, points=points, start=start, preset=preset, sets=sets,
                        constraints=[parse_constraint(c, "--constraint") for c in constraints],
                        free=parse_free(free, "--free") if free is not None else None, bounds=bnds or None,
                        seed=seed, evals_per_point=evals_per_point, anchor_evals=anchor_evals,
                        scheduler=scheduler, workers=workers, checkpoint=out, resume=resume, on_task=on_task)


def _plot(front, group, preset, path: Path, compare=None) -> Path:
    """The front, the single-objective optima and the paper's designs, on matplotlib's Agg canvas;
    ``compare`` = (label, F (N, 2)) adds another front (the benchmark's NSGA-II), its hypervolume
    against the same reference in the title."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.6), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    f1, f2 = front.objectives
    x = [p.values[0] for p in front.points]
    y = [p.values[1] for p in front.points]
    ax.plot(x, y, "o-", color="tab:blue", label="front (verified designs)")
    title = f"hypervolume {front.hypervolume:.4g}"
    if compare is not None:
        import numpy as np

        from ggopt.optimizers.pareto import hypervolume_2d

        label, other = compare[0], np.asarray(compare[1]).reshape(-1, 2)
        other = other[np.all(other < np.asarray(front.reference), axis=1)]  # the points that count
        other = other[np.argsort(other[:, 0])]
        ax.plot(other[:, 0], other[:, 1], "x", color="tab:gray", label=label)
        title = f"hypervolume {front.hypervolume:.4g} (NSGA-II {hypervolume_2d(other, front.reference):.4g})"
    for p in front.points:
        if p.kind == "anchor":
            ax.plot(*p.values, "*", ms=14, color="tab:red")
    ax.plot([], [], "*", ms=14, color="tab:red", label="single-objective optima")
    for k, name in enumerate(_MARKED):
        try:
            r = resolve_design(group, preset, name, [])
            v = compute(evaluate(group, r.design, spacecraft=r.spacecraft), list(front.objectives))
        except GGoptError:  # a start that does not apply to this group is simply not marked
            continue
        a, b = float(v[f1][0]), float(v[f2][0])
        if a == a and b == b and abs(a) < float("inf") and abs(b) < float("inf"):
            ax.plot(a, b, "s", color=("tab:green", "tab:orange", "tab:purple")[k], label=f"{name} (paper)")
    if len(x) and min(x) > 0 and max(x) / min(x) > 100:
        ax.set_xscale("log")  # one end of the front can be nearly undamped: thousands of orbits
    ax.set_xlabel(f1 + (" [orbits]" if f1.startswith("t_half") else ""))
    ax.set_ylabel(f2 + (" [abs(theta0)/e]" if f2 == "forced_pitch" else ""))
    ax.set_title(f"{group}: {title} vs reference "
                 f"({front.reference[0]:.3g}, {front.reference[1]:.3g})", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return write_bytes_atomic(path, buf.getvalue())
