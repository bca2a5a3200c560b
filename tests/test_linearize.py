"""The general linearizer (core/spacecraft/linear.py, core/spacecraft/multibody.py; docs/spacecraft.md).

Sources: the paper's Eqs. (26)-(27) (docs/model.md section 3, kept as the
oracle in core/spacecraft/model.py: paper_systems); invariants of a conservative
gyroscopic system; classical rigid-body limits (docs/model.md section 8); the
complex-step Jacobian of the nonlinear equations (an independent formulation).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.spacecraft import description_names, load_spacecraft, spacecraft_from_dict
from ggopt.core.spacecraft import model
from .paper import evaluate, systems as paper_preset_systems
from ggopt.core.errors import GGoptError, GroupError
from .etkin_tree import ETKIN
from ggopt.core.analysis.forced import forced_response
from ggopt.core.spacecraft.linear import groups, linearize, systems
from ggopt.core.analysis.modal import solve_modes
from ggopt.core.spacecraft.multibody import TrimError, linearize as linearize_numeric, nonlinear_equations
from ggopt.core.spacecraft.description import Body, Parameter, Part, Spacecraft

PRESETS = ("etkin-longitudinal", "etkin-lateral", "three-axis")


def _random_paper(n, seed):
    rng = np.random.default_rng(seed)
    return {
        "b_a": rng.uniform(0.3, 8.0, n), "bp_a": rng.uniform(0.0, 4.0, n), "gamma1": rng.uniform(0.0, 3.0, n),
        "gamma2": rng.uniform(0.0, 3.0, n), "i_hat": rng.uniform(0.0, 0.5, n), "mu": rng.uniform(0.001, 0.01, n),
        "A_b0": rng.uniform(0.3, 0.6, n), "B_b0": rng.uniform(0.3, 0.6, n), "C_b0": rng.uniform(0.3, 0.6, n),
    }


def _match(a, b):
    """Largest relative distance from each root of a to the nearest unused root of b (per design)."""
    worst = 0.0
    for x, y in zip(a, b):
        y = list(y)
        for s in x:
            j = int(np.argmin([abs(s - t) for t in y]))
            worst = max(worst, abs(s - y[j]) / max(1.0, abs(s)))
            y.pop(j)
    return worst


@pytest.mark.parametrize("group", ["longitudinal", "lateral", "three-axis"])
def test_paper_spacecraft_matches_eqs_26_27(group):
    """docs/model.md section 3: M, D, K and every eigenvalue equal Eqs. (26)-(27) to 1e-12 (random designs)."""
    p = _random_paper(200, seed=len(group))
    general, paper = paper_preset_systems(group, p), model.paper_systems(group, p)
    assert [s.group for s in general] == [s.group for s in paper]
    for g, o in zip(general, paper):
        assert g.coords == o.coords
        for X, Y in ((g.M, o.M), (g.D, o.D), (g.K, o.K)):
            scale = np.abs(Y).max(axis=(1, 2), keepdims=True)
            assert np.all(np.abs(X - Y) <= 1e-12 * scale)
        if o.forcing is None:
            assert g.forcing is None
        else:
            np.testing.assert_allclose(g.forcing, o.forcing, rtol=1e-12, atol=1e-12)
        assert [b.symmetry for b in g.blocks] == [b.symmetry for b in o.blocks]
        for bg, bo in zip(g.blocks, o.blocks):
            np.testing.assert_array_equal(bg.T, bo.T)
        ev_g = solve_modes(g, split=False).blocks[0].eigenvalues
        ev_o = solve_modes(o, split=False).blocks[0].eigenvalues
        assert _match(ev_g, ev_o) < 1e-12 * 1e2  # eigen-solver rounding of equal matrices is ~1e-14


@pytest.mark.parametrize("name", PRESETS)
def test_preset_files_are_the_production_spacecraft(name):
    """The shipped preset files (the production path) linearize exactly as the tree typed in code (tests/etkin_tree.py)."""
    sc = load_spacecraft(name)
    p = _random_paper(20, seed=5)
    a, b = linearize(sc, p), linearize(ETKIN, p)
    for k in ("M", "D", "G", "K", "forcing_sin", "forcing_cos"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=0, atol=1e-14)


def test_reference_values_through_the_general_path(longitudinal_fig5):
    """docs/model.md section 7 rows 1 and 4 (the model's own column, |error| below 1e-7)."""
    ev = evaluate("longitudinal", longitudinal_fig5)
    s = ev.eigenvalues("longitudinal", "antisymmetric")[0]
    top = s[np.argmax(s.imag)]
    assert abs(top - (-0.32368 + 1.70323j)) < 1e-5
    sym = ev.least_damped("longitudinal", "symmetric")[0]
    assert abs(sym - (-0.14933 + 1.88560j)) < 1e-5


def _random_design(sc, n, seed, spread=0.3):
    rng = np.random.default_rng(seed)
    return {k: v * rng.uniform(1 - spread, 1 + spread, n) if v else np.zeros(n) for k, v in sc.defaults.items()}


@pytest.mark.parametrize("name", ["etkin-tip-masses", "damped-boom", "skewed-hinges", "rigid-body", "three-axis"])
def test_invariants_of_every_description(name):
    """M SPD, D symmetric, G skew, K symmetric; forcing = -2 x theta column of M at q = 0 (docs/model.md 8)."""
    sc = load_spacecraft(name)
    lin = linearize(sc, _random_design(sc, 30, seed=1))
    assert np.all(lin.trim == 0)
    np.testing.assert_allclose(lin.M, np.swapaxes(lin.M, 1, 2), rtol=0, atol=1e-14)
    assert np.linalg.eigvalsh(lin.M).min() > 0
    np.testing.assert_allclose(lin.D, np.swapaxes(lin.D, 1, 2), rtol=0, atol=0)
    np.testing.assert_allclose(lin.G, -np.swapaxes(lin.G, 1, 2), rtol=0, atol=1e-14)
    np.testing.assert_allclose(lin.K, np.swapaxes(lin.K, 1, 2), rtol=0, atol=1e-13)
    theta = lin.coordinates.index("theta")
    np.testing.assert_allclose(lin.forcing_sin, -2.0 * lin.M[:, :, theta], rtol=0, atol=1e-13)
    np.testing.assert_allclose(lin.forcing_cos, 0.0, atol=1e-13)


@pytest.mark.parametrize("name", ["etkin-tip-masses", "damped-boom", "skewed-hinges", "three-axis"])
def test_generated_code_equals_numeric_kinematics(name):
    """Two formulations (mass-moment integrals on the tape, per-body kinematics) agree to rounding."""
    sc = load_spacecraft(name)
    p = _random_design(sc, 10, seed=2)
    a, b = linearize(sc, p), linearize_numeric(sc, p)
    for k in ("M", "D", "G", "K", "forcing_sin", "forcing_cos"):
        np.testing.assert_allclose(getattr(a, k), getattr(b, k), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["etkin-tip-masses", "damped-boom", "skewed-hinges"])
def test_linearization_is_the_jacobian_of_the_nonlinear_equations(name):
    sc = load_spacecraft(name)
    eq = nonlinear_equations(sc)
    p = _random_design(sc, 3, seed=3)
    lin = linearize(sc, p)
    n, h, z = eq.n, 1e-30, np.zeros((3, eq.n))
    for j in range(n):
        dq = np.zeros((3, n), complex)
        dq[:, j] = 1j * h
        np.testing.assert_allclose(-eq.forces(0.4, dq, z, p).imag / h, lin.K[:, :, j], rtol=0, atol=1e-12)
        np.testing.assert_allclose(-eq.forces(0.4, z, dq, p).imag / h, (lin.D + lin.G)[:, :, j], rtol=0, atol=1e-12)


def test_undamped_with_positive_definite_K_is_on_the_imaginary_axis():
    """Conservative gyroscopic system (docs/model.md section 7, last row): every Re s = 0 to rounding."""
    sc = load_spacecraft("etkin-tip-masses")
    p = _random_design(sc, 200, seed=4)
    p["gamma1"][:] = 0.0
    p["gamma2"][:] = 0.0
    lin = linearize(sc, p)
    pd = np.linalg.eigvalsh(lin.K).min(axis=1) > 1e-9
    assert pd.sum() > 20
    for s in systems(sc, "three-axis", {k: v[pd] for k, v in p.items()}):
        ev = np.concatenate([b.eigenvalues for b in solve_modes(s).blocks], axis=1)
        assert np.abs(ev.real).max() < 1e-9 * np.abs(ev).max()


def _rigid(A, B, C, extra=()):
    params = {k: Parameter(k, v) for k, v in dict(A=A, B=B, C=C).items()}
    hub = Body("body", None, parts=(Part("solid", (0.0, 0.0, 0.0), mass=1.0,
                                         inertia=(("name", "A"), ("name", "B"), ("name", "C"))),))
    return Spacecraft("rigid", "", params, (hub, *extra))


@pytest.mark.parametrize("A, B, C", [(0.9, 1.0, 0.4), (0.5, 0.6, 0.2), (1.2, 1.3, 0.5)])
def test_rigid_body_pitch_frequency_and_forced_pitch(A, B, C):
    """Classical limits (docs/model.md sections 3, 8): s = i sqrt(3 (A - C)/B); |theta0|/e = 2/(3 sigma_p - 1)."""
    sc = _rigid(A, B, C)
    p = {k: np.array([v]) for k, v in sc.defaults.items()}
    (lon, lat) = systems(sc, "three-axis", p)
    assert lon.coords == ("theta",)
    s = solve_modes(lon).blocks[0].eigenvalues[0]
    np.testing.assert_allclose(np.sort(s.imag), [-np.sqrt(3 * (A - C) / B), np.sqrt(3 * (A - C) / B)], rtol=1e-14)
    sigma = (A - C) / B
    amp = forced_response(lon).amplitude[0, 0]
    assert amp == pytest.approx(2.0 / abs(3 * sigma - 1), rel=1e-13)
    # roll-yaw of a rigid body: (A s^2 + 4 (B - C))(C s^2 + B - A) + (A - B + C)^2 s^2 = 0
    r = np.roots([A * C, 4 * (B - C) * C + (B - A) * A + (A - B + C) ** 2, 4 * (B - C) * (B - A)])
    expect = np.sort(np.sqrt(-r.real))
    got = np.sort(solve_modes(lat, split=False).blocks[0].eigenvalues[0].imag)
    np.testing.assert_allclose(got[got > 0], expect, rtol=1e-12)


def test_rigid_dumbbell_along_the_vertical():
    """Two point masses at z = -1 and +1 on fixed joints, a negligible hub: sqrt 3 in pitch, 2 in roll."""
    eps = 1e-10
    ends = tuple(Body(name, "body", (0.0, 0.0, z), "fixed", parts=(Part("point", (0.0, 0.0, 0.0), mass=1.0),))
                 for name, z in (("upper", -1.0), ("lower", 1.0)))
    sc = _rigid(eps, eps, eps, ends)
    p = {k: np.array([v]) for k, v in sc.defaults.items()}
    lon, lat = systems(sc, "three-axis", p)
    pitch = solve_modes(lon).blocks[0].eigenvalues[0]
    assert np.abs(pitch.imag).max() == pytest.approx(np.sqrt(3.0), rel=1e-8)
    roll = np.abs(solve_modes(lat, split=False).blocks[0].eigenvalues[0].imag)
    assert np.isclose(roll, 2.0, rtol=1e-8).any()


def _paper_doc(swap_axes=False, stabilizers_as_body=False):
    import tomllib

    from ggopt.configs import config_path

    data = tomllib.loads(config_path("presets", "three-axis.toml").read_text())
    if swap_axes:  # roll first, then pitch: a different universal joint, the same small motions
        for b in data["body"][1:]:
            b["axes"] = ["x", "y"]
            b["coordinates"] = b["coordinates"][::-1]
            b["damping"] = b["damping"][::-1]
    if stabilizers_as_body:  # the yaw stabilizers as a separate body on a fixed joint at x = 1
        hub = data["body"][0]
        rods = hub["parts"][2:]
        hub["parts"] = hub["parts"][:2]
        data["body"].append({"name": "stabilizers", "parent": "body", "hinge": [1, 0, 0], "joint": "fixed",
                             "parts": [{"rod": {"from": [0, 0, 0], "to": ["2*bp_a", 0, 0], "mass_per_length": "mu"}},
                                       {"rod": {"from": [-2, 0, 0], "to": ["-2 - 2*bp_a", 0, 0],
                                                "mass_per_length": "mu"}}]})
        del rods
    return data


@pytest.mark.parametrize("variant", [dict(swap_axes=True), dict(stabilizers_as_body=True)])
def test_spectrum_depends_only_on_the_mass_distribution(variant):
    """Invariant: the order of a joint's axes and where a fixed part is attached do not change the roots."""
    base = spacecraft_from_dict(_paper_doc(), "base.toml")
    other = spacecraft_from_dict(_paper_doc(**variant), "variant.toml")
    p = _random_paper(30, seed=6)

    def roots(sc):
        out = []
        for s in systems(sc, "three-axis", p):
            out.append(np.concatenate([b.eigenvalues for b in solve_modes(s).blocks], axis=1))
        return np.concatenate(out, axis=1)

    assert _match(roots(other), roots(base)) < 1e-10


def _offset_boom(offset, spring=0.5, tip=0.05):
    data = {
        "parameters": {"d": offset, "k": spring, "m": tip},
        "body": [
            {"name": "body", "parts": [{"solid": {"at": [0, 0, 0], "mass": 1, "inertia": [0.4, 0.6, 0.3]}}]},
            {"name": "boom", "parent": "body", "hinge": [0, 0, -1], "joint": "revolute", "axes": ["y"],
             "coordinates": ["alpha"], "damping": [0.2], "stiffness": ["k"],
             "parts": [{"rod": {"from": [0, 0, 0], "to": [0, 0, -4], "mass_per_length": 0.01}},
                       {"point": {"at": ["d", 0, -4], "mass": "m"}}]},
        ],
    }
    return spacecraft_from_dict(data, "offset.toml")


def test_offset_tip_mass_trims_and_linearizes_there():
    """q = 0 is not an equilibrium: Newton on the generalized forces, then the exact Jacobian there."""
    sc = _offset_boom(0.5)
    eq = nonlinear_equations(sc)
    p = {"d": np.array([0.5, 0.3]), "k": np.array([0.5, 0.2]), "m": np.array([0.05, 0.05])}
    lin = linearize(sc, p)
    assert np.all(np.abs(lin.trim[:, 3]) > 1e-3)  # the boom trims in pitch
    z = np.zeros((2, eq.n))
    np.testing.assert_allclose(eq.forces(0.0, lin.trim, z, p), 0.0, atol=1e-12)  # an equilibrium
    h = 1e-30
    for j in range(eq.n):
        dq = np.zeros((2, eq.n), complex)
        dq[:, j] = 1j * h
        np.testing.assert_allclose(-eq.forces(0.0, lin.trim + dq, z, p).imag / h, lin.K[:, :, j], atol=1e-12)
        np.testing.assert_allclose(-eq.forces(0.0, lin.trim, dq, p).imag / h, (lin.D + lin.G)[:, :, j], atol=1e-12)
    e = 1e-7
    for g in (0.3, 1.9):
        fe = (eq.forces(g, lin.trim, z, p, e=e) - eq.forces(g, lin.trim, z, p)) / e
        np.testing.assert_allclose(fe, lin.forcing_sin * np.sin(g) + lin.forcing_cos * np.cos(g), atol=1e-6)
    assert np.abs(lin.forcing_cos).max() > 1e-4  # a trimmed spacecraft is forced at cos(gamma) too


def test_no_equilibrium_nearby_names_the_force():
    """A heavy tip mass as far aside as below the hinge: the boom would hang at about 45 degrees."""
    sc = _offset_boom(4.0, spring=0.0, tip=1.0)
    with pytest.raises(TrimError, match="generalized force on (theta|alpha)") as err:
        linearize(sc, {"d": np.array([4.0]), "k": np.array([0.0]), "m": np.array([1.0])})
    assert isinstance(err.value, GGoptError) and isinstance(err.value, ValueError)


def test_groups_found_from_the_matrices():
    lin = linearize(ETKIN, {k: np.array([v]) for k, v in ETKIN.defaults.items()})
    names = groups(lin).names(lin.coordinates)
    assert names["longitudinal"] == model.LONGITUDINAL_COORDS and names["lateral"] == model.LATERAL_COORDS
    sc = load_spacecraft("skewed-hinges")
    p = {k: np.array([v]) for k, v in sc.defaults.items()}
    gr = groups(linearize(sc, p))
    assert not gr.decoupled and list(gr.names(sc.coordinates)) == ["three-axis"]
    with pytest.raises(GroupError, match=r"longitudinal group does not exist: M\[theta, alpha\]"):
        systems(sc, "longitudinal", p)
    (full,) = systems(sc, "three-axis", p)
    assert full.coords[0] == "theta" and set(full.coords) == set(sc.coordinates) and full.blocks == ()


def test_single_boom_has_no_mirror_split_but_the_paper_has():
    sc = load_spacecraft("damped-boom")
    p = {k: np.array([v]) for k, v in sc.defaults.items()}
    assert all(s.blocks == () for s in systems(sc, "three-axis", p))
    sc = load_spacecraft("etkin-tip-masses")
    p = {k: np.array([v]) for k, v in sc.defaults.items()}
    assert [[b.symmetry for b in s.blocks] for s in systems(sc, "three-axis", p)] == [
        ["antisymmetric", "symmetric"], ["antisymmetric", "symmetric"]]


def test_tip_masses_zero_is_the_three_axis_preset():
    """etkin-tip-masses with m_tip = 0 is the paper's spacecraft: the same matrices as Eqs. (26)-(27)."""
    sc = load_spacecraft("etkin-tip-masses")
    p = _random_paper(20, seed=7)
    lon, lat = systems(sc, "three-axis", dict(p, m_tip=np.zeros(20)))
    olon, olat = model.paper_systems("three-axis", p)
    for g, o in ((lon, olon), (lat, olat)):
        for X, Y in ((g.M, o.M), (g.D, o.D), (g.K, o.K)):
            np.testing.assert_allclose(X, Y, rtol=1e-12, atol=1e-13)


# -- the command ----------------------------------------------------------------
def _run(*args):
    return CliRunner().invoke(cli, list(args))


def test_cli_linearize_json_contract():
    r = _run("linearize", "longitudinal", "--preset", "etkin-longitudinal", "--set", "b_a=5", "--format", "json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    for key in ("coordinates", "groups", "trim", "M", "D", "G", "K", "forcing_sin", "forcing_cos"):
        assert key in doc
    assert doc["coordinates"] == ["theta", "alpha", "beta"]
    p = {k: np.array([v]) for k, v in doc["design"].items()}
    o = model.longitudinal_system(p)  # docs/model.md section 3
    np.testing.assert_allclose(doc["M"], o.M[0], rtol=1e-12)
    np.testing.assert_allclose(doc["K"], o.K[0], rtol=1e-12)
    np.testing.assert_allclose(doc["forcing_sin"], o.forcing[0].real, rtol=1e-12)
    assert doc["groups"]["lateral"] == ["phi", "psi", "kappa", "lambda"]


def test_cli_coupled_description(tmp_path):
    r = _run("linearize", "lateral", "--preset", "skewed-hinges")
    assert r.exit_code == 2 and "lateral group does not exist" in r.output and "Traceback" not in r.output
    r = _run("modes", "three-axis", "--preset", "skewed-hinges", "--format", "json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert set(doc["modes"][0]["shape"]) == {"theta", "phi", "psi", "alpha", "beta"}
    # a user's file: the same description copied elsewhere gives the same modes
    from ggopt.configs import config_path

    f = tmp_path / "mine.toml"
    f.write_text(config_path("descriptions", "skewed-hinges.toml").read_text())
    r2 = _run("modes", "three-axis", "--preset", str(f), "--format", "json")
    assert json.loads(r2.stdout)["modes"] == doc["modes"]


def test_every_shipped_description_loads():
    assert set(description_names()) >= {"etkin-tip-masses", "damped-boom", "skewed-hinges", "rigid-body"}
    for name in description_names():
        sc = load_spacecraft(name)
        assert sc.description


@pytest.mark.parametrize("key", ["b_a", "bp_a", "gamma1", "gamma2", "i_hat", "mu", "A_b0"])
def test_matrix_derivatives_by_complex_step(key):
    """dM, d(D+G), dK of the generated code equal central differences of Eqs. (26)-(27) (docs/model.md 3)."""
    from ggopt.core.spacecraft.linear import matrix_derivatives

    p = _random_paper(10, seed=8)
    d = matrix_derivatives(ETKIN, p, key)
    step = 1e-6 * np.maximum(np.abs(p[key]), 1.0)
    up, dn = dict(p), dict(p)
    up[key], dn[key] = p[key] + step, p[key] - step
    il, ia = [1, 3, 5], [0, 2, 4, 6]
    for idx, f in ((il, model.longitudinal_system), (ia, model.lateral_system)):
        a, b = f(up), f(dn)
        for X, A, B in (("M", a.M, b.M), ("DG", a.D, b.D), ("K", a.K, b.K)):
            fd = (A - B) / (2 * step[:, None, None])
            got = d[X][:, idx][:, :, idx]
            # central differences round at about eps |X| / step = 1e-10 |X|; the complex step does not
            np.testing.assert_allclose(got, fd, rtol=1e-6, atol=1e-8 * np.abs(A).max())


def test_one_design_is_evaluated_as_in_a_batch():
    """The one-design fast path (Python floats) gives bit-identical matrices to the batched path (IEEE arithmetic)."""
    p = _random_paper(3, seed=9)
    many = paper_preset_systems("three-axis", p)
    one = paper_preset_systems("three-axis", {k: v[1:2] for k, v in p.items()})
    for a, b in zip(many, one):
        for X, Y in ((a.M, b.M), (a.D, b.D), (a.K, b.K)):
            np.testing.assert_array_equal(X[1:2], Y)
