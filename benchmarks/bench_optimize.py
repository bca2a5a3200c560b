"""Benchmark: the optimizers at the evaluator's speed (issue 19), beside the general path in the same process.

Every case runs twice in this process: with the small-batch path
(:mod:`ggopt.core.analysis.fastmodal`: generated modal code, one design on Python
floats, the design space validated once) and with it switched off
(``fastmodal.ENABLED = False``), which is the batched general path called
per design -- validation and broadcasting per call, block matrices by a
Kronecker product, BLAS products, numpy's ``eigvals``, as before issue 19.
The same seed gives the same search on both (the same optimum to rounding).
CPU time (``time.process_time``) and wall time are printed with their
ratios, and the machine's load; no timed assertion.

Cases (``--cases``, comma-separated; default all but ``pareto``):

- ``evaluate``: one design through ``ggopt.evaluate("lateral", b_a=...)`` and its ``t_half()``.
- ``problem``: one design through ``Problem.evaluate`` (what every optimizer step calls).
- ``global``: ``ggopt.optimize("lateral", start="A", method="global", seed=0)``, and one batch of
  as many designs as it evaluated. Besides the same search on the general path (the ratio per
  evaluation), the search of the code before its convergence tests (:data:`OLD`: no restart hands
  over, every minimax polish runs all its restarts; the same evaluations as that code, bit for bit),
  on the general path (today's code before issue 19: the total ratio) and on the small-batch path
  (what the fewer evaluations alone gain).
- ``three-axis``: the same for the three-axis group (and ``--constrained``: forced_pitch<=2.5).
- ``pareto``: the default Pareto front of three-axis (minutes on the general path).

Run: ``python benchmarks/bench_optimize.py [--cases evaluate,problem,global,three-axis,pareto]
[--constrained] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import ggopt
from ggopt.core.analysis import fastmodal
from ggopt.optimizers import Problem


#: Issue 19's figures (seconds; the library before it, measured in one process on this 2-core machine,
#: the global searches "14.1 s (9.0 s at low load)", "about 20 s" three-axis): the goals' reference.
ISSUE = {"evaluate": 743e-6, "global lateral": 14.1, "global three-axis": 20.0}

#: The global search's options before its restarts and polishes stopped on their own convergence tests
#: (docs/optimize-global.md, "Convergence"): the same search as that code, evaluation for evaluation.
OLD = {"patience": None, "handover": False, "stall": None}


def _load() -> str:
    try:
        return "load %.2f %.2f %.2f" % os.getloadavg()
    except OSError:  # pragma: no cover
        return "load n/a"


def timed(fn, enabled: bool):
    """(cpu s, wall s, result) of ``fn()`` with the small-batch path on or off."""
    saved = fastmodal.ENABLED
    fastmodal.ENABLED = enabled
    try:
        c, w = time.process_time(), time.perf_counter()
        out = fn()
        return time.process_time() - c, time.perf_counter() - w, out
    finally:
        fastmodal.ENABLED = saved


def per_call(fn, enabled: bool, n: int, rounds: int = 5) -> float:
    """Best-of-rounds CPU seconds per call of ``fn``, interleaving nothing else."""
    best = np.inf
    for _ in range(rounds):
        c, _, _ = timed(lambda: [fn() for _ in range(n)], enabled)
        best = min(best, c / n)
    return best


def report(name: str, fast: tuple, slow: tuple, extra: str = "") -> None:
    (cf, wf), (cs, ws) = fast, slow
    print(f"{name}: {cf:.3f} s CPU ({wf:.3f} s wall); general path {cs:.3f} s CPU ({ws:.3f} s wall); "
          f"ratio {cs / cf:.1f}x CPU, {ws / wf:.1f}x wall{extra}  [{_load()}]", flush=True)


def case_evaluate() -> None:
    values = iter(np.linspace(2.0, 4.0, 1000000))

    def one():
        return ggopt.evaluate("lateral", b_a=float(next(values))).t_half()

    for enabled in (True, False):
        per_call(one, enabled, 50, rounds=1)  # warm up
    fast = per_call(one, True, 2000)
    slow = per_call(one, False, 200)
    print(f"ggopt.evaluate, one lateral design + t_half(): {fast * 1e6:.1f} us CPU; general path "
          f"{slow * 1e6:.1f} us; ratio {slow / fast:.1f}x; vs the issue's {ISSUE['evaluate'] * 1e6:.0f} us: "
          f"{ISSUE['evaluate'] / fast:.1f}x  [{_load()}]", flush=True)


def case_problem() -> None:
    p = Problem("lateral", start="A")
    x = p.x0[None, :]
    fast = per_call(lambda: p.evaluate(x), True, 2000)
    slow = per_call(lambda: p.evaluate(x), False, 200)
    X = p.from_unit(np.random.default_rng(0).random((40, p.n)))
    batch = per_call(lambda: p.evaluate(X), True, 50) / 40
    print(f"Problem.evaluate, one lateral design: {fast * 1e6:.1f} us CPU; general path {slow * 1e6:.1f} us; "
          f"ratio {slow / fast:.1f}x; in a batch of 40: {batch * 1e6:.1f} us per design  [{_load()}]", flush=True)


def case_global(group: str, seed: int, constraints=None) -> None:
    kw = {"constraints": constraints} if constraints else {}
    label = f"global {group} from A, seed {seed}" + (" (forced_pitch<=2.5)" if constraints else "")

    def run(options=None):
        return lambda: ggopt.optimize(group, start="A", method="global", seed=seed, options=options or {}, **kw)

    cf, wf, rf = timed(run(), True)
    cs, ws, rs = timed(run(), False)
    co, wo, ro = timed(run(OLD), False)
    cfo, wfo, rfo = timed(run(OLD), True)
    p = Problem(group, start="A", **kw)
    X = p.from_unit(np.random.default_rng(seed).random((rf.nfev, p.n)))
    cb, wb, _ = timed(lambda: p.evaluate(X), True)
    issue = ISSUE.get(f"global {group}") if not constraints else None
    versus = f"; vs the issue's {issue:g} s: {issue / cf:.1f}x (CPU), {issue / wf:.1f}x (wall)" if issue else ""
    report(label, (cf, wf), (cs, ws),
           f"; {rf.nfev} evaluations (general path {rs.nfev}), one batch of as many {cb:.3f} s CPU "
           f"({cf / cb:.1f}x of it); t_half {rf.t_half!r} / {rs.t_half!r}, status {rf.status} / {rs.status}"
           + versus)
    print(f"  before the convergence tests (options {OLD}), general path: {co:.3f} s CPU ({wo:.3f} s wall), "
          f"{ro.nfev} evaluations, t_half {ro.t_half!r}, status {ro.status}: total ratio {co / cf:.1f}x CPU, "
          f"{wo / wf:.1f}x wall; small-batch path: {cfo:.3f} s CPU ({wfo:.3f} s wall), {rfo.nfev} evaluations "
          f"(ratio {cfo / cf:.2f}x CPU, {rfo.nfev / rf.nfev:.2f}x evaluations)  [{_load()}]", flush=True)


def case_pareto(seed: int) -> None:
    from ggopt.optimizers.pareto import pareto_front

    def run():
        return pareto_front("three-axis", seed=seed)

    cf, wf, ff = timed(run, True)
    cs, ws, fs = timed(run, False)
    report("default Pareto front, three-axis", (cf, wf), (cs, ws),
           f"; evaluations {ff.evaluations} / {fs.evaluations}, points {len(ff.points)} / {len(fs.points)}, "
           f"hypervolume {ff.hypervolume!r} / {fs.hypervolume!r}, converged {ff.converged} / {fs.converged}")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="evaluate,problem,global,three-axis")
    ap.add_argument("--constrained", action="store_true", help="also three-axis with forced_pitch<=2.5")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    cases = [c.strip() for c in a.cases.split(",") if c.strip()]
    print(f"numpy {np.__version__}, {os.cpu_count()} CPUs, OPENBLAS_CORETYPE="
          f"{os.environ.get('OPENBLAS_CORETYPE', '(auto)')}  [{_load()}]", flush=True)
    ggopt.evaluate("lateral", b_a=3.0)  # imports and generated code, once
    if "evaluate" in cases:
        case_evaluate()
    if "problem" in cases:
        case_problem()
    if "global" in cases:
        case_global("lateral", a.seed)
    if "three-axis" in cases:
        case_global("three-axis", a.seed)
        if a.constrained:
            case_global("three-axis", a.seed, [("forced_pitch", "<=", 2.5)])
    if "pareto" in cases:
        case_pareto(a.seed)


if __name__ == "__main__":
    main()
