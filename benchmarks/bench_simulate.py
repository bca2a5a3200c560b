"""Benchmark of the nonlinear simulation and the Floquet analysis: compiled path against the numpy path.

In one process, for the paper's three-axis spacecraft through the multibody
nonlinear equations (ggopt.core.analysis.simulate.group_equations), rtol 1e-10, the
compiled kernels (ggopt.core.analysis.compiled, numba) against the numpy reference
path (ggopt.core.analysis.compiled.use(False): core/spacecraft/multibody.py's vectorized numpy
equations driven by scipy.integrate.solve_ivp):

  (a) one orbit of one design;
  (b) N designs (one orbit each): design-orbits per second, simulate's compiled
      path (the lanes kernel, ggopt.core.analysis.lanes: the designs side by side,
      each with its own steps; one process, one core) against the numpy equations
      stacked in one solve_ivp (run over --numpy-orbits and scaled); then the same
      batch with simulate's default threads (automatic: the CPUs this process may
      use, one per 32 designs at most) or --threads N groups at once, one thread
      each: wall time on as many cores, CPU summed over them; --rounds rounds
      alternate the three, each timed by its best round;
  (c) one Floquet evaluation, t_half_elliptic at e = 0.1 (periodic solution,
      monodromy, multipliers): compiled (Newton from the linear forced motion)
      against the numpy path as it was (continuation in e from 0);
  (d) the peer: the same spacecraft's equations from sympy.physics.mechanics
      (Kane's method, benchmarks/kane_peer.py), lambdified and integrated by
      solve_ivp (DOP853) at the same tolerance: time per orbit and the largest
      difference of the angles from ggopt's trajectory;
  (e) ggopt solar pointing at 6437 km (the typical rod, the CLI's settings), and
  (f) the typical rod's ceiling for a 5-degree budget, no spring (solar ceiling's
      defaults; on the numpy path only with --numpy-ceiling: minutes).

The design is a stable one (b_a 3, bp_a 1.5, gamma1 0.3, gamma2 1.5,
i_hat 0.1: t_half 1.55 orbits), the start its least-damped mode at 1 degree,
e = 0.1 for (a), (b) and (d); scattered designs around it for the batch.
Times are wall clock (time.perf_counter) and CPU (time.process_time) of this
process; report them with the machine's load (uptime).

    python benchmarks/bench_simulate.py [--n 100] [--numpy-orbits 0.1] [--rounds 3] [--threads N] [--no-peer] [--no-floquet] [--no-solar] [--numpy-ceiling]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from ggopt.configs import load_preset, spacecraft_of
from ggopt.core.analysis import compiled
from ggopt.core.analysis.floquet import floquet
from ggopt.core.analysis.simulate import batch_threads, design_params, group_equations, mode_state, simulate


def evaluate(group, design, **kw):
    """ggopt.core.evaluate on the group's paper preset."""
    return core_evaluate(group, design, spacecraft=spacecraft_of(None, group), **kw)


BASE = dict(b_a=3.0, bp_a=1.5, gamma1=0.3, gamma2=1.5, i_hat=0.1)
E = 0.1
RTOL = 1e-10


def designs(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """N three-axis designs within 5 % of BASE (the first is BASE)."""
    rng = np.random.default_rng(seed)
    d = dict(load_preset("three-axis").design)
    d.update(BASE)
    out = {k: np.full(n, float(v)) for k, v in d.items()}
    for k in BASE:
        f = 1 + 0.05 * rng.uniform(-1, 1, n)
        f[0] = 1.0
        out[k] = out[k] * f
    return design_params(out, spacecraft_of())


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def on(flag: bool):
    compiled.use(flag)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--numpy-orbits", type=float, default=0.1)
    ap.add_argument("--rounds", type=int, default=3, help="(b) rounds alternating the compiled and numpy runs")
    ap.add_argument("--threads", type=int, default=None,
                    help="(b) also in this many threads (default: simulate's automatic count; 1: not)")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--no-floquet", action="store_true")
    ap.add_argument("--no-solar", action="store_true")
    ap.add_argument("--numpy-ceiling", action="store_true", help="also the ceiling on the numpy path (minutes)")
    a = ap.parse_args()
    if not compiled.AVAILABLE:
        sys.exit(f"numba is not available ({compiled.REASON})")
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")

    one = designs(1)
    eqs, p = group_equations("three-axis", one, spacecraft=spacecraft_of())
    x0 = mode_state(eqs.linearize(p), 0, np.radians(1.0))
    w, c, _ = timed(lambda: simulate(eqs, p, x0, 0.01, E, rtol=RTOL))
    print(f"first compiled call (numba cache load or compile): {w:.2f} s wall, {c:.2f} s CPU")

    # (a) one orbit, one design
    on(True)
    runs = [timed(lambda: simulate(eqs, p, x0, 1.0, E, rtol=RTOL)) for _ in range(5)]
    wa, ca = min(r[0] for r in runs), min(r[1] for r in runs)
    sim = runs[0][2]
    on(False)
    wn, cn, ref = timed(lambda: simulate(eqs, p, x0, 1.0, E, rtol=RTOL))
    on(True)
    diff = np.max(np.abs(sim.x[0, :, :eqs.n] - ref.x[0, :, :eqs.n]))
    print(f"(a) one orbit, one design: compiled {wa * 1e3:.1f} ms wall / {ca * 1e3:.1f} ms CPU (best of 5), "
          f"numpy path {wn:.2f} s wall / {cn:.2f} s CPU: {wn / wa:.0f}x wall, {cn / max(ca, 1e-9):.0f}x CPU; "
          f"angles differ by {diff:.1e} rad ({sim.nfev} RHS evaluations)")

    # (b) N designs
    many = designs(a.n)
    eqb, pb = group_equations("three-axis", many, spacecraft=spacecraft_of())
    xb = mode_state(eqb.linearize(pb), 0, np.radians(1.0))
    simulate(eqb, pb, xb, 0.01, E, rtol=RTOL)  # the lanes kernel loaded (numba's cache: 0.1-0.2 s once)
    nt = batch_threads(a.threads, a.n)
    # rounds alternating one thread, the threads and the numpy path, each timed by its best round (the
    # others' load on a shared machine swings a single run's time by 2x)
    one, many_t, ref = [], [], []
    for _ in range(a.rounds):
        one.append(timed(lambda: simulate(eqb, pb, xb, 1.0, E, rtol=RTOL, threads=1)))
        if nt > 1:
            many_t.append(timed(lambda: simulate(eqb, pb, xb, 1.0, E, rtol=RTOL, threads=a.threads)))
        on(False)
        ref.append(timed(lambda: simulate(eqb, pb, xb, a.numpy_orbits, E, rtol=RTOL)))
        on(True)
    wb, cb = min(r[0] for r in one), min(r[1] for r in one)
    wbn, cbn = min(r[0] for r in ref), min(r[1] for r in ref)
    rc, rn = a.n / wb, a.n * a.numpy_orbits / wbn
    rcc, rnc = a.n / cb, a.n * a.numpy_orbits / cbn
    print(f"(b) {a.n} designs, one orbit each: compiled {wb:.3f} s wall / {cb:.3f} s CPU = {rc:.0f} / {rcc:.0f} "
          f"design-orbits/s; numpy path stacked ({a.numpy_orbits:g} orbit) {wbn:.2f} s wall / {cbn:.2f} s CPU = "
          f"{rn:.2f} / {rnc:.2f} design-orbits/s: {rc / rn:.0f}x wall, {rcc / rnc:.0f}x CPU "
          f"(best of {a.rounds} alternating rounds)")
    if nt > 1:
        wt, ct = min(r[0] for r in many_t), min(r[1] for r in many_t)
        same = np.array_equal(many_t[0][2].x, one[0][2].x, equal_nan=True)
        print(f"(b) {nt} threads{'' if a.threads else ' (the default)'}: {wt:.3f} s wall / {ct:.3f} s CPU = "
              f"{a.n / wt:.0f} design-orbits/s wall: {a.n / wt / rn:.0f}x wall against the numpy path (one core); "
              f"{'the same series' if same else 'THE SERIES DIFFER'} as one thread")

    # (c) Floquet at e = 0.1
    if not a.no_floquet:
        floquet(eqs, p, 0.01)  # the variational kernel loaded
        runs = [timed(lambda: floquet(eqs, p, E)) for _ in range(3)]
        wf, cf, fl = min(r[0] for r in runs), min(r[1] for r in runs), runs[0][2]
        on(False)
        wfn, cfn, fln = timed(lambda: floquet(eqs, p, E, start="continuation"))
        on(True)
        dm = np.max(np.abs(fl.multipliers - fln.multipliers))
        print(f"(c) Floquet t_half_elliptic@{E:g}: compiled {wf * 1e3:.0f} ms wall / {cf * 1e3:.0f} ms CPU (best of 3) "
              f"({fl.periodic.iterations} iterations), numpy path {wfn:.1f} s wall / {cfn:.1f} s CPU "
              f"({fln.periodic.iterations} Newton): {wfn / wf:.0f}x wall, {cfn / max(cf, 1e-9):.0f}x CPU; "
              f"t_half {fl.t_half[0]:.6f} / {fln.t_half[0]:.6f} orbits, multipliers differ by {dm:.1e}")

    # (e), (f) solar radiation: pointing at one altitude, the typical rod's ceiling for 5 deg, no spring
    if not a.no_solar:
        import math

        from ggopt.configs.solar import parse_physical
        from ggopt.configs.spacecraft import load_spacecraft
        from ggopt.core.spacecraft.multibody import nonlinear_equations
        from ggopt.core.environment.solar import SolarEquations, ceiling, pointing_error, solar_params

        sc = load_spacecraft("typical-rod")
        ph = parse_physical(sc)
        seq = SolarEquations(nonlinear_equations(sc), ph)
        design = dict(sc.defaults)
        sp = solar_params({k: np.array([v]) for k, v in design.items()}, ph, 6437.0)
        point = lambda: pointing_error(seq, sp, orbits=3.0, shoot=2)  # noqa: E731 (the CLI's defaults)
        we, ce, pe = timed(point)
        on(False)
        wen, cen, pen = timed(point)
        on(True)
        print(f"(e) solar pointing at 6437 km (3 orbits, 2 shooting iterations): compiled {we:.2f} s wall / {ce:.2f} s "
              f"CPU, numpy path {wen:.1f} s wall / {cen:.1f} s CPU: {wen / we:.0f}x wall, {cen / max(ce, 1e-9):.0f}x "
              f"CPU; error {math.degrees(pe.error[0]):.6f} / {math.degrees(pen.error[0]):.6f} deg")
        ceil = lambda: ceiling(seq, design, ph, math.radians(5.0), spring_si=0.0)  # noqa: E731 (the CLI's defaults)
        wc, cc_, ce_ = timed(ceil)
        if a.numpy_ceiling:
            on(False)
            wcn, ccn, cen_ = timed(ceil)
            on(True)
            print(f"(f) the typical rod's ceiling, 5 deg, no spring: compiled {wc:.1f} s wall / {cc_:.1f} s CPU "
                  f"({ce_.ceiling_km:.1f} km), numpy path {wcn:.0f} s wall / {ccn:.0f} s CPU "
                  f"({cen_.ceiling_km:.1f} km): {wcn / wc:.0f}x wall, {ccn / max(cc_, 1e-9):.0f}x CPU")
        else:
            print(f"(f) the typical rod's ceiling, 5 deg, no spring: compiled {wc:.1f} s wall / {cc_:.1f} s CPU "
                  f"({ce_.ceiling_km:.1f} km); --numpy-ceiling for the numpy path")

    # (d) the sympy.physics.mechanics peer
    if not a.no_peer:
        sys.path.insert(0, os.path.dirname(__file__))
        from kane_peer import derive

        rhs, ds = derive(eqs, p)
        n = eqs.n
        g = sim.gamma
        wk, ck, sol = timed(lambda: solve_ivp(lambda t, y: rhs(t, y, E), (g[0], g[-1]), x0[0], method="DOP853",
                                              t_eval=g, rtol=RTOL, atol=RTOL * 1e-3))
        dk = np.max(np.abs(sol.y[:n].T - sim.x[0, :, :n]))
        print(f"(d) sympy.physics.mechanics (Kane) peer, derived and lambdified in {ds:.1f} s: one orbit "
              f"{wk:.2f} s wall / {ck:.2f} s CPU ({sol.nfev} RHS evaluations, {ck / sol.nfev * 1e6:.0f} us CPU each); "
              f"ggopt {wk / wa:.0f}x faster wall, {ck / max(ca, 1e-9):.0f}x CPU; angles differ by {dk:.1e} rad")


if __name__ == "__main__":
    main()
