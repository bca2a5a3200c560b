"""``global``: the recommended strategy, seeded multi-start with local polish."""

from __future__ import annotations

import numpy as np

from .base import Algorithm, Capabilities, LocalStop, Run, get_method, register
from .epigraph import Epigraph
from .problem import OptimizeError
from .nlopt_methods import NLoptAlgorithm
from .steepest import SteepestDescent

__all__ = ["GlobalStrategy", "latin_hypercube"]


def latin_hypercube(rng: np.random.Generator, n_points: int, n_dims: int) -> np.ndarray:
    """A Latin-hypercube sample of [0, 1]^n_dims: one point per stratum of every axis."""
    u = (rng.random((n_points, n_dims)) + np.arange(n_points)[:, None]) / n_points
    for j in range(n_dims):
        u[:, j] = u[rng.permutation(n_points), j]
    return u


@register
class GlobalStrategy(Algorithm):
    """Seeded Latin-hypercube multi-start with local polish: the recommended method.

    1. Sample ``samples`` points (default 40 per free variable) by Latin
       hypercube in the scaled box, with ``numpy.random.default_rng(seed)``,
       and evaluate them in one batch (phase ``sample``).
    2. Take the ``starts`` best (default 6; feasible first by the continuous
       objective, then by least violation), at least ``spacing`` (scaled
       units, 0.15) apart, plus the start point.
    3. Screen each with a short local polish, sharing ``screen`` (0.4) of
       the budget: for a max Re s objective, steepest descent (kink-aware,
       at most ``polish_iter`` = 400 iterations; with constraints by
       feasible directions) followed by NLopt LN_NELDERMEAD (LN_COBYLA with
       constraints); for other objectives NLopt LN_COBYLA alone. ``local``
       names one NLopt algorithm to use instead.
    4. Continue the start point's screened end and the ``keep`` (2) best
       other screened points with the rest of the budget (default 40000
       evaluations in all), in equal shares.

    The result is the best point of all phases; with the same seed the run
    is identical. An iteration is one local iteration (a steepest-descent
    step or an NLopt objective call).
    """

    name = "global"
    capabilities = Capabilities(bounds=True, constraints=True, gradient=True, scope="global", stochastic=True)
    defaults = {"samples": None, "starts": 6, "spacing": 0.15, "polish_iter": 400, "screen": 0.4, "keep": 2,
                "local": None}
    default_budget = (40000, None)

    def _locals(self, problem):
        """(screening methods, final methods)."""
        local = self.options["local"]
        if local is not None:
            names = [local] if isinstance(local, str) else list(local)
            out = []
            for name in names:
                m = get_method(str(name))
                if m.capabilities.scope != "local":
                    raise OptimizeError(f"global: local method '{name}' is not a local method")
                out.append(m.factory())
            return out, out
        if problem.eigen_objective:
            return [SteepestDescent()], [Epigraph()]
        return [NLoptAlgorithm("LN_COBYLA")], [NLoptAlgorithm("LN_COBYLA")]

    def check(self, problem) -> None:
        super().check(problem)
        self._locals(problem)  # validates the 'local' option

    def solve(self, run: Run, u0, b0, phase=None):
        o = self.options
        problem = run.problem
        n = problem.n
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
        for i in order:
            if len(chosen) > int(o["starts"]):
                break
            if all(np.linalg.norm(allU[i] - allU[c]) >= float(o["spacing"]) for c in chosen):
                chosen.append(int(i))
        screen, final = self._locals(problem)
        # stage 1: screen every start with a short polish (a share of `screen` of the budget)
        left = run.remaining()
        share = int(float(o["screen"]) * left / len(chosen)) if np.isfinite(left) else None
        ends = []
        for k, i in enumerate(chosen):
            end = self._polish(run, screen, allU[i], f"polish-{k + 1}", share)
            if end is not None:
                ends.append(end)
        # stage 2: continue the start's screened end and the `keep` best others with the rest
        start_end = ends[:1]
        ends.sort(key=lambda e: (0 if e.feasible[0] else 1, float(e.surrogate[0]) if e.feasible[0]
                                 else float(e.violation[0])))
        best_ends = []
        for e in start_end + ends:
            u = problem.to_unit(e.x[0])
            if all(np.linalg.norm(u - v) >= 1e-3 for v in best_ends):
                best_ends.append(u)
            if len(best_ends) == int(o["keep"]) + len(start_end):
                break
        for k, u in enumerate(best_ends):
            left = run.remaining()
            share = int(left // (len(best_ends) - k)) if np.isfinite(left) else None
            self._polish(run, final, u, f"final-{k + 1}", share)
        if run.max_iter_reached():
            return 2, f"max_iter {run.max_iter} reached"
        if run.max_evals is not None and run.nfev >= run.max_evals:
            return 1, f"max_evals {run.max_evals} reached"
        return 0, (f"global: {n_samples} Latin-hypercube samples, {len(chosen)} starts screened and "
                   f"{len(best_ends)} (the start's among them) polished further "
                   f"({' + '.join(a.name for a in screen)}, then {' + '.join(a.name for a in final)})")

    def _polish(self, run: Run, locals_, u, phase, budget):
        """Polish from ``u`` with at most ``budget`` evaluations; return the local best (or None)."""
        if budget is None:
            budget = 4000
        if budget < 2 or run.max_iter_reached():
            return None
        run.push_limit(budget)
        run.mark()
        try:
            bu = run.evaluate(u[None, :], phase=phase)
            for algo in locals_:
                if isinstance(algo, SteepestDescent):
                    stop_at = run.nit + int(self.options["polish_iter"])
                    saved, run.max_iter = run.max_iter, stop_at if run.max_iter is None else min(stop_at, run.max_iter)
                    try:
                        algo.solve(run, u, bu, phase=phase)
                    finally:
                        run.max_iter = saved
                else:
                    algo.solve(run, u, bu, phase=phase)
                bu = run.local_best
                u = run.problem.to_unit(bu.x[0])
        except LocalStop:
            pass
        finally:
            run.pop_limit()
        return run.local_best
