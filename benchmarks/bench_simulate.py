"""Benchmark of the nonlinear simulation and the Floquet analysis.

In one process, for the paper's spacecraft through the multibody nonlinear
equations (ggopt.core.simulate.group_equations), at rtol 1e-10:

  (a) orbits simulated per second, one three-axis design (7 coordinates);
  (b) design-orbits per second, N three-axis designs stacked in one solve_ivp
      (one vectorized right-hand side), against (c) the same designs one by
      one (a subset of --loop of them, timed and scaled per design);
  (d) the Floquet analysis of one longitudinal design at e = 0.012 (periodic
      solution by shooting and Newton, monodromy, multipliers) against
      (e) ggopt.core.evaluate of the same design (circular-orbit eigenvalues).

The three-axis design is a stable one (b_a 3, bp_a 1.5, gamma1 0.3,
gamma2 1.5, i_hat 0.1: t_half 1.55 orbits), the start its least-damped mode
at 1 degree, scattered designs around it for the batch.

    python benchmarks/bench_simulate.py [--n 100] [--loop 5] [--orbits 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ggopt.configs import load_preset, spacecraft_of
from ggopt.core import evaluate as core_evaluate
from ggopt.core.floquet import floquet
from ggopt.core.linear import design_batch
from ggopt.core.simulate import group_equations, linearize, mode_state, simulate


def evaluate(group, design, **kw):
    """ggopt.core.evaluate on the group's paper preset."""
    return core_evaluate(group, design, spacecraft=spacecraft_of(None, group), **kw)


BASE = dict(b_a=3.0, bp_a=1.5, gamma1=0.3, gamma2=1.5, i_hat=0.1)


def designs(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """N three-axis designs within 5 % of BASE."""
    rng = np.random.default_rng(seed)
    d = dict(load_preset("three-axis").design)
    d.update(BASE)
    out = {k: np.full(n, float(v)) for k, v in d.items()}
    for k in BASE:
        out[k] = out[k] * (1 + 0.05 * rng.uniform(-1, 1, n)) if n > 1 else out[k]
    params, _ = design_batch(spacecraft_of(), out)
    return params


def run(params, orbits, rtol=1e-10):
    eqs, p = group_equations("three-axis", params, spacecraft=spacecraft_of())
    x0 = mode_state(linearize(eqs, p), 0, np.radians(1.0))
    t = time.perf_counter()
    sim = simulate(eqs, p, x0, orbits, rtol=rtol, samples_per_orbit=50)
    return time.perf_counter() - t, sim


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--loop", type=int, default=5)
    ap.add_argument("--orbits", type=float, default=1.0)
    a = ap.parse_args()

    one = designs(1)
    run(one, 0.05)  # warm-up: imports and first calls, not timed
    t1, sim = run(one, a.orbits)
    print(f"(a) one design: {a.orbits:g} orbit(s) in {t1:.2f} s = {a.orbits / t1:.3f} orbits/s "
          f"({sim.nfev} RHS evaluations, tumbled {bool(sim.tumbled[0])})")
    many = designs(a.n)
    tb, simb = run(many, a.orbits)
    rate_b = a.n * a.orbits / tb
    print(f"(b) {a.n} designs stacked: {tb:.2f} s = {rate_b:.3f} design-orbits/s ({simb.nfev} RHS evaluations)")
    tl = 0.0
    for i in range(a.loop):
        ti, _ = run({k: v[i:i + 1] for k, v in many.items()}, a.orbits)
        tl += ti
    rate_c = a.loop * a.orbits / tl
    print(f"(c) one by one: {a.loop} designs in {tl:.2f} s = {rate_c:.3f} design-orbits/s")
    print(f"    batched / one by one: {rate_b / rate_c:.1f}x")

    d = dict(load_preset("etkin-longitudinal").design)
    d.update(b_a=7.0, gamma1=1.0)
    params, _ = design_batch(spacecraft_of(), d)
    eqs, p = group_equations("longitudinal", params, spacecraft=spacecraft_of())
    t = time.perf_counter()
    fl = floquet(eqs, p, 0.012)
    tf = time.perf_counter() - t
    reps = 200
    t = time.perf_counter()
    for _ in range(reps):
        ev = evaluate("longitudinal", d)
    te = (time.perf_counter() - t) / reps
    print(f"(d) Floquet, longitudinal b_a 7 gamma1 1.0, e = 0.012: {tf:.2f} s "
          f"(t_half {fl.t_half[0]:.4f} orbits, {fl.periodic.iterations} Newton iterations)")
    print(f"(e) evaluate, the same design: {te * 1e3:.3f} ms (t_half {ev.t_half()[0]:.4f})")
    print(f"    Floquet / eigenvalues: {tf / te:.0f}x the time")


if __name__ == "__main__":
    main()
