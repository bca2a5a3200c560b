"""The solar radiation objectives trim_angle@ALT and pointing_error@ALT (docs/solar.md, "Objectives")."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs import resolve_design
from ggopt.configs.solar import parse_physical
from ggopt.core import get_objective, objectives_for
from .paper import evaluate
from ggopt.core.errors import ObjectiveError
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.solar import BLOWN_OVER_DEG, SolarEquations, solar_params, trim

#: One xdist worker runs this module, so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_solar_objectives")


@pytest.fixture(scope="module")
def rod():
    return resolve_design("three-axis", "typical-rod", None, ())


def _ev(rod, **over):
    d = {**rod.design, **over}
    return evaluate("three-axis", d, spacecraft=rod.spacecraft)


def test_trim_angle_is_the_core_trim_and_the_cli_trim(rod):
    """trim_angle@6437 on typical-rod: an independent call of core trim (1e-10), `ggopt solar trim
    --altitude 6437` (1e-10), and 13.00 deg to 0.01 (docs/solar.md section 9's table)."""
    value = get_objective("trim_angle@6437", "three-axis")(_ev(rod))
    sc = rod.spacecraft
    eqs = SolarEquations(nonlinear_equations(sc), parse_physical(sc))
    direct = math.degrees(float(trim(eqs, solar_params(rod.design, parse_physical(sc), 6437.0, shadow=False)).angle[0]))
    assert value.shape == (1,)
    assert abs(value[0] - direct) <= 1e-10
    res = CliRunner().invoke(cli, ["solar", "trim", "--preset", "typical-rod", "--altitude", "6437", "--format", "json"])
    assert res.exit_code == 0, res.output
    assert abs(value[0] - json.loads(res.output)["trim"][0]["trim_deg"]) <= 1e-10
    assert abs(value[0] - 13.00) <= 0.01
    # The plain name is the default altitude, 6437 km (docs/solar.md, "Objectives").
    assert get_objective("trim_angle")(_ev(rod))[0] == value[0]


def test_trim_angle_forms(rod):
    """The continuous form is the angle itself and ``trim_angle<=V`` is ``angle - V`` (``>=``: reversed),
    where an equilibrium exists (docs/solar.md, "Objectives")."""
    ev = _ev(rod, k_h=np.array([0.0, 0.5]))
    obj = get_objective("trim_angle@20000")
    a = obj(ev)
    assert np.all(np.isfinite(a)) and np.all(a < BLOWN_OVER_DEG)
    np.testing.assert_allclose(obj.surrogate(ev), a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(obj.constraint(ev, "<=", 30.0), a - 30.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(obj.constraint(ev, ">=", 30.0), 30.0 - a, rtol=0, atol=1e-12)
    assert obj.limit_error("<=", 0.0) is not None  # an angle limit must be > 0


def test_sweep_over_the_spring_reduces_the_trim():
    """`ggopt sweep --objective trim_angle@20000` over k_h: non-increasing (docs/solar.md section 7 and
    the issue's check: a spring reduces the trim monotonically), and a spring does reduce it."""
    res = CliRunner().invoke(cli, ["sweep", "three-axis", "--preset", "typical-rod", "--grid", "k_h=0:1:5",
                                   "--objective", "trim_angle@20000", "--out", "-"])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader(io.StringIO(res.output)))
    k = np.array([float(r["k_h"]) for r in rows])
    a = np.array([float(r["trim_angle@20000"]) for r in rows])
    assert k.tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert np.all(np.diff(a) <= 0.0)
    assert a[-1] < a[0] - 1.0


@pytest.mark.parametrize("name, words", [
    ("trim_angle@50", ["out of range", "100 <= ALT < 1e+06", "'50'"]),
    ("trim_angle@abc", ["not a number", "100 <= ALT < 1e+06", "'abc'"]),
    ("pointing_error@1e6", ["out of range", "100 <= ALT < 1e+06"]),
])
def test_bad_altitude_is_a_one_line_error(name, words):
    """A bad ALT names the parameter, the value and the valid range, one line (brief: bad input)."""
    with pytest.raises(ObjectiveError) as exc:
        get_objective(name)
    msg = str(exc.value)
    assert "\n" not in msg and "circular orbit altitude ALT" in msg
    for w in words:
        assert w in msg


def test_no_physical_scale_is_a_one_line_error():
    """The paper's preset and a description without [physical] name what is missing; the CLI exits 2."""
    obj = get_objective("trim_angle@20000")
    paper = evaluate("three-axis", resolve_design("three-axis", None, None, ()).design)
    with pytest.raises(ObjectiveError, match=r"needs a spacecraft description with a \[physical\] table") as e1:
        obj(paper)
    tip = resolve_design("three-axis", "etkin-tip-masses", None, ())
    with pytest.raises(ObjectiveError, match=r"etkin-tip-masses has no \[physical\] table") as e2:
        obj(evaluate("three-axis", tip.design, spacecraft=tip.spacecraft))
    assert "\n" not in str(e1.value) + str(e2.value)
    with pytest.raises(ObjectiveError, match=r"objective 'pointing_error' needs a spacecraft description"):
        get_objective("pointing_error")(paper)
    res = CliRunner().invoke(cli, ["sweep", "three-axis", "--grid", "b_a=3:5:2", "--objective", "trim_angle",
                                   "--out", "-"])
    assert res.exit_code == 2
    assert "[physical]" in res.output and "Traceback" not in res.output


def test_solar_objectives_are_asked_for_by_name_only():
    """Both need a [physical] table, so neither is in a group's "every objective" (docs/solar.md, "Objectives")."""
    for group in ("longitudinal", "lateral", "three-axis"):
        plain = [o.name for o in objectives_for(group)]
        every = [o.name for o in objectives_for(group, expensive=True)]
        assert "trim_angle" not in plain and "pointing_error" not in plain
        assert "trim_angle" in every and "pointing_error" in every


def test_optimize_with_a_trim_constraint(rod):
    """`optimize --constraint "trim_angle@20000<=30"` over k_h alone: t_half grows with the spring
    (docs/solar.md section 9: a spring pays in damping) and the trim falls with it, so the optimum
    is on the constraint's boundary: trim 30 deg (1e-4), feasible, at a k_h whose independent
    trim_angle is the same, and above the spring-free trim's k_h = 1 (34.43 deg > 30, measured)."""
    res = CliRunner().invoke(cli, ["optimize", "three-axis", "--preset", "typical-rod", "--free", "k_h",
                                   "--bounds", "k_h=0:5", "--objective", "t_half", "--constraint",
                                   "trim_angle@20000<=30", "--method", "nlopt:LN_COBYLA", "--max-evals", "60",
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    best = json.loads(res.output)["best"]
    c = best["constraints"]["trim_angle@20000<=30"]
    assert best["feasible"] and c["active"]
    assert abs(c["value"] - 30.0) <= 1e-4
    k = best["design"]["k_h"]
    assert 1.0 < k < 5.0
    again = get_objective("trim_angle@20000")(_ev(rod, k_h=k))[0]
    assert abs(again - c["value"]) <= 1e-10
    assert get_objective("t_half")(_ev(rod, k_h=0.99 * k))[0] < best["objective"]


def test_one_trim_per_evaluation_for_every_form(rod, monkeypatch):
    """An optimizer asks one Evaluation for trim_angle's value, continuous form and constraint form: the
    trim runs once (Evaluation.once), every form equals a fresh evaluation's, and what it hands out is a
    copy (changing it changes nothing after). Another altitude is another trim."""
    import ggopt.core.environment.solar as solar

    calls = []
    real = solar.trim

    def counted(eqs, p, *a, **kw):
        calls.append(1)
        return real(eqs, p, *a, **kw)

    monkeypatch.setattr(solar, "trim", counted)
    obj = get_objective("trim_angle@20000")
    ev = _ev(rod)
    value = obj(ev)
    form = obj.surrogate(ev)
    g = obj.constraint(ev, "<=", 10.0)
    assert len(calls) == 1
    fresh = obj(_ev(rod))
    assert len(calls) == 2
    np.testing.assert_array_equal(value, fresh)
    np.testing.assert_array_equal(form, fresh)  # the angle itself where an equilibrium exists
    np.testing.assert_array_equal(g, fresh - 10.0)
    value[:] = -1.0
    np.testing.assert_array_equal(obj(ev), fresh)
    get_objective("trim_angle@30000")(ev)
    assert len(calls) == 3
