"""The Pareto front (optimizers/pareto.py, docs/pareto.md): invariants and the 2-D hypervolume."""

from __future__ import annotations

import numpy as np
import pytest

from .paper import evaluate
from ggopt.core.objectives import compute
from ggopt.optimizers import OptimizeError
from ggopt.optimizers.pareto import hypervolume_2d, nondominated, pareto_front


def _grid_hypervolume(F, ref, n=2001):
    """An independent formulation: the dominated fraction of a fine grid of the reference box."""
    F = np.asarray(F)
    lo = F.min(axis=0)
    x = np.linspace(lo[0], ref[0], n)
    y = np.linspace(lo[1], ref[1], n)
    X, Y = np.meshgrid((x[:-1] + x[1:]) / 2, (y[:-1] + y[1:]) / 2)
    dom = np.zeros(X.shape, dtype=bool)
    for f1, f2 in F:
        dom |= (X >= f1) & (Y >= f2)
    return dom.mean() * (ref[0] - lo[0]) * (ref[1] - lo[1])


def test_hypervolume_of_a_staircase_matches_a_grid_count():
    F = np.array([[1.0, 5.0], [2.0, 3.0], [4.0, 1.0], [3.0, 4.0]])  # the last is dominated by (2, 3)
    ref = (6.0, 7.0)
    # by hand: (6-1)(7-5) + (6-2)(5-3) + (6-4)(3-1) = 10 + 8 + 4 = 22
    assert hypervolume_2d(F, ref) == pytest.approx(22.0, rel=1e-12)
    assert hypervolume_2d(F, ref) == pytest.approx(_grid_hypervolume(F, ref), rel=5e-3)
    assert list(nondominated(F)) == [True, True, True, False]


def test_longitudinal_front_is_verified_and_non_dominated():
    f = pareto_front("longitudinal", start="fig5", points=4, anchor_evals=1500, evals_per_point=300)
    assert len(f.points) >= 3
    F = np.array([p.values for p in f.points])
    assert nondominated(F).all()                       # invariant: nothing on it is dominated
    assert np.all(np.diff(F[:, 0]) > 0) and np.all(np.diff(F[:, 1]) < 0)  # a trade-off, ordered
    for p in f.points:                                 # each point re-evaluated afresh by the core
        v = compute(evaluate("longitudinal", p.design), ["t_half", "forced_pitch"])
        assert v["t_half"][0] == pytest.approx(p.values[0], rel=1e-12)
        assert v["forced_pitch"][0] == pytest.approx(p.values[1], rel=1e-12)
        if p.epsilon is not None:                      # the epsilon level holds
            assert p.values[1] <= p.epsilon * (1 + 1e-9)
    assert f.hypervolume == pytest.approx(_grid_hypervolume(F, f.reference), rel=5e-3)


def test_bad_objectives_name_the_parameter():
    with pytest.raises(OptimizeError, match="objectives"):
        pareto_front("longitudinal", objectives=("t_half", "t_half"))
    with pytest.raises(OptimizeError, match="points"):
        pareto_front("longitudinal", points=1)


def test_cli_writes_the_front_atomically_and_exits_0(tmp_path):
    import json

    import pandas as pd
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    out = tmp_path / "front"
    res = CliRunner().invoke(cli, ["pareto", "longitudinal", "--start", "fig5", "--points", "3",
                                   "--anchor-evals", "800", "--evals-per-point", "200", "--out", str(out),
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    csv = pd.read_csv(out / "front.csv")
    pq = pd.read_parquet(out / "front.parquet")
    assert len(csv) == len(pq) == len(doc["points"]) >= 2
    assert list(csv["t_half"]) == pytest.approx(list(pq["t_half"]), rel=1e-12)
    assert (out / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(out.glob(".*.tmp"))  # no temporary file left behind


def test_cli_bad_objectives_is_one_line_exit_2():
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    res = CliRunner().invoke(cli, ["pareto", "longitudinal", "--objectives", "t_half"])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and "--objectives" in lines[0] and "Traceback" not in res.output
