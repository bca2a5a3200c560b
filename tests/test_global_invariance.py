"""The global search does not depend on the rounding of the linear algebra (docs/optimize-global.md).

OpenBLAS picks its kernels per CPU when it loads (``OPENBLAS_CORETYPE`` overrides
the choice); their rounding differs in the last bits. On the lateral case from
start A that used to decide between two optima (0.2195 and 0.2212 orbits). Here
the search starts from the shallower one, where every gradient polish stops,
and must walk the valley of coalesced roots to the deeper one under two core
types, each in its own process. The expected value is the best known optimum
(docs/optimize-global.md, found independently by a profile over i_hat with the
other keys minimized), not a number this code printed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from .paper import evaluate
from ggopt.optimizers import Problem, minimize

#: Best known lateral t_half from start A (orbits), docs/optimize-global.md.
BEST_LATERAL = 0.219484
#: The shallower optimum next to it (orbits), a local minimum of every gradient polish.
SHALLOW = {"b_a": 2.651755783047512, "bp_a": 3.448720074913324, "gamma2": 0.49362966376381934,
           "i_hat": 0.14052495879859025}

_CHILD = """
import json, sys
from ggopt.optimizers import Problem, minimize
p = Problem("lateral", start="A", design=list(json.loads(sys.argv[1]).items()))
r = minimize(p, "global", seed=0, max_evals=12000, options={"starts": 1, "keep": 0, "polish_share": 0.1})
print(json.dumps({"t_half": r.t_half, "design": r.design, "feasible": r.feasible}))
"""


def _cpu_flags() -> set[str]:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags"):
                return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


#: core type -> the CPU flag its kernels need (a core type the CPU lacks would crash OpenBLAS)
_NEEDS = {"Haswell": "avx2", "SkylakeX": "avx512f", "Sandybridge": "avx"}


def _start(coretype: str) -> subprocess.Popen:
    env = dict(os.environ, OPENBLAS_CORETYPE=coretype, OPENBLAS_NUM_THREADS="1")
    return subprocess.Popen([sys.executable, "-c", _CHILD, json.dumps(SHALLOW)], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _result(proc: subprocess.Popen) -> dict:
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-2000:]
    return json.loads(out.strip().splitlines()[-1])


def test_shallow_start_is_a_local_optimum_of_the_gradient_polish():
    """The premise: epigraph (SLSQP on every mode) from the shallow point stays there, 0.77 % above."""
    p = Problem("lateral", start="A", design=list(SHALLOW.items()))
    r = minimize(p, "epigraph", max_evals=300)
    assert r.t_half > BEST_LATERAL * 1.005


def test_global_reaches_the_best_known_optimum_under_two_core_types():
    flags = _cpu_flags()
    usable = [ct for ct in ("Haswell", "SkylakeX", "Sandybridge") if _NEEDS[ct] in flags]
    if len(usable) < 2:
        pytest.skip(f"this CPU runs fewer than two of the OpenBLAS core types Haswell, SkylakeX, Sandybridge "
                    f"(flags avx2/avx512f/avx: {sorted(flags & set(_NEEDS.values()))})")
    procs = {ct: _start(ct) for ct in usable[:2]}  # in parallel, one process per core type
    results = {ct: _result(proc) for ct, proc in procs.items()}
    for ct, r in results.items():
        assert r["feasible"], ct
        # within 0.05 % of the best known optimum (the goal stated in docs/optimize-global.md), and not below it by more
        # than that (a lower value would be a new best, re-checked by the fresh evaluation below)
        assert r["t_half"] == pytest.approx(BEST_LATERAL, rel=5e-4), (ct, r["t_half"])
        # the reported design evaluates afresh (core.evaluate, no optimizer state, this process's kernels) to
        # the same t_half, up to the rounding of a triple root: its eigenvalues move by about eps^(1/3) ~ 6e-6
        # relative under another kernel (docs/optimize-global.md), so 2e-5 and not 1e-9
        assert evaluate("lateral", r["design"]).t_half()[0] == pytest.approx(r["t_half"], rel=2e-5)
