"""Designing for yield (optimizers/yield_opt.py) and yield batches on Dask (execution/executor.py).

Known answers come from root-finding on the deterministic one-parameter curve t_half(key)
(docs/model.md section 5: t_half = ln2 / (2 pi |max Re s|)), independent of the sampling and the
optimizer. Sampling tolerances rest on the stratification of a scrambled Sobol sequence: with
n = 2^m points, each coordinate has exactly one point in every interval [j/n, (j+1)/n) (a (0, m, 1)-net,
kept by scrambling), so the fraction of points in any interval of [0, 1] is within 2/n of its length,
and the k-th smallest point lies in [(k-1)/n, k/n).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import brentq

from ggopt.cli.main import cli
from ggopt.configs import resolve_design
from .paper import evaluate
from ggopt.optimizers import OptimizeError
from ggopt.optimizers.text import parse_constraint
from ggopt.optimizers.yield_ import design_yield
from ggopt.optimizers.yield_opt import optimize_yield, order_statistic

from .conftest import DASK

N = 1024
_BASE = resolve_design("lateral", None, "paper-optimum", []).design


def _t_half(key, x):
    """t_half of the lateral paper optimum with ``key`` set to each of ``x`` (the deterministic model)."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    d = {k: np.full(len(x), v) for k, v in _BASE.items()}
    d[key] = x
    return evaluate("lateral", d).t_half()


def test_order_statistic_definition():
    """The ceil(q N)-th smallest value; nan counts as +inf (an unphysical sample fails)."""
    v = np.array([5.0, 1.0, 4.0, 2.0, 3.0])
    assert order_statistic(v, 0.6) == 3.0          # ceil(3.0) = 3rd smallest
    assert order_statistic(v, 0.61) == 4.0         # ceil(3.05) = 4th
    assert order_statistic(v, 1.0) == 5.0 and order_statistic(v, 1e-9) == 1.0
    assert order_statistic(np.array([1.0, np.nan]), 1.0) == math.inf


def test_quantiles_of_unstable_samples_are_infinite():
    """Three-axis point A is unstable (docs/pareto.md: t_half infinite), so is every nearby sample:
    every quantile of t_half is +inf (not nan) and the yield is 0."""
    r = design_yield("three-axis", [parse_constraint("t_half<=5")], start="A", relative={"b_a": 1e-4}, samples=64)
    assert r.yield_ == 0.0 and all(v == math.inf for v in r.quantiles["t_half"].values())


def test_maximized_uniform_yield_matches_the_analytic_one():
    """gamma2 uniform +-h about c; t_half<=V holds on one interval [x1, x2] of gamma2 (root-finding),
    narrower than 2h, so the yield |[c-h, c+h] n [x1, x2]| / 2h is at most (x2 - x1) / 2h, reached
    for c in [x2 - h, x1 + h]."""
    V, h = 0.5, 0.15
    grid = np.linspace(0.30, 1.0, 7001)             # every sample of the run lies in [0.45-h, 0.95+h]
    tg = _t_half("gamma2", grid)
    i = int(np.argmin(tg))
    assert np.all(np.diff(tg[: i + 1]) < 0) and np.all(np.diff(tg[i:]) > 0)  # unimodal: one interval
    x1 = brentq(lambda v: _t_half("gamma2", v)[0] - V, grid[0], grid[i], xtol=1e-12)
    x2 = brentq(lambda v: _t_half("gamma2", v)[0] - V, grid[i], grid[-1], xtol=1e-12)
    best = (x2 - x1) / (2 * h)
    assert best < 1.0
    r = optimize_yield("lateral", [parse_constraint(f"t_half<={V}")], start="paper-optimum", sets={"gamma2": 0.85},
                       absolute={"gamma2": h}, distribution="uniform", free=["gamma2"],
                       bounds={"gamma2": (0.45, 0.95)}, samples=N, seed=3)
    c = r.optimum["gamma2"]

    def exact(c):
        return max(0.0, min(x2, c + h) - max(x1, c - h)) / (2 * h)

    assert r.start_value["yield"] == pytest.approx(exact(0.85), abs=2 / N)     # stratification
    assert r.optimum_value["yield"] == pytest.approx(best, abs=2 / N)
    # a sample yield within 2/n of the best lies within 2 * (2/n) * 2h of the plateau
    assert x2 - h - 8 * h / N <= c <= x1 + h + 8 * h / N
    assert r.check.seed == 4 and r.check.yield_ == pytest.approx(exact(c), abs=2 / N)
    assert r.check.interval[0] <= exact(c) <= r.check.interval[1]
    assert r.start["gamma2"] == 0.85 and "Nelder-Mead" in r.method


def test_minimized_quantile_of_a_monotone_case():
    """t_half is increasing in b_a on [3.4, 4.6], so the q-quantile of t_half(c + h(2U - 1)) is
    t_half(c + h(2 q - 1)) (a quantile commutes with an increasing map): least at the lower bound."""
    h, q, lo = 0.1, 0.9, 3.5
    grid = np.linspace(lo - h, 4.5 + h, 6001)
    assert np.all(np.diff(_t_half("b_a", grid)) > 0)
    r = optimize_yield("lateral", quantile=("t_half", q), start="paper-optimum", sets={"b_a": 4.0},
                       absolute={"b_a": h}, distribution="uniform", free=["b_a"], bounds={"b_a": (lo, 4.5)},
                       samples=N, seed=5)
    c = r.optimum["b_a"]
    assert c == pytest.approx(lo, abs=1e-3)          # XATOL 1e-4 of the unit width
    # the k = ceil(q n)-th smallest point u_(k) lies in [q - 1/n, q + 1/n) (stratification)
    lo_t, hi_t = _t_half("b_a", [c + h * (2 * (q - 1 / N) - 1), c + h * (2 * (q + 1 / N) - 1)])
    assert lo_t <= r.optimum_value["quantile"] <= hi_t
    assert lo_t <= r.check_quantile <= hi_t          # fresh samples, same bound
    assert r.optimum_value["quantile"] <= r.start_value["quantile"]
    assert r.start_value["yield"] is None


def test_optimized_yield_is_at_least_the_nominal_on_the_same_samples_and_reproducible():
    """Invariant: the start is a candidate, and the result is the best on the common samples.
    The start's yield on them is design_yield's (the same seed gives the same samples)."""
    reqs = [parse_constraint("t_half<=0.5")]
    kw = dict(start="A", relative={"b_a": 0.01, "gamma2": 0.01}, samples=256, seed=0)
    r = optimize_yield("lateral", reqs, free=["b_a", "gamma2"], max_evals=60, **kw)
    nominal = design_yield("lateral", reqs, **kw)
    assert r.start_value["yield"] == nominal.yield_
    assert r.optimum_value["yield"] >= nominal.yield_
    again = optimize_yield("lateral", reqs, free=["b_a", "gamma2"], max_evals=60, **kw)
    assert again.document() == r.document()
    assert r.evaluations <= 60 + 3                   # Nelder-Mead may finish its step (n + 1 points)


@DASK
def test_yield_on_a_local_cluster_equals_in_process(dask_cluster):
    """The same batches run as tasks on a real LocalCluster of two workers (the run's shared one) give the
    same numbers."""
    reqs = [parse_constraint("t_half<=0.5")]
    kw = dict(start="A", relative={"b_a": 0.01, "gamma2": 0.01}, samples=256, seed=1, batch=64)
    here = design_yield("lateral", reqs, **kw)
    opt_here = optimize_yield("lateral", reqs, free=["gamma2"], max_evals=6, **kw)
    there = design_yield("lateral", reqs, scheduler=dask_cluster.address, **kw)
    opt_there = optimize_yield("lateral", reqs, free=["gamma2"], max_evals=6, scheduler=dask_cluster.address, **kw)
    assert there.document() == here.document()
    assert opt_there.document() == opt_here.document()


@pytest.mark.parametrize("args, flag", [
    (["--minimize-quantile", "t_half"], "--minimize-quantile"),
    (["--minimize-quantile", "t_half:1.5"], "--minimize-quantile"),
    (["--minimize-quantile", "decay_rate:0.9"], "decay_rate"),
    (["--require", "t_half<=0.5", "--free", "b_a"], "--free"),
    ([], "--require"),
])
def test_cli_optimize_usage_errors(args, flag):
    res = CliRunner().invoke(cli, ["yield", "lateral", "--spread", "b_a=1%", "--samples", "16", *args])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and flag in res.output, res.output


def test_cli_optimize_json():
    res = CliRunner().invoke(cli, ["yield", "lateral", "--spread", "b_a=1%", "--require", "t_half<=0.5",
                                   "--samples", "64", "--optimize", "--free", "b_a", "--max-evals", "10",
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    import json

    doc = json.loads(res.output)
    assert doc["target"] == "yield" and doc["check"]["seed"] == 1 and doc["samples"] == 64
    assert doc["optimum"]["yield"] >= doc["start"]["yield"]
