"""The ceiling search (docs/solar.md section 8): every crossing of the budget, the ceiling, the windows below it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ggopt.configs import resolve_design
from ggopt.configs.solar import parse_physical
from ggopt.core.errors import GGoptError
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.solar import SolarEquations, SolarError, ceiling_search, pointing_error, solar_params

from .conftest import COMPILED

#: One xdist worker runs this module (the "compiled" group, tests/conftest.py: the kernels compile there only),
#: so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = COMPILED

BUDGET = math.radians(5.0)
LO, HI = 500.0, 40_000.0


def cubic_law(roots_km, sign=1.0):
    """error = budget (1 + sign c prod(ln h - ln h_i)): crosses the budget exactly at the roots h_i (analytic)."""
    xs = np.log(np.asarray(roots_km, float))

    def fn(h):
        x = np.log(np.asarray(h, float))
        e = BUDGET * (1.0 + sign * 0.3 * np.prod([x - xi for xi in xs], axis=0))
        return e, np.zeros_like(e)

    return fn


# Linear interpolation in log h between a bracket refined 16-fold from the scan's step (0.63 in ln h: 8 points
# over 500-40,000 km) leaves an error below |f''| dx^2 / (8 |f'|) ~ 1e-3 in ln h for these cubics: 0.2% in altitude.
REL = 2e-3


def test_non_monotone_error_gives_the_last_upward_crossing_and_the_window_below():
    """Over the budget on (1500, 3500) km and above 12,000 km: ceiling 12,000, one window 1500-3500 (section 8)."""
    res = ceiling_search(cubic_law([1500.0, 3500.0, 12_000.0]), BUDGET, LO, HI)
    assert [d for _, d in res.crossings] == ["up", "down", "up"]
    for (h, _), exact in zip(res.crossings, (1500.0, 3500.0, 12_000.0)):
        assert h == pytest.approx(exact, rel=REL)
    assert res.ceiling_km == pytest.approx(12_000.0, rel=REL)
    assert res.bracket[0] < 12_000.0 < res.bracket[1]
    assert len(res.windows) == 1
    assert res.windows[0] == pytest.approx((1500.0, 3500.0), rel=REL)
    assert np.all(np.diff(res.altitudes) > 0)  # the grid is reported ascending


def test_within_budget_at_the_top_is_no_ceiling_but_windows_are_reported():
    """The error dips back under the budget above 30,000 km: no ceiling in the range (inf), two windows."""
    res = ceiling_search(cubic_law([1500.0, 3500.0, 12_000.0, 30_000.0], sign=-1.0), BUDGET, LO, HI)
    assert math.isinf(res.ceiling_km)
    assert [d for _, d in res.crossings] == ["up", "down", "up", "down"]
    assert len(res.windows) == 2
    assert res.windows[0] == pytest.approx((1500.0, 3500.0), rel=REL)
    assert res.windows[1] == pytest.approx((12_000.0, 30_000.0), rel=REL)


def test_over_budget_at_the_bottom_starts_a_window_at_the_range_bottom():
    """Over at 500 km, under from 800 to 5000 km, over above: window 500-800, ceiling 5000."""
    res = ceiling_search(cubic_law([800.0, 5000.0, 200.0]), BUDGET, LO, HI)
    assert res.ceiling_km == pytest.approx(5000.0, rel=REL)
    assert res.windows[0][0] == LO and res.windows[0][1] == pytest.approx(800.0, rel=REL)


def test_monotone_law_and_the_limits():
    """A single crossing (the old search's case), everywhere over (nan), never over (inf, no crossing)."""
    res = ceiling_search(cubic_law([7000.0]), BUDGET, LO, HI)
    assert res.ceiling_km == pytest.approx(7000.0, rel=REL) and res.windows == () and len(res.crossings) == 1
    assert math.isnan(ceiling_search(lambda h: (np.full(h.size, 1.0), np.zeros(h.size)), BUDGET, LO, HI).ceiling_km)
    never = ceiling_search(lambda h: (np.zeros(h.size), np.zeros(h.size)), BUDGET, LO, HI)
    assert math.isinf(never.ceiling_km) and never.crossings == () and never.altitudes.size == 8


def test_a_stopped_case_counts_as_over_and_sits_at_the_log_middle():
    """inf (stopped over budget) above 9000 km: the crossing is the refined bracket's log middle, within it."""
    res = ceiling_search(lambda h: (np.where(h > 9000.0, np.inf, 0.0), np.zeros(h.size)), BUDGET, LO, HI)
    assert res.bracket[0] <= 9000.0 < res.bracket[1]
    assert res.ceiling_km == pytest.approx(math.sqrt(res.bracket[0] * res.bracket[1]), rel=1e-12)
    assert res.bracket[1] / res.bracket[0] < math.exp(0.63 / 16 * 1.01)  # 2 rounds of 4-fold k-section


@pytest.mark.parametrize("kw,needle", [({"budget": 0.0}, "budget = 0.0"), ({"points": 2}, "points = 2"),
                                       ({"lo_km": 50.0}, "altitude = 50.0"), ({"split": 0}, "split = 0")])
def test_bad_search_settings_are_one_line_errors(kw, needle):
    args = {"budget": BUDGET, "lo_km": LO, "hi_km": HI, **kw}
    b, lo, hi = args.pop("budget"), args.pop("lo_km"), args.pop("hi_km")
    with pytest.raises(SolarError) as exc:
        ceiling_search(cubic_law([7000.0]), b, lo, hi, **args)
    assert isinstance(exc.value, GGoptError) and needle in str(exc.value) and "valid" in str(exc.value)


def test_the_stop_limit_is_on_the_hub_only():
    """A rod's trim is not a pointing error: at 6437 km the typical rod trims 13 deg (section 9) while the body
    stays near 4 deg, so a 10 deg limit (a 5 deg budget's) must not stop it, and the motion is the one run
    without a limit (the stop is an event, which does not change the integration): equal to 1e-12 rad."""
    r = resolve_design("three-axis", "typical-rod", None, ())
    ph = parse_physical(r.spacecraft)
    eqs = SolarEquations(nonlinear_equations(r.spacecraft), ph)
    p = solar_params(r.design, ph, 6437.0)
    limited = pointing_error(eqs, p, orbits=2.0, limit_deg=10.0)
    free = pointing_error(eqs, p, orbits=2.0)
    assert not limited.tumbled[0]
    np.testing.assert_allclose(limited.peak, free.peak, rtol=0, atol=1e-12)
    assert limited.error[0] < math.radians(10.0)


def test_a_window_narrower_than_the_scan_step_is_missed_as_documented():
    """A window inside one scan step (11,506-21,542 km at 8 points) is not seen: the scan is what detects
    crossings (docs/solar.md section 8); 16 points see it."""
    law = cubic_law([12_000.0, 20_000.0], sign=-1.0)
    assert ceiling_search(law, BUDGET, LO, HI).crossings == ()
    res = ceiling_search(law, BUDGET, LO, HI, points=16)
    assert res.windows[0] == pytest.approx((12_000.0, 20_000.0), rel=REL)


# -- ceiling_km@BUDGET in the registry (docs/solar.md, "Objectives") ------------------------------------

def test_ceiling_km_is_the_ceiling_command(monkeypatch):
    """ceiling_km@5 on typical-rod equals `ggopt solar ceiling --budget 5` with the same search settings (an
    independent call path: the CLI calls core ceiling directly, the objective goes through the registry and its
    cache), to 1e-9 relative (the same arithmetic). The settings are made cheaper here (3 scan points, no refinement,
    2 orbits, no shooting) to keep the test short; the cache key includes them."""
    import json

    from click.testing import CliRunner

    import ggopt.core.environment.solar as solar
    from ggopt.cli.main import cli
    from ggopt.core import get_objective
    from .paper import evaluate

    cheap = {"lo_km": 500.0, "hi_km": 40_000.0, "points": 3, "rounds": 0, "orbits": 2.0, "shoot": 0}
    monkeypatch.setattr(solar, "CEILING_OBJECTIVE", cheap)
    r = resolve_design("three-axis", "typical-rod", None, ())
    ev = evaluate("three-axis", r.design, spacecraft=r.spacecraft)
    value = get_objective("ceiling_km@5", "three-axis")(ev)
    res = CliRunner().invoke(cli, ["solar", "ceiling", "--budget", "5", "--points", "3", "--rounds", "0",
                                   "--orbits", "2", "--shoot", "0", "--format", "json"])
    assert res.exit_code == 0, res.output
    expected = json.loads(res.output)["ceilings"][0]["ceiling_km"]
    assert value.shape == (1,) and math.isfinite(value[0])
    assert value[0] == pytest.approx(expected, rel=1e-9)
    assert get_objective("ceiling_km")(ev)[0] == value[0]  # the plain name is the default budget, 5 deg
    obj = get_objective("ceiling_km@5")
    assert obj.sense == "max" and obj.expensive
    np.testing.assert_allclose(obj.surrogate(ev), -value, rtol=0, atol=0)  # minimized: minus the ceiling
    np.testing.assert_allclose(obj.constraint(ev, ">=", 20_000.0), 20_000.0 - value, rtol=0, atol=1e-9)


def test_ceiling_km_forms_clip_to_the_range(monkeypatch):
    """inf (never over budget) clips to the range's top and nan (always over) to its bottom, so that
    `ceiling_km@B>=V` is continuous and finite (docs/solar.md, "Objectives"); the value keeps inf and nan."""
    import ggopt.core.environment.solar as solar
    from ggopt.core import get_objective
    from .paper import evaluate

    r = resolve_design("three-axis", "typical-rod", None, ())
    ev = evaluate("three-axis", {**r.design, "k_h": np.array([0.0, 1.0])}, spacecraft=r.spacecraft)
    monkeypatch.setattr(solar, "ceiling_km", lambda ev, b, name="ceiling_km": np.array([np.inf, np.nan]))
    obj = get_objective("ceiling_km@7")
    v = obj(ev)
    assert math.isinf(v[0]) and math.isnan(v[1])
    np.testing.assert_array_equal(obj.constraint(ev, ">=", 20_000.0), [20_000.0 - HI, 20_000.0 - LO])
    np.testing.assert_array_equal(obj.surrogate(ev), [-HI, -LO])


def test_ceiling_km_needs_a_physical_table_and_a_budget_in_range():
    """One-line ObjectiveError on the paper's preset (no [physical]); a bad BUDGET names it and its range;
    the CLI exits 2 without a traceback."""
    from click.testing import CliRunner

    from ggopt.cli.main import cli
    from ggopt.core import get_objective
    from .paper import evaluate
    from ggopt.core.errors import ObjectiveError

    paper = evaluate("three-axis", resolve_design("three-axis", None, None, ()).design)
    with pytest.raises(ObjectiveError, match=r"objective 'ceiling_km' needs a spacecraft description") as exc:
        get_objective("ceiling_km@5")(paper)
    assert "\n" not in str(exc.value)
    for bad in ("0", "45", "nan"):
        with pytest.raises(ObjectiveError, match=r"peak pointing error budget BUDGET = .*valid: 0.01 <= BUDGET < 45"):
            get_objective(f"ceiling_km@{bad}")
    res = CliRunner().invoke(cli, ["sweep", "three-axis", "--grid", "b_a=3:5:2", "--objective", "ceiling_km@5",
                                   "--out", "-"])
    assert res.exit_code == 2 and "[physical]" in res.output and "Traceback" not in res.output


# -- the eccentricity's forced pitch (docs/solar.md section 8) ------------------------------------------

@pytest.fixture(scope="module")
def rod():
    r = resolve_design("three-axis", "typical-rod", None, ())
    ph = parse_physical(r.spacecraft)
    return r, ph, SolarEquations(nonlinear_equations(r.spacecraft), ph)


def test_eccentricity_zero_is_the_circular_result_and_adds_its_forced_pitch_to_pitch(rod):
    """E = 0 gives the circular result exactly; E > 0 adds E |theta0|/e to the pitch peak alone (the linear
    superposition bounded by the sum of peaks), with |theta0|/e the linear model's (docs/model.md section 3.2)."""
    from .paper import evaluate

    r, ph, eqs = rod
    p = solar_params(r.design, ph, 500.0)
    circ = pointing_error(eqs, p, orbits=2.0)
    zero = pointing_error(eqs, p, orbits=2.0, eccentricity=0.0)
    np.testing.assert_array_equal(zero.peak, circ.peak)
    np.testing.assert_array_equal(zero.error, circ.error)
    np.testing.assert_array_equal(zero.forced_pitch, [0.0])
    ell = pointing_error(eqs, p, orbits=2.0, eccentricity=0.01)
    fp = evaluate("three-axis", r.design, spacecraft=r.spacecraft).forced_pitch()[0]
    np.testing.assert_allclose(ell.peak[:, [0, 2]], circ.peak[:, [0, 2]], rtol=0, atol=0)
    assert ell.peak[0, 1] == pytest.approx(circ.peak[0, 1] + 0.01 * fp, rel=1e-14)
    assert ell.error[0] == max(ell.peak[0])


def test_without_radiation_the_pitch_error_is_the_forced_pitch(rod):
    """No radiation, E = 0.01: the pitch error is E |theta0|/e (docs/model.md section 3.2), and that is the
    nonlinear periodic pitch amplitude in the exact elliptic orbit (pitch_amplitude@0.01, Floquet, an independent
    formulation) to 1e-3 relative (the difference is of higher order in E; 4e-5 measured)."""
    from ggopt.core import get_objective
    from .paper import evaluate

    r, ph, eqs = rod
    pe = pointing_error(eqs, solar_params(r.design, ph, 500.0, pressure_scale=0.0), orbits=2.0, eccentricity=0.01)
    ev = evaluate("three-axis", r.design, spacecraft=r.spacecraft)
    assert pe.peak[0, 0] == 0.0 and pe.peak[0, 2] == 0.0
    assert pe.error[0] == pytest.approx(0.01 * ev.forced_pitch()[0], rel=1e-12)
    exact = math.radians(get_objective("pitch_amplitude@0.01")(ev)[0])
    assert pe.error[0] == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("value,needle", [("1", "'1' is out of range"), ("-0.1", "'-0.1' is out of range"),
                                          ("nan", "'nan' is not a finite number")])
@pytest.mark.parametrize("command", [["pointing", "--altitude", "500"], ["ceiling", "--budget", "5"]])
def test_bad_eccentricity_is_one_line_exit_2(command, value, needle):
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    res = CliRunner().invoke(cli, ["solar", *command, "--eccentricity", value])
    msg = res.output.strip()
    assert res.exit_code == 2 and "\n" not in msg and "--eccentricity" in msg and needle in msg
    assert "valid: 0 <= E < 1" in msg
    with pytest.raises(SolarError, match="eccentricity = .* valid: 0 <= E < 1"):
        pointing_error(None, {}, eccentricity=float(value) if value != "nan" else math.nan)


def test_optimize_takes_a_ceiling_constraint(monkeypatch):
    """`optimize --constraint "ceiling_km@5>=20000"` is wired through the registry's constraint form: with an
    injected ceiling law 10,000 (1 + k_h) km (analytic, instead of the minutes-long search) the constraint holds
    for k_h >= 1, and t_half grows with the spring (docs/solar.md section 9), so the optimum is k_h = 1 (1e-3)
    with the constraint active."""
    import json

    from click.testing import CliRunner

    import ggopt.core.environment.solar as solar
    from ggopt.cli.main import cli

    monkeypatch.setattr(solar, "ceiling_km",
                        lambda ev, b, name="ceiling_km": 10_000.0 * (1.0 + np.asarray(ev.params["k_h"], float)))
    res = CliRunner().invoke(cli, ["optimize", "three-axis", "--preset", "typical-rod", "--free", "k_h",
                                   "--bounds", "k_h=0:5", "--objective", "t_half", "--constraint",
                                   "ceiling_km@5>=20000", "--method", "nlopt:LN_COBYLA", "--max-evals", "60",
                                   "--format", "json"])
    assert res.exit_code == 0, res.output
    best = json.loads(res.output)["best"]
    assert best["feasible"] and best["constraints"]["ceiling_km@5>=20000"]["active"]
    assert best["design"]["k_h"] == pytest.approx(1.0, abs=1e-3)
