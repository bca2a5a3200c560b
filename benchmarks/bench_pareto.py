"""Benchmark: ggopt's front against the reference front (the global search at each level) and NSGA-II.

The reference (``benchmarks/pareto_reference.py``, cached as data in
``benchmarks/data/pareto_reference_GROUP.json`` with the commands that made
it) is one full global search (``ggopt optimize GROUP --method global --seed
0 --constraint "F2<=LEVEL"``, with ``stable>=1``) per level. For ggopt's front
this reports, at each of its levels, the relative gap in F1 from the
reference at the same level (``(ggopt - reference) / reference``, positive
when ggopt's point is worse), the largest of them, and the hypervolume ratio
of ggopt's front to the reference front (every reference entry, its
non-dominated subset) against one reference point (ggopt's default: 1.1 x
the worst of each objective on ggopt's front), computed by pymoo's indicator
(``pymoo.indicators.hv.HV``) and by ggopt's exact 2-D formula. A level of
ggopt's front with no reference entry is reported as such (``--compute-missing``
solves it, by the global search, and adds it to the cache). NSGA-II (pymoo,
population 40, seeded, as many evaluations as ggopt's front used) stays as a
second comparison. Needs the ``bench`` extra (``pip install "ggopt[bench]"``).
No timed assertion; the time is wall and CPU (``time.process_time``) of the
front in this process, and where it went: the CPU of each kind of task (the
anchor searches, the levels' first solves, their re-solves) with its evaluations.

Run: ``python benchmarks/bench_pareto.py [--group three-axis] [--points N] [--resolution D] [--seed 0]
[--compute-missing] [--nsga-seeds 0] [--png FILE] [--markdown FILE] [--front-json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import pareto_reference as refmod  # noqa: E402


def nsga2_front(group: str, n_evals: int, seed: int, pop: int = 40, start: str = "A",
                names=("t_half", "forced_pitch")):
    """NSGA-II's final non-dominated set (F: (k, 2) of the two objectives) after ``n_evals`` evaluations,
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
            v = compute(evaluate(group, p.designs(X), spacecraft=p.spacecraft), list(names))
            F = np.column_stack([v[names[0]], v[names[1]]])
            out["F"] = np.where(np.isfinite(F), F, 1e6)
            out["G"] = (b.max_real + 1e-6)[:, None]

    res = moo_minimize(Front(), NSGA2(pop_size=pop), ("n_evals", int(n_evals)), seed=seed, verbose=False)
    F = np.atleast_2d(res.F) if res.F is not None else np.zeros((0, 2))
    return F[np.all(F < 1e5, axis=1)], int(res.algorithm.evaluator.n_eval)


def from_document(doc: dict):
    """A ParetoFront from its ``document()`` (front.json), for comparing a front computed elsewhere."""
    from ggopt.optimizers.pareto import ParetoFront, ParetoPoint

    f1, f2 = doc["objectives"]
    pts = [ParetoPoint(design={k: r[k] for k in doc["free"]}, values=(r[f1], r[f2]), t_half=r["t_half_orbits"],
                       epsilon=r["epsilon"], kind=r["kind"], converged=r["converged"]) for r in doc["points"]]
    return ParetoFront(doc["group"], (f1, f2), pts, tuple(doc["reference"]), doc["hypervolume"], doc["evaluations"],
                       dropped=doc["dropped"], free=tuple(doc["free"]), levels=doc["levels"])


def compare(front, ref: dict) -> list[dict]:
    """Per point of ggopt's front: its level, its values, the reference's F1 at the same level and the gap.

    The F1 anchor is compared with the reference's F1 optimum (level None); F2's anchor, by F2, with
    the reference's F2 optimum.
    """
    f1, f2 = front.objectives
    rows = []
    anchors = [p for p in front.points if p.kind == "anchor"]
    pitch = min(anchors, key=lambda p: p.values[1]) if len(anchors) == 2 else None
    for p in front.points:
        row = {"kind": p.kind, "level": p.epsilon, f1: p.values[0], f2: p.values[1], "converged": p.converged,
               "reference": None, "gap": None}
        if p is pitch:
            e = next((e for e in ref["entries"] if e["kind"] == "f2-anchor"), None)
            if e is not None:
                row.update(reference=e[f2], gap=(p.values[1] - e[f2]) / abs(e[f2]), by=f2)
        else:
            e = refmod.at_level(ref, p.epsilon)
            if e is not None:
                row.update(reference=e[f1], gap=(p.values[0] - e[f1]) / abs(e[f1]), by=f1)
        rows.append(row)
    return rows


def reference_F(ref: dict, names) -> np.ndarray:
    """Every feasible reference entry's (F1, F2)."""
    F = np.array([[e[names[0]], e[names[1]]] for e in ref["entries"] if e["feasible"]]).reshape(-1, 2)
    return F[np.all(np.isfinite(F), axis=1)]


def markdown(front, rows, ref_F, hv_ours, hv_ref, seconds, cpu, load) -> str:
    f1, f2 = front.objectives
    out = [f"| point | level ({f2} <=) | {f1} (ggopt) | {f2} (ggopt) | converged | reference (global search) | gap |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        lv = "-" if r["level"] is None else f"{r['level']:.4f}"
        refv = "-" if r["reference"] is None else f"{r['reference']:.6g}" + (f" ({r['by']})" if r.get("by") == f2
                                                                           else "")
        gap = "no reference at this level" if r["gap"] is None else f"{100 * r['gap']:+.3f} %"
        out.append(f"| {r['kind']} | {lv} | {r[f1]:.6g} | {r[f2]:.6g} | {'yes' if r['converged'] else 'budget'} "
                   f"| {refv} | {gap} |")
    for d in front.dropped:
        out.append(f"| dropped | {'-' if d['epsilon'] is None else format(d['epsilon'], '.4f')} | | | | | "
                   f"{d['reason']} |")
    gaps = [r["gap"] for r in rows if r["gap"] is not None]
    out.append("")
    out.append(f"{len(front.points)} points, {front.evaluations} evaluations, {seconds:.1f} s wall, {cpu:.1f} s CPU "
               f"(load {load}); largest gap {100 * max(gaps):+.3f} % ({len(gaps)} of {len(rows)} points with a "
               f"reference); hypervolume {hv_ours:.6g} against the reference front's {hv_ref:.6g}, ratio "
               f"{hv_ours / hv_ref:.5f}, reference point ({front.reference[0]:.6g}, {front.reference[1]:.6g}).")
    return "\n".join(out)


def plot(front, ref_F, nsga, path) -> None:
    """ggopt's front beside the reference front (and NSGA-II's points), in the figures' style
    (ggopt.reproduce.style: publication size, words and units on the axes, the numbers in the caption)."""
    from ggopt.cli.pareto import FRONT_SIZE
    from ggopt.reproduce.style import COLORS, LABELS, new_figure, save_figure

    f1, f2 = front.objectives
    fig = new_figure(FRONT_SIZE)
    ax = fig.add_subplot()
    R = ref_F[np.argsort(ref_F[:, 0])]
    R = R[np.all(R <= np.asarray(front.reference), axis=1)]
    ax.plot(R[:, 0], R[:, 1], "s", ms=7, mfc="none", mec=COLORS[1], mew=1.1, zorder=2,
            label="reference: global search at each level")
    if nsga is not None and len(nsga):
        G = nsga[np.all(nsga < np.asarray(front.reference), axis=1)]
        ax.plot(G[:, 0], G[:, 1], "x", color="0.55", ms=4, zorder=1, label="NSGA-II, same evaluations")
    x = [p.values[0] for p in front.points]
    y = [p.values[1] for p in front.points]
    ax.plot(x, y, "o-", color=COLORS[0], ms=3.5, lw=1.2, zorder=3, label="ggopt pareto (verified designs)")
    ax.set_xscale("log")
    ax.set_xlabel(LABELS.get(f1, f1), fontsize=9)
    ax.set_ylabel(LABELS.get(f2, f2), fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.9)
    fig.supxlabel(f"{front.group}: {len(front.points)} points of ggopt's front, {len(R)} reference levels "
                  "(one global search each)", fontsize=7, color="0.25")
    save_figure(fig, Path(path))


def task_profile(tasks: list, levels: list, cpu: float) -> str:
    """Where a front's CPU time went: the anchors, the levels' first solves and their re-solves (``levels``'
    ``resolve``: from a dominating point, or from the final neighbours), each as tasks, evaluations, CPU s."""
    levs = [t for t in tasks if t[0] == "level"]
    kinds = {"anchor searches": [t for t in tasks if t[0] == "anchor"]}
    for t, lv in zip(levs, levels):  # the levels' tasks finish in the order of ``levels`` (one process)
        kind = ("first solves of the levels" if lv["resolve"] == 0 else
                "re-solves from the final neighbours" if lv["resolve"] == "neighbours" else
                "re-solves from a dominating point")
        kinds.setdefault(kind, []).append(t)
    lines = [f"CPU by task ({cpu:.1f} s in all; the rest, placement and verification: "
             f"{cpu - sum(t[2] for t in tasks):.1f} s):"]
    for kind, ts in kinds.items():
        c = sum(t[2] for t in ts)
        lines.append(f"  {kind}: {len(ts)} tasks, {sum(t[1] for t in ts)} evaluations, {c:.1f} s CPU "
                     f"({100 * c / cpu if cpu else 0:.0f} %)")
    return "\n".join(lines)


def _args(argv):
    from ggopt.optimizers.pareto import DEFAULT_LEVEL_EVALS, DEFAULT_POINTS, DEFAULT_RESOLUTION

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--group", default="three-axis")
    ap.add_argument("--start", default="A")
    ap.add_argument("--points", type=int, default=DEFAULT_POINTS)
    ap.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--anchor-evals", type=int, default=None)
    ap.add_argument("--evals-per-point", type=int, default=DEFAULT_LEVEL_EVALS)
    ap.add_argument("--batch", type=int, default=4, help="levels per round")
    ap.add_argument("--reference", default=None, help="the reference cache (default benchmarks/data/...)")
    ap.add_argument("--compute-missing", action="store_true", help="solve the reference at levels it lacks")
    ap.add_argument("--nsga-seeds", default="0", help="NSGA-II seeds, comma-separated ('' for none)")
    ap.add_argument("--png", help="draw ggopt's front beside the reference to this PNG")
    ap.add_argument("--markdown", help="write the comparison table to this file")
    ap.add_argument("--front-json", help="write ggopt's front (front.json's document) to this file")
    ap.add_argument("--at-reference-levels", action="store_true",
                    help="also solve ggopt's level at each of the reference's own levels (best_at: warm-started "
                    "from the front's points on both sides) and report the gaps there")
    ap.add_argument("--from-front", help="compare this front.json (ggopt pareto --out) instead of computing one")
    return ap.parse_args(argv)


def main(argv=None) -> None:
    from pymoo.indicators.hv import HV

    from ggopt.optimizers.pareto import hypervolume_2d, pareto_front

    a = _args(argv)
    load = os.getloadavg()[0]
    t, c = time.perf_counter(), time.process_time()
    if a.from_front:
        front = from_document(json.loads(Path(a.from_front).read_text()))
    else:
        tasks: list = []  # (kind, evaluations, CPU s) per task, in the order they finish (in this process)
        clock = [time.process_time()]

        def note(kind, result):
            now = time.process_time()
            tasks.append((kind, int(result["nfev"]), now - clock[0]))
            clock[0] = now

        front = pareto_front(a.group, start=a.start, points=a.points, resolution=a.resolution, seed=a.seed,
                             anchor_evals=a.anchor_evals, evals_per_point=a.evals_per_point, batch=a.batch,
                             on_task=note)
    seconds, cpu = time.perf_counter() - t, time.process_time() - c
    if not a.from_front:
        print(task_profile(tasks, front.levels, cpu))
    load = f"{load:.1f} to {os.getloadavg()[0]:.1f}"
    if a.front_json:
        Path(a.front_json).write_text(json.dumps(front.document(), indent=1, default=float))
    names = front.objectives
    path = Path(a.reference) if a.reference else refmod.default_path(a.group)
    ref = refmod.load(path)
    if ref is None:
        sys.exit(f"no reference front in {path}: python benchmarks/pareto_reference.py --group {a.group}")
    if a.compute_missing:
        cmd = "python benchmarks/bench_pareto.py " + " ".join(argv if argv is not None else sys.argv[1:])
        for p in front.points:
            if p.epsilon is not None and refmod.at_level(ref, p.epsilon) is None:
                e = refmod.solve(a.group, names, p.epsilon, start=a.start, seed=a.seed)
                e["command"] = cmd  # the entry's maker (the global search at this level, as every entry)
                ref["entries"].append(e)
                if cmd not in ref.setdefault("commands", []):
                    ref["commands"].append(cmd)
                refmod._write(path, ref)
    rows = compare(front, ref)
    F = np.array([p.values for p in front.points])
    R = reference_F(ref, names)
    rp = np.array(front.reference)
    hv = HV(ref_point=rp)
    ours, theirs = float(hv(F)), float(hv(R)) if len(R) else 0.0
    print(f"{a.group}, start {a.start}, reference point ({rp[0]:.6g}, {rp[1]:.6g}); reference front: {path}")
    print(f"ggopt: {len(F)} points, {front.evaluations} evaluations, {seconds:.1f} s wall, {cpu:.1f} s CPU "
          f"(load {load}), hypervolume {ours:.6g} (pymoo HV), {hypervolume_2d(F, rp):.6g} (ggopt's exact 2-D)")
    for r in rows:
        gap = "no reference at this level" if r["gap"] is None else f"gap {100 * r['gap']:+.3f} % (by {r['by']})"
        print(f"  {r['kind']:7s} level {'-' if r['level'] is None else format(r['level'], '.6g'):>9s}  "
              f"{names[0]} {r[names[0]]:.6g}  {names[1]} {r[names[1]]:.6g}  "
              f"{'converged' if r['converged'] else 'BUDGET'}  {gap}")
    for d in front.dropped:
        print(f"  dropped level {d['epsilon']}: {d['reason']}")
    gaps = [r["gap"] for r in rows if r["gap"] is not None]
    print(f"largest gap {100 * max(gaps):+.3f} % over {len(gaps)} of {len(rows)} points; "
          f"hypervolume ratio ggopt / reference {ours / theirs:.5f} ({ours:.6g} / {theirs:.6g})")
    if a.at_reference_levels:
        from ggopt.optimizers.pareto import best_at

        worst = []
        for e in sorted((e for e in ref["entries"] if e["kind"] == "level"), key=lambda e: -e["level"]):
            c = time.process_time()
            v = best_at(front, e["level"], start=a.start, seed=a.seed, max_evals=a.evals_per_point)
            worst.append((v - e[names[0]]) / abs(e[names[0]]))
            print(f"  at the reference's level {e['level']:.6g}: ggopt {v:.6g}, reference {e[names[0]]:.6g}, gap "
                  f"{100 * worst[-1]:+.3f} % ({time.process_time() - c:.1f} s CPU)", flush=True)
        if worst:
            print(f"largest gap at the reference's levels {100 * max(worst):+.3f} % over {len(worst)} levels")
    nsga = None
    for seed in [int(x) for x in a.nsga_seeds.split(",") if x.strip()]:
        t = time.perf_counter()
        G, n_moo = nsga2_front(a.group, front.evaluations, seed, start=a.start, names=names)
        nsga = G if nsga is None else nsga
        hg = float(hv(G)) if len(G) else 0.0
        print(f"pymoo NSGA-II (pop 40, seed {seed}): {len(G)} points, {n_moo} evaluations, "
              f"{time.perf_counter() - t:.1f} s, hypervolume {hg:.6g}; ratio ggopt / NSGA-II "
              + (f"{ours / hg:.4f}" if hg > 0 else "(NSGA-II found no stable design)"))
    if a.markdown:
        Path(a.markdown).write_text(markdown(front, rows, R, ours, theirs, seconds, cpu, load) + "\n")
    if a.png:
        plot(front, R, nsga, a.png)


if __name__ == "__main__":
    main()
