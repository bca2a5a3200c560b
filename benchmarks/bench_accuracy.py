"""Benchmark of the accuracy check on the evaluator's hot path (issue 20 item 1).

``ggopt.core.analysis.modal.accuracy_check`` runs on every eigen-solved block of every evaluation: one
Newton step on det(M s^2 + D s + K) at the least-damped root and a determinant test of M. This
measures, in one process, ``ggopt.core.evaluate`` (and its generated fast path) with the check against
the same evaluation with the check (``inaccurate_designs``) replaced by a no-op (the previous code path), for N random designs of each group at a
large batch and at the optimizers' small batches, and prints the time per design and the ratio.

    python benchmarks/bench_accuracy.py [--n 20000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from ggopt.configs import load_preset
from ggopt.core import evaluate


def random_designs(group: str, n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """N designs within the optimizer's default bounds (docs/guide/optimize.md)."""
    rng = np.random.default_rng(seed)
    preset = {"longitudinal": "etkin-longitudinal", "lateral": "etkin-lateral", "three-axis": "three-axis"}[group]
    d = dict(load_preset(preset).design)
    d.update(b_a=rng.uniform(1, 10, n), bp_a=rng.uniform(0, 10, n), gamma1=rng.uniform(0.01, 3, n),
             gamma2=rng.uniform(0.01, 3, n), i_hat=rng.uniform(0, 1, n))
    return {k: np.broadcast_to(np.asarray(v, float), (n,)).copy() for k, v in d.items()}


def _no_check(systems, modes):
    return None, {}


def best_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; CPU time (process_time), best of {args.repeat}, interleaved; threads=1")
    print(f"{'group':13s} {'batch':>6s} {'designs':>8s} {'with check':>14s} {'without':>14s} {'ratio':>7s}")
    from ggopt.core.analysis import evaluate as ev_module

    real = ev_module.inaccurate_designs
    for group in ("longitudinal", "lateral", "three-axis"):
        big = random_designs(group, args.n)
        for batch in (args.n, 10, 1):
            k = max(1, min(args.n, 2000 if batch < 100 else args.n) // batch)  # calls of `batch` designs
            chunks = [{key: v[i * batch:(i + 1) * batch] for key, v in big.items()} for i in range(k)]

            def run():
                for c in chunks:
                    evaluate(group, c, threads=1)

            with_check = without = float("inf")
            for _ in range(args.repeat):  # interleaved: a change of the machine's load hits both alike
                ev_module.inaccurate_designs = real
                with_check = min(with_check, best_time(run, 1))
                ev_module.inaccurate_designs = _no_check
                without = min(without, best_time(run, 1))
            ev_module.inaccurate_designs = real
            n = k * batch
            print(f"{group:13s} {batch:6d} {n:8d} {1e6 * with_check / n:11.2f} us {1e6 * without / n:11.2f} us "
                  f"{with_check / without:7.3f}")


if __name__ == "__main__":
    main()
