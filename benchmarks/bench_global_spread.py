"""Benchmark: the spread of ``global`` over seeds 0-9, per case, under several OpenBLAS core types.

The global search must land on the same optimum whatever the seed and whatever
kernels OpenBLAS picks on the CPU (its rounding differs: docs/optimize-global.md).
For each case (lateral t_half; three-axis t_half; three-axis t_half with
``forced_pitch<=2.5``) this runs seeds 0-9 and prints best, worst, median, the
relative spread (worst - best) / best, the largest gap to the best known optimum,
how many runs are within 0.05 % of it, the mean and largest wall time per run
and the mean evaluations. Each core type and case runs in its own subprocess
(``OPENBLAS_CORETYPE`` is read when OpenBLAS loads; ``OPENBLAS_NUM_THREADS=1``,
so one process uses one core), one run after another; ``--jobs`` subprocesses
run at once (default 1), so times are those of one single-threaded process.

Run: ``python benchmarks/bench_global_spread.py [--coretypes Haswell,SkylakeX] [--seeds 0-9]
[--cases lateral,three-axis,three-axis-pitch] [--jobs 2] [--markdown]``. No timed assertion.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

#: name -> (group, constraints, best known optimum of t_half [orbits]; docs/optimize-global.md)
CASES = {
    "lateral": ("lateral", (), 0.219477),
    "three-axis": ("three-axis", (), 0.958844),
    "three-axis-pitch": ("three-axis", (("forced_pitch", "<=", 2.5),), 1.120340),
}


def run_case(case: str, seeds: list[int]) -> list[dict]:
    """Run ``global`` for every seed in this process; one record per seed."""
    from ggopt.optimizers import Problem, minimize

    group, constraints, _ = CASES[case]
    out = []
    for seed in seeds:
        problem = Problem(group, start="A", constraints=constraints)
        t = time.perf_counter()
        r = minimize(problem, "global", seed=seed)
        dt = time.perf_counter() - t
        # feasibility checked afresh: a new Problem evaluates the returned design
        fresh = Problem(group, start="A", constraints=constraints).evaluate(r.x[None, :])
        out.append({"seed": seed, "t_half": r.t_half, "time": dt, "evaluations": r.evaluations,
                    "feasible": bool(r.feasible), "fresh_feasible": bool(fresh.feasible[0]),
                    "active": list(r.get("active_constraints") or []), "status": r.status})
        print(f"# {os.environ.get('OPENBLAS_CORETYPE', 'default')} {case} seed {seed}: {r.t_half!r} "
              f"{dt:.1f} s {r.evaluations} evaluations status {r.status}", file=sys.stderr, flush=True)
    return out


def summarize(records: list[dict], best_known: float) -> dict:
    vals = [r["t_half"] for r in records]
    times = [r["time"] for r in records]
    best, worst = min(vals), max(vals)
    return {"best": best, "worst": worst, "median": statistics.median(vals),
            "spread": (worst - best) / best, "gap": (worst - best_known) / best_known,
            "within": sum(1 for v in vals if v <= best_known * (1 + 5e-4)), "runs": len(vals),
            "time_mean": statistics.mean(times), "time_max": max(times),
            "evals_mean": statistics.mean(r["evaluations"] for r in records),
            "all_feasible": all(r["fresh_feasible"] for r in records),
            "converged": sum(1 for r in records if r["status"] == 0)}


def _child(job, seeds: str) -> subprocess.CompletedProcess:
    ct, case = job
    env = dict(os.environ, OPENBLAS_CORETYPE=ct, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    # stderr passes through: each finished seed is reported there as it ends
    return subprocess.run([sys.executable, __file__, "--child", case, "--seeds", seeds], env=env,
                          stdout=subprocess.PIPE, text=True)


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--coretypes", default="Haswell,SkylakeX")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--jobs", type=int, default=1, help="subprocesses at once (one core each)")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    seeds = _seeds(args.seeds)
    if args.child:
        print(json.dumps(run_case(args.child, seeds)))
        return
    jobs = [(ct, case) for ct in args.coretypes.split(",") for case in args.cases.split(",")]
    rows = []
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        procs = list(pool.map(lambda job: _child(job, args.seeds), jobs))
    for (ct, case), p in zip(jobs, procs):
        if p.returncode:
            print(f"{ct} {case}: failed (exit {p.returncode})", file=sys.stderr)
            continue
        recs = json.loads(p.stdout.strip().splitlines()[-1])
        s = summarize(recs, CASES[case][2])
        rows.append((ct, case, s, recs))
        print(f"# {ct} {case}: " + " ".join(f"{r['seed']}:{r['t_half']!r}" for r in recs), file=sys.stderr)
        print(f"# {ct} {case}: best {s['best']:.6f} worst {s['worst']:.6f} median {s['median']:.6f} "
              f"gap {100 * s['gap']:+.4f} % within 0.05 %: {s['within']}/{s['runs']} time mean "
              f"{s['time_mean']:.2f} max {s['time_max']:.2f} s evaluations {s['evals_mean']:.0f} feasible afresh "
              f"{s['all_feasible']} active {sorted({a for r in recs for a in r['active']})}", file=sys.stderr)
    head = ["coretype", "case", "best", "worst", "median", "worst vs known", "within 0.05 %", "time mean [s]",
            "time max [s]", "evaluations", "feasible afresh", "status 0"]
    lines = []
    for ct, case, s, _ in rows:
        lines.append([ct, case, f"{s['best']:.6f}", f"{s['worst']:.6f}", f"{s['median']:.6f}",
                      f"{100 * s['gap']:+.4f} %", f"{s['within']}/{s['runs']}", f"{s['time_mean']:.2f}",
                      f"{s['time_max']:.2f}", f"{s['evals_mean']:.0f}", "yes" if s["all_feasible"] else "NO",
                      f"{s['converged']}/{s['runs']}"])
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for ln in lines:
            print("| " + " | ".join(ln) + " |")
    else:
        w = [max(len(h), *(len(ln[i]) for ln in lines)) if lines else len(h) for i, h in enumerate(head)]
        print("  ".join(h.ljust(w[i]) for i, h in enumerate(head)))
        for ln in lines:
            print("  ".join(c.ljust(w[i]) for i, c in enumerate(ln)))


if __name__ == "__main__":
    main()
