"""``ggopt optimize``: a thin click layer over :mod:`ggopt.optimizers`."""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import click

from ggopt.core import GROUPS, evaluate
from ggopt.configs import parse_set
from ggopt.core.errors import GGoptError
from ggopt.configs.files import ensure_dir, write_json

from ggopt.configs.files import versions
from ggopt.execution import discard_journal, has_journal, journal_path
from ggopt.core.errors import Interrupted

from .completion import complete_key_value, complete_keys, complete_method, complete_objective, complete_preset, complete_start
from .errors import UsageError
from .modes import mode_rows
from .options import FiniteFloat, Integer, out_option, scheduler_option, seed_option, unique_sets
from .output import csv_text, dumps_json, fmt_num, format_option, table
from .progress import Ticker
from .units import echo_conversions

if TYPE_CHECKING:
    from ggopt.optimizers import Problem

#: ``method_names()``, spelled here so that ``ggopt --help`` need not import the optimizers (and
#: scipy.optimize); tests/test_api.py checks it against the registry.
_METHODS_HELP = "steepest-descent, epigraph, minimax, global, nlopt:ALGORITHM"


@click.command(short_help="The best design within bounds and constraints.")
@click.argument("group", type=click.Choice(GROUPS, case_sensitive=False), metavar="{" + "|".join(GROUPS) + "}")
@click.option("--start", metavar="NAME|FILE.toml", shell_complete=complete_start,
              help="The start point: A (reconstructed), paper-optimum, fig5, or a TOML file. Default: the "
                   "spacecraft's own start (the paper's presets: A; a description without one: its defaults).")
@click.option("--preset", metavar="NAME", shell_complete=complete_preset, help="The spacecraft (default: the group's own). See 'ggopt presets'.")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", callback=unique_sets, shell_complete=complete_key_value,
              help="Override a design key of the start (repeatable, each key once).")
@click.option("--method", default="steepest-descent", show_default=True, metavar="NAME", shell_complete=complete_method,
              help=f"Optimizer: {_METHODS_HELP} (e.g. nlopt:LN_COBYLA). Case-insensitive.")
@click.option("--objective", default="t_half", show_default=True, metavar="NAME", shell_complete=complete_objective,
              help="A registry objective (see 'ggopt objectives'); t_half is minimized through max Re s.")
@click.option("--constraint", "constraints", multiple=True, metavar="EXPR", shell_complete=complete_objective,
              help="NAME<=VALUE or NAME>=VALUE on a registry objective, e.g. forced_pitch<=2.5 (repeatable).")
@click.option("--free", metavar="KEY,...", shell_complete=complete_keys,
              help="Free keys (default: longitudinal b_a,gamma1; lateral b_a,bp_a,gamma2,i_hat; "
                   "three-axis b_a,bp_a,gamma1,gamma2,i_hat).")
@click.option("--bounds", "bounds", multiple=True, metavar="KEY=LO:HI", shell_complete=complete_key_value,
              help="Bounds of a free key (default b_a 1:10, bp_a 0:10, gamma1 0.01:3, gamma2 0.01:3, i_hat 0:1).")
@click.option("--tie", "ties", multiple=True, metavar="KEY=KEY",
              help="Make the first key follow the second, e.g. gamma1=gamma2 (one isotropic hinge damper).")
@click.option("--tolerance", "tolerance", multiple=True, metavar="REL|KEY=ABS",
              help="Design to a manufacturing tolerance: REL puts every free key off by +-REL of its value "
                   "(0.01: +-1 %), KEY=ABS gives one key an absolute half-width (overrides REL; repeatable). "
                   "The worst case over the box (centre + corners) is optimized.")
@click.option("--max-evals", type=Integer(1), metavar="N", help="Stop after N design evaluations.")
@click.option("--max-iter", type=Integer(1), metavar="N", help="Stop after N iterations (steepest descent: steps).")
@click.option("--max-time", type=FiniteFloat(0, lo_open=True, metavar="S"), metavar="S", help="Stop after S seconds of wall time.")
@seed_option("Seed of every random number (stochastic methods); drawn, printed and recorded when not given.")
@out_option("Write DIR/history.csv (every evaluation) and DIR/result.json (with versions and seed), atomically, "
            "after the result is printed.")
@click.option("--resume", is_flag=True,
              help="With --method global and --out DIR: continue the interrupted run in DIR (its finished tasks "
                   "are loaded, not recomputed) to the result of an uninterrupted run.")
@scheduler_option
@format_option()
def optimize(group, start, preset, sets, method, objective, constraints, free, bounds, ties, tolerance,
             max_evals, max_iter, max_time, seed, out, resume, scheduler, workers, fmt):
    """Optimize a design from a start point: the least-damped mode's t_half by default.

    The optimizers work on continuous forms (max Re s for t_half, which is
    infinite past the stability boundary). Methods: steepest-descent (the
    paper's, kink-aware), epigraph (one constraint per mode, SLSQP), global
    (seeded Latin-hypercube multi-start with local polish, the recommended
    one), nlopt:ALGORITHM (any NLopt algorithm).
    Ctrl-C or SIGTERM stops with the best point so far, printed and
    written (exit 130 or 143). A budget stop is reported as not converged.
    global runs its independent tasks (one per start) in this process or
    on Dask (--scheduler), with the same result; with --out it journals
    finished tasks in DIR/.tasks, and --resume continues an interrupted run.

    Default budgets without --max-evals/--max-iter: steepest-descent 100
    iterations, epigraph 10000 evaluations, nlopt 2000 evaluations (5000
    for a global algorithm), global 40000 evaluations. An infeasible problem is a result (success
    false, the least-infeasible point), not an error.

    With --tolerance every design is judged by its worst case over the
    tolerance box (2^n corners and the centre; a fixed subset for n > 6):
    budgets count designs, each costing the box's points. The best design
    is then re-checked on a denser set (a 5^n grid), reported as
    worst_case_check: corners are a sampling, not a guarantee.
    """
    from ggopt.configs import default_start
    from ggopt.optimizers import minimize

    start = default_start(start, preset, group)  # without --start: the spacecraft's own (the paper's: A)
    problem = _problem(group, start, preset, sets, objective, constraints, free, bounds, ties, tolerance)
    echo_conversions(problem.resolved)
    if resume and out is not None and not has_journal(out):
        raise UsageError(f"--resume: no interrupted run in '{out}' (no {journal_path(out)}); run without --resume")
    if out is not None:
        ensure_dir(out, UsageError)  # before the run: a read-only folder fails now, not after it
    ticker = Ticker(f"optimize {method}")

    def progress(state) -> bool:
        ticker.update(f"{state.nfev} evaluations, {state.nit} iterations, best {problem.objective.name} "
                      f"{fmt_num(state.objective_value)}" + ("" if state.feasible else " (infeasible)"))
        return False

    tasks = _check_tasks(method, out, resume, scheduler)
    from ggopt.execution import get_executor

    try:
        with get_executor(scheduler, workers) as executor:
            result = minimize(problem, method, max_evals=max_evals, max_iter=max_iter, max_time=max_time,
                              seed=seed, callback=progress if ticker.active else None, executor=executor,
                              checkpoint=out if tasks else None, resume=resume)
    finally:
        ticker.close()
    if seed is None and result.seed is not None:
        click.echo(f"seed {result.seed} drawn (pass --seed {result.seed} to repeat this run)", err=True)
    doc = result.document()
    doc["versions"] = versions()
    history = Path(out) / "history.csv" if out is not None else None
    if history is not None:
        doc["history"] = str(history)
    # the result first, then the files: a full disk cannot lose it
    if fmt == "json":
        click.echo(dumps_json(doc))
    elif fmt == "csv":
        click.echo(_csv(problem, result), nl=False)
    else:
        click.echo(_table(problem, result))
    sys.stdout.flush()
    if out is not None:
        result.log.write(history)
        write_json(Path(out) / "result.json", doc)
        if tasks and result.status not in (3, 4):  # finished: the journal has served
            discard_journal(out)
    if result.status == 4:
        signum = result.get("signal") or 2
        raise Interrupted(signum, "the best point so far is printed" + (f" and written to {out}" if out else ""))
    return 0


def _check_tasks(method: str, out, resume: bool, scheduler) -> bool:
    """Whether the run journals its tasks (a method whose capabilities include tasks, with --out);
    --resume and --scheduler need such a method."""
    from ggopt.optimizers import get_method, method_names

    has_tasks = get_method(method).capabilities.tasks
    with_tasks = " or ".join(f"--method {m}" for m in method_names()
                             if ":" not in m and get_method(m).capabilities.tasks)  # not a prefix's pattern
    if resume and not (has_tasks and out is not None):
        raise UsageError(f"--resume continues a {with_tasks} run written with --out DIR; got --method {method}"
                         + ("" if out is not None else " without --out"))
    if scheduler is not None and not has_tasks:
        raise UsageError(f"--scheduler runs the tasks of {with_tasks}; method {method} has none")
    return has_tasks and out is not None


#: The library's parameter names (``bounds['b_a']``) as this command's flags (``--bounds b_a``).
_FLAGS = {"bounds": "--bounds", "ties": "--tie", "tolerance": "--tolerance", "free": "--free",
          "sets": "--set", "design": "--set", "constraints": "--constraint"}
_PARAM_RE = re.compile(r"\b(bounds|ties|tolerance|free|sets|design|constraints)\[('[^']*'|\d+)\]")


def _flagged(message: str) -> str:
    """A library message with its parameter names translated to the flags (an index is dropped)."""
    def sub(m):
        key = m.group(2)
        return _FLAGS[m.group(1)] + (" " + key.strip("'") if key.startswith("'") else "")
    return _PARAM_RE.sub(sub, message)


def _problem(group, start, preset, sets, objective, constraints, free, bounds, ties, tolerance) -> "Problem":
    """The typed Problem from this command's text options (errors name the flags)."""
    from ggopt.optimizers import Problem, RobustProblem
    from ggopt.optimizers.text import parse_bounds, parse_constraint, parse_free, parse_tie, parse_tolerance

    try:
        bnds = {}
        for text in bounds:
            key, lo, hi = parse_bounds(text, "--bounds")
            bnds[key] = (lo, hi)
        from ggopt.configs.spacecraft import description_table

        table = description_table(preset, group)
        pairs = [parse_set(x, table) for x in sets]
        problem = Problem(group, preset, pairs, start=start, objective=objective,
                          constraints=[parse_constraint(c, "--constraint") for c in constraints],
                          free=parse_free(free, "--free") if free is not None else None, bounds=bnds or None,
                          ties=[parse_tie(t, "--tie") for t in ties])
        return RobustProblem(problem, parse_tolerance(tolerance, "--tolerance")) if tolerance else problem
    except GGoptError as exc:
        raise type(exc)(_flagged(str(exc))) from None


def _csv(problem: "Problem", r) -> str:
    """The result as CSV: one row per design key and figure, columns field, start, best."""
    st = r.start
    rows = [[k, st["design"][k], r.design[k]] for k in r.design]
    rows.append([f"objective:{r.objective}", st["objective"], r.objective_value])
    rows.append(["t_half_orbits", st["t_half_orbits"], r.t_half])
    for expr, c in r.constraints.items():
        rows.append([f"constraint:{expr}", st["constraints"][expr]["value"], c["value"]])
    rows += [["success", "", str(bool(r.success)).lower()], ["status", "", r.status], ["message", "", r.message],
             ["evaluations", "", r.evaluations], ["seed", "", "" if r.seed is None else r.seed]]
    return csv_text(["field", "start", "best"], rows)


def _modes_rows(group, design, label, k=3, *, spacecraft):
    ev = evaluate(group, design, vectors=True, spacecraft=spacecraft)
    return mode_rows(ev.modes(0)[:k], label=label)


def _verdict(r) -> str:
    """``converged``, ``not converged`` (a budget stop or interruption: the best point so far), ``FAILED``."""
    if not r.feasible:
        return "FAILED (no feasible point)"
    if r.success:
        return "converged"
    return "not converged"


def _result_line(r) -> str:
    """``converged: <the method's message>``, the verdict said once (a method's message may start with it)."""
    verdict, message = _verdict(r), str(r.message)
    if message.lower().startswith(verdict.lower() + ":"):
        message = message[len(verdict) + 1:].lstrip()
    return f"{verdict}: {message}"


def _bound_note(problem: "Problem", key: str, value: float) -> str:
    """`` (lower bound)`` or `` (upper bound)`` when a free (or tied) key's best value is on its bound."""
    key = key if key in problem.free else problem.ties.get(key)
    if key not in problem.free:
        return ""
    j = list(problem.free).index(key)
    lo, hi = float(problem.lower[j]), float(problem.upper[j])
    tol = 1e-9 * max(1.0, abs(hi - lo))
    if abs(value - lo) <= tol:
        return " (lower bound)"
    if abs(value - hi) <= tol:
        return " (upper bound)"
    return ""


def _constraint_label(problem: "Problem", expr: str, c: dict) -> str:
    """A constraint row's name: the user's expression, or for an implicit one what its number is."""
    implicit = {imp.label: imp for imp in problem.implicit}
    if expr in implicit:
        return f"{expr}: max Re s <= {c['limit']:g}"
    return expr


def _table(problem: "Problem", r) -> str:
    st = r.start
    lines = [f"optimize {r.group}   method {r.method}   objective {r.objective}   preset {problem.resolved.preset}"
             + (f"   start {st['name']}" if st["name"] else "")]
    lines.append(f"result   {_result_line(r)}")
    lines.append(f"         {r.evaluations} evaluations, {r.iterations} iterations, {r.elapsed:.2f} s"
                 + (f", seed {r.seed}" if r.seed is not None else ""))
    if r.get("untrusted"):
        lines.append(f"         {r.untrusted} evaluations untrusted (no value within the numerics' budget, "
                     "docs/simulate.md \"Budget\"): counted infeasible, not a verdict")
    if r.history:
        lines.append(f"history  {r.history}")
    wc = r.get("worst_case")
    if wc:
        tol = wc["tolerance"]
        parts = ([f"+-{100 * tol['relative']:g} % of every free key"] if tol["relative"] else []) + [
            f"{k} +-{v:g}" for k, v in tol["absolute"].items()]
        if wc["points"] == 1:
            lines.append("tolerance zero half-widths: the worst case is the nominal design")
        else:
            lines.append(f"tolerance {', '.join(parts)}: worst case over {wc['points']} points per design "
                         f"({wc['sampling']})")
        chk = wc["worst_case_check"]
        lines.append(f"         check of the best: {chk['sampling']}: worst t_half {fmt_num(chk['t_half_orbits'])}"
                     + (", worse than at the box points" if chk["exceeds_box_points"] else
                        ", not worse than at the box points"))
    lines.append("")
    rows = []
    for k in r.design:
        mark = "*" if k in problem.free else ("=" + problem.ties[k] if k in problem.ties else "")
        rows.append([k + (" " + mark if mark else ""), repr(st["design"][k]),
                     repr(r.design[k]) + _bound_note(problem, k, r.design[k])])
    if r.objective != "t_half":
        rows.append([f"{r.objective} (objective)", fmt_num(st["objective"]), fmt_num(r.objective_value)])
    rows.append(["t_half [orbits]", fmt_num(st["t_half_orbits"]), fmt_num(r.t_half)])
    wc = r.get("worst_case")
    if wc:
        sw = st["worst_case"]
        if r.objective != "t_half":
            rows.append([f"{r.objective} worst case", fmt_num(sw["objective"]), fmt_num(wc["objective"])])
        rows.append(["t_half worst case [orbits]", fmt_num(sw["t_half_orbits"]), fmt_num(wc["t_half_orbits"])])
    for expr, c in r.constraints.items():
        sc = st["constraints"][expr]
        rows.append([_constraint_label(problem, expr, c) + (" (worst case)" if wc else ""),
                     f"{fmt_num(sc['value'])} {'ok' if sc['satisfied'] else 'VIOLATED'}",
                     f"{fmt_num(c['value'])} {'ok' if c['satisfied'] else 'VIOLATED'}"])
    lines.append(table(["key (* free)", "start", "best"], rows, right=[False, True, True]))
    lines.append("")
    lines.append("least-damped modes")
    h1, rows1, n1 = _modes_rows(r.group, st["design"], "start", spacecraft=problem.spacecraft)
    h2, rows2, n2 = _modes_rows(r.group, r.design, "best", spacecraft=problem.spacecraft)
    headers = h1 if len(h1) >= len(h2) else h2
    if len(h1) != len(h2):  # one of them has a growing mode: its t_double column
        pad = headers.index("t_double [orbits]")
        rows1 = [row if len(row) == len(headers) else row[:pad] + ["-"] + row[pad:] for row in rows1]
        rows2 = [row if len(row) == len(headers) else row[:pad] + ["-"] + row[pad:] for row in rows2]
    lines.append(table(headers, rows1 + rows2, right=[False, False, False] + [True] * (len(headers) - 3)))
    lines += sorted(set(n1 + n2))
    return "\n".join(lines)
