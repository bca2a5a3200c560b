"""The independent pieces of ``global``, as tasks (docs/optimize-global.md).

A task is :func:`run_task` of a :class:`LocalTask`: a pure function of the
problem, a start point (scaled coordinates), an evaluation budget, the run's
seed and the task's index. It runs in a :class:`~ggopt.optimizers.base.Run`
of its own, whose random numbers come from
``numpy.random.default_rng(SeedSequence([seed, stage, index]))``, so its result does not
depend on what else ran, nor where: in this process or on a Dask worker
(:mod:`ggopt.execution`) it is the same, bit for bit, and a journal
of finished tasks lets an interrupted run resume to the same result.

Kinds of task:

- ``polish``: one start fully polished: steepest descent (at most
  ``polish_iter`` steps), then the epigraph form, then the minimax polish
  (for a max Re s objective; otherwise the ``local`` NLopt methods).
- ``restart``: from a polished end, polish again (epigraph, coalescence,
  minimax), walk the valley of coalesced roots
  (:func:`~ggopt.optimizers.valley.valley_walk`) and polish where it leads
  lower, at most ``hops`` times. Its own convergence tests: a walk finds no
  lower point, or its best point comes within ``basin`` of the start of an
  earlier restart of the stage (``others``: that basin is the earlier restart's).
- ``final``: the minimax polish of the best point, restarted until a whole
  round of restarts no longer improves it (the run's convergence test).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .coalesce import CoalescePolish
from .base import LocalStop, Run, Stop, _install_signals, get_method, row_merit as _key
from .epigraph import Epigraph
from .minimax import MinimaxPolish
from .problem import Evaluated, Problem
from .steepest import SteepestDescent
from .valley import valley_walk

__all__ = ["LocalTask", "TaskResult", "TaskStopped", "run_task", "absorb"]

#: stage name -> its number in the task's seed sequence
STAGES = {"polish": 1, "restart": 2, "final": 3}


@dataclass(frozen=True)
class LocalTask:
    """What one task needs (picklable).

    Attributes
    ----------
    problem : Problem
    u0 : ndarray, shape (n,)
        The start, scaled coordinates [0, 1]^n.
    budget : int or None
        Evaluations the task may use (None: 4000).
    seed : int
        The run's seed.
    kind : str
        ``polish``, ``restart`` or ``final``.
    index : int
        The task's index within its stage.
    options : dict
        The global strategy's options.
    max_time : float or None
        Seconds the task may run (only with the run's ``max_time``).
    others : tuple of tuple of float
        A restart's hand-over points: the starts (scaled coordinates) of the
        stage's earlier restarts. Its best point coming within ``basin`` of one
        of them (after a method of its polish or a move of the epigraph's trust
        region) ends it (status 0): the earlier restart walks from that basin.
    """

    problem: Problem
    u0: np.ndarray
    budget: int | None
    seed: int
    kind: str
    index: int
    options: dict = field(default_factory=dict)
    max_time: float | None = None
    others: tuple = ()

    @property
    def label(self) -> str:
        return f"{self.kind}-{self.index + 1}"


@dataclass
class TaskResult:
    """The outcome of one task: its best point and everything the run records.

    Attributes
    ----------
    best : Evaluated
        The task's best point (one row; feasible first).
    chunks : list of (phase, iteration, Evaluated)
        Every evaluation, in order (without the core evaluations).
    nfev, nit, njev : int
        Evaluations, iterations, gradient evaluations.
    path : list of dict
        Iteration records (steepest descent).
    status : int
        0: the task ended on its own convergence test (``message`` says which); 1: its budget
        was used up.
    message : str
    """

    best: Evaluated
    chunks: list
    nfev: int
    nit: int
    njev: int
    path: list
    status: int
    message: str


class TaskStopped(Exception):
    """A task stopped by an interruption or the run's max_time: not finished, never journaled.

    Attributes
    ----------
    result : TaskResult
        What it did so far (its evaluations count).
    status : int
        4 (interrupted) or 3 (max_time).
    """

    def __init__(self, result: TaskResult, status: int, message: str, signum=None):
        super().__init__(message)
        self.result, self.status, self.message, self.signum = result, status, message, signum


def run_task(task: LocalTask) -> TaskResult:
    """Run one task in a run of its own (module docstring); the result depends on ``task`` only.

    Parameters
    ----------
    task : LocalTask

    Returns
    -------
    TaskResult

    Raises
    ------
    TaskStopped
        When interrupted (Ctrl-C, SIGTERM in this process) or out of the run's time.
    """
    budget = 4000 if task.budget is None else int(task.budget)
    run = Run(task.problem, "global", max_evals=max(1, budget), max_time=task.max_time,
              seed=task_seed(task))
    run.rng = np.random.default_rng(_sequence(task))
    restore = _install_signals(run)  # in-process only (the main thread); a no-op on a worker
    status, message = 0, f"{task.label}: converged"
    try:
        u = np.clip(np.asarray(task.u0, dtype=float), 0.0, 1.0)
        b = run.evaluate(u[None, :], phase=task.label)
        _KINDS[task.kind](run, task, u, b)
    except Stop as stop:
        status, message = stop.status, stop.message
    except LocalStop:
        status, message = 1, f"{task.label}: budget used up"
    except _Converged as done:
        message = str(done)
    except KeyboardInterrupt:
        status, message = 4, "interrupted (Ctrl-C): best point so far"
    finally:
        restore()
    result = _result(run, status, message)
    if status in (3, 4):
        raise TaskStopped(result, status, message, run.interrupted or None)
    return result


def _sequence(task: LocalTask) -> np.random.SeedSequence:
    return np.random.SeedSequence([int(task.seed), STAGES[task.kind], int(task.index)])


def task_seed(task: LocalTask) -> int:
    """The task's integer seed (for ``nlopt.srand``), drawn from ``SeedSequence([seed, stage, index])``;
    the task's ``run.rng`` is ``default_rng`` of that sequence itself."""
    return int(_sequence(task).generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def _result(run: Run, status: int, message: str) -> TaskResult:
    # the batches without their Evaluation (memory, pickling to a worker); the arrays shared, not copied
    chunks = [(phase, it, b.without_evaluation()) for phase, it, b in run.history._chunks]
    return TaskResult(best=run.best, chunks=chunks, nfev=run.nfev, nit=run.nit, njev=run.njev, path=run.path,
                      status=status, message=message)


class _Converged(Exception):
    """A task's own convergence test passed inside a chain (the message says which)."""


def _chain(run: Run, task: LocalTask, u, b, methods, phase: str):
    """Run ``methods`` one after the other from ``u``, each from the best point so far.

    Raises _Converged when, after a method or a move of the epigraph's trust region, the best point
    is within ``basin`` of one of the task's hand-over points (``task.others``)."""
    for algo in methods:
        if isinstance(algo, Epigraph) and task.others:
            algo.after_move = lambda v: _handover(task, v, "a move of the epigraph's trust region")
        try:
            if isinstance(algo, SteepestDescent):
                saved = run.max_iter
                run.max_iter = run.nit + int(task.options.get("polish_iter", 150))
                try:
                    algo.solve(run, u, b, phase=phase)
                finally:
                    run.max_iter = saved
            else:
                algo.solve(run, u, b, phase=phase)
        except Stop as stop:
            if stop.status != 2:  # a steepest descent's step limit ends that method only
                raise
        b = run.best
        u = run.problem.to_unit(b.x[0])
        _handover(task, u, str(getattr(algo, "name", type(algo).__name__)))
    return u, b


def _handover(task: LocalTask, u, after: str) -> None:
    """End a restart whose polish reached the basin of an earlier restart's start (``task.others``)."""
    basin = float(task.options.get("basin", 0.03))
    for j, v in enumerate(task.others):
        if np.linalg.norm(np.asarray(u) - np.asarray(v)) < basin:
            raise _Converged(f"{task.label}: converged into the basin of restart-{j + 1} (after {after}, within "
                             f"basin {basin:g} of its start, from where restart-{j + 1} walks)")


def local_methods(problem: Problem, local, patience=None, stall=None) -> tuple[list, list]:
    """(polish methods, re-polish methods): ``local`` names NLopt or other local methods to use instead;
    ``patience`` and ``stall``: the re-polish's minimax and coalescence convergence tests
    (:class:`~ggopt.optimizers.minimax.MinimaxPolish`, :class:`~ggopt.optimizers.coalesce.CoalescePolish`)."""
    if local is not None:
        names = [local] if isinstance(local, str) else list(local)
        out = [get_method(str(name)).factory() for name in names]
        return out, out
    if problem.eigen_objective:
        return ([SteepestDescent(), Epigraph(), CoalescePolish(), MinimaxPolish()],
                [Epigraph(), CoalescePolish(stall=stall), MinimaxPolish(patience=patience)])
    from .nlopt_methods import NLoptAlgorithm

    return [NLoptAlgorithm("LN_COBYLA")], [NLoptAlgorithm("LN_COBYLA")]


def _polish(run: Run, task: LocalTask, u, b):
    first, _ = local_methods(run.problem, task.options.get("local"))
    _chain(run, task, u, b, first, task.label)


def _restart(run: Run, task: LocalTask, u, b):
    """Valley walks out of a shallow optimum, each followed by a polish where it leads lower."""
    problem = run.problem
    _, again = local_methods(problem, task.options.get("local"), task.options.get("patience"),
                             task.options.get("stall"))
    if not problem.eigen_objective or task.options.get("local") is not None:
        _chain(run, task, u, b, again, task.label)
        return
    u, b = _chain(run, task, u, b, again, task.label)
    hops = int(task.options.get("hops", 6))
    for hop in range(hops):
        leads = valley_walk(run, u, b, phase=f"{task.label}:valley", halvings=int(task.options.get("halvings", 1)))
        if not leads:
            raise _Converged(f"{task.label}: converged (the valley walk from its polished end, hop {hop + 1}, "
                             "finds no lower point)")
        u, b = _chain(run, task, leads[0], run.evaluate(leads[0][None, :], phase=task.label), again, task.label)
    raise _Converged(f"{task.label}: {hops} valley walks (the hop limit), each led lower")


def _final(run: Run, task: LocalTask, u, b):
    """Minimax restarts (``patience``: :class:`MinimaxPolish`) from the best point until a whole round no longer improves it."""
    if run.problem.eigen_objective and task.options.get("local") is None and not run.problem.constraints:
        # (with user constraints the restarts' epigraph polish has been run; the final keeps its budget
        # for the convergence test)
        _chain(run, task, u, b, [Epigraph()], task.label)
    polish = MinimaxPolish(restarts=4, patience=task.options.get("patience"))
    tol = float(polish.options["ftol_rel"])
    while True:
        before = _key(run.best)
        if run.problem.eigen_objective and task.options.get("local") is None:
            CoalescePolish(stall=task.options.get("stall")).solve(run, run.problem.to_unit(run.best.x[0]),
                                                                  run.best, phase=task.label)
        polish.solve(run, run.problem.to_unit(run.best.x[0]), run.best, phase=task.label)
        after = _key(run.best)
        if after[0] == before[0] and before[1] - after[1] <= tol * max(1e-300, abs(before[1])):
            return


_KINDS = {"polish": _polish, "restart": _restart, "final": _final}


def absorb(run: Run, result: TaskResult, phase_prefix: str = "") -> None:
    """Add a task's evaluations, iterations and path to the parent ``run`` (its best point tracked).

    Parameters
    ----------
    run : Run
        The parent run.
    result : TaskResult
    phase_prefix : str
        Prepended to the task's phases in the history.
    """
    base_it, base_ev = run.nit, run.nfev
    for phase, it, b in result.chunks:
        run.history.add(phase_prefix + phase, base_it + it, b)
        run.nfev += len(b)
        run._track(b)
    run.njev += result.njev
    run.nit += result.nit
    for rec in result.path:
        run.path.append({**rec, "iteration": base_it + rec["iteration"], "evaluations": base_ev + rec["evaluations"]})
