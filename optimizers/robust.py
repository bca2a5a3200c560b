"""Designing to a tolerance: a wrapper around a :class:`~ggopt.optimizers.problem.Problem`.

``RobustProblem(problem, tolerance)`` (or ``ggopt.optimize(..., tolerance=...)``,
``ggopt optimize --tolerance``): every free key may be off by a half-width,
``REL * abs(value)`` (relative) or an absolute ``{KEY: ABS}`` (which overrides the
relative one for that key). Each design is then evaluated at a set of perturbed
designs (:func:`box_points`): the centre and the 2^n corners of the box of the n
toleranced keys (n <= 6), or for n > 6 the centre, the 2n face centres and the
distinct corners of a fixed 64-point Latin hypercube (seed 0) -- deterministic.
Tied keys follow their leader; perturbed values are clipped to the physical range
of each key (its ``[parameters]`` min and max: i_hat >= 0, b_a > 0, ...; a body's
principal moment at most the sum of the other two), not to the optimizer's
bounds. The objective, its continuous form and every constraint (registry value
and continuous form) are the worst over these points (one batch of N * points
designs of the wrapped problem), so every method optimizes the worst case. The
corners are a sampling, not a guarantee: the largest Re s over a box need not be
at a corner (near a coalescence of roots it often is not), so
:meth:`RobustProblem.worst_case_check` re-evaluates the best design on a denser
set (a 5-level grid, 5^n points, or 2000 seeded random points plus the box points
when 5^n > 4096) and the result reports it.

The wrapped problem is the nominal one, unchanged: the wrapper has its
coordinates, bounds, objective and constraints (every attribute it does not
define is the problem's) and replaces only the evaluation.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ggopt.core.spacecraft.linear import inertia_keys

from .problem import FEASIBILITY_TOL, Evaluated, OptimizeError, Problem, _design_key, _number

__all__ = ["RobustProblem", "Tolerance", "box_points", "CHECK_ROUNDING", "FULL_CORNERS", "SUBSET_CORNERS"]

#: Rounding allowance of :meth:`RobustProblem.worst_case_check` (relative, and absolute on violations).
CHECK_ROUNDING = 1e-9

#: Up to this many toleranced keys, every corner of the box is evaluated.
FULL_CORNERS = 6
#: Above FULL_CORNERS, this many corners (a fixed Latin hypercube, seed 0) besides the face centres.
SUBSET_CORNERS = 64


def box_points(n: int) -> tuple[np.ndarray, str]:
    """The perturbation pattern of an n-key tolerance box, in units of the half-widths.

    Parameters
    ----------
    n : int
        The number of toleranced keys (the box's dimensions), >= 0.

    Returns
    -------
    Z : ndarray (p, n), entries in {-1, 0, 1}
        Row 0 is the centre (zeros). For n <= :data:`FULL_CORNERS` the other
        rows are the 2^n corners; above, the 2n face centres (+-1 on one key)
        and the distinct corners nearest to a :data:`SUBSET_CORNERS`-point
        Latin hypercube (``numpy.random.default_rng(0)``; before duplicates
        are dropped every key is at -1 and +1 equally often), so the set is
        deterministic.
    sampling : str
        Its description, e.g. ``"centre + 16 corners"``.
    """
    if n == 0:
        return np.zeros((1, 0)), "centre only (no toleranced key)"
    if n <= FULL_CORNERS:
        corners = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
        return np.vstack([np.zeros((1, n)), corners]), f"centre + {len(corners)} corners"
    faces = np.vstack([np.eye(n), -np.eye(n)])
    rng = np.random.default_rng(0)
    k = SUBSET_CORNERS
    u = (rng.random((k, n)) + np.arange(k)[:, None]) / k
    for j in range(n):
        u[:, j] = u[rng.permutation(k), j]
    corners = np.unique(np.where(u < 0.5, -1.0, 1.0), axis=0)
    return (np.vstack([np.zeros((1, n)), faces, corners]),
            f"centre + {2 * n} face centres + {len(corners)} Latin-hypercube corners (seed 0)")


@dataclass(frozen=True, eq=False)
class Tolerance:
    """A manufacturing tolerance box around each design.

    Attributes
    ----------
    relative : float
        Half-width as a fraction of each free key's value (0: none).
    absolute : dict of str to float
        Absolute half-widths (key's unit) of single keys; they override ``relative``.
    keys : tuple of str
        The free keys with a nonzero half-width (the box's dimensions).
    columns : tuple of int
        Their columns in the problem's free vector.
    pattern : ndarray (p, len(keys))
        :func:`box_points`: the centre first.
    sampling : str
    """

    relative: float
    absolute: dict
    keys: tuple
    columns: tuple
    pattern: np.ndarray = field(repr=False)
    sampling: str = ""

    @property
    def points(self) -> int:
        """Perturbed designs per design (the centre included)."""
        return len(self.pattern)

    def half_widths(self, x: np.ndarray) -> np.ndarray:
        """(N, len(keys)) half-widths at free values ``x`` (N, n), in the keys' units."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        h = np.empty((len(x), len(self.keys)))
        for i, (k, j) in enumerate(zip(self.keys, self.columns)):
            h[:, i] = self.absolute[k] if k in self.absolute else self.relative * np.abs(x[:, j])
        return h

    def document(self, x: np.ndarray | None = None) -> dict:
        """``{"relative", "absolute", "half_widths" (at x, when given)}``."""
        doc = {"relative": self.relative, "absolute": dict(self.absolute)}
        if x is not None:
            doc["half_widths"] = {k: float(v) for k, v in zip(self.keys, self.half_widths(x)[0])}
        return doc


def tolerance_box(problem: Problem, spec) -> Tolerance:
    """The tolerance box of ``problem``'s free keys: a relative half-width and absolute ones.

    Parameters
    ----------
    problem : Problem
    spec : float, mapping key -> float, or (float or None, mapping)
        ``0.01`` puts every free key off by +-1 % of its value, ``{"gamma2": 0.01}``
        gives one key an absolute half-width (overriding the relative one),
        ``(0.01, {"gamma2": 0.005})`` both.
    """
    if isinstance(spec, str):
        raise OptimizeError(f"tolerance = {spec!r} is text; valid: a number, a mapping key -> half-width, "
                            "or (relative, mapping) (parse text with ggopt.optimizers.text)")
    if isinstance(spec, Mapping):
        rel, absolute = None, spec
    elif isinstance(spec, (tuple, list)) and len(spec) == 2 and (spec[1] is None or isinstance(spec[1], Mapping)):
        rel, absolute = spec[0], spec[1] or {}
    else:
        rel, absolute = spec, {}
    if rel is not None:
        rel = _number(rel, "tolerance (relative)")
        if not (math.isfinite(rel) and 0 <= rel < 1):
            raise OptimizeError(f"tolerance = {rel:g}: the relative tolerance must be >= 0 and < 1; "
                                "valid: 0 <= REL < 1, e.g. 0.01 for +-1 %")
    checked: dict[str, float] = {}
    for k, v in absolute.items():
        what = f"tolerance[{k!r}]"
        _design_key(k, what, problem.table)
        x = _number(v, what)
        if not (math.isfinite(x) and x >= 0):
            raise OptimizeError(f"{what} = {x:g}: the half-width of {k} must be >= 0 and finite")
        if k in problem.ties:
            raise OptimizeError(f"{what} = {x:g}: {k} follows {problem.ties[k]} (ties[{k!r}]); "
                                f"give the tolerance of {problem.ties[k]}")
        if k not in problem.free:
            raise OptimizeError(f"{what} = {x:g}: {k} is not free; valid: the free keys {', '.join(problem.free)}")
        checked[k] = x
    rel = rel or 0.0
    cols = [j for j, k in enumerate(problem.free) if checked.get(k, rel) > 0]
    pattern, sampling = box_points(len(cols))
    return Tolerance(rel, checked, tuple(problem.free[j] for j in cols), tuple(cols), pattern, sampling)


class RobustProblem:
    """A :class:`Problem` designed to a tolerance: each design's values are the worst case over its box.

    Parameters
    ----------
    problem : Problem
        The nominal problem (its free keys, bounds, objective and constraints).
    tolerance : float, mapping key -> float, or (float or None, mapping)
        See :func:`tolerance_box`.

    Notes
    -----
    Every attribute the wrapper does not define (``free``, ``lower``, ``x0``,
    ``objective``, ``from_unit``, ...) is the wrapped problem's; :meth:`evaluate`
    gives the worst case (module docstring).
    """

    def __init__(self, problem: Problem, tolerance):
        if not isinstance(problem, Problem):
            raise OptimizeError(f"problem = {problem!r} is not a Problem; valid: ggopt.Problem(...)")
        #: The nominal problem.
        self.problem = problem
        #: The box (:class:`Tolerance`).
        self.tolerance: Tolerance = tolerance_box(problem, tolerance)

    def __getattr__(self, name):
        if name.startswith("__") or name in ("problem", "tolerance"):  # copies and pickles: not yet set
            raise AttributeError(name)
        return getattr(self.problem, name)

    def __repr__(self) -> str:
        return f"RobustProblem({self.problem!r}, tolerance={self.tolerance.points} points)"

    @property
    def points(self) -> int:
        """Designs evaluated per design: the tolerance box's points."""
        return self.tolerance.points

    def evaluate(self, x: np.ndarray) -> Evaluated:
        """Each design of an (N, n) batch ``x`` (clipped to bounds) as the worst case over its box's points.

        One batch of N * :attr:`points` designs of the wrapped problem.
        """
        x = np.clip(np.atleast_2d(np.asarray(x, dtype=float)), self.problem.lower, self.problem.upper)
        b = self.problem._evaluate(self.perturb(x).reshape(-1, self.problem.n))
        return self._worst(x, b, self.tolerance.points)

    def perturb(self, x: np.ndarray, pattern: np.ndarray | None = None) -> np.ndarray:
        """The perturbed designs of an (N, n) batch: shape (N, p, n), the centre first.

        ``pattern`` (p, k) in [-1, 1] (default the tolerance's box points) is in
        units of the half-widths of the k toleranced keys. Values are clipped to
        each key's physical range (its min and max; a body inertia to at most the sum
        of the other two), not to the bounds.
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        tol, pr = self.tolerance, self.problem
        Z = tol.pattern if pattern is None else np.asarray(pattern, dtype=float)
        X = np.repeat(x[:, None, :], len(Z), axis=1)
        if tol.keys:
            cols = list(tol.columns)
            X[:, :, cols] += tol.half_widths(x)[:, None, :] * Z[None, :, :]
            for k, j in zip(tol.keys, cols):
                prm = pr.table[k]
                lo = np.nextafter(prm.lo, np.inf) if prm.lo_open else prm.lo
                X[:, :, j] = np.minimum(np.maximum(X[:, :, j], lo), prm.hi)
            # principal moments of a body: each at most the sum of the other two (core design_batch)
            for body in inertia_keys(pr.spacecraft):
                for k in body:
                    if k in tol.keys:
                        j = pr.free.index(k)
                        others = [X[:, :, pr.free.index(o)] if o in pr.free else pr.base_design[o]
                                  for o in body if o != k]
                        X[:, :, j] = np.minimum(X[:, :, j], others[0] + others[1])
        return X

    def _worst(self, x: np.ndarray, b: Evaluated, p: int) -> Evaluated:
        """Reduce an evaluated (N * p) batch of perturbed designs to each design's worst case."""
        N = len(x)

        def r(a, how=np.max):
            return how(np.asarray(a).reshape((N, p) + np.shape(a)[1:]), axis=1)

        pr = self.problem
        sense_max = pr.objective.sense == "max"
        cvals = np.empty((N, len(pr.constraints)))
        for j, c in enumerate(pr.constraints):
            cvals[:, j] = r(b.constraint_values[:, j], np.max if c.op == "<=" else np.min)
        g = r(b.g)
        violation = np.maximum(0.0, g.max(axis=1)) if g.shape[1] else np.zeros(N)
        centre = slice(0, None, p)
        return Evaluated(
            x=x, design=pr.designs(x), objective=r(b.objective, np.min if sense_max else np.max),
            surrogate=r(b.surrogate), t_half=b.t_half[centre], max_real=b.max_real[centre],
            constraint_values=cvals, g=g, violation=violation, feasible=violation <= FEASIBILITY_TOL,
            evaluation=b.evaluation, nominal_objective=b.objective[centre], worst_t_half=r(b.t_half),
        )

    def worst_case_check(self, x: np.ndarray, *, levels: int = 5, max_grid: int = 4096, n_random: int = 2000,
                         seed: int = 0) -> dict:
        """Re-evaluate one design's tolerance box densely (the box points are only a sampling).

        Parameters
        ----------
        x : ndarray (n,)
            Free values (physical units).
        levels : int
            Grid levels per toleranced key (5: -1, -0.5, 0, 0.5, 1 half-widths).
        max_grid : int
            Largest grid; above it ``n_random`` uniform points (``default_rng(seed)``)
            and the box points are used instead.

        Returns
        -------
        dict
            ``sampling`` (text), ``points``, ``t_half_orbits`` (worst t_half),
            ``objective`` (worst registry value), ``max_violation`` (of the
            continuous constraint forms), ``feasible`` (every point, up to
            :data:`CHECK_ROUNDING`), and ``exceeds_box_points`` (True when the
            dense set found a worse t_half, objective or violation than the box
            points by more than :data:`CHECK_ROUNDING`, relative; the grid holds
            the box points).
        """
        k = len(self.tolerance.keys)
        if k == 0:
            Z, sampling = np.zeros((1, 0)), "the centre (no toleranced key)"
        elif levels ** k <= max_grid:
            Z = np.array(list(itertools.product(np.linspace(-1.0, 1.0, levels), repeat=k))).reshape(-1, k)
            sampling = f"{levels}-level grid over the box ({levels}^{k} points)"
        else:
            Z = np.vstack([self.tolerance.pattern, np.random.default_rng(seed).uniform(-1.0, 1.0, (n_random, k))])
            sampling = f"the box points + {n_random} uniform random points (seed {seed})"
        pr = self.problem
        x = np.clip(np.asarray(x, dtype=float).reshape(1, -1), pr.lower, pr.upper)
        dense = self._worst(x, pr._evaluate(self.perturb(x, Z)[0]), len(Z))
        box = self.evaluate(x)
        sense_max = pr.objective.sense == "max"

        def worse(a, b):  # a is worse than b beyond rounding
            return bool(a > b + CHECK_ROUNDING * max(1.0, abs(b))) if np.isfinite(b) else False

        worse_obj = (worse(-dense.objective[0], -box.objective[0]) if sense_max
                     else worse(dense.objective[0], box.objective[0]))
        return {
            "sampling": sampling, "points": len(Z), "t_half_orbits": float(dense.worst_t_half[0]),
            "objective": float(dense.objective[0]), "max_violation": float(dense.violation[0]),
            "feasible": bool(dense.violation[0] <= CHECK_ROUNDING),
            "exceeds_box_points": bool(worse(dense.worst_t_half[0], box.worst_t_half[0]) or worse_obj
                                       or dense.violation[0] > box.violation[0] + CHECK_ROUNDING),
        }
