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
      in for the baseline).

Ratios are general / paper time (1.0 = as fast; below 1 = faster).

    python benchmarks/bench_linearize.py [--n 100000] [--sweep-n 1000000] [--repeat 3]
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


def best(f, repeat):
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


class paper_path:
    """Context: evaluate() (and so sweeps) through Eqs. (26)-(27) instead of the general path."""

    def __enter__(self):
        self.saved = ev_module.systems
        ev_module.systems = lambda spacecraft, group, p: model.paper_systems(group, p)

    def __exit__(self, *exc):
        ev_module.systems = self.saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--sweep-n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    print("(a) derivation per description (generate + compile the linear equations, fresh):")
    for name in preset_names() + description_names():
        sc = load_spacecraft(name)
        t = best(lambda: LinearModel(sc), args.repeat)
        print(f"    {name:20s} {t * 1e3:7.2f} ms   {LinearModel(sc).n_ops:4d} array operations (all coordinates)")

    from bench_core import random_lateral

    p = random_lateral(args.n)
    print(f"(b) systems of {args.n} designs (min of {args.repeat}):")
    for group in ("longitudinal", "lateral", "three-axis"):
        sc = spacecraft_of(None, group)
        general_systems(sc, group, p)
        tg = best(lambda: general_systems(sc, group, p), args.repeat)
        tp = best(lambda: model.paper_systems(group, p), args.repeat)
        print(f"    {group:12s} general {tg:7.4f} s  paper {tp:7.4f} s  ratio {tg / tp:5.2f}")
    p1 = {k: v[:1] for k, v in p.items()}
    lat = spacecraft_of(None, "lateral")
    tg = best(lambda: [general_systems(lat, "lateral", p1) for _ in range(200)], args.repeat) / 200
    tp = best(lambda: [model.paper_systems("lateral", p1) for _ in range(200)], args.repeat) / 200
    print(f"    one design, lateral: general {tg * 1e3:.3f} ms  paper {tp * 1e3:.3f} ms")

    d = {k: v for k, v in p.items()}
    d1 = {k: float(v[0]) for k, v in p.items()}
    for group in ("lateral", "three-axis"):
        sc = spacecraft_of(None, group)
        print(f"(c) evaluate t_half, {group} ({sc.name}), {args.n} designs:")
        tg = best(lambda: ev_module.evaluate(group, d, spacecraft=sc).t_half(), args.repeat)
        with paper_path():
            tp = best(lambda: ev_module.evaluate(group, d, spacecraft=sc).t_half(), args.repeat)
        print(f"    general {tg:.3f} s ({args.n / tg:.0f} designs/s)  paper {tp:.3f} s ({args.n / tp:.0f} designs/s)  "
              f"ratio {tg / tp:.3f}")
        tg = best(lambda: [ev_module.evaluate(group, d1, spacecraft=sc) for _ in range(200)], args.repeat) / 200
        with paper_path():
            tp = best(lambda: [ev_module.evaluate(group, d1, spacecraft=sc) for _ in range(200)], args.repeat) / 200
        print(f"    one design: general {tg * 1e3:.3f} ms  paper {tp * 1e3:.3f} ms  ratio {tg / tp:.2f}")

    if args.sweep_n:
        from bench_sweep import grid_for

        from ggopt.studies import Grid, SweepSpec, run_sweep

        spec = SweepSpec("lateral", Grid.parse(grid_for(args.sweep_n)))
        with tempfile.TemporaryDirectory(prefix="bench_linearize_") as tmp:
            out = os.path.join(tmp, "s.csv")
            times = {"general": [], "paper": []}
            for _ in range(max(1, args.repeat - 1)):
                for which in ("general", "paper"):
                    if os.path.exists(out):
                        os.unlink(out)
                    t0 = time.perf_counter()
                    if which == "paper":
                        with paper_path():
                            run_sweep(spec, out)
                    else:
                        run_sweep(spec, out)
                    times[which].append(time.perf_counter() - t0)
        tg, tp = min(times["general"]), min(times["paper"])
        print(f"(d) sweep lateral grid to CSV, {args.sweep_n} designs: general {tg:.2f} s "
              f"({args.sweep_n / tg:.0f} designs/s)  paper {tp:.2f} s ({args.sweep_n / tp:.0f} designs/s)  "
              f"ratio {tg / tp:.3f}")


if __name__ == "__main__":
    main()
