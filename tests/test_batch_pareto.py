"""The batch kind ``pareto`` (studies/kinds.py, docs/pareto.md): expectations on a front."""

from __future__ import annotations

import json

from click.testing import CliRunner

from ggopt.cli.main import cli

STUDY = """
[[study]]
name = "front"
kind = "pareto"
group = "longitudinal"
start = "fig5"
points = 3
anchor_evals = 300
evals_per_point = 200
at = 4.2115
expect = ["n_points >= 2", "hypervolume >= 1e-9", "f1_at <= 0.3408"]
"""


def test_pareto_study_meets_its_expectations(tmp_path):
    f = tmp_path / "b.toml"
    f.write_text(STUDY)
    out = tmp_path / "out"
    r = CliRunner().invoke(cli, ["batch", str(f), "--out", str(out)])
    # fig5 (b_a 5, gamma1 0.4) has forced pitch 4.2115 and t_half 0.3408 (docs/model.md section 7), so
    # the front's best t_half at forced pitch <= 4.2115 can be no worse than fig5's own. (The budgets, 300 and
    # 200 evaluations, gave the same 3 points, hypervolume and f1_at (0.29825) as 800 and 600, at 1/3 the CPU.)
    assert r.exit_code == 0, r.output
    doc = json.loads(next(out.rglob("front.json")).read_text())
    assert len(doc["points"]) >= 2
