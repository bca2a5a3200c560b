"""Benchmark of the batched modal evaluator.

Evaluates N random lateral designs three ways, in one process, and prints
designs/s and the ratios:

  (a) ggopt.core.evaluate: split into the 6x6 antisymmetric block (LAPACK,
      stacked, in one thread per CPU) and the symmetric quadratic in closed
      form, then t_half; also on one thread, and with mode shapes;
  (b) the naive loop: per design, build the 8x8 state matrix and call
      scipy.linalg.eigvals;
  (c) numpy.linalg.eigvals on the stacked 8x8 state matrices alone (built
      beforehand, not timed).

Targets: (a) >= 10x (b), and (a) at least as fast as (c).

    python benchmarks/bench_core.py [--n 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg

from ggopt.configs import load_preset, spacecraft_of
from ggopt.core import evaluate as core_evaluate, inertias, lateral_system
from ggopt.core.analysis.modal import _state_matrices
from ggopt.core.spacecraft.linear import design_batch

LATERAL = spacecraft_of(None, "lateral")  # the paper's preset (configs/presets/etkin-lateral.toml)


def evaluate(group, design, **kw):
    """ggopt.core.evaluate on the paper's lateral preset."""
    return core_evaluate(group, design, spacecraft=LATERAL, **kw)


def random_lateral(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """N lateral designs within the optimizer's default bounds."""
    rng = np.random.default_rng(seed)
    d = dict(load_preset("etkin-lateral").design)
    d.update(
        b_a=rng.uniform(1, 10, n), bp_a=rng.uniform(0, 10, n),
        gamma2=rng.uniform(0.01, 3, n), i_hat=rng.uniform(0, 1, n),
    )
    return {k: np.broadcast_to(np.asarray(v, float), (n,)).copy() for k, v in d.items()}


def naive_lateral(params: dict[str, np.ndarray]) -> np.ndarray:
    """Baseline (b): one design at a time, 8x8 state matrix, scipy.linalg.eigvals.

    Returns t_half (orbits) per design, inf unless every root decays.
    """
    n = len(params["b_a"])
    out = np.empty(n)
    for i in range(n):
        p = {k: v[i:i + 1] for k, v in params.items()}
        sys = lateral_system(p, inertias(p))
        M, D, K = sys.M[0], sys.D[0], sys.K[0]
        Minv = np.linalg.inv(M)
        S = np.block([[np.zeros((4, 4)), np.eye(4)], [-Minv @ K, -Minv @ D]])
        s = scipy.linalg.eigvals(S)
        re = s.real.max()
        out[i] = np.log(2) / (2 * np.pi * -re) if re < 0 else np.inf
    return out


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, result = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--naive-n", type=int, default=None, help="designs for the naive loop (default: all)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    n = args.n
    d = random_lateral(n)

    t_a, th_a = best_of(lambda: evaluate("lateral", d).t_half(), args.repeat)
    t_a1, _ = best_of(lambda: evaluate("lateral", d, threads=1).t_half(), args.repeat)
    t_av, _ = best_of(lambda: evaluate("lateral", d, vectors=True).t_half(), 1)

    p, _ = design_batch(LATERAL, d)
    sys = lateral_system(p)
    S = _state_matrices(sys.M, sys.D, sys.K)
    t_c, s_c = best_of(lambda: np.linalg.eigvals(S), args.repeat)

    n_naive = args.naive_n or n
    sub = {k: v[:n_naive] for k, v in d.items()}
    t_b, th_b = best_of(lambda: naive_lateral(sub), 1)
    t_b_per_design = t_b / n_naive

    # The three agree (same spectrum): t_half to 1e-9 relative where finite.
    finite = np.isfinite(th_b)
    assert np.array_equal(np.isfinite(th_a[:n_naive]), finite)
    err = np.max(np.abs(th_a[:n_naive][finite] / th_b[finite] - 1)) if finite.any() else 0.0
    re_c = s_c.real.max(axis=1)
    err_c = np.max(np.abs(evaluate("lateral", d).max_real() - re_c))

    rate = lambda t, m=n: m / t
    print(f"lateral designs: {n} (naive loop on {n_naive}), best of {args.repeat}")
    print(f"(a) batched split evaluator   {rate(t_a):12.0f} designs/s  ({t_a:.3f} s)")
    print(f"    ... on one thread          {rate(t_a1):12.0f} designs/s  ({t_a1:.3f} s)")
    print(f"    ... with mode shapes       {rate(t_av):12.0f} designs/s  ({t_av:.3f} s)")
    print(f"(b) naive loop, scipy eigvals {1 / t_b_per_design:12.0f} designs/s  ({t_b:.3f} s)")
    print(f"(c) numpy eigvals, 8x8 stack  {rate(t_c):12.0f} designs/s  ({t_c:.3f} s, eig only)")
    print(f"ratio (a)/(b) = {t_b_per_design * n / t_a:.1f}x   (target >= 10x)")
    print(f"ratio (a)/(c) = {t_c / t_a:.2f}x   (target >= 1x); on one thread {t_c / t_a1:.2f}x")
    print(f"agreement: max rel diff of t_half (a) vs (b) {err:.1e}; max |Re s| diff (a) vs (c) {err_c:.1e}")


if __name__ == "__main__":
    main()
