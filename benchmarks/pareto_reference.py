"""The reference front: the global search (``global``, its default budget) at each epsilon level.

For a group and a pair of objectives (default t_half against forced_pitch), each entry is one
``ggopt optimize GROUP --start START --method global --seed SEED --constraint "F2<=LEVEL"`` run
(with ``stable>=1``, every mode damped, as in ``ggopt pareto``), plus the two single-objective
optima: ``F1`` alone (level None) and ``F2`` alone (kind ``"f2-anchor"``). The entries are cached
as data in ``benchmarks/data/pareto_reference_GROUP.json`` with the command that made them; the
file is rewritten atomically after each entry, so an interrupted computation continues where it
stopped (levels already in the file are not solved again).

Run: ``python benchmarks/pareto_reference.py --group three-axis [--levels 12] [--extra 2.68,2.5]
[--at-front FRONT.json] [--seed 0] [--start A] [--out FILE]``. CPU heavy (a global search per level:
tens of seconds each on the 2-core machine); run it in the background.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"


def default_path(group: str) -> Path:
    return DATA / f"pareto_reference_{group}.json"


def load(path) -> dict | None:
    """The cached reference (None when the file does not exist)."""
    p = Path(path)
    if not p.exists():
        return None
    doc = json.loads(p.read_text())
    doc["entries"] = [e for e in doc["entries"] if e["status"] != 4]  # an interrupted search is no reference
    return doc


def _write(path: Path, doc: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def same_level(a, b) -> bool:
    """Two levels are the same to 1e-9 (relative)."""
    if a is None or b is None:
        return a is None and b is None
    return abs(float(a) - float(b)) <= 1e-9 * max(1.0, abs(float(b)))


def at_level(doc: dict, level) -> dict | None:
    """The reference entry of an F1 optimum at ``level`` (None: F1 alone), or None."""
    for e in doc.get("entries", []):
        if e["kind"] != "f2-anchor" and same_level(e["level"], level):
            return e
    return None


def solve(group: str, names, level, *, start: str, seed: int, minimize_f2: bool = False) -> dict:
    """One global search: min F1 s.t. F2 <= level (level None: F1 alone), or min F2 alone."""
    from ggopt.core import evaluate
    from ggopt.core.objectives import compute
    from ggopt.optimizers import Problem, minimize
    from ggopt.optimizers.pareto import STABLE

    f1, f2 = names
    cons = [STABLE] + ([] if level is None or minimize_f2 else [(f2, "<=", float(level))])
    p = Problem(group, start=start, objective=f2 if minimize_f2 else f1, constraints=cons)
    t = time.process_time()
    r = minimize(p, "global", seed=seed)
    cpu = time.process_time() - t
    if r.status == 4:  # interrupted (Ctrl-C, SIGTERM): not recorded
        raise KeyboardInterrupt
    v = compute(evaluate(group, r.design, spacecraft=p.spacecraft), [f1, f2])
    return {"kind": "f2-anchor" if minimize_f2 else ("f1-anchor" if level is None else "level"),
            "level": None if level is None else float(level), f1: float(v[f1][0]), f2: float(v[f2][0]),
            "feasible": bool(r.feasible), "status": int(r.status), "message": str(r.message),
            "nfev": int(r.nfev), "cpu_s": round(cpu, 2), "design": {k: float(r.design[k]) for k in p.free}}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--group", default="three-axis")
    ap.add_argument("--objectives", default="t_half,forced_pitch")
    ap.add_argument("--start", default="A")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--levels", type=int, default=12, help="levels evenly spaced in F2 between the anchors")
    ap.add_argument("--extra", default="", help="more levels, comma-separated")
    ap.add_argument("--at-front", default=None, help="also every level of this front.json (ggopt pareto --out)")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    names = tuple(s.strip() for s in a.objectives.split(","))
    path = Path(a.out) if a.out else default_path(a.group)
    doc = load(path) or {"group": a.group, "objectives": list(names), "start": a.start, "seed": a.seed,
                         "method": "global (default budget)", "entries": []}
    if (doc["group"], tuple(doc["objectives"]), doc["start"], doc["seed"]) != (a.group, names, a.start, a.seed):
        sys.exit(f"{path}: made for another group, objectives, start or seed; use --out")
    cmd = "python benchmarks/pareto_reference.py " + " ".join(argv if argv is not None else sys.argv[1:])
    doc.setdefault("commands", [])
    if cmd not in doc["commands"]:
        doc["commands"].append(cmd)

    def run(level, minimize_f2=False):
        have = [e for e in doc["entries"] if e["kind"] == "f2-anchor"] if minimize_f2 else \
            ([e] if (e := at_level(doc, level)) else [])
        if have:
            return have[0]
        e = solve(a.group, names, level, start=a.start, seed=a.seed, minimize_f2=minimize_f2)
        doc["entries"].append(e)
        _write(path, doc)
        print(json.dumps({k: v for k, v in e.items() if k != "design"}), flush=True)
        return e

    hi = run(None)[names[1]]
    lo = run(None, minimize_f2=True)[names[1]]
    levels = list(np.linspace(hi, lo, a.levels + 2)[1:-1]) if a.levels else []
    levels += [float(x) for x in a.extra.split(",") if x.strip()]
    if a.at_front:
        front = json.loads(Path(a.at_front).read_text())
        levels += [p["epsilon"] for p in front["points"] if p.get("epsilon") is not None]
    for lv in levels:
        run(float(lv))


if __name__ == "__main__":
    main()
