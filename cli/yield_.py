"""``ggopt yield``: a thin click layer over :func:`ggopt.optimizers.yield_.design_yield` and, with
``--optimize`` or ``--minimize-quantile``, :func:`ggopt.optimizers.yield_opt.optimize_yield`."""

from __future__ import annotations

import click

from ggopt.configs import parse_finite
from ggopt.core import GROUPS
from ggopt.optimizers.text import parse_constraint

from .errors import UsageError
from .options import Integer, out_option, scheduler_option, unique_sets
from .output import design_line, dumps_json, fmt_num, table
from .tasks import check_resume


def _spreads(values) -> tuple[dict, dict]:
    """``KEY=P%`` (relative) or ``KEY=ABS`` (absolute) -> (relative, absolute) mappings."""
    rel, ab = {}, {}
    for text in values:
        key, sep, val = text.partition("=")
        key, val = key.strip(), val.strip()
        if not sep or not key or not val:
            raise UsageError(f"--spread '{text}' is malformed; valid: KEY=P% (relative) or KEY=ABS, e.g. b_a=1%")
        if key in rel or key in ab:
            raise UsageError(f"--spread {key} is given twice; valid: each key once")
        if val.endswith("%"):
            x = parse_finite(val[:-1], f"--spread '{text}':", UsageError)
            if x < 0:
                raise UsageError(f"--spread '{text}': {x:g} % is invalid; valid: >= 0 %")
            rel[key] = x / 100.0
        else:
            x = parse_finite(val, f"--spread '{text}':", UsageError)
            if x < 0:
                raise UsageError(f"--spread '{text}': {x:g} is invalid; valid: >= 0")
            ab[key] = x
    return rel, ab


def _quantile(text):
    """``NAME:Q`` -> (name, q); ``@`` already gives an objective its parameter (pitch_amplitude@0.05)."""
    if text is None:
        return None
    name, sep, q = text.rpartition(":")
    if not sep or not name.strip() or not q.strip():
        raise UsageError(f"--minimize-quantile '{text}' is malformed; valid: NAME:Q with 0 < Q <= 1, e.g. t_half:0.9")
    x = parse_finite(q.strip(), f"--minimize-quantile '{text}':", UsageError)
    if not 0 < x <= 1:
        raise UsageError(f"--minimize-quantile '{text}': Q = {x:g} is invalid; valid: 0 < Q <= 1")
    return name.strip(), x


@click.command("yield", short_help="The fraction of built spacecraft that meet a requirement.")
@click.argument("group", type=click.Choice(GROUPS, case_sensitive=False), metavar="{" + "|".join(GROUPS) + "}")
@click.option("--start", metavar="NAME|FILE.toml",
              help="The nominal design (default: the spacecraft's own start, the paper's A; else its defaults).")
@click.option("--preset", metavar="NAME", help="The spacecraft (default: the group's own).")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", callback=unique_sets,
              help="Override a design key of the nominal design (repeatable).")
@click.option("--spread", "spreads", multiple=True, metavar="KEY=P%|KEY=ABS",
              help="A key's manufacturing spread: relative (1%) or absolute (0.02); the standard deviation "
                   "(normal) or the half-width (uniform). Repeatable.")
@click.option("--require", "requires", multiple=True, metavar="EXPR",
              help="NAME<=VALUE or NAME>=VALUE on a registry objective, e.g. t_half<=0.3 (repeatable: all must hold). "
                   "Required, except with --minimize-quantile.")
@click.option("--samples", type=Integer(1), default=4096, show_default=True, metavar="N",
              help="Quasi-Monte Carlo samples (scrambled Sobol; a power of 2 is best); with --optimize, "
                   "the common samples of every candidate.")
@click.option("--seed", type=Integer(0), default=0, show_default=True, metavar="N",
              help="Seed of the scrambling.")
@click.option("--distribution", type=click.Choice(["normal", "uniform"], case_sensitive=False), default="normal",
              show_default=True, help="How each key is distributed about its nominal value.")
@click.option("--optimize", is_flag=True,
              help="Maximize the yield over the --free keys (Nelder-Mead on a smoothed yield, common samples), "
                   "then re-check the optimum on fresh samples.")
@click.option("--minimize-quantile", "quantile", metavar="NAME:Q",
              help="Instead, minimize the Q-quantile of an objective over the spread, e.g. t_half:0.9 "
                   "(implies --optimize).")
@click.option("--free", metavar="KEY,...",
              help="With --optimize: the free keys (default: as ggopt optimize).")
@click.option("--bounds", "bounds", multiple=True, metavar="KEY=LO:HI",
              help="With --optimize: bounds of a free key (default: as ggopt optimize; repeatable).")
@click.option("--max-evals", type=Integer(1), metavar="N",
              help="With --optimize: at most about N candidate designs (default 200 per free key).")
@click.option("--check-seed", type=Integer(0), metavar="N",
              help="With --optimize: the seed of the fresh samples of the re-check (default: --seed + 1).")
@out_option("Write DIR/yield.json after the result is printed; with --optimize, keep each candidate evaluated in "
            "DIR/.tasks (for --resume after Ctrl-C).")
@click.option("--resume", is_flag=True, help="With --optimize and --out DIR: continue the interrupted search in DIR "
              "(its candidates are loaded, not evaluated again) to the uninterrupted run's result.")
@scheduler_option
@click.option("--format", "fmt", type=click.Choice(["table", "json"], case_sensitive=False), default="table",
              show_default=True, help="An aligned table or JSON.")
def yield_(group, start, preset, sets, spreads, requires, samples, seed, distribution, optimize, quantile, free,
           bounds, max_evals, check_seed, out, resume, scheduler, workers, fmt):
    """The yield of a design under manufacturing spreads: the fraction of
    quasi-Monte Carlo samples (scrambled Sobol, batched) that meet every
    --require, with Wilson's 95 % interval. A sample outside a key's
    physical range counts as failing.

    With --optimize, the design that maximizes the yield over the --free
    keys; with --minimize-quantile NAME:Q, the one that minimizes the
    Q-quantile of NAME. Every candidate is evaluated on the same samples.

    With --optimize, a terminal shows the candidates evaluated, the best so
    far and the elapsed time (stderr); Ctrl-C or SIGTERM prints the best
    candidate so far (on the common samples, not re-checked) and, with --out
    DIR, keeps every candidate in DIR/.tasks: --resume replays the
    deterministic search from them to the uninterrupted run's result."""
    rel, ab = _spreads(spreads)
    reqs = [parse_constraint(t, "--require") for t in requires]
    q = _quantile(quantile)
    if not reqs and q is None:
        raise UsageError("--require is missing; valid: at least one NAME<=VALUE or NAME>=VALUE (optional only "
                         "with --minimize-quantile)")
    if not (optimize or q):
        for flag, v in (("--free", free), ("--bounds", bounds), ("--max-evals", max_evals),
                        ("--check-seed", check_seed), ("--resume", resume)):
            if v:
                raise UsageError(f"{flag} is given without --optimize; valid: add --optimize or drop {flag}")
        return _estimate(group, start, preset, sets, rel, ab, reqs, samples, seed, distribution, scheduler,
                         workers, fmt, out)
    check_resume(out, resume)
    from ggopt.optimizers.text import parse_bounds, parse_free
    from ggopt.optimizers.yield_opt import optimize_yield

    bnd = {}
    for t in bounds:
        k, lo, hi = parse_bounds(t, "--bounds")
        bnd[k] = (lo, hi)
    from .progress import Ticker

    best = [0, None]  # candidates evaluated, the best record so far
    what = "the yield" if q is None else f"the {q[0]} quantile"

    def progress(k, rec):
        best[:] = [k, rec]
        tick.update(f"optimizing {what}: {k} candidate{'s' if k != 1 else ''} on {samples} common samples, best "
                    f"{_best_text(rec)}")

    with Ticker("yield").heartbeat() as tick:  # on a terminal: the candidates, the best so far, the elapsed time
        tick.update(f"optimizing {what} on {samples} common samples, then the re-check on fresh samples", force=True)
        try:
            r = optimize_yield(group, reqs, quantile=q, start=start, preset=preset, sets=sets, relative=rel,
                               absolute=ab, free=parse_free(free, "--free") if free else None, bounds=bnd or None,
                               samples=samples, seed=seed, check_seed=check_seed, distribution=distribution,
                               max_evals=max_evals, scheduler=scheduler, workers=workers, callback=progress,
                               checkpoint=out, resume=resume)
        except KeyboardInterrupt as exc:
            tick.close()
            _interrupted(exc, best, out, fmt)
    doc = r.document()
    if fmt == "json":
        click.echo(dumps_json(doc))
    else:
        _print_optimum(r)
    _write(out, doc)
    return 0


def _best_text(rec) -> str:
    """``yield 93.75 %`` or ``t_half 0.31`` of a candidate's record on the common samples."""
    if rec is None:
        return "-"
    return f"yield {100 * rec['yield']:.2f} %" if rec["quantile"] is None else f"quantile {fmt_num(rec['quantile'])}"


def _interrupted(exc, best, out, fmt):
    """What an interrupted --optimize has: the best candidate so far on the common samples (not re-checked)."""
    from ggopt.core.errors import Interrupted

    k, rec = best
    if rec is not None:
        if fmt == "json":
            click.echo(dumps_json({"interrupted": True, "evaluations": k, "best_so_far": rec}))
        else:
            click.echo(f"yield --optimize interrupted after {k} candidates: the best so far, on the common samples "
                       f"(not re-checked): {_best_text(rec)}")
            click.echo("design  " + design_line(rec["design"]))
    kept = (f"; they are kept in {out}: run the same command with --resume" if out is not None
            else " (with --out DIR they are kept for --resume)")
    raise Interrupted(getattr(exc, "signum", 2), f"{k} candidates evaluated{kept}") from None


def _write(out, doc) -> None:
    """DIR/yield.json (atomically), after the result is printed; the journal of a finished search removed."""
    if out is None:
        return
    import sys
    from pathlib import Path

    from ggopt.configs.files import write_json
    from ggopt.execution import discard_journal

    sys.stdout.flush()
    write_json(Path(out) / "yield.json", doc)
    discard_journal(out)


def _estimate(group, start, preset, sets, rel, ab, reqs, samples, seed, distribution, scheduler, workers, fmt,
              out=None):
    """The yield of one design (no --optimize): one batched evaluation of the samples (seconds), nothing to
    resume."""
    from ggopt.optimizers.yield_ import design_yield  # scipy.stats loads only for this command

    check_resume(out, False)
    r = design_yield(group, reqs, start=start, preset=preset, sets=sets, relative=rel, absolute=ab,
                     samples=samples, seed=seed, distribution=distribution, scheduler=scheduler, workers=workers)
    if fmt == "json":
        click.echo(dumps_json(r.document()))
    else:
        click.echo(f"yield {group}   {r.samples} samples ({distribution}, Sobol, seed {seed})")
        _print_result(r)
    _write(out, r.document())
    return 0


def _print_result(r, quantile=None):
    """The yield line, the spreads, the requirements and the objectives' quantiles of one YieldResult."""
    lo, hi = r.interval
    if r.per_requirement:
        click.echo(f"yield {100 * r.yield_:.2f} %   95 % interval {100 * lo:.2f} - {100 * hi:.2f} % (Wilson)   "
                   f"{r.passed} of {r.samples} meet every requirement")
    rows = [[k, fmt_num(r.nominal[k]), fmt_num(v)] for k, v in r.spreads.items()]
    if rows:
        click.echo(table(["key", "nominal", "spread"], rows, right=[False, True, True]))
    if r.per_requirement:
        click.echo(table(["requirement", "met by"], [[k, f"{100 * v:.2f} %"] for k, v in r.per_requirement.items()],
                         right=[False, True]))
    click.echo(table(["objective", "5 %", "median", "95 %"],
                     [[k, fmt_num(q["5%"]), fmt_num(q["50%"]), fmt_num(q["95%"])] for k, q in r.quantiles.items()],
                     right=[False, True, True, True]))


def _print_optimum(r):
    """The optimize mode's table: method, start and optimum on the common samples, the re-check."""
    click.echo(f"yield {r.group}   optimize {r.target} over {', '.join(r.free)}   {r.samples} common samples "
               f"({r.distribution}, Sobol, seed {r.seed}), {r.evaluations} candidates")
    click.echo(f"method: {r.method} ({r.message})")
    rows = [[k, fmt_num(r.start[k]), fmt_num(r.optimum[k]), f"{lo:g}:{hi:g}"] for k, (lo, hi) in r.bounds.items()]
    click.echo(table(["key", "start", "optimum", "bounds"], rows, right=[False, True, True, True]))
    head, cols = ["on the common samples"], []
    if r.start_value["yield"] is not None:
        head.append("yield")
        cols.append(lambda v: f"{100 * v['yield']:.2f} %")
    if r.start_value["quantile"] is not None:
        head.append(r.target)
        cols.append(lambda v: fmt_num(v["quantile"]))
    click.echo(table(head, [[name] + [c(v) for c in cols] for name, v in
                            (("start", r.start_value), ("optimum", r.optimum_value))],
                     right=[False] + [True] * len(cols)))
    c = r.check
    click.echo(f"re-check of the optimum on {c.samples} fresh samples (seed {c.seed})"
               + ("" if r.check_quantile is None else f": {r.target} {fmt_num(r.check_quantile)}"))
    _print_result(c)
