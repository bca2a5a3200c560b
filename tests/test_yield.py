"""Design yield (optimizers/yield_.py): Wilson's interval, limits, and an independent 1-D quadrature."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs import resolve_design
from .paper import evaluate
from ggopt.optimizers import OptimizeError
from ggopt.optimizers.text import parse_constraint
from ggopt.optimizers.yield_ import design_yield, wilson_interval


def test_wilson_interval_limits():
    z = 1.959963984540054
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(z * z / (10 + z * z), rel=1e-12)  # closed form at p = 0
    lo, hi = wilson_interval(10, 10)
    assert hi == pytest.approx(1.0, abs=1e-12) and lo == pytest.approx(10 / (10 + z * z), rel=1e-12)  # p = 1
    lo, hi = wilson_interval(500, 1000)
    assert (lo + hi) / 2 == pytest.approx(0.5, abs=1e-12)                      # symmetric at p = 1/2
    assert hi - lo == pytest.approx(2 * z * np.sqrt(0.25 / 1000 + z * z / 4e6) / (1 + z * z / 1000), rel=1e-12)


def test_zero_spread_gives_the_nominal_verdict():
    t = float(evaluate("lateral", resolve_design("lateral", None, "A", []).design).t_half()[0])  # 0.4680, model.md 7
    ok = design_yield("lateral", [parse_constraint(f"t_half<={t * 1.001!r}")], start="A", samples=16)
    bad = design_yield("lateral", [parse_constraint(f"t_half<={t * 0.999!r}")], start="A", samples=16)
    assert ok.yield_ == 1.0 and bad.yield_ == 0.0


def test_uniform_one_key_matches_a_quadrature():
    """One key uniform +-10 %: the yield is the measure of the interval meeting the requirement."""
    req = parse_constraint("t_half<=0.32")
    r = design_yield("lateral", [req], start="paper-optimum", relative={"b_a": 0.10}, samples=4096, seed=2,
                     distribution="uniform")
    d = resolve_design("lateral", None, "paper-optimum", []).design
    b = d["b_a"] * (1 + np.linspace(-0.1, 0.1, 20001))
    grid = {k: np.full(b.shape, v) for k, v in d.items()}
    grid["b_a"] = b
    exact = float(np.mean(evaluate("lateral", grid).t_half() <= 0.32))
    assert 0.0 < exact < 1.0
    assert r.yield_ == pytest.approx(exact, abs=2e-3)
    assert r.interval[0] <= exact <= r.interval[1]


def test_cli_yield_and_bad_spread():
    res = CliRunner().invoke(cli, ["yield", "lateral", "--spread", "b_a=1%", "--require", "t_half<=0.5",
                                   "--samples", "64", "--format", "json"])
    assert res.exit_code == 0, res.output
    assert '"yield"' in res.output
    res = CliRunner().invoke(cli, ["yield", "lateral", "--spread", "b_a=-1%", "--require", "t_half<=0.5"])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--spread" in res.output
    with pytest.raises(OptimizeError, match="distribution"):
        design_yield("lateral", [parse_constraint("t_half<=0.5")], distribution="beta")
