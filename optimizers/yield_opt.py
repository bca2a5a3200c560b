"""Designing for yield: maximize the yield, or minimize a quantile of an objective, over the spreads.

The spreads are those of :func:`ggopt.optimizers.yield_.design_yield`: each
toleranced key is normal or uniform about the candidate's value (a relative
spread is a fraction of the candidate's own value). Every candidate is
evaluated on the *same* standardized samples (common random numbers: one
scrambled Sobol set from ``seed``), so the objective is a deterministic
function of the design, and differences between candidates are not sampling
noise.

- **Yield** (``target="yield"``). The sample yield is piecewise constant in
  the design, so it is not what is optimized. Each requirement ``j`` has a
  continuous form ``g_j`` (:meth:`ggopt.core.objectives.Objective.constraint`:
  ``<= 0`` exactly where it holds; for a t_half limit, ``max Re s`` against
  ``-ln2 / (2 pi V)``, docs/model.md section 5), plus the implicit stability
  form of an objective that presumes damped modes. Each form is scaled by
  ``s_j``, its standard deviation over the samples at the start design, and a
  sample's margin is ``m = max_j g_j / s_j`` (it passes where ``m <= 0``). The
  smoothed yield is ``mean(logistic(-m / smoothing))`` (``smoothing`` 0.1: the
  logistic's width is a tenth of the margin's spread), and its negative
  logarithm is minimized (the same maximizer, finite far from any pass).
- **Quantile** (``target=("t_half", 0.9)``). The objective is the q-quantile of
  the sampled values as an order statistic: the ``ceil(q N)``-th smallest, the
  least value that a fraction q of the builds do not exceed; an unphysical
  sample counts as +inf. For an objective whose continuous form is a max Re s
  (the t_half family) the order statistic of that form is minimized: t_half is
  an increasing function of max Re s (docs/model.md section 5), so both order
  statistics belong to the same sample and the optimum is the same. Only
  objectives to minimize (``sense "min"``) are accepted.

The method is Nelder-Mead (:func:`scipy.optimize.minimize`, derivative-free,
deterministic) in the free keys scaled to [0, 1] within their bounds, from
the start design with an initial simplex of edge 0.1, ``xatol`` 1e-4. The
result is the evaluated candidate with the best *true* objective on the
optimization samples (the highest sample yield, ties broken by the smoothed
one; or the least quantile), so it is never worse than the start on those
samples. It is then re-checked on fresh samples (``check_seed``, default
``seed + 1``): the yield with Wilson's 95 % interval, and the quantile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import minimize as scipy_minimize

from ggopt.core.objectives import get_objective

from ggopt.execution import Executor, TaskJournal, get_executor, task_key
from .problem import Constraint, OptimizeError, Problem
from .yield_ import (BATCH, SpreadSpec, YieldResult, evaluate_samples, sample_designs,
                     spread_spec, standard_samples, yield_at)
from .yield_ import check_samples as _count
from .yield_ import set_pairs
from ggopt.configs import default_start

__all__ = ["YieldOptimum", "optimize_yield", "order_statistic", "SMOOTHING", "SIMPLEX_EDGE", "XATOL"]

#: Width of the logistic, in units of each margin's spread at the start.
SMOOTHING = 0.1
#: Edge of Nelder-Mead's initial simplex, in the scaled coordinates ([0, 1] over the bounds).
SIMPLEX_EDGE = 0.1
#: Nelder-Mead's absolute tolerance on the scaled coordinates.
XATOL = 1e-4
#: What the optimizer sees for a candidate with no usable value (every sample unphysical or infinite).
_WORST = 1e300


def order_statistic(values: np.ndarray, q: float) -> float:
    """The q-quantile of a sample as an order statistic: its ``ceil(q N)``-th smallest value (nan as +inf).

    Parameters
    ----------
    values : ndarray (N,)
    q : float
        0 < q <= 1.
    """
    v = np.where(np.isnan(values), np.inf, np.asarray(values, dtype=float))
    k = min(len(v), max(1, math.ceil(q * len(v) - 1e-9)))
    return float(np.partition(v, k - 1)[k - 1])


@dataclass(frozen=True)
class YieldOptimum:
    """The design for yield (or for a quantile) and its re-check on fresh samples.

    Attributes
    ----------
    group : str
    target : str
        ``"yield"`` or ``"NAME q=Q"``.
    method : str
        The optimizer and the objective it saw.
    free : tuple of str
    bounds : dict
        key -> (lo, hi).
    samples, seed : int
        The common samples of the optimization.
    distribution : str
    evaluations : int
        Candidate designs evaluated (each on every sample).
    message : str
        Nelder-Mead's own.
    start, optimum : dict
        Every design key; ``*_value`` dicts hold, on the optimization samples,
        ``yield`` (None without requirements), ``quantile`` (None for the yield
        target) and ``objective`` (what the optimizer minimized).
    start_value, optimum_value : dict
    check : YieldResult
        The optimum on ``check_samples`` fresh samples (seed ``check_seed``).
    check_quantile : float or None
        The target quantile on those samples.
    """

    group: str
    target: str
    method: str
    free: tuple
    bounds: dict
    samples: int
    seed: int
    distribution: str
    evaluations: int
    message: str
    start: dict
    optimum: dict
    start_value: dict
    optimum_value: dict
    check: YieldResult = field(repr=False)
    check_quantile: float | None = None

    def document(self) -> dict:
        """The JSON contract (docs/yield.md)."""
        return {"group": self.group, "target": self.target, "method": self.method, "free": list(self.free),
                "bounds": {k: list(v) for k, v in self.bounds.items()}, "samples": self.samples,
                "seed": self.seed, "distribution": self.distribution, "evaluations": self.evaluations,
                "message": self.message, "start": {"design": self.start, **self.start_value},
                "optimum": {"design": self.optimum, **self.optimum_value},
                "check": {**self.check.document(), "quantile": self.check_quantile}}


@dataclass
class _Candidates:
    """Evaluates candidates on the common samples; remembers every one."""

    problem: Problem
    spec: SpreadSpec
    requirements: tuple
    quantile: tuple | None
    z: np.ndarray
    executor: Executor
    batch: int
    smoothing: float
    forms: tuple = ()
    scale: np.ndarray | None = None
    seen: dict = field(default_factory=dict)
    journal: TaskJournal | None = None
    callback: object = None

    def __post_init__(self):
        group = self.problem.group
        forms = [("constraint", get_objective(c.name, group).name, c.op, c.limit) for c in self.requirements]
        stable = {get_objective(c.name, group).requires_stable for c in self.requirements if c.op == "<="}
        forms += [("implicit", g) for g in sorted(s for s in stable if s)]
        if self.quantile is not None:
            obj = get_objective(self.quantile[0], group)
            forms = [("surrogate", obj.name)] if obj.eigen else []
        self.forms = tuple(forms)

    def __call__(self, u: np.ndarray, x: np.ndarray | None = None) -> float:
        """The objective at scaled ``u`` (or at the free values ``x``, exactly: the start)."""
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        key = tuple(u.tolist())
        if key not in self.seen:
            self.seen[key] = self._journaled(key, self.problem.from_unit(u) if x is None else x)
            if self.callback is not None:
                self.callback(len(self.seen), self.best())
        return self.seen[key]["objective"]

    def _journaled(self, key: tuple, x: np.ndarray) -> dict:
        """A candidate's record: from the journal of an interrupted run (with the margins' scales of the
        start, so that the replayed search is the same), else evaluated and journaled."""
        if self.journal is None:
            return self._evaluate(x)
        k = task_key(list(key))
        if self.journal.done(k):
            rec, scale = self.journal.load(k)
            if self.scale is None and scale is not None:
                self.scale = np.asarray(scale)
            return rec
        rec = self._evaluate(x)
        self.journal.record(k, (rec, self.scale))
        return rec

    def _evaluate(self, x: np.ndarray) -> dict:
        p = self.problem
        design = p.design(x)
        keys = self.spec.keys()
        designs, physical = sample_designs(design, self.spec.at(design), keys, self.z, p.spacecraft.parameters)
        names = [c.name for c in self.requirements] + ([self.quantile[0]] if self.quantile else [])
        values, forms = evaluate_samples(p.group, designs, physical, names or ["t_half"], self.forms,
                                         self.executor, self.batch, spacecraft=p.spacecraft)
        out = {"design": design, "yield": None, "quantile": None}
        if self.requirements:
            ok = physical.copy()
            for c in self.requirements:
                ok &= np.asarray(c.satisfied_by(values[get_objective(c.name, p.group).name]), dtype=bool)
            out["yield"] = float(ok.mean())
        if self.quantile is None:
            out["objective"] = self._smoothed(forms)
        else:
            name, q = get_objective(self.quantile[0], p.group).name, self.quantile[1]
            out["quantile"] = order_statistic(values[name], q)
            f = order_statistic(forms[:, 0], q) if self.forms else out["quantile"]
            out["objective"] = f if math.isfinite(f) else _WORST
        return out

    def _smoothed(self, forms: np.ndarray) -> float:
        """``-log mean logistic(-max_j g_j / (smoothing s_j))`` (module docs); s_j fixed at the first call."""
        if self.scale is None:
            self.scale = np.array([_spread_of(forms[:, j]) for j in range(forms.shape[1])])
        with np.errstate(invalid="ignore", over="ignore"):
            m = np.max(forms / self.scale, axis=1) / self.smoothing
            m = np.where(np.isnan(m), np.inf, m)
            log_p = -np.logaddexp(0.0, m)  # log logistic(-m), stable for any m
        top = np.max(log_p)
        if not np.isfinite(top):
            return _WORST
        return float(-(top + np.log(np.mean(np.exp(log_p - top)))))

    def best(self) -> dict:
        """The candidate with the best true objective (module docs)."""
        if self.quantile is None:
            return min(self.seen.values(), key=lambda r: (-r["yield"], r["objective"]))
        return min(self.seen.values(), key=lambda r: (r["quantile"], r["objective"]))


def _spread_of(g: np.ndarray) -> float:
    """A form's scale: its standard deviation over the finite samples (else abs(median), else 1)."""
    g = g[np.isfinite(g)]
    s = float(np.std(g)) if len(g) > 1 else 0.0
    if s > 0:
        return s
    m = float(abs(np.median(g))) if len(g) else 0.0
    return m if m > 0 else 1.0


def _nelder_mead(fun: _Candidates, u0: np.ndarray, max_evals: int) -> str:
    """Minimize ``fun`` over [0, 1]^n from ``u0`` (module docs); returns scipy's message."""
    n = len(u0)
    simplex = [u0.copy()]
    for j in range(n):
        v = u0.copy()
        v[j] = v[j] + SIMPLEX_EDGE if v[j] + SIMPLEX_EDGE <= 1.0 else v[j] - SIMPLEX_EDGE
        simplex.append(v)
    res = scipy_minimize(fun, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * n,
                         options={"maxfev": max_evals, "xatol": XATOL, "fatol": 1e-12,
                                  "initial_simplex": np.array(simplex)})
    return str(res.message)


def _target(quantile, requirements, group: str) -> tuple | None:
    """Validate ``quantile`` (None, or (name, q) of an objective to minimize) and the requirements."""
    for c in requirements:
        why = get_objective(c.name, group).limit_error(c.op, c.limit)
        if why:
            raise OptimizeError(f"requirement {c.expr}: {why}")
    if quantile is None:
        if not requirements:
            raise OptimizeError("requirements = [] is invalid for the yield target; valid: at least one "
                                "NAME<=VALUE or NAME>=VALUE, or a quantile target")
        return None
    name, q = quantile
    obj = get_objective(name, group)
    if obj.sense != "min":
        raise OptimizeError(f"quantile = ({name!r}, {q!r}): {obj.name} is to be maximized; valid: an objective "
                            "to minimize, e.g. t_half")
    if not (isinstance(q, (int, float)) and math.isfinite(q) and 0 < q <= 1):
        raise OptimizeError(f"quantile = ({name!r}, {q!r}): the level is invalid; valid: 0 < Q <= 1")
    return obj.name, float(q)


def optimize_yield(group: str, requirements: Sequence[Constraint] = (), *, quantile: tuple | None = None,
                   start: str | None = None, preset: str | None = None, sets=(),
                   relative: Mapping[str, float] | None = None, absolute: Mapping[str, float] | None = None,
                   free: Sequence[str] | None = None, bounds: Mapping[str, tuple] | None = None,
                   samples: int = 1024, seed: int = 0, check_seed: int | None = None,
                   check_samples: int | None = None, distribution: str = "normal", max_evals: int | None = None,
                   smoothing: float = SMOOTHING, scheduler: str | None = None, workers: int | None = None,
                   batch: int = BATCH, callback=None, checkpoint=None, resume: bool = False) -> YieldOptimum:
    """Maximize the yield, or minimize a quantile of an objective, over the free keys (module docs).

    Parameters
    ----------
    group : str
    requirements : sequence of Constraint
        As :func:`~ggopt.optimizers.yield_.design_yield`; required for the yield target.
    quantile : (str, float), optional
        ``("t_half", 0.9)``: minimize the 0.9-quantile of t_half instead of maximizing the yield.
    start, preset, sets
        The start design (paper keys only), as :func:`~ggopt.optimizers.yield_.design_yield`.
    relative, absolute, distribution
        The spreads, as :func:`~ggopt.optimizers.yield_.design_yield`.
    free, bounds
        As :class:`~ggopt.optimizers.Problem` (default free keys and bounds of the group).
    samples, seed : int
        The common samples of every candidate.
    check_seed, check_samples : int, optional
        The fresh samples of the re-check (default ``seed + 1``, ``samples``).
    max_evals : int, optional
        Candidate designs (default 200 per free key).
    smoothing : float
        The logistic's width (yield target), > 0.
    scheduler, workers, batch
        Where each candidate's sample batches run (:func:`ggopt.execution.get_executor`).
    callback : callable, optional
        ``callback(candidates evaluated, best record so far)`` after each new candidate; the record has
        ``design``, ``yield``, ``quantile`` and ``objective`` on the common samples (for progress, and
        what an interrupted run has).
    checkpoint : path, optional
        A folder: each candidate is journaled in ``checkpoint/.tasks`` (:class:`ggopt.execution.TaskJournal`,
        keyed by its scaled coordinates) as it is evaluated.
    resume : bool
        Continue the interrupted run in ``checkpoint``: Nelder-Mead is deterministic, so it asks the same
        candidates again, which are loaded, not evaluated, and the result is the uninterrupted run's.
        The journal is left in ``checkpoint``; remove it with :func:`ggopt.execution.discard_journal`.

    Returns
    -------
    YieldOptimum
    """
    pairs = set_pairs(sets)
    start = default_start(start, preset, group)  # without one: the spacecraft's own (the paper's A)
    problem = Problem(group, preset, pairs, start=start, free=free, bounds=bounds)
    spec = spread_spec(relative, absolute, distribution, problem.spacecraft)
    n = _count(samples)
    m = _count(n if check_samples is None else check_samples, "check_samples")
    batch = _count(batch, "batch")
    if not (isinstance(smoothing, (int, float)) and math.isfinite(smoothing) and smoothing > 0):
        raise OptimizeError(f"smoothing = {smoothing!r} is invalid; valid: a number > 0")
    reqs = tuple(requirements)
    target = _target(quantile, reqs, problem.group)
    budget = _count(200 * problem.n if max_evals is None else max_evals, "max_evals")
    z = standard_samples(len(spec.keys()), n, seed, distribution)
    journal = None
    if checkpoint is not None:
        sc = problem.spacecraft
        identity = {"kind": "yield-optimize", "group": problem.group,
                    "spacecraft": [sc.name, task_key(repr(sc.parameters), repr(sc.bodies))],
                    "requirements": [c.expr for c in reqs], "target": target, "free": list(problem.free),
                    "lower": problem.lower.tolist(), "upper": problem.upper.tolist(),
                    "start": problem.design(problem.x0), "spreads": [spec.relative, spec.absolute], "samples": n, "seed": int(seed),
                    "distribution": distribution, "max_evals": budget, "smoothing": float(smoothing)}
        journal = TaskJournal(checkpoint, identity, resume=resume)
    with get_executor(scheduler, workers) as ex:
        cands = _Candidates(problem, spec, reqs, target, z, ex, batch, float(smoothing), journal=journal,
                            callback=callback)
        u0 = problem.to_unit(problem.x0)
        cands(u0, problem.x0)
        message = _nelder_mead(cands, u0, budget)
        start_rec = cands.seen[next(iter(cands.seen))]
        best = cands.best()
        check, values = yield_at(problem.group, best["design"], spec, reqs, m,
                                 seed + 1 if check_seed is None else check_seed,
                                 names=[target[0]] if target else [], executor=ex, batch=batch)
    return YieldOptimum(
        group=problem.group, target="yield" if target is None else f"{target[0]} q={target[1]:g}",
        method=_method_text(target, smoothing), free=problem.free,
        bounds={k: (float(lo), float(hi)) for k, lo, hi in zip(problem.free, problem.lower, problem.upper)},
        samples=n, seed=int(seed), distribution=distribution, evaluations=len(cands.seen), message=message,
        start=start_rec["design"], optimum=best["design"], start_value=_values(start_rec),
        optimum_value=_values(best), check=check,
        check_quantile=None if target is None else order_statistic(values[target[0]], target[1]))


def _values(rec: dict) -> dict:
    return {"yield": rec["yield"], "quantile": rec["quantile"], "objective": rec["objective"]}


def _method_text(target, smoothing: float) -> str:
    if target is None:
        return (f"Nelder-Mead on the smoothed yield: mean of logistic(-margin / {smoothing:g}), "
                "margins scaled by their spread at the start")
    return f"Nelder-Mead on the order statistic (ceil(q N)-th smallest) of {target[0]}"
