"""Benchmark of the general linearizer against the paper's equations.

In one process, alternating the two paths so that a shared machine's load
hits both alike:

  (a) derivation time per description: generating the linear equations
      (core/spacecraft/linear.py: the traced mass-moment formulas, compiled) from scratch;
  (b) building the SecondOrderSystems of N designs: the general path
      (``core.spacecraft.linear.systems`` of the preset's description, production) vs
      Eqs. (26)-(27) typed in (``core.spacecraft.model.paper_systems``, the oracle);
  (c) ``evaluate`` end to end (t_half of every design) through each path,
      lateral (etkin-lateral) and three-axis (three-axis), a large batch and
      one design;
  (d) ``run_sweep`` of a lateral grid to CSV through each path (the
      ``ggopt sweep`` of bench_sweep.py, with the paper's equations swapped
      in for the baseline);
  (e) ``Problem.evaluate`` of one design (N = 1, the optimizers' hot call), lateral
      and three-axis: the production path (the generated design space,
      ``ggopt.core.analysis.fastmodal``) vs the same problem's designs through
      ``evaluate`` with Eqs. (26)-(27).

Ratios are general / paper time (1.0 = as fast; below 1 = faster). The claim of
issue 17 ("the general path is no slower") is the ratio in the same run. Each
timing is CPU time (``time.process_time``: another process's load on a shared
machine does not count), the minimum over ``--repeat`` rounds, the two paths
alternated within each round, so that the load of a round hits both; the wall
clock ratio is printed beside it. The summary line at the end lists every ratio.

    python benchmarks/bench_linearize.py [--n 100000] [--sweep-n 1000000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ggopt.configs.spacecraft import description_names, load_spacecraft  # noqa: E402
from ggopt.configs import preset_names, spacecraft_of  # noqa: E402
from ggopt.core.spacecraft import model  # noqa: E402
from ggopt.core.spacecraft.linear import LinearModel, systems as general_systems  # noqa: E402

from ggopt.core.analysis import evaluate as ev_module  # noqa: E402  (the module; ggopt.core.evaluate is the function)
from ggopt.core.analysis import fastmodal  # noqa: E402


def best(f, repeat):
    """The minimum CPU time of ``repeat`` calls of ``f``."""
    t = []
    for _ in range(repeat):
        t0 = time.process_time()
        f()
        t.append(time.process_time() - t0)
    return min(t)


def paired(general, paper, repeat, inner=1):
    """Both paths timed alternately, ``repeat`` rounds of ``inner`` calls each.

    Returns ((general CPU, paper CPU), (general wall, paper wall)): per call, the minimum over the rounds.
    """
    cpu = {"g": [], "p": []}
    wall = {"g": [], "p": []}
    for r in range(repeat):
        for which, f in (("g", general), ("p", paper)) if r % 2 == 0 else (("p", paper), ("g", general)):
            c0, w0 = time.process_time(), time.perf_counter()
            for _ in range(inner):
                f()
            cpu[which].append((time.process_time() - c0) / inner)
            wall[which].append((time.perf_counter() - w0) / inner)
    return (min(cpu["g"]), min(cpu["p"])), (min(wall["g"]), min(wall["p"]))


RATIOS: dict[str, float] = {}


def report(label: str, cpu, wall, unit: str = "s", scale: float = 1.0) -> None:
    """Print one paired timing (CPU and wall, general and paper) and keep its CPU ratio."""
    RATIOS[label] = cpu[0] / cpu[1]
    print(f"    {label}: CPU general {cpu[0] * scale:.4g} {unit}  paper {cpu[1] * scale:.4g} {unit}  "
          f"ratio {cpu[0] / cpu[1]:.3f}   (wall {wall[0] * scale:.4g} / {wall[1] * scale:.4g} {unit}, "
          f"ratio {wall[0] / wall[1]:.3f})")


class paper_path:
    """Context: evaluate() (and so sweeps) through Eqs. (26)-(27) instead of the general path.

    The generated modal code (fastmodal) is switched off too: otherwise evaluate() never builds the
    systems, and both "paths" would be the same code.
    """

    def __init__(self, paper: bool = True):
        self.paper = paper

    def __enter__(self):
        self.saved = ev_module.systems, fastmodal.ENABLED
        if self.paper:
            ev_module.systems = lambda spacecraft, group, p: model.paper_systems(group, p)
        fastmodal.ENABLED = False

    def __exit__(self, *exc):
        ev_module.systems, fastmodal.ENABLED = self.saved


def general_systems_path():
    """Context: evaluate() through the general linearizer's systems and the modal solver (fastmodal off)."""
    return paper_path(paper=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--sweep-n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs; CPU time, min of {args.repeat} "
          "alternated rounds")

    print("(a) derivation per description (generate + compile the linear equations, fresh; CPU):")
    for name in preset_names() + description_names():
        sc = load_spacecraft(name)
        t = best(lambda: LinearModel(sc), args.repeat)
        print(f"    {name:20s} {t * 1e3:7.2f} ms   {LinearModel(sc).n_ops:4d} array operations (all coordinates)")

    from bench_core import random_lateral

    p = random_lateral(args.n)
    print(f"(b) systems of {args.n} designs:")
    for group in ("longitudinal", "lateral", "three-axis"):
        sc = spacecraft_of(None, group)
        general_systems(sc, group, p)
        cpu, wall = paired(lambda: general_systems(sc, group, p), lambda: model.paper_systems(group, p), args.repeat)
        report(f"systems {group} {args.n} designs", cpu, wall)
    p1 = {k: v[:1] for k, v in p.items()}
    lat = spacecraft_of(None, "lateral")
    cpu, wall = paired(lambda: general_systems(lat, "lateral", p1), lambda: model.paper_systems("lateral", p1),
                       args.repeat, inner=200)
    report("systems lateral one design", cpu, wall, "ms", 1e3)

    d = {k: v for k, v in p.items()}
    d1 = {k: float(v[0]) for k, v in p.items()}
    for group in ("lateral", "three-axis"):
        sc = spacecraft_of(None, group)

        def under(ctx, f):
            def g():
                with ctx():
                    return f()
            return g

        print(f"(c) evaluate t_half, {group} ({sc.name}): production (generated modal code) and the general "
              "systems + modal solver, each against the paper's equations:")
        batch = lambda: ev_module.evaluate(group, d, spacecraft=sc).t_half()  # noqa: E731
        cpu, wall = paired(batch, under(paper_path, batch), args.repeat)
        report(f"{group} {args.n} designs, production", cpu, wall)
        cpu, wall = paired(under(general_systems_path, batch), under(paper_path, batch), args.repeat)
        report(f"{group} {args.n} designs, general systems", cpu, wall)
        one = lambda: ev_module.evaluate(group, d1, spacecraft=sc)  # noqa: E731
        cpu, wall = paired(one, under(paper_path, one), args.repeat, inner=200)
        report(f"{group} one design, production", cpu, wall, "ms", 1e3)
        cpu, wall = paired(under(general_systems_path, one), under(paper_path, one), args.repeat, inner=200)
        report(f"{group} one design, general systems", cpu, wall, "ms", 1e3)

    print("(e) Problem.evaluate of one design (N = 1), the production design space vs the paper's equations:")
    from ggopt.optimizers import Problem

    for group in ("lateral", "three-axis"):
        prob = Problem(group, start="A")
        x = prob.x0[None, :]
        prob.evaluate(x)

        def paper_eval(prob=prob, x=x, group=group):
            with paper_path():
                return ev_module.evaluate(group, prob.designs(x), spacecraft=prob.spacecraft).t_half()

        cpu, wall = paired(lambda: prob.evaluate(x), paper_eval, args.repeat, inner=500)
        report(f"Problem.evaluate {group} N=1", cpu, wall, "us", 1e6)

    if args.sweep_n:
        from bench_sweep import grid_for

        from ggopt.studies import Grid, SweepSpec, run_sweep

        spec = SweepSpec("lateral", Grid.parse(grid_for(args.sweep_n)))
        with tempfile.TemporaryDirectory(prefix="bench_linearize_") as tmp:
            out = os.path.join(tmp, "s.csv")

            def sweep():
                if os.path.exists(out):
                    os.unlink(out)
                run_sweep(spec, out)

            def paper_sweep():
                with paper_path():
                    sweep()

            print(f"(d) sweep lateral grid to CSV, {args.sweep_n} designs (in this process):")
            cpu, wall = paired(sweep, paper_sweep, max(2, args.repeat - 3))
            report(f"sweep {args.sweep_n}", cpu, wall)
    print("summary (general / paper, CPU; below 1 = the general path is faster): "
          + ", ".join(f"{k} {v:.3f}" for k, v in RATIOS.items()))


if __name__ == "__main__":
    main()
