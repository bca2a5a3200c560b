"""Tests of tolerance-aware (robust) optimization: ``RobustProblem(Problem(...), tolerance)``, ``--tolerance``.

Known answers used here:
- the symmetric pitch mode, docs/model.md section 6: (B2 - B3) s^2 + G1 s + 3 B1 = 0, G1 = gamma1 B_b.
  Below critical damping Re s = -G1 / (2 (B2 - B3)), so over gamma1 +- d the worst case is at
  the low end; above it the slow real root (-G1 + sqrt(G1^2 - 12 B1 (B2 - B3))) / (2 (B2 - B3))
  rises with G1, so the worst case is at the high end. The robust optimum over a relative box
  +-d balances the two ends: with a = G(1 - d), c = G(1 + d), -a = -c + sqrt(c^2 - 4 m k)
  gives a (2 c - a) = 4 m k = G*^2, i.e. G = G* / sqrt((1 - d)(1 + 3 d)) (G* critical damping);
- invariants: the worst case over a box that contains the design is >= its nominal value; a
  zero tolerance is the nominal problem; the dense check contains the box's corners;
- the pitch stability boundary of three-axis (docs/model.md 7: the yaw stabilizers make pitch
  diverge): a design just inside it has a box that crosses it.
"""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.optimize import brentq, minimize_scalar

from ggopt.cli.main import cli
from ggopt.configs import resolve_design
from .paper import evaluate
from ggopt.optimizers import Problem, RobustProblem, minimize
from ggopt.optimizers.robust import box_points

MU, B_B0, B = 0.0025, 0.6, 5.0  # etkin-longitudinal preset and the fig5 start (docs/model.md 5)
LN2 = math.log(2)


def symmetric_coefficients(b: float = B):
    """(m, k) of the symmetric pitch mode m s^2 + G1 s + k (docs/model.md 3 and 6), a = 1."""
    mp = 2 * MU * b
    m_total = 1 + 2 * mp  # no yaw stabilizer in etkin-longitudinal
    Bp = mp * b * b / 3
    B1 = Bp + mp * b * (1 + b)
    B2 = Bp + mp * b * b * (1 - mp / m_total)
    B3 = (mp / m_total) * mp * b * b
    return B2 - B3, 3 * B1


def symmetric_re(gamma1: float) -> float:
    """max Re s of the symmetric mode at gamma1 (closed form)."""
    m, k = symmetric_coefficients()
    G = gamma1 * B_B0
    disc = G * G - 4 * m * k
    return -G / (2 * m) if disc <= 0 else (-G + math.sqrt(disc)) / (2 * m)


M_SYM, K_SYM = symmetric_coefficients()
GAMMA1_CRIT = 2 * math.sqrt(M_SYM * K_SYM) / B_B0


def sym_problem(tolerance=None):
    p = Problem("longitudinal", start="fig5", objective="t_half_symmetric", free=["gamma1"],
                bounds={"gamma1": (0.1, 10.0)})
    return p if tolerance is None else RobustProblem(p, tolerance)


def lhs(n_points, n_dims, seed=0):
    rng = np.random.default_rng(seed)
    u = (rng.random((n_points, n_dims)) + np.arange(n_points)[:, None]) / n_points
    for j in range(n_dims):
        u[:, j] = u[rng.permutation(n_points), j]
    return u


# -- the worst case itself ------------------------------------------------------
def test_symmetric_worst_case_is_at_the_low_end_below_critical_damping():
    assert 0.4 < GAMMA1_CRIT  # fig5's gamma1 0.4 is below critical damping (the periodic mode, docs/model.md 7)
    for spec, low in ((0.05, 0.4 * 0.95), ({"gamma1": 0.03}, 0.4 - 0.03)):
        p = sym_problem(tolerance=spec)
        b = p.evaluate(np.array([[0.4]]))
        sigma = low * B_B0 / (2 * M_SYM)  # docs/model.md 6: Re s = -G1 / (2 (B2 - B3))
        assert b.objective[0] == pytest.approx(LN2 / (2 * math.pi * sigma), rel=1e-9)
        assert b.nominal_objective[0] == pytest.approx(LN2 / (2 * math.pi * 0.4 * B_B0 / (2 * M_SYM)), rel=1e-9)
        assert b.surrogate[0] == pytest.approx(-sigma, rel=1e-9)


def test_symmetric_worst_case_is_at_the_high_end_above_critical_damping():
    g = 1.5 * GAMMA1_CRIT  # inside the bounds 0.1:10
    b = sym_problem(tolerance=0.1).evaluate(np.array([[g]]))
    assert b.surrogate[0] == pytest.approx(symmetric_re(1.1 * g), rel=1e-9)
    assert b.surrogate[0] > symmetric_re(0.9 * g)


def test_worst_case_is_never_better_than_nominal():
    nominal = Problem("lateral", start="A")
    robust = RobustProblem(Problem("lateral", start="A"), (0.02, {"gamma2": 0.01}))
    X = nominal.from_unit(lhs(60, nominal.n))
    bn, br = nominal.evaluate(X), robust.evaluate(X)
    assert robust.points == 17 and br.evaluation.n == 60 * 17
    # the nominal fields are the design's own
    np.testing.assert_array_equal(br.t_half, bn.t_half)
    np.testing.assert_array_equal(br.nominal_objective, bn.objective)
    # the box contains the design: the worst case is at least as bad
    assert np.all(br.worst_t_half >= br.t_half)
    assert np.all(br.objective >= bn.objective)
    assert np.all(br.surrogate >= bn.surrogate)
    assert np.any(br.surrogate > bn.surrogate + 1e-6)


def test_box_points_and_physical_clipping():
    Z, text = box_points(4)
    assert Z.shape == (17, 4) and not Z[0].any() and text == "centre + 16 corners"
    assert len({tuple(r) for r in Z}) == 17
    Z, _ = box_points(8)  # above FULL_CORNERS: centre, 16 faces, a fixed corner subset
    Z2, _ = box_points(8)
    np.testing.assert_array_equal(Z, Z2)
    assert np.all(np.abs(Z[17:]) == 1) and len(Z) <= 1 + 16 + 64
    assert np.all(np.abs((Z[17:] > 0).mean(axis=0) - 0.5) <= 0.1)  # each key low and high alike
    # an absolute half-width past i_hat = 0 is clipped to the physical range, not to the bounds
    p = RobustProblem(Problem("lateral", start="A", bounds={"i_hat": (0.02, 1)}), {"i_hat": 0.05})
    P = p.perturb(np.array([[3.0, 2.5, 0.73, 0.03]]))
    assert P.shape == (1, 3, 4)
    assert sorted(P[0, :, 3]) == pytest.approx([0.0, 0.03, 0.08])
    # a body inertia stays at most the sum of the other two (principal moments; B_b0 = C_b0 = 0.4)
    p = RobustProblem(Problem("lateral", start="A", free=["b_a", "A_b0"], bounds={"A_b0": (0.2, 0.8)},
                              design={"A_b0": 0.8}), 0.01)
    P = p.perturb(p.x0[None])
    assert P[0, :, 1].max() == pytest.approx(0.8, rel=1e-15) and P[0, :, 1].min() == pytest.approx(0.792)
    assert p.evaluate(p.x0[None]).worst_t_half.shape == (1,)  # evaluated, not a DesignError


def test_the_dense_check_finds_an_interior_worst_case():
    # forced pitch has an interior maximum in b_a at the resonance of Fig. 7 (docs/model.md 7: b_a 4,
    # gamma1 0.1 is near it). With the peak half-way between the centre and a corner of the box,
    # no box point sees it but the 5-level grid (levels at +-0.5 half-widths) does.
    kw = dict(start="fig5", design={"gamma1": 0.1}, objective="forced_pitch", free=["b_a"])
    nominal = Problem("longitudinal", **kw)
    peak = minimize_scalar(lambda b: -float(nominal.evaluate(np.array([[b]])).objective[0]),
                           bounds=(3.8, 4.6), method="bounded", options={"xatol": 1e-10}).x
    h = 0.2
    p = RobustProblem(Problem("longitudinal", **kw), {"b_a": h})
    x = np.array([peak - h / 2])
    box = p.evaluate(x[None])
    chk = p.worst_case_check(x)
    top = float(nominal.evaluate(np.array([[peak]])).objective[0])
    assert chk["points"] == 5 and chk["exceeds_box_points"] is True
    assert chk["objective"] == pytest.approx(top, rel=1e-9) and chk["objective"] > box.objective[0] * 1.01
    # at the peak itself the centre is the worst point: nothing to find
    assert p.worst_case_check(np.array([peak]))["exceeds_box_points"] is False


def test_tied_key_follows_its_leader_in_the_box():
    p = RobustProblem(Problem("three-axis", start="A", ties={"gamma1": "gamma2"}), 0.01)
    assert "gamma1" not in p.free and "gamma2" in p.tolerance.keys
    d = p.designs(p.perturb(p.x0[None])[0])
    np.testing.assert_array_equal(d["gamma1"], d["gamma2"])
    assert d["gamma2"].min() == pytest.approx(p.x0[p.free.index("gamma2")] * 0.99)


def test_a_box_across_the_pitch_stability_limit_is_unstable():
    # three-axis A with bp_a just inside the divergence of pitch (docs/model.md 7): nominal stable,
    # but a +1 % corner crosses the limit, so the worst case has no steady forced pitch
    base = dict(resolve_design("three-axis", None, "A", []).design)

    def pitch(bp):
        return float(evaluate("three-axis", dict(base, bp_a=bp)).max_real(group="longitudinal")[0])

    limit = brentq(pitch, 1.0, 2.0, xtol=1e-12)
    bp = limit * (1 - 0.002)
    p = RobustProblem(Problem("three-axis", start="A", design={"bp_a": bp},
                              constraints=[("forced_pitch", "<=", 100)]), 0.01)
    b = p.evaluate(p.x0[None])
    assert pitch(bp) < 0 and math.isfinite(b.t_half[0])
    assert b.worst_t_half[0] == math.inf
    assert b.constraint_values[0, 0] == math.inf and not b.feasible[0]
    r = minimize(p, "steepest-descent", max_iter=3)
    assert r.start["constraints"]["forced_pitch<=100"]["satisfied"] is False


# -- the methods on a tolerance --------------------------------------------------
def test_zero_tolerance_is_the_nominal_run():
    for method, kw in (("steepest-descent", {"max_iter": 8}), ("global", {"seed": 1, "max_evals": 400})):
        a = minimize(Problem("lateral", start="A"), method, **kw)
        b = minimize(RobustProblem(Problem("lateral", start="A"), 0.0), method, **kw)
        ra, rb = list(a.log.rows()), list(b.log.rows())
        cols = b.log.columns
        assert len(ra) == len(rb) > 0
        assert [c for c in cols if c not in ("worst_t_half_orbits", "nominal_objective")] == a.log.columns
        i, j = cols.index("worst_t_half_orbits"), cols.index("t_half_orbits")
        for x, y in zip(ra, rb):
            assert y[:i] + y[i + 2:] == x
            assert y[i] == y[j] and y[i + 1] == y[cols.index("objective")]
        assert b.design == a.design and b.worst_case["t_half_orbits"] == a.t_half


@pytest.mark.parametrize("method, kw, tol", [
    ("steepest-descent", {"max_iter": 200}, 1e-6),
    ("epigraph", {"max_evals": 400}, 1e-6),
    ("global", {"seed": 3, "max_evals": 1500}, 1e-6),
    ("nlopt:LN_COBYLA", {"max_evals": 400}, 1e-4),
    ("nlopt:LD_MMA", {"max_evals": 600}, 1e-4),
])
def test_every_method_finds_the_robust_critical_damping(method, kw, tol):
    d = 0.1
    r = minimize(sym_problem(tolerance=d), method, **kw)
    assert r.success or (method == "global" and r.status == 1 and r.feasible), r.message  # global: budget stop
    g_robust = GAMMA1_CRIT / math.sqrt((1 - d) * (1 + 3 * d))  # the module docstring
    s_robust = symmetric_re(g_robust * (1 - d))
    assert s_robust == pytest.approx(symmetric_re(g_robust * (1 + d)), rel=1e-9)  # both ends balance
    assert r.fun == pytest.approx(s_robust, abs=tol)
    assert r.design["gamma1"] == pytest.approx(g_robust, rel=1e-2)
    assert r.objective_value == pytest.approx(LN2 / (2 * math.pi * -symmetric_re(r.design["gamma1"])), rel=1e-9)
    assert r.worst_case["objective"] == pytest.approx(LN2 / (2 * math.pi * -s_robust), rel=1e-3)


def test_robust_optimum_beats_the_nominal_optimum_in_the_worst_case():
    nominal = minimize(Problem("lateral", start="A"), "global", seed=1, max_evals=1500)
    robust_problem = RobustProblem(Problem("lateral", start="A"), 0.01)
    robust = minimize(robust_problem, "global", seed=1, max_evals=1500)
    nominal_worst = float(robust_problem.evaluate(nominal.x[None]).worst_t_half[0])
    wc = robust.worst_case
    assert nominal_worst > nominal.t_half  # the nominal optimum is fragile
    assert wc["t_half_orbits"] < nominal_worst
    assert robust.t_half <= wc["t_half_orbits"]
    assert wc["points"] == 17 and wc["tolerance"]["relative"] == 0.01
    assert set(wc["tolerance"]["half_widths"]) == set(robust_problem.free)
    chk = wc["worst_case_check"]
    assert chk["points"] == 625 and chk["t_half_orbits"] >= wc["t_half_orbits"]  # the grid holds the corners
    assert robust.start["worst_case"]["t_half_orbits"] >= robust.start["t_half_orbits"]


# -- the command line -----------------------------------------------------------
def test_cli_reports_nominal_and_worst_case(tmp_path):
    out = tmp_path / "run"
    res = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", "--max-iter", "2", "--tolerance", "0.01",
                                   "--tolerance", "gamma2=0.005", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "t_half worst case [orbits]" in res.output and "17 points per design" in res.output
    assert "0.4680" in res.output  # the start's nominal t_half, docs/model.md 7
    doc = json.loads((out / "result.json").read_text())
    wc = doc["best"]["worst_case"]
    assert wc["tolerance"]["absolute"] == {"gamma2": 0.005}
    assert wc["tolerance"]["half_widths"]["gamma2"] == 0.005
    assert wc["t_half_orbits"] >= doc["best"]["t_half_orbits"]
    assert doc["start"]["worst_case"]["t_half_orbits"] >= doc["start"]["t_half_orbits"]
    with open(out / "history.csv") as f:
        rows = list(csv.DictReader(f))
    assert rows and all(float(r["worst_t_half_orbits"]) >= float(r["t_half_orbits"]) for r in rows)
    assert float(rows[0]["objective"]) == pytest.approx(doc["start"]["worst_case"]["objective"], rel=1e-15)


@pytest.mark.parametrize("args, needle", [
    (["--tolerance", "-0.01"], "the relative tolerance must be >= 0 and < 1"),
    (["--tolerance", "1.5"], "valid: 0 <= REL < 1"),
    (["--tolerance", "abc"], "'abc' is not a number"),
    (["--tolerance", "nan"], "the relative tolerance must be >= 0 and < 1"),
    (["--tolerance", "0.01", "--tolerance", "0.02"], "a relative tolerance is already given (0.01)"),
    (["--tolerance", "gamma2=-1"], "the half-width of gamma2 must be >= 0 and finite"),
    (["--tolerance", "gamma2=inf"], "the half-width of gamma2 must be >= 0 and finite"),
    (["--tolerance", "gamma2=0.1", "--tolerance", "gamma2=0.2"], "gamma2 is given twice"),
    (["--tolerance", "gama2=0.1"], "unknown design key 'gama2' (did you mean 'gamma2'?)"),
    (["--tolerance", "mu=0.001"], "mu is not free; valid: the free keys b_a, bp_a, gamma2, i_hat"),
    (["--tolerance", "gamma2="], "malformed --tolerance"),
])
def test_bad_tolerance_is_one_line_exit_2(args, needle):
    res = CliRunner().invoke(cli, ["optimize", "lateral", "--start", "A", *args])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), res.output
    assert needle in lines[0], lines[0]


def test_tolerance_on_a_tied_key_names_its_leader():
    res = CliRunner().invoke(cli, ["optimize", "three-axis", "--start", "A", "--tie", "gamma1=gamma2",
                                   "--tolerance", "gamma1=0.01"])
    assert res.exit_code == 2
    assert "gamma1 follows gamma2 (--tie gamma1); give the tolerance of gamma2" in res.output


def test_the_wrapper_is_the_worst_over_the_nominal_problems_box_points():
    """RobustProblem (a wrapper) evaluates the nominal Problem at the box's points and keeps the worst: its
    objective, continuous form and constraint forms equal the max over separate nominal evaluations of each
    perturbed design (an independent computation, the centre and 2^4 corners built here), bit for bit; the
    wrapped problem is unchanged (still nominal) and the wrapper has its coordinates."""
    import itertools

    nominal = Problem("lateral", start="A", constraints=[("period", ">=", 0.5)])
    robust = RobustProblem(nominal, 0.02)
    assert nominal.tolerance is None and nominal.points == 1 and robust.points == 17
    assert (robust.free, robust.x0.tolist(), robust.group) == (nominal.free, nominal.x0.tolist(), nominal.group)
    X = nominal.from_unit(np.random.default_rng(5).random((3, nominal.n)))
    b = robust.evaluate(X)
    for i, x in enumerate(X):
        corners = [x + 0.02 * np.abs(x) * np.array(z) for z in itertools.product((-1.0, 1.0), repeat=nominal.n)]
        points = np.vstack([x] + corners)
        e = nominal._evaluate(points)  # each perturbed design, nominal (no clipping to the bounds)
        assert b.objective[i] == e.objective.max() and b.surrogate[i] == e.surrogate.max()
        np.testing.assert_array_equal(b.g[i], e.g.max(axis=0))
        assert b.nominal_objective[i] == e.objective[0] and b.worst_t_half[i] == e.t_half.max()
        assert b.t_half[i] == nominal.evaluate(x[None, :]).t_half[0]
