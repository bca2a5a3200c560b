"""Design yield: the fraction of built spacecraft that meet a requirement, by quasi-Monte Carlo.

Each toleranced key is distributed about its nominal value: normally (the
spread is the standard deviation) or uniformly (the spread is the half-width),
relative (a fraction of abs(nominal)) or absolute (in the key's normalized unit,
docs/model.md section 4). The samples are a scrambled Sobol sequence
(:class:`scipy.stats.qmc.Sobol`, seeded), mapped through the inverse normal CDF
for the normal case, and evaluated in batches of :data:`BATCH` (:func:`ggopt.core.evaluate`
and the objective registry). A sample meets the requirements when every
``NAME<=V`` / ``NAME>=V`` holds literally. A sample outside a key's physical
range (for example a negative rod length) is counted as failing. The yield's
95 % confidence interval is Wilson's score interval. It treats the samples as
independent, which is conservative for a randomized quasi-Monte Carlo sequence.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.stats import norm, qmc

from ggopt.configs import default_start, older_names, parse_set, resolve_design
from ggopt.core import evaluate
from ggopt.core.objectives import compute, get_objective
from ggopt.core.spacecraft.params import suggest

from ggopt.execution import Executor, InProcess, get_executor
from .problem import Constraint, OptimizeError, StabilityConstraint

__all__ = ["BATCH", "SpreadSpec", "YieldResult", "design_yield", "evaluate_batch", "evaluate_samples",
           "sample_designs", "set_pairs", "spread_spec", "standard_samples", "wilson_interval", "yield_at"]


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson's score interval of a binomial proportion (default 95 %).

    Parameters
    ----------
    successes, n : int
        Samples meeting the requirement, and all samples (n >= 1).
    z : float
        The normal quantile of the confidence level (1.96 for 95 %).

    Returns
    -------
    (float, float)
        Lower and upper limit, in [0, 1].
    """
    if n < 1:
        raise OptimizeError(f"samples = {n!r} is invalid; valid: an integer >= 1")
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class YieldResult:
    """The estimated yield.

    Attributes
    ----------
    yield_ : float
        Fraction of samples meeting every requirement.
    interval : (float, float)
        Wilson's 95 % interval.
    samples, passed : int
    per_requirement : dict
        expr -> fraction of samples meeting that requirement alone.
    quantiles : dict
        Objective name -> {"5%", "50%", "95%"} of its sampled values.
    nominal : dict
        The nominal design (every key).
    spreads : dict
        key -> absolute spread (standard deviation or half-width) at the nominal design.
    distribution : str
    seed : int
    """

    yield_: float
    interval: tuple
    samples: int
    passed: int
    per_requirement: dict
    quantiles: dict
    nominal: dict
    spreads: dict
    distribution: str
    seed: int

    def document(self) -> dict:
        return {"yield": self.yield_, "confidence_95": list(self.interval), "samples": self.samples,
                "passed": self.passed, "per_requirement": self.per_requirement, "quantiles": self.quantiles,
                "nominal": self.nominal, "spreads": self.spreads, "distribution": self.distribution,
                "seed": self.seed}


#: Samples per task: the batches are the same in this process and on a cluster, so the results are too.
BATCH = 1024


@dataclass(frozen=True)
class SpreadSpec:
    """The toleranced keys and how each spreads: a fraction of abs(value) or an absolute spread.

    Attributes
    ----------
    relative, absolute : dict
        key -> fraction of abs(value), key -> spread in the key's unit (absolute wins).
    distribution : {"normal", "uniform"}
    spacecraft : Spacecraft
        The description whose keys spread (its order is the samples' columns).
    """

    relative: dict
    absolute: dict
    distribution: str
    spacecraft: object

    def at(self, design: Mapping[str, float]) -> dict:
        """key -> absolute spread at ``design`` (every toleranced key, zeros included)."""
        out = {k: v * abs(float(design[k])) for k, v in self.relative.items() if k not in self.absolute}
        out.update(self.absolute)
        return out

    def keys(self) -> list[str]:
        """The keys that are sampled (a nonzero relative or absolute spread), in a fixed order."""
        return [k for k in self.spacecraft.keys if self.absolute.get(k, self.relative.get(k, 0.0)) > 0]


def spread_spec(relative: Mapping[str, float] | None, absolute: Mapping[str, float] | None,
                distribution: str, spacecraft) -> SpreadSpec:
    """Validate the spreads (known keys, finite, >= 0) and the distribution.

    Parameters
    ----------
    relative, absolute : mapping, optional
        As :func:`design_yield`.
    distribution : {"normal", "uniform"}
    spacecraft : Spacecraft
        Whose design keys may spread.

    Returns
    -------
    SpreadSpec
    """
    if distribution not in ("normal", "uniform"):
        raise OptimizeError(f"distribution = {distribution!r} is invalid; valid: normal, uniform")
    checked = []
    for src in (relative or {}, absolute or {}):
        out = {}
        for k, v in src.items():
            keys = spacecraft.keys
            if k not in keys:
                raise OptimizeError(f"unknown design key '{k}'{suggest(k, keys)} for {spacecraft.name}; "
                                    f"valid: {', '.join(keys)}")
            if not (np.isfinite(v) and v >= 0):
                raise OptimizeError(f"spread of {k} = {v!r} is invalid; valid: a finite number >= 0")
            out[k] = float(v)
        checked.append(out)
    return SpreadSpec(checked[0], checked[1], distribution, spacecraft)


def set_pairs(sets) -> list[tuple[str, float]]:
    """``sets`` (a mapping, (key, value) pairs or ``"KEY=VALUE"`` texts) as (key, value) pairs."""
    items = sets.items() if isinstance(sets, Mapping) else (sets or ())
    return [parse_set(t) if isinstance(t, str) else (t[0], t[1]) for t in items]


def check_samples(samples, what: str = "samples") -> int:
    """``samples`` as an int >= 1, else an OptimizeError naming ``what``."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise OptimizeError(f"{what} = {samples!r} is invalid; valid: an integer >= 1")
    return int(samples)


def standard_samples(d: int, n: int, seed: int, distribution: str) -> np.ndarray:
    """(n, d) standardized perturbations: scrambled Sobol points, through the inverse normal CDF
    (``normal``: standard deviation 1) or mapped to [-1, 1] (``uniform``: half-width 1).

    Parameters
    ----------
    d, n : int
        Toleranced keys and samples.
    seed : int
        Seed of the scrambling (:class:`scipy.stats.qmc.Sobol`).
    distribution : {"normal", "uniform"}
    """
    if d == 0:
        return np.zeros((n, 0))
    u = qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    return norm.ppf(np.clip(u, 1e-12, 1 - 1e-12)) if distribution == "normal" else 2.0 * u - 1.0


def sample_designs(design: Mapping[str, float], spreads: Mapping[str, float], keys: Sequence[str],
                   z: np.ndarray, table: Mapping) -> tuple[dict, np.ndarray]:
    """The sampled designs about ``design`` and which of them are physical.

    Parameters
    ----------
    design : mapping
        The nominal design (every key).
    spreads : mapping
        key -> absolute spread.
    keys : sequence of str
        The sampled keys, the columns of ``z``.
    z : ndarray (n, len(keys))
        Standardized perturbations (:func:`standard_samples`).
    table : mapping of str to Parameter
        The description's parameters (their ranges).

    Returns
    -------
    designs : dict of str to ndarray (n,)
    physical : ndarray of bool (n,)
        Every sampled key inside its physical range (``table``).
    """
    n = len(z)
    designs = {k: np.full(n, float(v)) for k, v in design.items()}
    physical = np.ones(n, dtype=bool)
    for j, k in enumerate(keys):
        designs[k] = float(design[k]) + spreads[k] * z[:, j]
        physical &= np.asarray(table[k].ok(designs[k]), dtype=bool)
    return designs, physical


def evaluate_batch(task: tuple) -> tuple[dict, np.ndarray]:
    """One task: evaluate a batch of physical designs (a pure function of its argument).

    Parameters
    ----------
    task : tuple
        ``(group, designs, names, forms, spacecraft)``: designs a dict of (b,) arrays,
        names the registry objectives to compute, forms a tuple of continuous
        forms, each ``("constraint", name, op, limit)``, ``("implicit", group)``
        (``max Re s + STABILITY_MARGIN``) or ``("surrogate", name)``.

    Returns
    -------
    values : dict of str to ndarray (b,)
    forms : ndarray (b, len(forms))
    """
    group, designs, names, forms, spacecraft = task
    ev = evaluate(group, designs, spacecraft=spacecraft)
    with np.errstate(all="ignore"):
        values = compute(ev, names)
        out = np.empty((len(next(iter(designs.values()))), len(forms)))
        for j, f in enumerate(forms):
            if f[0] == "constraint":
                out[:, j] = get_objective(f[1], group).constraint(ev, f[2], f[3])
            elif f[0] == "implicit":
                out[:, j] = StabilityConstraint(f[1]).form(ev)
            else:
                out[:, j] = get_objective(f[1], group).surrogate(ev)
    return values, out


def evaluate_samples(group: str, designs: Mapping[str, np.ndarray], physical: np.ndarray, names: Sequence[str],
                     forms: Sequence[tuple] = (), executor: Executor | None = None,
                     batch: int = BATCH, *, spacecraft) -> tuple[dict, np.ndarray]:
    """Registry values and continuous forms of the physical samples, in batches of ``batch`` (tasks).

    Parameters
    ----------
    group : str
    designs : mapping of str to ndarray (n,)
    physical : ndarray of bool (n,)
        Unphysical samples are not evaluated: their values are nan, their forms +inf.
    names, forms
        As :func:`evaluate_batch`.
    executor : Executor, optional
        Where the batches run (default: in this process).
    batch : int
        Physical samples per task.
    spacecraft : Spacecraft
        The description the designs are of.

    Returns
    -------
    values : dict of str to ndarray (n,)
    forms : ndarray (n, len(forms))
    """
    n = len(physical)
    names = tuple(get_objective(nm, group).name for nm in names)
    values = {nm: np.full(n, np.nan) for nm in names}
    out = np.full((n, len(forms)), np.inf)
    idx = np.flatnonzero(physical)
    chunks = [idx[i:i + batch] for i in range(0, len(idx), batch)]
    tasks = [(group, {k: v[c] for k, v in designs.items()}, names, tuple(forms), spacecraft) for c in chunks]
    ex = executor or InProcess()
    for c, (vals, f) in zip(chunks, ex.map(evaluate_batch, tasks, name="yield-batch")):
        for nm in names:
            values[nm][c] = vals[nm]
        out[c] = f
    return values, out


def yield_at(group: str, design: Mapping[str, float], spec: SpreadSpec, requirements: Sequence[Constraint],
             samples: int, seed: int, *, names: Sequence[str] = (), executor: Executor | None = None,
             batch: int = BATCH) -> tuple[YieldResult, dict]:
    """The yield of one design (every key given) and the sampled registry values.

    Parameters
    ----------
    group : str
    design : mapping
        The nominal design, every key.
    spec : SpreadSpec
    requirements : sequence of Constraint
        May be empty (then every physical sample passes).
    samples, seed : int
    names : sequence of str
        Further objectives to sample (t_half and the requirements' always are).
    executor : Executor, optional
    batch : int

    Returns
    -------
    (YieldResult, dict of str to ndarray (samples,))
        The values are nan for unphysical samples.
    """
    keys = spec.keys()
    spreads = spec.at(design)
    z = standard_samples(len(keys), samples, seed, spec.distribution)
    sc = spec.spacecraft
    designs, physical = sample_designs(design, spreads, keys, z, sc.parameters)
    wanted = sorted({get_objective(nm, group).name for nm in [c.name for c in requirements] + ["t_half", *names]})
    values, _ = evaluate_samples(group, designs, physical, wanted, executor=executor, batch=batch, spacecraft=sc)
    ok = physical.copy()
    per = {}
    for c in requirements:
        meets = physical & np.asarray(c.satisfied_by(values[get_objective(c.name, group).name]), dtype=bool)
        per[c.expr] = float(meets.mean())
        ok &= meets
    passed = int(ok.sum())
    quant = {}
    for nm in wanted:
        v = values[nm][physical]
        with np.errstate(invalid="ignore"):  # between two infinite values (unstable samples) it is +inf, not nan
            quant[nm] = {q: _quantile(v, f) for q, f in (("5%", 0.05), ("50%", 0.5), ("95%", 0.95))}
    res = YieldResult(yield_=passed / samples, interval=wilson_interval(passed, samples), samples=samples,
                      passed=passed, per_requirement=per, quantiles=quant, nominal=dict(design),
                      spreads={k: spreads[k] for k in spreads}, distribution=spec.distribution, seed=int(seed))
    return res, values


def _quantile(v: np.ndarray, f: float) -> float:
    """np.quantile (linear), +inf where it interpolates between two +inf values."""
    if not len(v):
        return float("nan")
    x = float(np.quantile(v, f))
    return math.inf if math.isnan(x) and not np.isnan(v).any() else x


def design_yield(group: str, requirements: Sequence[Constraint], *, start: str | None = None,
                 spacecraft=None, design=None, relative: Mapping[str, float] | None = None,
                 absolute: Mapping[str, float] | None = None, samples: int = 4096, seed: int = 0,
                 distribution: str = "normal", scheduler: str | None = None, workers: int | None = None,
                 batch: int = BATCH, preset=None, sets=None) -> YieldResult:
    """The yield of a design under manufacturing spreads (module docs).

    Parameters
    ----------
    group : str
    requirements : sequence of Constraint
        Each a registry objective, ``<=`` or ``>=``, and a limit in its unit.
    start, spacecraft, design
        The nominal design, as :func:`ggopt.configs.resolve_design` (``design`` a mapping,
        (key, value) pairs or ``"KEY=VALUE"`` texts); without ``start`` the spacecraft's own
        (:func:`ggopt.configs.default_start`: the paper's A).
    preset, sets : optional
        The older names of ``spacecraft`` and ``design`` (:func:`~ggopt.configs.older_names`).
    relative : mapping, optional
        key -> spread as a fraction of abs(nominal) (0.01: 1 %).
    absolute : mapping, optional
        key -> spread in the key's unit (overrides ``relative`` for that key).
    samples : int
        Sobol points (a power of 2 avoids a balance warning; others are allowed).
    seed : int
        Seed of the scrambling.
    distribution : {"normal", "uniform"}
    scheduler, workers
        Where the sample batches run (:func:`ggopt.execution.get_executor`):
        None in this process, ``"local"`` a Dask LocalCluster of ``workers``
        processes, or a scheduler address. The result is the same.
    batch : int
        Samples per task.

    Returns
    -------
    YieldResult
    """
    preset, sets = older_names(spacecraft, design, preset, sets, OptimizeError)
    resolved = resolve_design(group, preset, default_start(start, preset, group), set_pairs(sets))
    spec = spread_spec(relative, absolute, distribution, resolved.spacecraft)
    n = check_samples(samples)
    batch = check_samples(batch, "batch")
    if not requirements:
        raise OptimizeError("requirements = [] is invalid; valid: at least one NAME<=VALUE or NAME>=VALUE")
    nominal = dict(resolved.design)
    with get_executor(scheduler, workers) as ex:
        res, _ = yield_at(group, nominal, spec, requirements, n, seed, executor=ex, batch=batch)
    return res
