"""Benchmark: why the optimizers evaluate in batches.

Steepest descent evaluates its whole line search (several directions x 10 steps) in one call of
``Problem.evaluate``. This measures that against evaluating the same points one at a time, in the
same process, and prints the ratio (no timed assertion). Run: ``python benchmarks/bench_optimize.py``.
"""

from __future__ import annotations

import time

import numpy as np

from ggopt.optimizers import Problem, minimize


def best_of(fn, repeat=5):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    p = Problem("lateral", start="A")
    rng = np.random.default_rng(0)
    X = p.from_unit(rng.random((40, p.n)))  # one steepest-descent line search: 4 directions x 10 steps
    batched = best_of(lambda: p.evaluate(X))
    looped = best_of(lambda: [p.evaluate(x[None, :]) for x in X])
    print(f"40 lateral designs: batched {batched * 1e3:.2f} ms, one at a time {looped * 1e3:.2f} ms, "
          f"ratio {looped / batched:.1f}x")
    sd = best_of(lambda: minimize(p, "steepest-descent", max_iter=12), repeat=3)
    epi = best_of(lambda: minimize(p, "epigraph", max_evals=300), repeat=3)
    print(f"steepest-descent 12 iterations: {sd:.3f} s; epigraph 300 evaluations: {epi:.3f} s")


if __name__ == "__main__":
    main()
