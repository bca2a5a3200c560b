"""The method registry, the algorithm base class and :func:`minimize`.

An algorithm subclasses :class:`Algorithm` and implements
:meth:`Algorithm.solve`; the base class (template method) checks the
capabilities against the problem, runs it inside a :class:`Run` that counts
evaluations, enforces the budgets, keeps the best point and the history,
turns Ctrl-C/SIGTERM into a clean stop, and builds the
:class:`~ggopt.optimizers.result.OptimizeResult`.
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ggopt.core.objectives import get_objective
from ggopt.core.spacecraft.params import suggest

from .problem import FEASIBILITY_TOL, STABILITY_MARGIN, Evaluated, OptimizeError, Problem
from .result import STATUS, History, OptimizeResult

__all__ = ["Capabilities", "Method", "Algorithm", "Run", "Stop", "register", "get_method", "method_names",
           "minimize", "METHODS"]


@dataclass(frozen=True)
class Capabilities:
    """What a method can do.

    Attributes
    ----------
    bounds : bool
        Honors box bounds (every ggopt method does: points are clipped).
    constraints : bool
        Handles inequality constraints.
    gradient : bool
        Uses gradients (and how they are obtained is in the method's docs).
    scope : {"local", "global"}
    stochastic : bool
        Uses random numbers (seeded by ``seed``).
    objectives : str
        ``"any"``, or ``"eigen"`` for max Re s objectives only (t_half family, decay_rate).
    tasks : bool
        Runs independent tasks: on an ``executor`` (a Dask cluster with ``--scheduler``),
        journaled in ``checkpoint`` and resumable with ``resume`` (:mod:`ggopt.execution`).
    """

    bounds: bool = True
    constraints: bool = False
    gradient: bool = False
    scope: str = "local"
    stochastic: bool = False
    objectives: str = "any"
    tasks: bool = False


class Stop(Exception):
    """Raised inside a run to end it; ``status`` is a key of STATUS."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


class LocalStop(Exception):
    """A sub-budget of a run (one local polish) is used up."""


def row_merit(b: Evaluated) -> tuple:
    """Merit of a one-row batch: feasible first by the continuous objective, then by violation
    (the order every local method and task compares points in; :meth:`Run.merit` is its batch form)."""
    return (0, float(b.surrogate[0])) if b.feasible[0] else (1, float(b.violation[0]))


class Run:
    """The state of one optimization run, shared by nested algorithms.

    Algorithms call :meth:`evaluate` (scaled coordinates) and :meth:`iteration`.
    """

    def __init__(self, problem: Problem, method: str, *, max_evals=None, max_iter=None, max_time=None,
                 callback=None, seed=None, executor=None, checkpoint=None, resume=False):
        self.problem = problem
        #: Where a method's independent tasks run (an :class:`~ggopt.execution.Executor`;
        #: None: in this process), and the folder that journals finished tasks (None: none).
        self.executor = executor
        self.checkpoint = checkpoint
        self.resume = resume
        self.method = method
        self.max_evals = max_evals
        self.max_iter = max_iter
        self.max_time = max_time
        self.callback = callback
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.history = History([c.expr for c in problem.constraints], robust=problem.tolerance is not None,
                               keys=problem.keys)
        self.nfev = 0
        self.nit = 0
        self.njev = 0
        self.path: list[dict] = []
        self.phase = method
        self.t0 = time.perf_counter()
        self.interrupted = False
        #: True while the problem evaluates a batch: a signal then ends the evaluation at once
        #: (an expensive objective, such as Floquet's, may take long), the batch discarded.
        self.evaluating = False
        self._limits: list[int] = []
        self.best: Evaluated | None = None
        self._best_key = None
        self._local_key = None
        self.local_best: Evaluated | None = None

    # -- budgets -----------------------------------------------------------
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def check(self) -> None:
        """Raise :class:`Stop` when interrupted or out of time."""
        if self.interrupted:
            name = "SIGTERM" if self.interrupted == signal.SIGTERM else "Ctrl-C"
            raise Stop(4, f"interrupted ({name}): best point so far")
        if self.max_time is not None and self.elapsed() >= self.max_time:
            raise Stop(3, f"max_time {self.max_time:g} s reached")

    def remaining(self) -> float:
        """Evaluations left before the tightest budget (inf when unlimited)."""
        r = float("inf") if self.max_evals is None else self.max_evals - self.nfev
        for lim in self._limits:
            r = min(r, lim - self.nfev)
        return r

    def push_limit(self, n: int) -> None:
        """Open a sub-budget of ``n`` more evaluations (see :class:`LocalStop`)."""
        self._limits.append(self.nfev + int(n))

    def pop_limit(self) -> None:
        self._limits.pop()

    # -- evaluation --------------------------------------------------------
    def merit(self, b: Evaluated) -> np.ndarray:
        """Sort key per row: feasible rows by surrogate, then infeasible ones by violation."""
        return np.where(b.feasible, b.surrogate, 1e300 + 0 * b.surrogate), b.violation

    def evaluate(self, u: np.ndarray, *, phase: str | None = None) -> Evaluated:
        """Evaluate scaled points ``u`` (N, n) in [0, 1]^n; counted, recorded, best tracked.

        Never evaluates more than the budget allows: a batch that would cross
        it is truncated, recorded, and then :class:`Stop` (or :class:`LocalStop`) is raised.
        """
        self.check()
        u = np.atleast_2d(np.asarray(u, dtype=float))
        left = self.remaining()
        if left <= 0:
            self._out_of_evals()
        truncated = len(u) > left
        if truncated:
            u = u[: int(left)]
        self.evaluating = True
        try:
            b = self.problem.evaluate(self.problem.from_unit(u))
        finally:
            self.evaluating = False
        self._record(b, phase)
        if truncated:
            self._out_of_evals()
        return b

    def evaluate_again(self, u: np.ndarray, b: Evaluated, *, phase: str | None = None) -> Evaluated:
        """:meth:`evaluate` of points ``u`` already evaluated as ``b`` (a method asking for the same batch
        twice): counted, recorded and tracked as that call would (the same budget, history and best point),
        without computing them again. A batch that would cross the budget is evaluated by :meth:`evaluate`."""
        self.check()
        if len(b) != len(u) or len(b) > self.remaining():
            return self.evaluate(u, phase=phase)
        self._record(b, phase)
        return b

    def _record(self, b: Evaluated, phase: str | None) -> None:
        """Count, record and track the evaluated batch ``b``. The history keeps it without its core
        evaluation, so a run holds no modal objects (memory; the garbage collector's passes)."""
        bare = b.without_evaluation()
        self.history.add(phase or self.phase, self.nit, bare)
        self.nfev += len(b)
        self._track(bare)

    def _out_of_evals(self):
        if self.max_evals is not None and self.nfev >= self.max_evals:
            raise Stop(1, f"max_evals {self.max_evals} reached")
        raise LocalStop()

    def _track(self, b: Evaluated) -> None:
        one = len(b) == 1
        if one:  # one design (a line search's step): it is the batch's best
            i = 0
        else:
            feas_key, viol = self.merit(b)
            i = int(np.lexsort((viol, feas_key))[0])
        key = (0, float(b.surrogate[i])) if b.feasible[i] else (1, float(b.violation[i]))
        best = self._best_key is None or key < self._best_key
        local = self._local_key is None or key < self._local_key
        if best or local:  # the row without its Evaluation (one row: the batch itself, its arrays shared)
            row = (b if b.evaluation is None else b.without_evaluation()) if one else b.take(slice(i, i + 1))
            if best:
                self._best_key, self.best = key, row
            if local:
                self._local_key, self.local_best = key, row

    def mark(self) -> None:
        """Start tracking a local best (``local_best``) from the next evaluation on."""
        self._local_key = None
        self.local_best = None

    def iteration(self, record: dict | None = None) -> None:
        """Count one iteration, record it in the path, call the callback; enforce max_iter."""
        self.nit += 1
        if record is not None:
            record = {"iteration": self.nit, "evaluations": self.nfev, **record}
            self.path.append(record)
        self.notify()
        self.check()

    def notify(self) -> None:
        """Call the callback with the best point so far (progress); True or StopIteration stops the run."""
        if self.callback is None:
            return
        try:
            stop = self.callback(self.intermediate())
        except StopIteration:
            stop = True
        if stop:
            raise Stop(5, "stopped by the callback")

    def max_iter_reached(self) -> bool:
        return self.max_iter is not None and self.nit >= self.max_iter

    def intermediate(self) -> OptimizeResult:
        """The best point so far (x, fun, design, nfev, nit)."""
        b = self.best
        return OptimizeResult(x=b.x[0].copy(), fun=float(b.surrogate[0]), nfev=self.nfev, nit=self.nit,
                              design=self.problem.design(b.x[0]), objective_value=float(b.nominal_objective[0]),
                              feasible=bool(b.feasible[0]))


class Algorithm:
    """Base class of every method (template method).

    Subclasses set :attr:`capabilities`, :attr:`defaults` (their options and
    default values) and implement :meth:`solve`. Unknown options are an error.
    """

    name = "base"
    capabilities = Capabilities()
    #: option name -> default value
    defaults: dict = {}
    #: default budgets when the caller gives none: (max_evals, max_iter)
    default_budget: tuple = (None, None)

    def __init__(self, **options):
        for k in options:
            if k not in self.defaults:
                valid = ", ".join(self.defaults) or "none"
                raise OptimizeError(f"unknown option '{k}' for method {self.name}{suggest(k, self.defaults)}; "
                                    f"valid: {valid}")
        self.options = {**self.defaults, **options}

    def check(self, problem: Problem) -> None:
        """Raise OptimizeError when the method cannot solve ``problem`` (before any evaluation)."""
        cap = self.capabilities
        if problem.n_constraints and not cap.constraints:
            raise OptimizeError(
                f"method {self.name} does not handle constraints; valid for constraints: global, "
                "nlopt:LN_COBYLA, nlopt:GN_ISRES, or any nlopt algorithm (routed through AUGLAG)"
            )
        if cap.objectives == "eigen" and not problem.eigen_objective:
            raise OptimizeError(
                f"method {self.name} optimizes the damping of the least-damped mode only; objective "
                f"'{problem.objective.name}' needs global or an nlopt method"
            )
        if cap.scope == "global" and not (np.all(np.isfinite(problem.lower)) and np.all(np.isfinite(problem.upper))):
            raise OptimizeError(f"method {self.name} is global and needs finite bounds on every free key")

    def solve(self, run: Run, u0: np.ndarray, b0: Evaluated) -> tuple[int, str]:
        """Minimize from the scaled start ``u0`` (already evaluated: ``b0``); return (status, message).

        Use ``run.evaluate`` for every evaluation and ``run.iteration`` per iteration.
        Raising :class:`Stop` ends the run with the best point so far.
        """
        raise NotImplementedError

    def minimize(self, problem: Problem, *, max_evals=None, max_iter=None, max_time=None, seed=None,
                 history=None, callback=None, executor=None, checkpoint=None, resume=False) -> OptimizeResult:
        """Run the method on ``problem``; see :func:`ggopt.optimizers.minimize`."""
        self.check(problem)
        _check_budget("max_evals", max_evals, int)
        _check_budget("max_iter", max_iter, int)
        _check_budget("max_time", max_time, float)
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise OptimizeError(f"seed = {seed!r} is invalid; valid: an integer >= 0")
        if seed is None and self.capabilities.stochastic:
            seed = int(np.random.SeedSequence().generate_state(1)[0])
        if max_evals is None and max_iter is None:
            max_evals, max_iter = self.default_budget
        run = Run(problem, self.name, max_evals=max_evals, max_iter=max_iter, max_time=max_time,
                  callback=callback, seed=seed, executor=executor, checkpoint=checkpoint, resume=resume)
        restore = _install_signals(run)
        status, message = 0, "converged"
        try:
            try:
                u0 = problem.to_unit(problem.x0)
                b0 = run.evaluate(u0[None, :], phase="start")
                status, message = self.solve(run, u0, b0)
            except Stop as stop:
                status, message = stop.status, stop.message
            except LocalStop:  # pragma: no cover - a method forgot to catch its own sub-budget
                status, message = 1, "evaluation budget used up"
            except KeyboardInterrupt:
                name = "SIGTERM" if run.interrupted == signal.SIGTERM else "Ctrl-C"
                status, message = 4, f"interrupted ({name}): best point so far"
                if run.best is None:  # during the start's evaluation: no point to return
                    raise
        finally:
            restore()
        return _result(run, problem, self.name, status, message, history)


def _check_budget(name, value, kind):
    if value is None:
        return
    bad = isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating))
    if bad or not np.isfinite(value) or value <= 0 or (kind is int and int(value) != value):
        valid = "an integer >= 1" if kind is int else "a number > 0 (seconds)"
        raise OptimizeError(f"{name} = {value!r} is invalid; valid: {valid}")


def _install_signals(run: Run) -> Callable[[], None]:
    """SIGINT/SIGTERM set ``run.interrupted`` (a second SIGINT raises KeyboardInterrupt).

    During an evaluation the signal also raises KeyboardInterrupt there, so a long
    evaluation (an expensive objective) does not delay the stop: the batch being
    evaluated is dropped and the run ends with the best point of the batches before it.
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum, frame):
        if run.interrupted and signum == signal.SIGINT:
            raise KeyboardInterrupt
        run.interrupted = signum  # truthy; which signal decides the exit code (130 or 143)
        if run.evaluating:
            raise KeyboardInterrupt

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}

    def restore():
        for s, h in old.items():
            signal.signal(s, h)

    return restore


def _constraints_doc(problem: Problem, b: Evaluated) -> dict:
    out = {}
    m = len(problem.constraints)
    implicit_ok = all(bool(b.g[0, j] <= FEASIBILITY_TOL) for j in range(m, problem.n_constraints))
    for j, c in enumerate(problem.constraints):
        value = float(b.constraint_values[0, j])
        literal = bool(c.satisfied_by(np.array(value))) or abs(value - c.limit) <= 1e-12 * max(1.0, abs(c.limit))
        ok = bool(b.g[0, j] <= FEASIBILITY_TOL) and literal
        if c.op == "<=" and get_objective(c.name).requires_stable:
            ok = ok and implicit_ok  # no steady state unless the presumed modes decay
        out[c.expr] = {"name": c.name, "op": c.op, "limit": c.limit, "value": value, "satisfied": ok,
                       "active": ok and _active(float(b.g[0, j]), c.limit)}
    for j, imp in enumerate(problem.implicit, start=m):
        ok = bool(b.g[0, j] <= FEASIBILITY_TOL)
        out[imp.label] = {"name": imp.name, "op": "<=", "limit": -STABILITY_MARGIN,
                          "value": float(b.g[0, j] - STABILITY_MARGIN), "satisfied": ok,
                          "active": ok and _active(float(b.g[0, j]), 1.0)}
    return out


#: A satisfied constraint is active when its continuous form g is within this of 0, relative
#: to max(1, |limit|): it binds at the optimum (a multiplier may be positive).
ACTIVE_TOL = 1e-4


def _active(g: float, limit: float) -> bool:
    return bool(abs(g) <= ACTIVE_TOL * max(1.0, abs(limit)))


def _untrusted(run: Run) -> int:
    """Evaluations whose objective or a constraint has no value (NaN: the numerics ran out of their budget,
    e.g. a Floquet search; their continuous forms count them infeasible)."""
    chunks = run.history._chunks
    if not chunks:
        return 0
    bad = np.isnan(np.concatenate([b.objective for _, _, b in chunks]))
    cv = np.concatenate([b.constraint_values for _, _, b in chunks])
    if cv.size:
        bad |= np.isnan(cv).any(axis=1)
    return int(bad.sum())


def _result(run: Run, problem: Problem, method: str, status: int, message: str, history) -> OptimizeResult:
    b = run.best
    start = run.history.first
    feasible = bool(b.feasible[0])
    if not feasible:
        message = (f"no feasible point found ({message}); the least-infeasible point is returned, "
                   f"max violation {float(b.violation[0]):.6g}")
    hist_path = None
    if history is not None:
        hist_path = str(run.history.write(Path(history)))
    worst_case = start_worst = None
    if problem.tolerance is not None:
        worst_case = {"t_half_orbits": float(b.worst_t_half[0]), "objective": float(b.objective[0]),
                      "tolerance": problem.tolerance.document(b.x), "points": problem.points,
                      "sampling": problem.tolerance.sampling, "worst_case_check": problem.worst_case_check(b.x[0])}
        if start is not None:
            start_worst = {"t_half_orbits": float(start.worst_t_half[0]), "objective": float(start.objective[0]),
                           "tolerance": problem.tolerance.document(start.x)}
    res = OptimizeResult(
        # scipy's convention: success means the method's own convergence test passed (status 0), so a
        # budget stop (status 1-3) is not a success even though its best point is returned.
        x=b.x[0].copy(), fun=float(b.surrogate[0]), success=feasible and status == 0, status=status,
        message=message, nfev=run.nfev, evaluations=run.nfev, nit=run.nit, iterations=run.nit, njev=run.njev,
        elapsed=run.elapsed(), group=problem.group, method=method, objective=problem.objective.name,
        free=problem.free, design=problem.design(b.x[0]), objective_value=float(b.nominal_objective[0]),
        t_half=float(b.t_half[0]), constraints=(cons := _constraints_doc(problem, b)), feasible=feasible,
        active_constraints=[k for k, c in cons.items() if c["active"]],
        max_violation=float(b.violation[0]), history=hist_path, path=run.path, seed=run.seed,
        status_text=STATUS[status],
        signal=(int(run.interrupted) if status == 4 and run.interrupted else (2 if status == 4 else None)),
        start={"name": problem.start_label, "design": problem.design(start.x[0]),
               "objective": float(start.nominal_objective[0]), "t_half_orbits": float(start.t_half[0]),
               "constraints": _constraints_doc(problem, start),
               **({"worst_case": start_worst} if start_worst else {})} if start is not None else None,
        worst_case=worst_case, untrusted=_untrusted(run),
    )
    object.__setattr__(res, "log", run.history)  # an attribute, not a key of the result dict
    return res


# -- registry -----------------------------------------------------------------
@dataclass(frozen=True)
class Method:
    """A registered method: its name, capabilities, description and class."""

    name: str
    capabilities: Capabilities
    description: str
    factory: Callable[..., "Algorithm"]


METHODS: dict[str, Method] = {}
_PREFIXES: dict[str, Callable[[str], Method]] = {}


def register(cls: type) -> type:
    """Class decorator: register an :class:`Algorithm` subclass under ``cls.name``."""
    METHODS[cls.name.lower()] = Method(cls.name, cls.capabilities, (cls.__doc__ or "").strip().splitlines()[0], cls)
    return cls


def register_prefix(prefix: str, resolver: Callable[[str], Method]) -> None:
    """Register a family of methods named ``prefix:NAME`` (e.g. ``nlopt:LN_COBYLA``)."""
    _PREFIXES[prefix.lower()] = resolver


def method_names() -> list[str]:
    """Registered method names, with the families as ``prefix:ALGORITHM``."""
    return list(m.name for m in METHODS.values()) + [f"{p}:ALGORITHM" for p in _PREFIXES]


def get_method(name: str) -> Method:
    """Look a method up by name, case-insensitively (``nlopt:ln_cobyla`` works)."""
    key = name.strip().lower()
    if key in METHODS:
        return METHODS[key]
    prefix, sep, rest = key.partition(":")
    if sep and prefix in _PREFIXES:
        return _PREFIXES[prefix](name.strip().partition(":")[2])
    raise OptimizeError(f"unknown method '{name}'{suggest(key, list(METHODS))}; valid: {', '.join(method_names())}")


def minimize(problem: Problem, method: str = "steepest-descent", *, max_evals: int | None = None,
             max_iter: int | None = None, max_time: float | None = None, seed: int | None = None,
             history=None, callback=None, options: dict | None = None, executor=None, checkpoint=None,
             resume: bool = False) -> OptimizeResult:
    """Minimize ``problem`` with a registered method.

    Parameters
    ----------
    problem : Problem
    method : str
        A name of :func:`method_names`, case-insensitive: ``steepest-descent``,
        ``epigraph``, ``global``, or ``nlopt:ALGORITHM``.
    max_evals, max_iter : int, optional
        Budgets; the run stops at the first reached. With neither, the method's default.
    max_time : float, optional
        Seconds of wall time.
    seed : int, optional
        Seeds every random number (numpy default_rng, nlopt.srand). A stochastic
        method without a seed draws one and reports it in ``result.seed``.
    history : path, optional
        Write every evaluation there as CSV (atomically) at the end, also when interrupted.
    callback : callable, optional
        ``callback(intermediate_result)`` after each iteration; returning True
        (or raising StopIteration) stops the run.
    options : dict, optional
        Method options; unknown ones are an error.
    executor : Executor, optional
        Where the independent tasks of a method that has them (``global``) run
        (:func:`ggopt.execution.get_executor`); default in this process.
        The result is the same wherever they run.
    checkpoint : path, optional
        A folder where such a method journals its finished tasks (``DIR/.tasks``).
    resume : bool
        Continue the journal in ``checkpoint`` of an interrupted run with the same
        inputs: finished tasks are loaded, not recomputed, and the result is that of
        an uninterrupted run.

    Returns
    -------
    OptimizeResult
    """
    m = get_method(method)
    algo = m.factory(**(options or {}))
    return algo.minimize(problem, max_evals=max_evals, max_iter=max_iter, max_time=max_time, seed=seed,
                         history=history, callback=callback, executor=executor, checkpoint=checkpoint,
                         resume=resume)
