"""The Pareto front of two registry objectives, by the epsilon-constraint method, each level solved to its optimum.

The paper's design question is a trade-off it never drew: fast damping (small
t_half, docs/model.md section 1) against small forced pitch (abs(theta0)/e,
docs/model.md section 3), with the whole design stable. :func:`pareto_front`
computes the front of any two minimized registry objectives (``F1`` against
``F2``) of any group and spacecraft description as follows (docs/pareto.md):

1. **Anchors**: the minimum of each objective alone by the global search
   (``anchor_method``, default ``global`` at its own default budget: the
   values ``ggopt optimize --method global`` gives), each with the user's
   constraints and ``stable>=1`` (every mode damped), then made
   lexicographic: F1's optimum improved in F2 with F1 held within 1e-6
   (COBYLA), F2's optimum improved in F1 with F2 held within 1e-3 (a level
   solve, step 2).
2. **Levels**: ``min F1 s.t. F2 <= eps`` (plus the user's constraints and
   ``stable>=1``), solved by the pieces of the global search
   (:mod:`~ggopt.optimizers.global_tasks`), warm-started from the front's
   points on *both* sides of the level: from each of the two neighbours a
   ``restart`` task (the epigraph form, the coalescence polish
   :mod:`~ggopt.optimizers.coalesce` exact where the least-damped roots
   coalesce, the minimax polish :mod:`~ggopt.optimizers.minimax`, and valley
   walks of coalesced roots), then the ``final`` task on the better end
   (rounds of coalescence polish and minimax restarts until a whole round
   improves it by no more than 1e-9: the global search's own convergence
   test). A level whose final task stops on its budget is flagged
   (``converged`` False on the point and in ``levels``), never silently.
   Each level's design is then improved in F2 with F1 held within 1e-6
   (the augmentation), so a point whose level is slack moves onto the front.
3. **Placement where the front bends**: the levels go, in rounds of at most
   ``batch``, to the largest gaps between neighbouring points in the
   normalized objective space (each objective scaled to [0, 1] over the
   front so far, on a log scale when it spans more than a decade: t_half
   from 1 to 1500 orbits on three-axis), ``m`` levels splitting a gap's F2
   into ``m + 1`` even steps, until every gap is at most ``resolution``
   long or ``points`` (a maximum) designs are solved.
4. **Verification**: every point is evaluated afresh (the core and the
   objective registry, no optimizer state) and checked against every other
   and the anchors. A level whose solution another point dominates (that
   point meets the level, so the level's optimum is at least as good) is
   solved again from the dominating point, at most twice; a level whose point
   lies on the worse side of the chord between its final neighbours (normalized
   space), or whose solve stopped on its budget, is solved once more from both,
   the better solve kept, the looser
   neighbour followed to the level by continuation through the middle level
   (an early level starts from the far anchors; a restart from a neighbour far
   outside the level can land on another branch of local optima). A level that
   adds no point is listed in ``dropped`` with its reason: no feasible
   design, or the same design as another point (the level is slack there: the
   front jumps; a level still dominated after its re-solves takes the
   dominating point, which meets it). The hypervolume of the
   front is computed exactly (2-D) against a stated reference point.

Every anchor and level is a task, a top-level pure function
(:func:`solve_anchor`, :func:`solve_level`) of the problem's data, the
level, the warm starts and the seed, run through
:mod:`ggopt.execution` (in this process or on Dask). Which levels
a round holds depends only on earlier rounds' results, never on the number
of workers or on the order in which tasks finish, so a run gives the same
front wherever its tasks ran, and a journal of finished tasks
(``checkpoint``) lets an interrupted run resume to the same front.

A maximized objective (``sense == "max"``, e.g. ``ceiling_km@BUDGET``)
enters as its negation (its cost): its levels are lower bounds
(``ceiling_km >= level``), and the points, levels and reference point are
reported in its own unit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ggopt.configs import older_names
from ggopt.core import evaluate
from ggopt.core.analysis import fastmodal
from ggopt.core.objectives import compute, get_objective

from .base import minimize, row_merit as _merit
from ggopt.execution import TaskJournal, get_executor, task_key
from .global_ import GlobalStrategy
from .global_tasks import LocalTask, TaskStopped, run_task
from .problem import Constraint, OptimizeError, Problem

__all__ = ["ParetoPoint", "ParetoFront", "pareto_front", "hypervolume_2d", "nondominated", "best_at", "solve_anchor",
           "solve_level", "normalized", "DEFAULT_POINTS", "DEFAULT_RESOLUTION", "DEFAULT_LEVEL_EVALS"]

#: Defaults of :func:`pareto_front`: at most this many designs, gaps refined to this normalized length,
#: and each level's budget (its tasks usually end on their own test well before it).
DEFAULT_POINTS, DEFAULT_RESOLUTION, DEFAULT_LEVEL_EVALS = 21, 0.1, 12000


@dataclass(frozen=True)
class ParetoPoint:
    """One verified design of the front.

    Attributes
    ----------
    design : dict
        Every design key (normalized units, docs/model.md section 4).
    values : tuple of float
        The two objectives, re-evaluated afresh (registry units: t_half in orbits,
        forced_pitch in abs(theta0)/e).
    t_half : float
        Orbits to half amplitude of the least-damped mode.
    epsilon : float or None
        The level of the second objective this point was solved for (None for an anchor).
    kind : str
        ``"anchor"`` or ``"epsilon"``.
    converged : bool
        The solve ended on its method's own convergence test (False: it stopped on its budget).
    """

    design: dict
    values: tuple
    t_half: float
    epsilon: float | None
    kind: str
    converged: bool = True


@dataclass
class ParetoFront:
    """The non-dominated front, ordered by the first objective.

    Attributes
    ----------
    group : str
    objectives : tuple of str
    points : list of ParetoPoint
    reference : tuple of float
        The hypervolume's reference point (both objectives, registry units).
    hypervolume : float
        The area dominated by the front and bounded by ``reference``.
    evaluations : int
        Design evaluations of every optimization run.
    dropped : list of dict
        Anchors and levels that added no point: ``epsilon`` (None for an anchor), ``anchor`` (the
        objective of an unsolved anchor: no feasible design, an objective not finite, or a design
        another point dominates; else None), ``reason`` (text), ``values`` (None when no feasible
        design was found).
    free : tuple of str
        The free keys.
    levels : list of dict
        Per level solve, in order: ``epsilon``, ``feasible``, ``converged``, ``evaluations``,
        ``round`` (the round of tasks it ran in) and ``resolve`` (0; 1 and 2 for the solves
        again from a dominating point; ``"neighbours"`` for the solve again from its final neighbours).
    journal : TaskJournal or None
        The journal of the run's finished tasks (with ``checkpoint``); clear it once the
        outputs are written. Not part of :meth:`document`.
    """

    group: str
    objectives: tuple
    points: list
    reference: tuple
    hypervolume: float
    evaluations: int
    dropped: list = field(default_factory=list)
    free: tuple = field(default_factory=tuple)
    levels: list = field(default_factory=list)
    journal: object = field(default=None, repr=False, compare=False)

    @property
    def converged(self) -> bool:
        """Every point ended on its method's convergence test, and both anchors were solved."""
        return all(p.converged for p in self.points) and not any(d.get("anchor") for d in self.dropped)

    def rows(self) -> list[dict]:
        """One flat dict per point: the objectives, t_half, kind, epsilon, converged and every design key."""
        out = []
        for p in self.points:
            row = {self.objectives[0]: p.values[0], self.objectives[1]: p.values[1], "t_half_orbits": p.t_half,
                   "kind": p.kind, "epsilon": p.epsilon, "converged": p.converged}
            row.update(p.design)
            out.append(row)
        return out

    def document(self) -> dict:
        """A JSON-ready summary (plain Python types)."""
        return {"group": self.group, "objectives": list(self.objectives), "free": list(self.free),
                "reference": list(self.reference), "hypervolume": self.hypervolume,
                "evaluations": self.evaluations, "converged": self.converged, "dropped": self.dropped,
                "levels": self.levels, "points": self.rows()}


def nondominated(F: np.ndarray) -> np.ndarray:
    """Mask of the rows of ``F`` (N, 2), both minimized, that no other row dominates.

    Of identical rows only the first is kept.
    """
    F = np.asarray(F, dtype=float)
    keep = np.ones(len(F), dtype=bool)
    for i in range(len(F)):
        others = np.delete(np.arange(len(F)), i)
        dom = np.all(F[others] <= F[i], axis=1) & np.any(F[others] < F[i], axis=1)
        same = np.all(F[others] == F[i], axis=1) & (others < i)
        if np.any(dom) or np.any(same):
            keep[i] = False
    return keep


def hypervolume_2d(F: np.ndarray, reference: Sequence[float]) -> float:
    """The area dominated by points ``F`` (N, 2), both minimized, up to ``reference``.

    Points not strictly better than the reference in both objectives add nothing.

    Parameters
    ----------
    F : ndarray, shape (N, 2)
    reference : (float, float)

    Returns
    -------
    float
        In the product of the two objectives' units.
    """
    F = np.asarray(F, dtype=float).reshape(-1, 2)
    r1, r2 = float(reference[0]), float(reference[1])
    F = F[(F[:, 0] < r1) & (F[:, 1] < r2)]
    if len(F) == 0:
        return 0.0
    F = F[nondominated(F)]
    F = F[np.argsort(F[:, 0])]
    hv, prev2 = 0.0, r2
    for f1, f2 in F:  # f1 ascending, so f2 descending on a front
        hv += (r1 - f1) * (prev2 - f2)
        prev2 = f2
    return float(hv)


def normalized(F: np.ndarray) -> np.ndarray:
    """``F`` (N, 2) with each column scaled to [0, 1] over its rows: on a log scale when the column is
    positive and spans more than a decade (t_half from 1 to 1500 orbits), linearly otherwise."""
    F = np.asarray(F, dtype=float).reshape(-1, 2).copy()
    for j in range(2):
        c = F[:, j]
        if len(c) and np.all(c > 0) and c.max() > 10 * c.min():
            c = np.log10(c)
        span = c.max() - c.min() if len(c) else 0.0
        F[:, j] = (c - c.min()) / span if span > 0 else 0.0
    return F


#: Every mode damped (the registry's ``stable`` objective, docs/model.md section 1).
STABLE = Constraint("stable", ">=", 1.0)

#: Relative slack of the lexicographic steps: F1 held within 1e-6 (the augmentation, F1's anchor),
#: F2 within 1e-3 at F2's anchor.
HOLD_F1, HOLD_F2 = 1e-6, 1e-3

#: Two values are the same point to this relative tolerance (a slack level returns its neighbour).
SAME = 1e-7

#: Solves again of a level whose solution is dominated, each from the dominating point.
RESOLVES = 2


def _values(spec: dict, design: dict) -> tuple[float, float, float]:
    """The costs of F1 and F2 (each objective's value, negated for a maximized one: both minimized) and
    t_half of one design, evaluated afresh by the core and the registry."""
    names, signs = spec["names"], spec["signs"]
    ev = evaluate(spec["group"], design, spacecraft=_spacecraft(spec))
    v = compute(ev, list(names) + ["t_half"])
    return signs[0] * float(v[names[0]][0]), signs[1] * float(v[names[1]][0]), float(v["t_half"][0])


def _bound(spec: dict, j: int, cost: float) -> Constraint:
    """Objective ``j``'s cost at most ``cost``: ``F <= cost`` (minimized) or ``F >= -cost`` (maximized)."""
    name = spec["names"][j]
    return Constraint(name, "<=", float(cost)) if spec["signs"][j] > 0 else Constraint(name, ">=", -float(cost))


def _held(cost: float, rel: float) -> float:
    """A cost relaxed by ``rel`` of its size (the lexicographic steps' slack)."""
    return float(cost) + rel * abs(float(cost))


_SPACECRAFT: dict = {}


def _spacecraft(spec: dict):
    """The spec's spacecraft description, loaded once per process."""
    key = (spec["group"], spec["preset"], spec["start"])
    if key not in _SPACECRAFT:
        _SPACECRAFT[key] = _problem(spec, spec["names"][0], []).spacecraft
    return _SPACECRAFT[key]


def _as_constraint(c) -> tuple:
    """A constraint (text ``NAME<=VALUE``, a Constraint or a (name, op, limit) triple) as a plain triple."""
    if isinstance(c, str):
        from .text import parse_constraint

        c = parse_constraint(c, "constraint")
    if isinstance(c, Constraint):
        return (c.name, c.op, float(c.limit))
    return tuple(c)


def _as_bounds(bounds):
    """Bounds (a mapping, (key, (lo, hi)) pairs, or text ``KEY=LO:HI``) as sorted (key, (lo, hi)) pairs."""
    if bounds is None:
        return None
    if isinstance(bounds, dict):
        bounds = list(bounds.items())
    out = []
    for b in bounds:
        if isinstance(b, str):
            from .text import parse_bounds

            key, lo, hi = parse_bounds(b, "bounds")
            b = (key, (lo, hi))
        out.append(b)
    return out


def _spec(group, names, start, preset, sets, constraints, free, bounds) -> dict:
    """The problem's data as plain values (picklable, JSON-able, the same on every worker), checked once.
    ``start`` None: the spacecraft's own start (the paper's presets: A), else its defaults."""
    from ggopt.configs import default_start

    start = default_start(start, preset, group)  # the spacecraft's own start (the paper's presets: A)
    spec = {"group": group, "names": list(names), "start": start, "preset": preset,
            "sets": [(str(k), float(v)) for k, v in (sets.items() if isinstance(sets, dict) else sets)],
            "constraints": [_as_constraint(c) for c in constraints],
            "free": None if free is None else list(free), "bounds": _as_bounds(bounds)}
    objs = [get_objective(nm, group) for nm in names]
    spec["signs"] = [1.0 if o.sense == "min" else -1.0 for o in objs]
    # every error of names, limits, keys and bounds here, as one line, without evaluating the start
    p = _problem(spec, names[0], [_bound(spec, 1, spec["signs"][1])], check=False)
    if not any(o.expensive for o in objs + [get_objective(c.name, group) for c in p.constraints]):
        p._check_applies()  # every objective applies (one cheap evaluation of the start)
    else:  # an expensive one (seconds per design) is checked by the anchor search that evaluates it first
        p._check_damped()
    spec["constraints"] = [(c.name, c.op, float(c.limit)) for c in p.constraints[:-1]]
    spec["free_keys"] = list(p.free)
    return spec


def _problem(spec: dict, objective: str, extra, design=None, check: bool = False) -> Problem:
    """The problem of ``objective`` under the user's constraints plus ``extra``, started at ``design``.

    ``check``: evaluate the start to check that every objective applies (Problem's ``check``); the
    anchors' problems do (each objective and the user's constraints, before its search), the levels'
    and the lexicographic steps' do not (their objectives are the anchors', checked)."""
    sets = list(spec["sets"])
    if design is not None:
        sets += [(k, float(design[k])) for k in spec.get("free_keys", ())]
    cons = [Constraint(*c) for c in spec["constraints"]] + list(extra)
    return Problem(spec["group"], spec["preset"], sets, start=spec["start"], objective=objective,
                   constraints=cons, free=spec["free"], bounds=spec["bounds"], check=check)


def _solve(problem: Problem, method: str, seed: int, budget):
    """One run of ``method``; an interrupted run raises KeyboardInterrupt (a partial result is never kept)."""
    r = minimize(problem, method, seed=seed, max_evals=None if budget is None else int(budget))
    if r.status == 4:
        raise KeyboardInterrupt
    return r


def _task(task: LocalTask):
    """One task of the global search; an interrupted one raises KeyboardInterrupt (never journaled)."""
    try:
        return run_task(task)
    except TaskStopped:
        raise KeyboardInterrupt from None


#: (evaluations, best point, status) of the tasks of level solves run in this process, by what decides them (see
#: :func:`_memo_task`); at most MEMO entries (the oldest dropped first).
_MEMO: dict = {}
MEMO = 256


def _problem_key(spec: dict, objective: str, extra, design) -> tuple:
    """What decides :func:`_problem`'s problem: the spec, the objective, the extra constraints (their
    limits' bits) and the start's free keys."""
    return (repr(spec), objective, tuple((c.name, c.op, float(c.limit).hex()) for c in extra),
            tuple((k, float(design[k]).hex()) for k in spec.get("free_keys", ())))


def _memo_task(key: tuple, task: LocalTask) -> tuple:
    """(evaluations, best point, status) of ``task`` on the problem that ``key`` (:func:`_problem_key`) decides.

    A task depends on its problem, start, budget, seed, kind, index and options alone (:func:`run_task`;
    and on whether the small-batch path is on, :data:`ggopt.core.analysis.fastmodal.ENABLED`),
    and a level solved again from a final neighbour that has not changed since the level's first solve
    (from the same point, at the same share of the budget) runs the first solve's restart task again: its
    result is taken instead, the same bits. An interrupted task raises and is not kept. The memo is per
    process, as the spacecraft descriptions are (:func:`_spacecraft`), and emptied when a front starts
    (:func:`pareto_front`): a description file edited between two fronts is not answered from the first."""
    k = (key, np.asarray(task.u0, dtype=float).tobytes(), task.budget, task.seed, task.kind, task.index,
         repr(sorted(task.options.items())), fastmodal.ENABLED)  # (the general path rounds otherwise)
    hit = _MEMO.get(k)
    if hit is None:
        r = _task(task)
        hit = (int(r.nfev), r.best, r.status)
        if len(_MEMO) >= MEMO:
            del _MEMO[next(iter(_MEMO))]
        _MEMO[k] = hit
    return hit


def _polish_at(problem: Problem, starts: list, seed: int, budget: int, key: tuple) -> tuple[dict | None, bool, int]:
    """``problem`` solved from each of ``starts`` (designs) by a restart task of the global search, then
    the final task (its convergence test) on the best end (``key``: what decides the problem, for
    :func:`_memo_task`). Returns (design or None when no feasible design was found, converged,
    evaluations)."""
    options = dict(GlobalStrategy.defaults)
    xs, seen = [], []
    for d in starts:
        u = problem.to_unit(np.array([float(d[k]) for k in problem.free]))
        if not any(np.array_equal(u, v) for v in seen):
            seen.append(u)
    share = max(50, int(budget) // (2 * len(seen)))
    nfev, ends = 0, []
    for k, u in enumerate(seen):
        n, end, _ = _memo_task(key, LocalTask(problem, u, share, int(seed), "restart", k, options))
        nfev += n
        ends.append(end)
    best = min(ends, key=_merit)
    left = max(50, int(budget) - nfev)
    n, end, status = _memo_task(key, LocalTask(problem, problem.to_unit(best.x[0]), left, int(seed), "final", 0,
                                               options))
    nfev += n
    best = min([best, end], key=_merit)
    if not best.feasible[0]:
        return None, False, nfev
    return problem.design(best.x[0]), status == 0, nfev


def _augment(spec, design: dict, seed: int, budget: int) -> tuple[dict, int]:
    """``design`` improved in F2 with F1 held within HOLD_F1 (COBYLA), the lexicographic step; returns the
    better design and the evaluations."""
    f1, f2 = spec["names"]
    v1, v2, _ = _values(spec, design)
    if not (np.isfinite(v1) and np.isfinite(v2)):  # nothing to hold (an unstable design): never a level of inf
        return dict(design), 0
    cons = [STABLE, _bound(spec, 0, _held(v1, HOLD_F1))]
    r = _solve(_problem(spec, f2, cons, design), "nlopt:LN_COBYLA", seed, max(20, budget // 10))
    if r.feasible and _values(spec, r.design)[1] < v2:
        return dict(r.design), int(r.nfev)
    return dict(design), int(r.nfev)


def solve_anchor(item: tuple) -> dict:
    """One anchor of the front, a pure task: the minimum of one objective alone, made lexicographic.

    Parameters
    ----------
    item : tuple
        ``(spec, which, seed, budgets)``: the problem's data (``_spec``), 0 for the first objective's
        anchor or 1 for the second's, the seed, and ``(anchor_method, anchor_evals, level_evals)``
        (``anchor_evals`` None: the method's default budget).

    Returns
    -------
    dict
        ``design`` (every key), ``converged`` (both solves ended on their own test), ``nfev``, and
        ``unsolved``: None, or why the search found no design for the anchor (none feasible: unstable
        or outside a constraint; or an objective not finite). An unsolved anchor is not made
        lexicographic (its values are never turned into a constraint level) and adds no point.
    """
    spec, which, seed, (anchor_method, anchor_evals, evals) = item
    f1, f2 = spec["names"]
    r = _solve(_problem(spec, spec["names"][which], [STABLE], check=True), anchor_method, seed, anchor_evals)
    nfev, converged = int(r.nfev), r.status == 0
    design = dict(r.design)
    v = _values(spec, design)
    if not r.feasible or not (np.isfinite(v[0]) and np.isfinite(v[1])):
        if r.feasible:
            why = f"{spec['names'][0 if not np.isfinite(v[0]) else 1]} is not finite at the search's design"
        else:
            why = (f"no feasible design found in {nfev} evaluations (the best one is "
                   + ("unstable: t_half inf)" if not np.isfinite(v[2]) else "outside a constraint)"))
        return {"design": design, "converged": False, "nfev": nfev, "unsolved": why}
    if which == 0:
        design, n = _augment(spec, design, seed, evals)
        return {"design": design, "converged": converged, "nfev": nfev + n, "unsolved": None}
    cons = [STABLE, _bound(spec, 1, _held(_values(spec, design)[1], HOLD_F2))]
    better, conv, n = _polish_at(_problem(spec, f1, cons, design), [design], seed, evals,
                                 _problem_key(spec, f1, cons, design))
    if better is not None and _values(spec, better)[0] < _values(spec, design)[0]:
        design, converged = better, converged and conv
    return {"design": design, "converged": converged, "nfev": nfev + n, "unsolved": None}


def solve_level(item: tuple) -> dict:
    """One epsilon level, a pure task: ``min F1 s.t. F2 <= level`` from its warm starts, then augmented.

    Parameters
    ----------
    item : tuple
        ``(spec, level, starts, seed, evals[, path])``: the problem's data, the level of the second
        objective's cost (its value, negated when it is maximized), the warm starts (designs: the
        front's points on both sides of the level, or the dominating point of a re-solve), the seed,
        the level's budget, and optionally a continuation path: levels between the last start's cost
        and ``level``, each solved in turn from the previous one's design (the last start first), whose
        end replaces the last start (each step has the level's budget).

    Returns
    -------
    dict
        ``epsilon``, ``feasible``, ``converged``, ``design`` (None when infeasible) and ``nfev``.
    """
    spec, level, starts, seed, evals = item[:5]
    f1, f2 = spec["names"]
    starts, nfev = list(starts), 0
    for step in (item[5] if len(item) > 5 else ()):
        cons = [STABLE, _bound(spec, 1, step)]
        d, _, n = _polish_at(_problem(spec, f1, cons, starts[-1]), [starts[-1]], seed, evals,
                             _problem_key(spec, f1, cons, starts[-1]))
        nfev += n
        if d is None:
            break
        starts[-1] = d
    cons = [STABLE, _bound(spec, 1, level)]
    design, converged, n = _polish_at(_problem(spec, f1, cons, starts[0]), starts, seed, evals,
                                      _problem_key(spec, f1, cons, starts[0]))
    nfev += n
    out = {"epsilon": float(level), "feasible": design is not None, "converged": bool(converged),
           "design": None, "nfev": int(nfev)}
    if design is not None:
        out["design"], n = _augment(spec, design, seed, evals)
        out["nfev"] += n
    return out


def _run(executor, journal, fn, items: list, name: str, note) -> list:
    """``[fn(item) for item in items]`` on ``executor``, through ``journal`` when there is one;
    ``note(result)`` as each task finishes (streamed back as completed)."""
    if journal is None:
        out: list = [None] * len(items)
        for i, result in executor.map_unordered(fn, items, name=name):
            out[i] = result
            note(result)
        return out
    keys = [task_key(name, journal.digest, item) for item in items]
    return journal.run(executor, fn, items, keys, name=name, on_result=lambda i, result: note(result))


def pareto_front(group: str, *, objectives: Sequence[str] = ("t_half", "forced_pitch"),
                 points: int = DEFAULT_POINTS, resolution: float = DEFAULT_RESOLUTION, start: str | None = None,
                 spacecraft=None, design=None, constraints=(), free=None, bounds=None, seed: int = 0,
                 evals_per_point: int = DEFAULT_LEVEL_EVALS, anchor_method: str = "global",
                 anchor_evals: int | None = None, reference=None, batch: int = 4, scheduler: str | None = None,
                 workers: int | None = None, checkpoint=None, resume: bool = False, on_task=None,
                 preset=None, sets=None) -> ParetoFront:
    """The non-dominated front of two objectives by epsilon-constraint, each level solved to its optimum
    (module docs).

    Parameters
    ----------
    group : str
        ``longitudinal``, ``lateral`` or ``three-axis`` (both objectives must apply to it).
    objectives : (str, str)
        Registry objectives (``NAME@VALUE`` for a parametric one), both minimized; the first is
        optimized under levels of the second.
    points : int
        At most this many designs are solved (the two anchors and the levels), >= 2.
    resolution : float
        Levels are added until every gap between neighbouring points is at most this long in the
        normalized objective space (:func:`normalized`; the front's diagonal is about 1.4), > 0.
    start, spacecraft, design, constraints, free, bounds
        As :class:`~ggopt.optimizers.problem.Problem` (``design`` a mapping or (key, value) pairs;
        constraints and bounds may also be text, ``NAME<=VALUE`` and ``KEY=LO:HI``). ``start`` None:
        point A on the paper's spacecraft, the description's own defaults on a description.
    preset, sets : optional
        The older names of ``spacecraft`` and ``design`` (:func:`~ggopt.configs.older_names`).
    seed : int
        Seed of every task (anchors and levels).
    evals_per_point : int
        Evaluation budget of each level (its tasks end on their own test, usually well before).
    anchor_method, anchor_evals
        Method and budget of the two anchors (None: the method's default, 40000 for ``global``).
    reference : (float, float), optional
        Hypervolume reference; default 1.1 x the worst value of each objective over the front.
    batch : int
        Levels per round (the round's tasks run at once; the front depends on it, not on the workers).
    scheduler, workers
        Where the tasks run (:func:`ggopt.execution.get_executor`; None: this process).
    checkpoint : path, optional
        A folder for the journal of finished tasks (:class:`~ggopt.execution.TaskJournal`).
    resume : bool
        Continue the interrupted run journaled in ``checkpoint``.
    on_task : callable, optional
        Called as ``on_task(kind, result)`` as each task finishes (``"anchor"`` or ``"level"``; a
        resumed run calls it for the journaled tasks too), e.g. for progress.

    Returns
    -------
    ParetoFront
    """
    names = _front_objectives(group, objectives, points)
    if isinstance(batch, bool) or int(batch) != batch or batch < 1:
        raise OptimizeError(f"batch = {batch!r} is invalid; valid: an integer >= 1")
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float)) or not resolution > 0:
        raise OptimizeError(f"resolution = {resolution!r} is invalid; valid: a number > 0")
    preset, sets = older_names(spacecraft, design, preset, sets, OptimizeError)
    spec = _spec(group, names, start, preset, sets or (), constraints, free, bounds)
    budgets = (anchor_method, None if anchor_evals is None else int(anchor_evals), int(evals_per_point))
    identity = {"kind": "pareto-2", "spec": spec, "points": int(points), "resolution": float(resolution),
                "seed": int(seed), "budgets": budgets, "batch": int(batch),
                "reference": None if reference is None else [float(x) for x in reference]}
    journal = None if checkpoint is None else TaskJournal(checkpoint, identity, resume=resume)
    _MEMO.clear()  # a front's tasks repeat its own (a description edited since the last front is read afresh)
    with get_executor(scheduler, workers) as ex:
        front = _Front(spec, ex, journal, int(seed), budgets, on_task).run(int(points), float(resolution),
                                                                           int(batch), reference)
    front.journal = journal
    return front


class _Front:
    """The rounds of tasks of one front: the anchors, then rounds of levels and re-solves."""

    def __init__(self, spec, executor, journal, seed, budgets, on_task):
        self.spec, self.ex, self.journal, self.seed, self.budgets = spec, executor, journal, seed, budgets
        self.note = on_task or (lambda kind, result: None)
        self.nfev = 0
        self.solves: list = []    # every level solve, in order (the result's ``levels``)
        self.found: dict = {}     # level -> (values, design, converged, solve index) of its latest solve
        self.dropped: dict = {}   # level -> reason
        self.kinked: set = set()  # levels solved again from their final neighbours
        self.unsolved: dict = {}  # objective index -> why its anchor adds no point
        self.anchor_of: list = [0, 1]  # the objective of each entry of self.anchors
        self._cache: dict = {}

    def values(self, design: dict) -> tuple:
        key = tuple(sorted(design.items()))
        if key not in self._cache:
            self._cache[key] = _values(self.spec, design)
        return self._cache[key]

    def run(self, points: int, resolution: float, batch: int, reference) -> ParetoFront:
        spec = self.spec
        anchors = _run(self.ex, self.journal, solve_anchor, [(spec, w, self.seed, self.budgets) for w in (0, 1)],
                       "pareto-anchor", lambda result: self.note("anchor", result))
        self.nfev += sum(a["nfev"] for a in anchors)
        self.unsolved = {j: a["unsolved"] for j, a in enumerate(anchors) if a.get("unsolved")}
        self.anchor_of = [j for j in (0, 1) if j not in self.unsolved]  # which objective's anchor each is
        self.anchors = [(self.values(anchors[j]["design"]), anchors[j]["design"], bool(anchors[j]["converged"]))
                        for j in self.anchor_of]
        rnd, resolves = 0, {}
        while True:
            todo = self._dominated(resolves)
            left = points - 2 - len({s["epsilon"] for s in self.solves})
            if not todo and left > 0:
                todo = self._gaps(min(batch, left), resolution)
            if not todo:
                todo = self._kinks(batch)
            if not todo:
                break
            items = [(spec, t[0], t[1], self.seed, self.budgets[2]) + tuple(t[3:]) for t in todo]
            results = _run(self.ex, self.journal, solve_level, items, "pareto-level",
                           lambda result: self.note("level", result))
            for (lv, starts, again, *_), res in zip(todo, results):
                self.nfev += res["nfev"]
                self.solves.append({"epsilon": res["epsilon"], "feasible": res["feasible"],
                                    "converged": res["converged"], "evaluations": res["nfev"], "round": rnd,
                                    "resolve": again})
                old = self.found.get(lv)
                if res["design"] is None:
                    if old is None:
                        self.dropped[lv] = "no feasible design found at this level"
                else:
                    new = (self.values(res["design"]), res["design"], res["converged"])
                    if isinstance(again, int) and again > 0:  # from the dominating point: never worse than it
                        v = self.values(starts[0])
                        if v[:2] < new[0][:2]:
                            conv = next((p[4] for p in self._points() if p[2] is starts[0]), res["converged"])
                            new = (v, starts[0], conv)
                    if old is None or new[0][:2] < old[0][:2]:  # the same level: the better solve is kept
                        self.found[lv] = new
                    self.dropped.pop(lv, None)
            rnd += 1
        return self._assemble(reference)

    def _points(self) -> list[tuple]:
        """Every current candidate: (f1, f2, design, level or None, converged), anchors first."""
        out = []
        for (v, d, c) in self.anchors:
            out.append((v[0], v[1], d, None, c))
        for lv, (v, d, c) in sorted(self.found.items()):  # the tightest level first: kept of duplicates
            out.append((v[0], v[1], d, lv, c))
        return [p for p in out if np.isfinite(p[0]) and np.isfinite(p[1])]

    def _dominated(self, resolves: dict) -> list:
        """Re-solves of the levels whose solution another point dominates, from the dominating point
        (at most RESOLVES per level). The dominating point meets the level, so a re-solve keeps it when it
        finds nothing better, and after RESOLVES the level takes it: the level is slack there (reported
        as the same design as that point), where two levels solved to nearly the same design would
        otherwise dominate each other by turns."""
        pts = self._points()
        todo = []
        for a in pts:
            if a[3] is None:
                continue
            doms = [b for b in pts if b is not a and b[0] <= a[0] and b[1] <= a[1] and (b[0] < a[0] or b[1] < a[1])
                    and not _same(a, b)]
            if not doms:
                continue
            best = min(doms, key=lambda b: (b[0], b[1]))
            n = resolves.get(a[3], 0)
            if n < RESOLVES:
                resolves[a[3]] = n + 1
                todo.append((a[3], [best[2]], n + 1))
            else:  # the dominating point meets the level: it is the level's best design known
                self.found[a[3]] = (self.values(best[2]), best[2], best[4])
        return todo

    def _kinks(self, k: int = 4) -> list:
        """Levels whose point lies on the worse side of the chord between its final neighbours on the
        front (normalized space), or whose solve stopped on its budget: solved again, once, from both
        final neighbours, the looser neighbour followed to the level
        by continuation through the middle level (an early level is started from the anchors, far away
        where the front bends; a restart from a neighbour far outside the level can fall onto another
        branch of local optima, where the continuation stays on the neighbour's)."""
        front = self._front()
        if len(front) < 3:
            return []
        N = normalized(np.array([p[:2] for p in front]))
        out = []
        for i in range(1, len(front) - 1):
            a, p, b = front[i - 1], front[i], front[i + 1]
            lv = p[3]
            if lv is None or lv in self.kinked or not N[i - 1][1] > N[i + 1][1]:
                continue
            w = (N[i - 1][1] - N[i][1]) / (N[i - 1][1] - N[i + 1][1])
            chord = N[i - 1][0] + w * (N[i + 1][0] - N[i - 1][0])
            if len(out) < k and (N[i][0] > chord + 1e-3 or not p[4]):  # above the chord, or on its budget
                self.kinked.add(lv)  # (at most k a round: the others wait for the next round)
                out.append((lv, [b[2], a[2]], "neighbours", [0.5 * (a[1] + lv)]))
        return out

    def _front(self) -> list[tuple]:
        """The current non-dominated points (duplicates once, the anchors kept first), ordered by F1."""
        pts = self._points()
        keep = []
        for a in pts:
            if any(_same(a, b) for b in keep):
                continue
            if any(b[0] <= a[0] and b[1] <= a[1] and (b[0] < a[0] or b[1] < a[1]) for b in pts):
                continue
            keep.append(a)
        return sorted(keep, key=lambda p: (p[0], -p[1]))

    def _gaps(self, k: int, resolution: float) -> list:
        """``k`` new levels for the longest gaps of the front (normalized objective space), each
        warm-started from both ends of its gap; gaps at most ``resolution`` long are done."""
        front = self._front()
        if len(front) < 2:
            return []
        N = normalized(np.array([p[:2] for p in front]))
        tried = [s["epsilon"] for s in self.solves]
        gaps = []
        for i in range(len(front) - 1):
            a, b = front[i], front[i + 1]  # a: less F1, more F2; the level is between their F2
            length = float(np.hypot(*(N[i + 1] - N[i])))
            if length <= resolution or not a[1] > b[1]:
                continue
            inside = [t for t in tried if b[1] < t < a[1]]
            lo = max(inside, default=b[1])  # tried levels inside gave b again (the front jumps there)
            if (a[1] - lo) <= 1e-6 * max(1.0, abs(a[1])) or len(inside) >= 2:
                continue
            gaps.append([length, a, b, lo, 0])
        for _ in range(int(k)):  # m levels leave a gap's pieces about length / (m + 1) long
            g = max(gaps, key=lambda g: g[0] / (g[4] + 1), default=None)  # first of equal ones: by F1
            if g is None or g[0] / (g[4] + 1) <= resolution:
                break
            g[4] += 1
        out = []
        for length, a, b, lo, m in gaps:
            for j in range(1, m + 1):
                lv = float(a[1] - j * (a[1] - lo) / (m + 1))
                if not any(abs(lv - t) <= 1e-9 * max(1.0, abs(t)) for t in tried):
                    out.append((lv, [b[2], a[2]], 0))  # b meets the level: first
        return out

    def _assemble(self, reference) -> ParetoFront:
        """The front (each point re-evaluated afresh), its drops with their reasons, the hypervolume."""
        spec = self.spec
        front = self._front()
        on = {id(p[2]) for p in front if p[3] is None}  # the anchors on the front, and the levels
        on_levels = {p[3] for p in front if p[3] is not None}
        dropped = dict(self.dropped)
        s1, s2 = spec["signs"]
        for p in self._points():
            if p[3] is None and id(p[2]) not in on and not any(_same(p, b) for b in front):  # an anchor
                j = self.anchor_of[next(i for i, a in enumerate(self.anchors) if a[1] is p[2])]
                best = min((b for b in front if b[0] <= p[0] and b[1] <= p[1]), key=lambda b: (b[0], b[1]))
                self.unsolved[j] = (f"its search's design ({s1 * p[0]:.6g}, {s2 * p[1]:.6g}) is dominated by the "
                                    f"point ({s1 * best[0]:.6g}, {s2 * best[1]:.6g}): the search stopped short of "
                                    "the optimum")
            if p[3] is None or p[3] in on_levels:  # an anchor, or a level on the front
                continue
            twin = next((b for b in front if _same(p, b)), None)
            dropped[p[3]] = ("the same design as the point " + (f"of level {spec['signs'][1] * twin[3]:.6g}"
                                                                 if twin[3] is not None
                                                                 else "of an anchor")
                             + " (the level is slack there: the front jumps)") if twin else \
                "dominated by another point"
        pts, C = [], []
        for f1, f2, d, lv, conv in front:
            c1, c2, th = _values(spec, d)  # afresh: no cache
            C.append((c1, c2))
            pts.append(ParetoPoint(design=dict(d), values=(s1 * c1, s2 * c2), t_half=th,
                                   epsilon=None if lv is None else s2 * lv, kind="anchor" if lv is None else "epsilon",
                                   converged=bool(conv)))
        Cf = np.array(C).reshape(-1, 2)
        if reference is None:  # 1.1 x the worst of each objective (a tenth of the worst cost beyond it)
            ref = tuple(float(_held(Cf[:, j].max(), 0.1)) for j in range(2)) if len(Cf) else (np.inf, np.inf)
        else:
            ref = (s1 * float(reference[0]), s2 * float(reference[1]))
        drops = [{"epsilon": None, "anchor": spec["names"][j], "reason": f"the {spec['names'][j]} anchor is unsolved: "
                  + why, "values": None} for j, why in sorted(self.unsolved.items())]
        drops += [{"epsilon": s2 * lv, "anchor": None, "reason": why,
                   "values": None if lv not in self.found else [s1 * self.found[lv][0][0], s2 * self.found[lv][0][1]]}
                  for lv, why in sorted(dropped.items())]
        levels = [dict(lv, epsilon=s2 * lv["epsilon"]) for lv in self.solves]
        return ParetoFront(group=spec["group"], objectives=tuple(spec["names"]), points=pts,
                           reference=(s1 * ref[0], s2 * ref[1]),
                           hypervolume=hypervolume_2d(Cf, ref) if len(Cf) else 0.0,
                           evaluations=int(self.nfev), dropped=drops, free=tuple(spec["free_keys"]), levels=levels)


def _same(a, b) -> bool:
    """Two candidates are the same point (both objectives equal to SAME, relative)."""
    return all(abs(a[j] - b[j]) <= SAME * max(1e-300, abs(b[j])) for j in range(2))


def _front_objectives(group: str, objectives, points) -> tuple[str, str]:
    """The two registry names of a front's objectives, checked (both minimized, distinct; points >= 2)."""
    names = tuple(get_objective(o, group).name for o in objectives)
    if len(names) != 2 or names[0] == names[1]:
        raise OptimizeError(f"objectives = {list(objectives)!r} is invalid; valid: two different registry "
                            "objectives, e.g. t_half,forced_pitch")
    if isinstance(points, bool) or int(points) != points or points < 2:
        raise OptimizeError(f"points = {points!r} is invalid; valid: an integer >= 2")
    return names


def best_at(front: ParetoFront, level: float, *, start: str | None = None, preset: str | None = None, sets=(),
            constraints=(), free=None, bounds=None, seed: int = 0, method: str = "global",
            max_evals: int = DEFAULT_LEVEL_EVALS) -> float:
    """The best first objective with the second within ``level`` (``<=``; ``>=`` when it is maximized),
    solved afresh from the front.

    One level solve (:func:`solve_level`) at exactly ``level``, warm-started from the front's two
    points on either side of it (or the nearest one).

    Parameters
    ----------
    front : ParetoFront
    level : float
        The level of the second objective (its registry unit).
    start, preset, sets, constraints, free, bounds, seed
        As :func:`pareto_front` (use the same values).
    method : str
        Kept for compatibility: the level solve uses the global search's tasks.
    max_evals : int
        The level's budget.

    Returns
    -------
    float
        The first objective (inf when no feasible design was found).
    """
    names = front.objectives
    spec = _spec(front.group, names, start, preset, sets, constraints, free, bounds)
    s1, s2 = spec["signs"]
    cost = s2 * float(level)
    meeting = [p for p in front.points if s2 * p.values[1] <= cost]
    above = [p for p in front.points if s2 * p.values[1] > cost]
    starts = ([min(meeting, key=lambda p: s1 * p.values[0]).design] if meeting else []) + \
        ([min(above, key=lambda p: s2 * p.values[1]).design] if above else [])
    res = solve_level((spec, cost, starts, int(seed), int(max_evals)))
    best = min([s1 * p.values[0] for p in meeting], default=np.inf)
    if res["design"] is not None:
        c1, c2, _ = _values(spec, res["design"])
        if c2 <= cost:
            best = min(best, c1)
    return float(s1 * best)
