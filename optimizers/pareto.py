"""The Pareto front of two registry objectives, by the epsilon-constraint method.

The paper's design question is a trade-off it never drew: fast damping (small
t_half, docs/model.md section 1) against small forced pitch (abs(theta0)/e,
docs/model.md section 3), with the whole design stable. :func:`pareto_front`
computes it as follows (docs/pareto.md):

1. The anchors: the minimum of each objective alone (``anchor_method``,
   default ``global``), each with the user's constraints and ``stable>=1``
   (every mode damped), then made lexicographic: each improved in the other
   objective with its own held (F2's optimum within 1e-3 of F2, F1's within
   1e-6 of F1). The two anchors are two independent tasks.
2. First round of epsilon levels: ``ceil((points - 2) / 2)`` values of the
   second objective evenly between its values at the two anchors. Each
   level solves ``min f1 s.t. f2 <= eps`` (plus the user's constraints) with
   ``method`` (default ``global``: a seeded multi-start whose first start is
   the given design, each basin polished by the epigraph form and the
   minimax polish, exact at coalescing roots), started from the second
   objective's anchor (which meets every level).
3. Adaptive rounds of at most ``batch`` levels, until ``points - 2`` levels
   are solved: the gaps of the front so far with the largest hypervolume
   contribution (the rectangle between two neighbouring points, clipped at
   the reference) are bisected at the middle of their second objective,
   each warm-started from the gap's end that meets the new level. The
   points go where the front is steep (on three-axis t_half rises from 6 to
   1500 orbits as forced pitch falls from 1.51 to 1.28), where evenly
   spaced levels left one wide step.
4. Augmentation (lexicographic): each level's design is then improved in f2
   with f1 held, ``min f2 s.t. f1 <= f1* (1 + 1e-6)``, so a weakly dominated
   point (one whose epsilon constraint is slack) moves to the front.
5. Every point is evaluated afresh (:func:`ggopt.core.evaluate` and the
   objective registry, no optimizer state); infeasible and dominated points
   are dropped, and the hypervolume of the rest is computed exactly (2-D)
   against a reference point, stated in the result.

Every anchor and level is a task, a top-level pure function
(:func:`solve_anchor`, :func:`solve_level`) of the problem's data, the
level, the start design and the seed, run through
:mod:`ggopt.optimizers.executor` (in this process or on Dask). Which levels
a round holds depends only on earlier rounds' results, never on the number
of workers or on the order in which tasks finish, so a run gives the same
front wherever its tasks ran, and a journal of finished tasks
(``checkpoint``) lets an interrupted run resume to the same front.

Both objectives are minimized (a registry objective with ``sense == "max"``
is not accepted here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ggopt.configs import default_start, spacecraft_of

from ggopt.core import evaluate
from ggopt.core.objectives import compute, get_objective

from .base import minimize
from .executor import TaskJournal, get_executor, task_key
from .problem import Constraint, OptimizeError, Problem

__all__ = ["ParetoPoint", "ParetoFront", "pareto_front", "hypervolume_2d", "nondominated", "best_at", "solve_anchor",
           "solve_level"]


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
    """

    design: dict
    values: tuple
    t_half: float
    epsilon: float | None
    kind: str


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
    dropped : int
        Points removed as infeasible (afresh) or dominated.
    free : tuple of str
        The free keys.
    levels : list of dict
        Per epsilon level: ``epsilon``, ``feasible`` (did the level's solve find a feasible
        design), ``evaluations``, ``round`` (0: the evenly spaced levels, then the adaptive
        rounds). An infeasible level adds no point.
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
    dropped: int = 0
    free: tuple = field(default_factory=tuple)
    levels: list = field(default_factory=list)
    journal: object = field(default=None, repr=False, compare=False)

    def rows(self) -> list[dict]:
        """One flat dict per point: the objectives, t_half, kind, epsilon and every design key."""
        out = []
        for p in self.points:
            row = {self.objectives[0]: p.values[0], self.objectives[1]: p.values[1], "t_half_orbits": p.t_half,
                   "kind": p.kind, "epsilon": p.epsilon}
            row.update(p.design)
            out.append(row)
        return out

    def document(self) -> dict:
        """A JSON-ready summary (plain Python types)."""
        return {"group": self.group, "objectives": list(self.objectives), "free": list(self.free),
                "reference": list(self.reference), "hypervolume": self.hypervolume,
                "evaluations": self.evaluations, "dropped": self.dropped, "levels": self.levels,
                "points": self.rows()}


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


#: Every mode damped (the registry's ``stable`` objective, docs/model.md section 1).
STABLE = Constraint("stable", ">=", 1.0)

#: Relative slack of the lexicographic steps: F1 held within 1e-6 (the augmentation, F1's anchor),
#: F2 within 1e-3 at F2's anchor.
HOLD_F1, HOLD_F2 = 1e-6, 1e-3


def _values(group: str, design: dict, names, spacecraft) -> tuple[float, float, float]:
    ev = evaluate(group, design, spacecraft=spacecraft)
    v = compute(ev, list(names) + ["t_half"])
    return float(v[names[0]][0]), float(v[names[1]][0]), float(v["t_half"][0])


def _spacecraft(spec: dict):
    """The spacecraft description of a front's problem (its preset: a paper preset, a description or a file)."""
    return spacecraft_of(spec["preset"], spec["group"])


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
    """The problem's data as plain values (picklable, JSON-able, the same on every worker), checked once."""
    spec = {"group": group, "names": list(names), "start": start, "preset": preset,
            "sets": [(str(k), float(v)) for k, v in (sets.items() if isinstance(sets, dict) else sets)],
            "constraints": [_as_constraint(c) for c in constraints],
            "free": None if free is None else list(free), "bounds": _as_bounds(bounds)}
    p = _problem(spec, names[0], [])  # every error (a key, a bound, a constraint) here, as one line
    spec["constraints"] = [(c.name, c.op, float(c.limit)) for c in p.constraints]
    spec["free_keys"] = list(p.free)
    return spec


def _problem(spec: dict, objective: str, extra, design=None) -> Problem:
    """The problem of ``objective`` under the user's constraints plus ``extra``, started at ``design``."""
    sets = list(spec["sets"])
    if design is not None:
        sets += [(k, float(design[k])) for k in spec.get("free_keys", ())]
    cons = [Constraint(*c) for c in spec["constraints"]] + list(extra)
    return Problem(spec["group"], start=spec["start"], preset=spec["preset"], sets=sets, objective=objective,
                   constraints=cons, free=spec["free"], bounds=spec["bounds"])


def _solve(problem: Problem, method: str, seed: int, budget: int):
    """One run of ``method``; an interrupted run raises KeyboardInterrupt (a partial result is never kept)."""
    r = minimize(problem, method, seed=seed, max_evals=int(budget))
    if r.status == 4:
        raise KeyboardInterrupt
    return r


def _lexicographic(spec, which: int, design: dict, method: str, seed: int, budget: int) -> tuple[dict, int]:
    """Objective ``1 - which`` improved with objective ``which`` held; returns the better design and the cost."""
    names = spec["names"]
    sc = _spacecraft(spec)
    held = _values(spec["group"], design, names, sc)[which]
    if which == 0:  # F1 held within 1e-6, F2 improved (COBYLA, a fifth of the budget)
        cons, goal, meth, n = [STABLE, Constraint(names[0], "<=", held * (1 + HOLD_F1))], names[1], \
            "nlopt:LN_COBYLA", max(20, budget // 5)
    else:  # F2 held within 1e-3, F1 improved
        cons, goal, meth, n = [STABLE, Constraint(names[1], "<=", held * (1 + HOLD_F2))], names[0], method, budget
    r = _solve(_problem(spec, goal, cons, design), meth, seed, n)
    other = 1 - which
    if r.feasible and _values(spec["group"], r.design, names, sc)[other] < _values(spec["group"], design, names, sc)[other]:
        return dict(r.design), int(r.nfev)
    return dict(design), int(r.nfev)


def solve_anchor(item: tuple) -> dict:
    """One anchor of the front, a pure task: the minimum of one objective alone, made lexicographic.

    Parameters
    ----------
    item : tuple
        ``(spec, which, seed, budgets)``: the problem's data (``_spec``), 0 for the first objective's
        anchor or 1 for the second's, the seed, and ``(anchor_method, anchor_evals, method,
        evals_per_point)``.

    Returns
    -------
    dict
        ``design`` (every key) and ``nfev`` (evaluations of both runs).
    """
    spec, which, seed, (anchor_method, anchor_evals, method, evals) = item
    r = _solve(_problem(spec, spec["names"][which], [STABLE]), anchor_method, seed, anchor_evals)
    design, n = _lexicographic(spec, which, r.design, method, seed, evals)
    return {"design": design, "nfev": int(r.nfev) + n}


def solve_level(item: tuple) -> dict:
    """One epsilon level, a pure task: ``min f1 s.t. f2 <= level`` from ``start``, then augmented.

    Parameters
    ----------
    item : tuple
        ``(spec, level, start, seed, method, evals)``: the problem's data, the level of the
        second objective, the start design (a neighbouring point's), the seed, the method and
        the level's budget (the augmentation gets a fifth of it).

    Returns
    -------
    dict
        ``epsilon``, ``feasible``, ``design`` (None when infeasible) and ``nfev``.
    """
    spec, level, start, seed, method, evals = item
    names = spec["names"]
    r = _solve(_problem(spec, names[0], [Constraint(names[1], "<=", float(level))], start), method, seed, evals)
    out = {"epsilon": float(level), "feasible": bool(r.feasible), "design": None, "nfev": int(r.nfev)}
    if r.feasible:
        out["design"], n = _lexicographic(spec, 0, r.design, method, seed, evals)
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


def _current(group, names, designs: list, reference, spacecraft) -> list[tuple]:
    """The verified, non-dominated ``(f1, f2, design)`` of ``designs``, by f1 (the gaps' ends)."""
    pts = []
    for d in designs:
        v1, v2, th = _values(group, d, names, spacecraft)
        if np.isfinite(v1) and np.isfinite(v2) and np.isfinite(th):
            pts.append((v1, v2, d))
    if not pts:
        return []
    keep = nondominated(np.array([p[:2] for p in pts]))
    return sorted([p for p, k in zip(pts, keep) if k], key=lambda p: p[0])


def _gaps(front: list, reference, tried: list, k: int) -> list[tuple[float, dict]]:
    """``k`` new levels for the gaps of the front, as (level, warm start: the gap's end meeting it).

    Each gap (neighbours a, b) has the area ``A`` of the rectangle between them, clipped at the
    reference: what a new point in it can add at most. The levels go one at a time to the gap
    of largest ``A / (m + 1)`` (m: levels it already got this round; m levels split it into m + 1
    even steps of f2, each leaving about ``A / (m + 1)``). A gap whose middle was tried is closed
    (the level gave no new point); a level that was tried is not given again.
    """
    r1, r2 = reference

    def was_tried(level):
        return any(abs(level - t) <= 1e-9 * max(1.0, abs(t)) for t in tried)

    gaps = []
    for (a1, a2, _), (b1, b2, db) in zip(front[:-1], front[1:]):
        area = max(0.0, min(b1, r1) - a1) * max(0.0, min(a2, r2) - b2)
        if area > 0 and not was_tried(0.5 * (a2 + b2)):
            gaps.append([area, a2, b2, db, 0])
    for _ in range(int(k)):
        if not gaps:
            break
        max(gaps, key=lambda g: g[0] / (g[4] + 1))[4] += 1  # first of equal ones: by f1
    out = []
    for area, a2, b2, db, m in gaps:
        out += [(float(a2 - j * (a2 - b2) / (m + 1)), db) for j in range(1, m + 1)]
    return [(lv, d) for lv, d in out if not was_tried(lv)]


def pareto_front(group: str, *, objectives: Sequence[str] = ("t_half", "forced_pitch"), points: int = 41,
                 start: str | None = None, preset: str | None = None, sets=(), constraints=(), free=None, bounds=None,
                 seed: int = 0, method: str = "global", evals_per_point: int = 1000,
                 anchor_method: str = "global", anchor_evals: int = 10000, reference=None, batch: int = 4,
                 scheduler: str | None = None, workers: int | None = None, checkpoint=None,
                 resume: bool = False, on_task=None) -> ParetoFront:
    """The non-dominated front of two objectives by augmented epsilon-constraint (module docs).

    Parameters
    ----------
    group : str
        ``longitudinal`` or ``three-axis`` for forced_pitch.
    objectives : (str, str)
        Registry objectives, both minimized; the first is optimized under levels of the second.
    points : int
        Designs solved (the two anchors and ``points - 2`` levels), >= 2.
    start, preset, sets, constraints, free, bounds
        As :class:`~ggopt.optimizers.problem.Problem` (constraints and bounds may also be text,
        ``NAME<=VALUE`` and ``KEY=LO:HI``).
    seed : int
        Seed of every task (anchors and levels).
    method : str
        Method of the epsilon levels (``global``; ``epigraph`` needs a max Re s first objective).
    evals_per_point : int
        Evaluation budget of each level (and of each augmentation, a fifth of it).
    anchor_method, anchor_evals
        Method and budget of the two anchors.
    reference : (float, float), optional
        Hypervolume reference; default 1.1 x the worst value of each objective over the front.
    batch : int
        Levels per adaptive round (the round's tasks run at once; the front depends on it, not on
        the workers).
    scheduler, workers
        Where the tasks run (:func:`ggopt.optimizers.executor.get_executor`; None: this process).
    checkpoint : path, optional
        A folder for the journal of finished tasks (:class:`~ggopt.optimizers.executor.TaskJournal`).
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
    spec = _spec(group, names, default_start(start, preset, group), preset, sets, constraints, free, bounds)
    budgets = (anchor_method, int(anchor_evals), method, int(evals_per_point))
    identity = {"kind": "pareto", "spec": spec, "points": int(points), "seed": int(seed), "budgets": budgets,
                "batch": int(batch), "reference": None if reference is None else [float(x) for x in reference]}
    journal = None if checkpoint is None else TaskJournal(checkpoint, identity, resume=resume)
    with get_executor(scheduler, workers) as ex:
        front = _front(spec, ex, journal, int(points), int(seed), budgets, reference, int(batch), on_task)
    front.journal = journal
    return front


def _front(spec, ex, journal, points, seed, budgets, reference, batch, on_task) -> ParetoFront:
    """The rounds of tasks: the anchors, the evenly spaced levels, then the adaptive rounds."""
    group, names = spec["group"], tuple(spec["names"])
    sc = _spacecraft(spec)
    note = on_task or (lambda kind, result: None)
    anchors = _run(ex, journal, solve_anchor, [(spec, w, seed, budgets) for w in (0, 1)], "pareto-anchor",
                   lambda result: note("anchor", result))
    d1, d2 = anchors[0]["design"], anchors[1]["design"]
    nfev = sum(a["nfev"] for a in anchors)
    hi_v, lo_v = _values(group, d1, names, sc)[1], _values(group, d2, names, sc)[1]
    ref = reference
    if ref is None:  # the default reference is known once the anchors are: 1.1 x their worst
        ends = np.array([_values(group, d, names, sc)[:2] for d in (d1, d2)])
        ref = tuple(float(1.1 * np.nanmax(np.where(np.isfinite(ends[:, j]), ends[:, j], np.nan)))
                    if np.isfinite(ends[:, j]).any() else np.inf for j in range(2))
    n_levels = points - 2
    first = int(np.ceil(n_levels / 2))
    todo = [(float(e), d2) for e in np.linspace(hi_v, lo_v, first + 2)[1:-1]] if first else []
    levels: list = []
    rnd = 0
    while todo:
        items = [(spec, lv, start, seed, budgets[2], budgets[3]) for lv, start in todo]
        for res in _run(ex, journal, solve_level, items, "pareto-level", lambda result: note("level", result)):
            levels.append(dict(res, round=rnd))
            nfev += res["nfev"]
        rnd += 1
        left = n_levels - len(levels)
        if left <= 0:
            break
        found = [d1, d2] + [lv["design"] for lv in levels if lv["design"] is not None]
        todo = _gaps(_current(group, names, found, ref, sc), ref, [lv["epsilon"] for lv in levels], min(batch, left))
    raw = [(d1, None, "anchor")] + [(lv["design"], lv["epsilon"], "epsilon")
                                    for lv in sorted(levels, key=lambda lv: -lv["epsilon"])
                                    if lv["design"] is not None] + [(d2, None, "anchor")]
    summary = [{"epsilon": lv["epsilon"], "feasible": lv["feasible"], "evaluations": lv["nfev"],
                "round": lv["round"]} for lv in levels]
    return _assemble(group, names, raw, reference, nfev, spec["free_keys"], summary, sc)


def _front_objectives(group: str, objectives, points) -> tuple[str, str]:
    """The two registry names of a front's objectives, checked (both minimized, distinct; points >= 2)."""
    names = tuple(get_objective(o, group).name for o in objectives)
    if len(names) != 2 or names[0] == names[1]:
        raise OptimizeError(f"objectives = {list(objectives)!r} is invalid; valid: two different registry "
                            "objectives, e.g. t_half,forced_pitch")
    for nm in names:
        if get_objective(nm, group).sense != "min":
            raise OptimizeError(f"objective '{nm}' is maximized; valid: objectives that are minimized")
    if isinstance(points, bool) or int(points) != points or points < 2:
        raise OptimizeError(f"points = {points!r} is invalid; valid: an integer >= 2")
    return names


def _assemble(group: str, names, raw: list, reference, nfev: int, free_keys, levels: list,
              spacecraft) -> ParetoFront:
    """Every candidate re-evaluated afresh, the dominated and unstable ones dropped, the hypervolume
    against ``reference`` (default 1.1 x the front's worst value in each objective)."""
    pts = []
    for d, eps, kind in raw:
        v1, v2, th = _values(group, d, names, spacecraft)
        if np.isfinite(v1) and np.isfinite(v2) and np.isfinite(th):
            pts.append(ParetoPoint(design=dict(d), values=(v1, v2), t_half=th, epsilon=eps, kind=kind))
    F = np.array([p.values for p in pts]).reshape(-1, 2)
    keep = nondominated(F) if len(F) else np.zeros(0, dtype=bool)
    front = sorted([p for p, k in zip(pts, keep) if k], key=lambda p: p.values[0])
    Ff = np.array([p.values for p in front]).reshape(-1, 2)
    if reference is None:
        reference = tuple(float(1.1 * Ff[:, j].max()) for j in range(2)) if len(Ff) else (np.inf, np.inf)
    reference = (float(reference[0]), float(reference[1]))
    return ParetoFront(group=group, objectives=names, points=front, reference=reference,
                       hypervolume=hypervolume_2d(Ff, reference) if len(Ff) else 0.0, evaluations=int(nfev),
                       dropped=len(raw) - len(front), free=tuple(free_keys), levels=levels)


def best_at(front: ParetoFront, level: float, *, start: str | None = None, preset: str | None = None, sets=(),
            constraints=(), free=None, bounds=None, seed: int = 0, method: str = "global",
            max_evals: int = 4000) -> float:
    """The least first objective with the second <= ``level``, solved afresh from the front.

    One epsilon-constraint solve at exactly ``level``, warm-started from the front's
    point that meets the level with the least first objective (or, when none does, the
    point with the least second objective).

    Parameters
    ----------
    front : ParetoFront
    level : float
        The level of the second objective (its registry unit).
    start, preset, sets, constraints, free, bounds, seed, method, max_evals
        As :func:`pareto_front` (use the same values).

    Returns
    -------
    float
        The first objective (inf when no feasible design was found).
    """
    names = front.objectives
    meeting = [p for p in front.points if p.values[1] <= level]
    near = min(meeting, key=lambda p: p.values[0]) if meeting else min(front.points, key=lambda p: p.values[1])
    start = default_start(start, preset, front.group)
    base = Problem(group := front.group, start=start, preset=preset, sets=sets, free=free, bounds=bounds)
    s = list(sets) + [(k, float(near.design[k])) for k in base.free]
    prob = Problem(group, start=start, preset=preset, sets=s, free=free, bounds=bounds, objective=names[0],
                   constraints=list(constraints) + [Constraint(names[1], "<=", float(level))])
    r = minimize(prob, method, seed=seed, max_evals=int(max_evals))
    best = min([p.values[0] for p in meeting], default=np.inf)
    if r.feasible:
        v1, v2, _ = _values(group, r.design, names, prob.spacecraft)
        if v2 <= level:
            best = min(best, v1)
    return float(best)
