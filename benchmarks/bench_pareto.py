"""Benchmark: ggopt's epsilon-constraint front against pymoo's NSGA-II at the same evaluations.

Both fronts are scored by hypervolume against one reference point (ggopt's default:
1.1 x the worst of each objective on ggopt's front), with pymoo's indicator
(``pymoo.indicators.hv.HV``) and, for ggopt's, with ggopt's own exact 2-D
formula as a cross-check. NSGA-II (population 40, seeded) gets exactly as many
design evaluations as ggopt's front used; its designs must be stable (constraint
max Re s + 1e-6 <= 0, docs/model.md section 1). Needs the ``bench`` extra
(``pip install "ggopt[bench]"``). No timed assertion.

Run: ``python benchmarks/bench_pareto.py [--group longitudinal|three-axis] [--points 41]
[--seed 0] [--anchor-evals N] [--evals-per-point N] [--batch 4] [--nsga-seeds 0,1,2] [--png FILE]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def nsga2_front(group: str, n_evals: int, seed: int, pop: int = 40, start: str = "A"):
    """NSGA-II's final non-dominated set (F: (k, 2) of t_half, forced_pitch) after ``n_evals`` evaluations,
    over the same free keys and base design (``start``) as ggopt's front."""
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem as MooProblem
    from pymoo.optimize import minimize as moo_minimize

    from ggopt.core import evaluate
    from ggopt.core.objectives import compute
    from ggopt.optimizers import Problem

    p = Problem(group, start=start)

    class Front(MooProblem):
        def __init__(self):
            super().__init__(n_var=p.n, n_obj=2, n_ieq_constr=1, xl=p.lower, xu=p.upper)

        def _evaluate(self, X, out, *args, **kwargs):
            b = p.evaluate(X)
            v = compute(evaluate(group, p.designs(X), spacecraft=p.spacecraft), ["t_half", "forced_pitch"])
            F = np.column_stack([v["t_half"], v["forced_pitch"]])
            out["F"] = np.where(np.isfinite(F), F, 1e6)
            out["G"] = (b.max_real + 1e-6)[:, None]

    res = moo_minimize(Front(), NSGA2(pop_size=pop), ("n_evals", int(n_evals)), seed=seed, verbose=False)
    F = np.atleast_2d(res.F) if res.F is not None else np.zeros((0, 2))
    return F[np.all(F < 1e5, axis=1)], int(res.algorithm.evaluator.n_eval)


def _args(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--group", default="longitudinal")
    ap.add_argument("--start", default=None)
    ap.add_argument("--points", type=int, default=41)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--anchor-evals", type=int, default=10000)
    ap.add_argument("--evals-per-point", type=int, default=1000)
    ap.add_argument("--batch", type=int, default=4, help="levels per adaptive round")
    ap.add_argument("--nsga-seeds", default=None, help="NSGA-II seeds, comma-separated (default: --seed)")
    ap.add_argument("--png", help="also draw ggopt's front beside NSGA-II's (first seed) to this PNG")
    return ap.parse_args(argv)


def main(argv=None) -> None:
    from pymoo.indicators.hv import HV

    from ggopt.optimizers.pareto import hypervolume_2d, pareto_front

    a = _args(argv)
    start = a.start or ("fig5" if a.group == "longitudinal" else "A")
    t = time.perf_counter()
    front = pareto_front(a.group, start=start, points=a.points, seed=a.seed, anchor_evals=a.anchor_evals,
                         evals_per_point=a.evals_per_point, batch=a.batch)
    t_ours = time.perf_counter() - t
    F = np.array([pt.values for pt in front.points])
    ref = np.array(front.reference)
    hv = HV(ref_point=ref)
    ours = float(hv(F))
    print(f"{a.group}, start {start}, reference point (t_half, forced_pitch) = ({ref[0]:.6g}, {ref[1]:.6g})")
    print(f"ggopt epsilon-constraint: {len(F)} points, {front.evaluations} evaluations, {t_ours:.1f} s, "
          f"hypervolume {ours:.6g} (pymoo HV), {hypervolume_2d(F, ref):.6g} (ggopt's exact 2-D)")
    print("ggopt front (t_half, forced_pitch): " + ", ".join(f"({x:.4g}, {y:.4g})" for x, y in F))
    seeds = [int(x) for x in (a.nsga_seeds or str(a.seed)).split(",")]
    first = None
    for seed in seeds:
        t = time.perf_counter()
        G, n_moo = nsga2_front(a.group, front.evaluations, seed, start=start)
        t_moo = time.perf_counter() - t
        first = G if first is None else first
        theirs = float(hv(G)) if len(G) else 0.0
        print(f"pymoo NSGA-II (pop 40, seed {seed}): {len(G)} points, {n_moo} evaluations, {t_moo:.1f} s, "
              f"hypervolume {theirs:.6g}; ratio ggopt / NSGA-II: "
              + (f"{ours / theirs:.4f}" if theirs > 0 else "NSGA-II found no stable design"))
    inside = first[np.all(first < ref, axis=1)]
    print(f"NSGA-II (seed {seeds[0]}) inside the reference: "
          + ", ".join(f"({x:.4g}, {y:.4g})" for x, y in inside[np.argsort(inside[:, 0])]))
    free = [g for g in inside if not np.any(np.all(F <= g, axis=1))]  # not weakly dominated by ggopt's front
    print(f"of these, {len(free)} not dominated by ggopt's front"
          + (f", t_half {min(g[0] for g in free):.4g} to {max(g[0] for g in free):.4g}" if free else ""))
    if a.png:
        from pathlib import Path

        from ggopt.cli.pareto import _plot

        _plot(front, a.group, None, Path(a.png), compare=(f"NSGA-II, same evaluations (seed {seeds[0]})", first))


if __name__ == "__main__":
    main()
