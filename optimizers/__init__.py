"""ggopt.optimizers: pluggable optimizers behind ``ggopt optimize``.

The library API (stable; ``ggopt batch`` and ``ggopt reproduce`` call it)::

    from ggopt.optimizers import Problem, minimize

    problem = Problem("lateral", start="A")                 # validated once
    result = minimize(problem, "steepest-descent", max_iter=12)
    result.t_half, result.design, result.success, result.message
    result.document()                                       # the JSON contract

:class:`Problem` (``ggopt.optimizers.problem``)
    ``Problem(group, spacecraft=None, design=None, *, start=None, objective="t_half",
    constraints=(), free=None, bounds=None, ties=())``. ``spacecraft`` is a
    ``Spacecraft`` built in Python, a description as a mapping, a shipped name or a FILE.toml
    (default: the group's paper preset); ``design`` ``{"b_a": 3.1}`` is laid over its defaults and
    the start (:func:`ggopt.configs.resolve_design`). Every argument is typed; free keys default to the description's (its parameters'
    ``free``) and must enter the group's equations; ``bounds`` ``{"b_a": (1, 10)}``
    override its ``bounds``; ``constraints`` ``[("forced_pitch", "<=", 2.5)]`` or
    :class:`Constraint` objects on registry objectives; ``ties``
    ``{"gamma1": "gamma2"}`` make the first key follow the second (same kind).
    Errors name the parameter (``bounds['b_a']``). The text spellings of the
    command line (``b_a=1:10``, ``forced_pitch<=2.5``, ``gamma1=gamma2``) are
    parsed by :mod:`ggopt.optimizers.text` (``parse_bounds``, ``parse_constraint``,
    ``parse_tie``, ``parse_tolerance``, ``parse_free``).
    ``problem.evaluate(X)`` maps an (N, n) array of free values (physical
    units, order ``problem.free``) to an :class:`Evaluated` batch: ``objective``
    (registry value), ``surrogate`` (its continuous form), ``t_half``,
    ``max_real``, ``constraint_values``, ``g`` (continuous constraint forms,
    <= 0 feasible), ``violation``, ``feasible``. Optimizers minimize the
    continuous forms each objective of :mod:`ggopt.core.objectives` carries,
    never t_half itself (infinite past the stability boundary).

:class:`RobustProblem` (``ggopt.optimizers.robust``)
    ``RobustProblem(problem, tolerance)`` wraps a Problem: ``tolerance`` (``0.01``,
    ``{"gamma2": 0.01}`` or ``(0.01, {"gamma2": 0.005})``) makes every objective and
    constraint value the worst case over the tolerance box of each design
    (centre + 2^n corners; :class:`Tolerance`, :func:`box_points`); then
    ``Evaluated.nominal_objective`` and ``worst_t_half`` hold the nominal
    objective and the worst t_half, and ``robust.worst_case_check(x)``
    re-evaluates one design on a denser grid. :func:`minimize` takes either.

:func:`minimize`
    ``minimize(problem, method="steepest-descent", *, max_evals=None,
    max_iter=None, max_time=None, seed=None, history=None, callback=None,
    options=None) -> OptimizeResult``. ``history`` is a path for history.csv
    (written atomically at the end, also when interrupted); ``result.log``
    holds the same rows in memory. Ctrl-C/SIGTERM
    during a run stop it with the best point so far (``status`` 4).

:class:`OptimizeResult`
    A ``scipy.optimize.OptimizeResult`` with ``x``, ``fun``, ``success``,
    ``status`` (:data:`STATUS`), ``message``, ``nfev``/``evaluations``,
    ``nit``/``iterations``, ``njev``, ``elapsed`` (s), and the domain fields
    ``group``, ``method``, ``objective``, ``free``, ``design`` (every key,
    full precision), ``objective_value``, ``t_half`` (orbits), ``constraints``
    (expr -> name, op, limit, value, satisfied), ``feasible``,
    ``max_violation``, ``start``, ``history`` (path), ``path`` (per-iteration
    records of steepest descent), ``seed``, ``worst_case`` (with a
    tolerance; else None). ``document()`` is the JSON
    contract: ``group``, ``method``, ``objective``, ``free``, ``start``
    {``name``, ``design``, ``objective``, ``t_half_orbits``, ``constraints``},
    ``best`` {``design``, ``objective`` (number), ``t_half_orbits``,
    ``constraints``, ``feasible``, ``max_violation``, and with a tolerance
    ``worst_case`` {``t_half_orbits``, ``objective``, ``tolerance``,
    ``points``, ``sampling``, ``worst_case_check``}}, ``success``,
    ``status``, ``message``, ``evaluations``, ``iterations``, ``elapsed_s``,
    ``seed``, ``history``, ``path``. ``success`` is True when the best point
    is feasible and the run ended normally (converged, or a budget reached:
    ``status`` 0-3 says which). An infeasible problem gives ``success``
    False with the least-infeasible point.

The method registry (:func:`get_method`, case-insensitive; :func:`method_names`)
    ``steepest-descent``: the paper's, with analytic eigenvalue
    sensitivities (left/right eigenvectors) and the min-norm element of the
    convex hull of the active modes' gradients at crossings.
    ``epigraph``: minimize t subject to Re s_i <= t per mode (NLopt LD_SLSQP
    in a moving trust region; analytic mode gradients), exact at crossings.
    ``nlopt:ALGORITHM``: any NLopt algorithm; gradients for LD_ by central
    finite differences; constraints routed through AUGLAG where the
    algorithm has none. ``global``: seeded Latin-hypercube multi-start, each start polished
    as an independent task (``minimize(..., executor=, checkpoint=, resume=)``: on Dask, journaled,
    resumable; :mod:`ggopt.optimizers.global_tasks`) and finished at the coalesced root (the
    recommended method). Each has declared
    :class:`Capabilities` (bounds, constraints, gradient, scope, stochastic);
    a request a method cannot serve is an error before any evaluation, as
    is an unknown option. New methods subclass :class:`Algorithm` (template
    method: implement ``solve(run, u0, b0)``) and use :func:`register`.
"""

from .base import METHODS, Algorithm, Capabilities, Method, Run, Stop, get_method, method_names, minimize, register
from .problem import (
    FEASIBILITY_TOL,
    Constraint,
    Evaluated,
    OptimizeError,
    Problem,
    StabilityConstraint,
)
from .robust import RobustProblem, Tolerance, box_points
from .text import parse_bounds, parse_constraint, parse_free, parse_tie, parse_tolerance
from .result import STATUS, History, OptimizeResult

from . import steepest, nlopt_methods, global_, epigraph, minimax  # noqa: E402,F401  (register the methods)

__all__ = [
    "Problem", "Evaluated", "Constraint", "OptimizeError", "OptimizeResult", "STATUS", "History",
    "minimize", "get_method", "method_names", "METHODS", "Method", "Capabilities", "Algorithm", "Run", "Stop",
    "register", "FEASIBILITY_TOL",
    "StabilityConstraint", "parse_bounds", "parse_constraint", "parse_free", "parse_tie", "parse_tolerance",
    "RobustProblem", "Tolerance", "box_points",
]
