"""One result type for every method, the evaluation history and atomic output files."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

from scipy.optimize import OptimizeResult as _ScipyResult

from ggopt.configs.files import jsonable, write_text_atomic

__all__ = ["OptimizeResult", "STATUS", "History"]

#: status code -> meaning. ``success`` is True for 0 (the method's own convergence test passed) with a
#: feasible best point; a budget stop (1-3) returns its best point with success False (scipy's convention).
STATUS = {
    0: "converged",
    1: "max_evals reached",
    2: "max_iter reached",
    3: "max_time reached",
    4: "interrupted",
    5: "stopped by the callback",
    6: "stopped by the algorithm (roundoff or failure)",
}


class OptimizeResult(_ScipyResult):
    """The result of :func:`ggopt.optimizers.minimize`, a ``scipy.optimize.OptimizeResult``.

    Attributes
    ----------
    x : ndarray (n,)
        Best free-variable values (physical units), clipped to the bounds.
    fun : float
        The continuous form minimized at ``x`` (e.g. max Re s, 1/rad).
    success : bool
        The best point is feasible and the method's convergence test passed (status 0); a budget
        stop (max_evals, max_iter, max_time) is not a success.
    status : int
        A key of :data:`STATUS`.
    message : str
    nfev, evaluations : int
        Designs evaluated (every row of the history): every design a method asked for, counted
        again when a method asks again for a batch it has just had, which is then not recomputed
        (:meth:`~ggopt.optimizers.base.Run.evaluate_again`). So budgets do not depend on that reuse.
    nit, iterations : int
        Iterations (steepest descent: steps; NLopt: objective calls; global: local iterations).
    njev : int
        Gradient evaluations (steepest descent: mode sensitivities; NLopt LD_: finite-difference batches).
    elapsed : float
        Wall time, seconds.
    group, method, objective : str
    free : tuple of str
    design : dict of str to float
        The best design, every key at full precision.
    objective_value : float
        The registry value of the objective at the best design (t_half: orbits, inf if unstable);
        the nominal value, also with a tolerance.
    t_half : float
        Orbits to half amplitude of the best design's least-damped mode (nominal).
    constraints : dict
        ``expr -> {"name", "op", "limit", "value", "satisfied", "active"}`` at the best design (with a
        tolerance: the worst case over the box, which is what ``feasible`` is judged on).
        ``active``: satisfied with its continuous form within ``ACTIVE_TOL`` (1e-4, relative to
        max(1, abs(limit))) of zero, i.e. it binds at the optimum.
    active_constraints : list of str
        The expressions of the active constraints (the implicit pitch stability included).
    worst_case : dict or None
        With a tolerance: ``t_half_orbits`` and ``objective`` (the worst over the box's points),
        ``tolerance`` (``relative``, ``absolute``, ``half_widths`` at the best design),
        ``points`` (per design), ``sampling``, and ``worst_case_check`` (the denser
        re-evaluation of :meth:`RobustProblem.worst_case_check`). None without a tolerance.
    feasible : bool
    untrusted : int
        Evaluations without a value (NaN objective or constraint: an expensive figure such as
        Floquet's ran out of its budget, docs/simulate.md "Budget"); counted infeasible, never a verdict.
    max_violation : float
        Largest continuous constraint form (0 when feasible).
    start : dict
        ``{"name", "design", "objective", "t_half_orbits", "constraints"}`` of the start point,
        with a tolerance also ``worst_case`` {``t_half_orbits``, ``objective``, ``tolerance``}.
    history : str or None
        Path of the written history.csv.
    path : list of dict
        One record per iteration (steepest descent; the global strategy's polishes).
    seed : int or None
        The seed used (drawn and reported when none was given to a stochastic method).
    log : History
        Every evaluation (an attribute, not a key): ``log.rows()``, ``log.csv_text()``.
    """

    def __repr__(self) -> str:
        if "method" not in self:  # an empty or partial result
            return super().__repr__()
        same = self.objective_value == self.t_half  # the objective is t_half itself
        value = "" if same else f"{self.objective} {self.objective_value:.6g}, "
        verdict = "converged" if self.success else ("not converged" if self.get("feasible", True) else "FAILED")
        return (f"OptimizeResult({self.group}, {self.method}, {verdict}: "
                f"{self.message}; {value}t_half {self.t_half:.6g} orbits, {self.nfev} evaluations, "
                f"{self.nit} iterations, {self.elapsed:.2f} s)")

    def document(self) -> dict:
        """The JSON contract of ``ggopt optimize`` (plain Python types; inf/nan as None)."""
        doc = {
            "group": self.group,
            "method": self.method,
            "objective": self.objective,
            "free": list(self.free),
            "start": self.start,
            "best": {
                "design": self.design,
                "objective": self.objective_value,
                "t_half_orbits": self.t_half,
                "constraints": self.constraints,
                "active_constraints": list(self.get("active_constraints") or []),
                "feasible": self.feasible,
                "max_violation": self.max_violation,
                **({"worst_case": self.worst_case} if self.get("worst_case") else {}),
            },
            "success": self.success,
            "status": self.status,
            "message": self.message,
            "evaluations": self.evaluations,
            **({"untrusted_evaluations": self.untrusted} if self.get("untrusted") else {}),
            "iterations": self.iterations,
            "elapsed_s": self.elapsed,
            "seed": self.seed,
            "history": self.history,
            "path": self.path,
        }
        return jsonable(doc)


class History:
    """Every evaluation of a run, in order: the rows of history.csv.

    Columns: eval (0-based id), phase, iteration, every design key, objective
    (registry value), surrogate (continuous form), t_half_orbits, one column
    per constraint (registry value), violation, feasible (0/1).

    With a tolerance (``robust``), objective, surrogate, the constraint
    columns, violation and feasible are the worst case over the box (what
    the optimizer sees); t_half_orbits stays the nominal design's, and two
    columns follow it: worst_t_half_orbits and nominal_objective.
    """

    def __init__(self, constraint_names: list[str], robust: bool = False, keys=()):
        self.constraint_names = list(constraint_names)
        self.robust = robust
        #: The design keys' columns: the spacecraft description's keys.
        self.keys = list(keys)
        self.columns = (["eval", "phase", "iteration"] + self.keys
                        + ["objective", "surrogate", "t_half_orbits"]
                        + (["worst_t_half_orbits", "nominal_objective"] if robust else [])
                        + self.constraint_names + ["violation", "feasible"])
        self._chunks: list[tuple[str, int, Any]] = []
        self.n = 0

    @property
    def first(self):
        """The first recorded batch (the start point's evaluation), or None before any."""
        return self._chunks[0][2] if self._chunks else None

    def add(self, phase: str, iteration: int, batch) -> None:
        """Record an :class:`~ggopt.optimizers.problem.Evaluated` batch."""
        self._chunks.append((phase, iteration, batch))
        self.n += len(batch)

    def rows(self):
        """Yield each row as a list (floats at full precision)."""
        i = 0
        for phase, it, b in self._chunks:
            for r in range(len(b)):
                yield ([i, phase, it] + [float(b.design[k][r]) for k in self.keys]
                       + [float(b.objective[r]), float(b.surrogate[r]), float(b.t_half[r])]
                       + ([float(b.worst_t_half[r]), float(b.nominal_objective[r])] if self.robust else [])
                       + [float(v) for v in b.constraint_values[r]]
                       + [float(b.violation[r]), int(bool(b.feasible[r]))])
                i += 1

    def csv_text(self) -> str:
        """The CSV text (repr floats round-trip; inf as 'inf')."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.columns)
        for row in self.rows():
            w.writerow([repr(v) if isinstance(v, float) else v for v in row])
        return buf.getvalue()

    def write(self, path: str | Path) -> Path:
        """Write history.csv atomically."""
        return write_text_atomic(path, self.csv_text())
