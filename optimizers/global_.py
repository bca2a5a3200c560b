"""``global``: the recommended strategy, seeded multi-start with local polish, as independent tasks."""

from __future__ import annotations

import numpy as np

from .base import Algorithm, Capabilities, Run, Stop, get_method, register, row_merit as _merit
from ggopt.execution import InProcess, TaskJournal, task_key
from .global_tasks import LocalTask, TaskStopped, absorb, run_task
from .problem import OptimizeError

__all__ = ["GlobalStrategy", "latin_hypercube"]


def latin_hypercube(rng: np.random.Generator, n_points: int, n_dims: int) -> np.ndarray:
    """A Latin-hypercube sample of [0, 1]^n_dims: one point per stratum of every axis.

    The algorithm of :class:`scipy.stats.qmc.LatinHypercube` (scrambled, strength 1:
    uniform points within their strata, one permutation of the strata per axis),
    drawing from a child of ``rng`` (:meth:`numpy.random.Generator.spawn`) in the same order, so a seed gives the same sample to the
    last bit (tests/test_global_sampling.py checks it against scipy's), without
    importing :mod:`scipy.stats` (0.5-3 s, more than a lateral search's sampling).
    """
    child = rng.spawn(1)[0]  # scipy draws from a child of the generator's seed sequence
    samples = child.uniform(size=(n_points, n_dims))
    perms = np.tile(np.arange(1, n_points + 1), (n_dims, 1))
    for i in range(n_dims):
        child.shuffle(perms[i, :])
    return (perms.T - samples) / n_points


@register
class GlobalStrategy(Algorithm):
    """Seeded Latin-hypercube multi-start, each start polished as an independent task: the recommended method.

    Built so that the optimum does not depend on the seed, on the rounding
    of the linear algebra (OpenBLAS picks its kernels per CPU:
    docs/optimize-global.md), or on where the tasks run. Optima of max Re s
    sit where the least-damped modes coalesce (double and triple roots),
    where max Re s is not Lipschitz and gradient polishes stop at
    rounding-dependent points; and neighbouring basins differ by under 1 %
    (lateral: 0.2195 vs 0.2212 orbits). Hence many independent, fully
    polished starts and restarts from the best few:

    1. Sample ``samples`` points (default 40 per free variable) by Latin
       hypercube in the scaled box (the algorithm of :class:`scipy.stats.qmc.LatinHypercube`,
       drawing from ``numpy.random.default_rng(seed)``), and evaluate them in
       one batch (phase ``sample``).
    2. Take the ``starts`` best (default 10; feasible first by the continuous
       objective, then by least violation), at least ``spacing`` (scaled
       units, 0.15) apart, plus the start point.
    3. Polish each start as a task (``polish``,
       :mod:`~ggopt.optimizers.global_tasks`): steepest descent (at most
       ``polish_iter`` = 40 steps), the epigraph form, the coalescence
       polish (:mod:`~ggopt.optimizers.coalesce`: solves for the point where
       the least-damped cluster of roots coincides), then the minimax
       polish; for other objectives NLopt LN_COBYLA (``local`` names local
       methods to use instead). The tasks share ``polish_share`` (0.25) of
       the budget equally.
    4. From the start's own polished end (a narrow basin, misjudged by a
       short polish, can hold the optimum) and the ``keep`` (1) best other
       polished ends at least ``basin`` (0.03 scaled units) apart, a
       ``restart`` task each: polish again (epigraph, coalescence, minimax), walk the valley of
       coalesced roots (:func:`~ggopt.optimizers.valley.valley_walk`) and
       polish where it leads lower, at most ``hops`` (6) times (a walk that
       finds nothing is repeated ``halvings`` (1) times with half the step); they share
       ``restart_share`` (0.9) of what is left after ``final_share`` of it is kept for step 5
       (default 0.25 with user constraints, whose polish converges more slowly, else 0.1: the
       valley walks would otherwise take the budget the convergence test needs).
       A restart ends on its own convergence test (task status 0) when a
       walk finds no lower point, or, with ``handover`` (True), when its
       best point (after a method of its polish or a move of the epigraph's
       trust region) comes within ``basin`` of the start of an earlier
       restart: that basin is the earlier restart's, which walks from it. Their minimax
       polishes, and the final's, stop once ``patience`` (2) restarts in a
       row improve by no more than 1e-9 (relative;
       :class:`~ggopt.optimizers.minimax.MinimaxPolish`), and their
       coalescence polishes' cluster solves once ``stall`` (10) SLSQP
       iterations in a row do
       (:class:`~ggopt.optimizers.coalesce.CoalescePolish`). ``patience=None,
       handover=False, stall=None`` is the search before these tests,
       evaluation for evaluation.
    5. A ``final`` task polishes the best point with what is left: the
       epigraph form (without user constraints), then rounds of the coalescence polish
       (:mod:`~ggopt.optimizers.coalesce`) and at most four minimax restarts, until
       a whole round improves it by no more than 1e-9 (relative). That is
       the convergence test: when it passes within the budget the run ends
       with status 0 (success), otherwise as a budget stop (status 1).

    Each task has its own budget and random numbers
    (``default_rng([seed, stage, index])``), so its result does not depend on
    what else ran: the tasks of a stage run on the run's executor (in this
    process, or on Dask: :mod:`~ggopt.execution`) with the same
    result, and with a checkpoint folder finished tasks are journaled and a
    resumed run reaches the same result. Default budget 40000 evaluations;
    with the same seed the run is identical. An iteration is one local
    iteration.
    """

    name = "global"
    capabilities = Capabilities(bounds=True, constraints=True, gradient=True, scope="global", stochastic=True,
                                tasks=True)
    defaults = {"samples": None, "starts": 10, "spacing": 0.15, "polish_iter": 40, "polish_share": 0.25,
                "keep": 1, "basin": 0.03, "restart_share": 0.9, "final_share": None, "hops": 6, "halvings": 1,
                "local": None, "patience": 2, "handover": True, "stall": 10}
    default_budget = (40000, None)

    def check(self, problem) -> None:
        super().check(problem)
        local = self.options["local"]
        for name in ([] if local is None else [local] if isinstance(local, str) else list(local)):
            if get_method(str(name)).capabilities.scope != "local":
                raise OptimizeError(f"global: local method '{name}' is not a local method")

    def solve(self, run: Run, u0, b0, phase=None):
        problem, o = run.problem, self.options
        allU, chosen, n_samples = self._starts(run, u0, b0)
        journal = self._journal(run)
        left = run.remaining()
        share = int(float(o["polish_share"]) * left / len(chosen)) if np.isfinite(left) else None
        polished = self._stage(run, journal, "polish", [allU[i] for i in chosen], share)
        basins = self._basins(problem, polished, start_first=chosen[0] == 0)
        left = run.remaining()
        if np.isfinite(left):  # the final polish's reserve is kept out of the restarts' shares
            left = left * (1.0 - self._final_share(problem))
        share = int(float(o["restart_share"]) * left / max(1, len(basins))) if np.isfinite(left) else None
        restarted = self._stage(run, journal, "restart", basins, share)
        left = run.remaining()
        final = self._stage(run, journal, "final", [problem.to_unit(run.best.x[0])],
                            int(left) if np.isfinite(left) else None)
        summary = (f"{n_samples} Latin-hypercube samples, {len(chosen)} starts polished, "
                   f"{len(restarted)} restarted by valley walks")
        if final and final[0].status == 0:
            return 0, f"global converged (no minimax restart improves the best point): {summary}"
        if run.max_evals is not None and run.nfev >= run.max_evals:
            return 1, f"max_evals {run.max_evals} reached ({summary})"
        return 1, f"the final polish used up its budget ({summary})"

    def _final_share(self, problem) -> float:
        """The share of what the polish leaves that is kept for the final polish: ``final_share``, by
        default 0.25 with user constraints (their polish converges more slowly), else 0.1."""
        share = self.options["final_share"]
        if share is None:
            share = 0.25 if problem.constraints else 0.1
        return float(share)

    def _basins(self, problem, polished: list, start_first: bool) -> list:
        """The start's own polished end (a narrow basin can hold the optimum: docs/optimize-global.md)
        and the ``keep`` best other distinct ends, at least ``basin`` apart (scaled units)."""
        o = self.options
        ends = [r.best for r in polished]
        own = [problem.to_unit(ends[0].x[0])] if ends and start_first else []
        others = [u for u in _distinct(problem, ends, int(o["keep"]) + len(own), float(o["basin"]))
                  if all(np.linalg.norm(u - v) >= float(o["basin"]) for v in own)]
        return own + others[: int(o["keep"])]

    def _journal(self, run: Run):
        """The run's journal of finished tasks (a checkpoint folder was given), or None."""
        if run.checkpoint is None:
            return None
        p = run.problem
        identity = {"method": self.name, "options": {k: repr(v) for k, v in self.options.items()},
                    "seed": run.seed, "max_evals": run.max_evals, "group": p.group,
                    "spacecraft": [p.spacecraft.name,  # and its tree: two descriptions may share a name
                                   task_key(repr(p.spacecraft.parameters), repr(p.spacecraft.bodies))],
                    "objective": p.objective.name, "free": list(p.free), "lower": p.lower.tolist(),
                    "upper": p.upper.tolist(), "start": p.design(p.x0), "ties": dict(p.ties),
                    "constraints": [c.expr for c in p.constraints],
                    "tolerance": None if p.tolerance is None else repr(p.tolerance.document(p.x0[None, :]))}
        return TaskJournal(run.checkpoint, identity, resume=bool(run.resume))

    def _stage(self, run: Run, journal, kind: str, points: list, budget) -> list:
        """Run one stage's tasks (one per point) on the run's executor; absorbed in index order."""
        if not points or (budget is not None and budget < 2):
            return []
        left_time = None if run.max_time is None else max(1e-3, run.max_time - run.elapsed())
        # a restart hands over to an earlier one whose basin its polish reaches (global_tasks.LocalTask.others)
        tasks = [LocalTask(run.problem, np.asarray(u, dtype=float), budget, int(run.seed or 0), kind, k,
                           self.options, left_time,
                           tuple(tuple(float(x) for x in v) for v in points[:k])
                           if kind == "restart" and self.options["handover"] else ())
                 for k, u in enumerate(points)]
        keys = [task_key(kind, k, t.u0.tolist(), budget) for k, t in enumerate(tasks)]
        executor = run.executor or InProcess()
        done: dict = {}
        order = _Absorber(run, done)
        try:
            if journal is None:
                for i, r in executor.map_unordered(run_task, tasks, name=f"global-{kind}"):
                    order(i, r)
            else:
                journal.run(executor, run_task, tasks, keys, name=f"global-{kind}", on_result=order)
        except TaskStopped as stop:
            order.flush_all()
            absorb(run, stop.result)
            if stop.signum:
                run.interrupted = stop.signum
            raise Stop(stop.status, stop.message) from None
        return [done[i] for i in range(len(tasks))]

    def _starts(self, run: Run, u0, b0):
        """Sample the box (a seeded Latin hypercube) and choose distinct starts, the start point first.

        Returns (every point in unit coordinates, the chosen indices into it, the number of samples).
        """
        o = self.options
        n = run.problem.n
        n_samples = int(o["samples"] or 40 * n)
        left = run.remaining()
        if np.isfinite(left):
            n_samples = max(1, min(n_samples, int(left) // 3))
        U = latin_hypercube(run.rng, n_samples, n)
        b = run.evaluate(U, phase="sample")
        allU = np.vstack([u0[None, :], U])
        feas = np.concatenate([b0.feasible, b.feasible])
        sur = np.concatenate([b0.surrogate, b.surrogate])
        vio = np.concatenate([b0.violation, b.violation])
        order = np.lexsort((vio, np.where(feas, sur, np.inf)))
        chosen = [0]  # the start point
        n_starts = int(o["starts"])
        left = run.remaining()
        if np.isfinite(left):  # a small budget screens fewer starts, each at least 300 evaluations
            n_starts = max(1, min(n_starts, int(float(o["polish_share"]) * left / 300) - 1))
        for i in order:
            if len(chosen) > n_starts:
                break
            if all(np.linalg.norm(allU[i] - allU[c]) >= float(o["spacing"]) for c in chosen):
                chosen.append(int(i))
        return allU, chosen, n_samples



class _Absorber:
    """Absorbs task results into the run in index order as they arrive; checks for a stop after each."""

    def __init__(self, run: Run, done: dict):
        self.run, self.done, self.next = run, done, 0

    def __call__(self, i: int, result) -> None:
        self.done[i] = result
        while self.next in self.done:
            absorb(self.run, self.done[self.next])
            self.next += 1
            _notify(self.run)
        self.run.check()
        if self.run.max_iter_reached():
            raise Stop(2, f"max_iter {self.run.max_iter} reached")

    def flush_all(self) -> None:
        """Absorb every finished result (an interrupted stage: index order no longer matters)."""
        for i in sorted(self.done):
            if i >= self.next:
                absorb(self.run, self.done[i])
        self.next = max(self.done, default=-1) + 1


def _notify(run: Run) -> None:
    """Call the run's callback with the best point so far (progress; True stops the run)."""
    run.notify()


def _distinct(problem, ends, k: int, distance: float) -> list[np.ndarray]:
    """The ``k`` best of ``ends`` (one-row batches; feasible first) at least ``distance`` apart, scaled."""
    out: list[np.ndarray] = []
    for e in sorted(ends, key=_merit):
        u = problem.to_unit(e.x[0])
        if all(np.linalg.norm(u - v) >= distance for v in out):
            out.append(u)
        if len(out) == k:
            break
    return out
