"""The compiled equations and integrator (core/analysis/compiled.py) against the numpy reference path.

Independent formulations of the same model (docs/model.md section 8): the
numba kernels are loops written separately from core/spacecraft/multibody.py's
vectorized numpy expressions; the compiled DOP853 is checked against
scipy.integrate.solve_ivp's DOP853 driving the numpy equations at the same
tolerance; the compiled complex-step Jacobian against central differences.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ggopt.configs import load_preset, preset_names
from ggopt.configs.spacecraft import description_names, load_spacecraft
from ggopt.core.analysis import compiled
from ggopt.core.analysis.floquet import shoot
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.analysis.simulate import (RestrictedEquations, design_params, group_equations, rhs_and_jacobian,
                                 simulate, state_jacobian, state_rhs)

from .conftest import COMPILED

#: The "compiled" xdist group (tests/conftest.py): the kernels compile on one worker only.
pytestmark = [pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed"), COMPILED]


@pytest.fixture
def numpy_path():
    """The numpy reference path for the duration of a block (restored after)."""
    class Switch:
        def __enter__(self):
            self.prev = compiled.use(False)

        def __exit__(self, *a):
            compiled.use(self.prev)

    return Switch()


def _cases():
    out = [("description", n) for n in description_names()]
    out += [("preset", n) for n in preset_names()]
    return out


def _equations(kind, name):
    if kind == "description":
        sc = load_spacecraft(name)
        eqs = nonlinear_equations(sc)
        return eqs, {k: np.array([v]) for k, v in sc.defaults.items()}
    pr, sc = load_preset(name), load_spacecraft(name)
    group = {"etkin-lateral": "lateral", "etkin-longitudinal": "longitudinal"}.get(name, "three-axis")
    return group_equations(group, design_params(dict(pr.design), sc), spacecraft=sc)


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


@pytest.mark.parametrize("kind,name", _cases())
def test_rhs_and_jacobian_equal_the_numpy_path(kind, name, numpy_path):
    """Every shipped description and preset: f and J at random states, e = 0 and 0.3, to 1e-12 relative."""
    eqs, p = _equations(kind, name)
    m = 2 * eqs.n
    rng = np.random.default_rng(7)
    X = rng.normal(0.0, 0.3, (1, m))
    for e in (0.0, 0.3):
        ea = np.array([e])
        f = state_rhs(eqs, p, ea)
        fj, used = rhs_and_jacobian(eqs, p, ea)
        assert used == "complex"
        with numpy_path:
            f_ref = state_rhs(eqs, p, ea)
            jac_ref, used_ref = state_jacobian(eqs, p, ea, "complex")
            for g in (0.0, 1.9):
                assert _rel(f(g, X), f_ref(g, X)) <= 1e-12
        for g in (0.0, 1.9):
            F, J = fj(g, X)
            with numpy_path:
                J_ref = jac_ref(g, X)
                F_ref = f_ref(g, X)
            assert _rel(F, F_ref) <= 1e-12
            assert _rel(J, J_ref) <= 1e-12


def test_batch_and_restriction():
    """N designs at once equal one by one; a restricted set equals the full set's rows (locked at zero)."""
    eqs, p = _equations("description", "etkin-tip-masses")
    N = 4
    rng = np.random.default_rng(3)
    pb = {k: np.repeat(v, N) for k, v in p.items()}
    pb["b_a"] = rng.uniform(1.0, 5.0, N)
    X = rng.normal(0.0, 0.2, (N, 2 * eqs.n))
    e = rng.uniform(0.0, 0.5, N)
    batch = state_rhs(eqs, pb, e)(0.4, X)
    for i in range(N):
        one = state_rhs(eqs, {k: v[i:i + 1] for k, v in pb.items()}, e[i:i + 1])(0.4, X[i:i + 1])
        np.testing.assert_allclose(batch[i], one[0], rtol=0, atol=1e-14 * np.abs(one).max())
    lon = RestrictedEquations(eqs, ("theta", "alpha", "beta"))
    Xl = X[:, [1, 3, 5, 8, 10, 12]]
    fr = state_rhs(lon, pb, e)(0.4, Xl)
    # the numpy reference of the same restriction
    prev = compiled.use(False)
    try:
        fr_ref = state_rhs(lon, pb, e)(0.4, Xl)
    finally:
        compiled.use(prev)
    assert _rel(fr, fr_ref) <= 1e-12


def test_jacobian_against_central_differences():
    """The compiled complex step against central differences (error O(h^2) ~ 1e-10) to 1e-7 relative."""
    eqs, p = _equations("description", "skewed-hinges")
    X = np.random.default_rng(5).normal(0.0, 0.3, (1, 2 * eqs.n))
    e = np.array([0.2])
    fj, _ = rhs_and_jacobian(eqs, p, e)
    _, J = fj(0.8, X)
    jd, _ = state_jacobian(eqs, p, e, "central")
    assert _rel(J, jd(0.8, X)) <= 1e-7


@pytest.fixture(scope="module")
def rigid():
    sc = load_spacecraft("rigid-body")
    return nonlinear_equations(sc), {k: np.array([v]) for k, v in sc.defaults.items()}


def test_simulate_equals_solve_ivp(rigid, numpy_path):
    """The compiled DOP853 against solve_ivp's DOP853 on the numpy equations, rtol 1e-10: series to 1e-8 rad."""
    eqs, p = rigid
    x0 = np.zeros((1, 6))
    x0[0, 0], x0[0, 1], x0[0, 5] = 0.2, 0.3, 0.1
    sim = simulate(eqs, p, x0, 0.25, 0.1)
    with numpy_path:
        ref = simulate(eqs, p, x0, 0.25, 0.1)
    assert not sim.tumbled[0] and not ref.tumbled[0]
    assert np.max(np.abs(sim.x - ref.x)) <= 1e-8


def test_tumble_event_equals_solve_ivp(rigid, numpy_path):
    """A start that tumbles (pitch past 85 deg): the same tumble time (to 1e-8 orbits) and series up to it."""
    eqs, p = rigid
    x0 = np.zeros((1, 6))
    x0[0, 1], x0[0, 4] = 1.3, 1.0
    sim = simulate(eqs, p, x0, 0.3, 0.0)
    with numpy_path:
        ref = simulate(eqs, p, x0, 0.3, 0.0)
    assert sim.tumbled[0] and ref.tumbled[0]
    assert abs(sim.tumble_orbit[0] - ref.tumble_orbit[0]) <= 1e-8
    assert np.array_equal(np.isnan(sim.x), np.isnan(ref.x))
    assert np.nanmax(np.abs(sim.x - ref.x)) <= 1e-8


def test_variational_shot_equals_solve_ivp(rigid, numpy_path):
    """One orbit of the variational equations: the monodromy matrix to 1e-8 of solve_ivp's, Liouville holds."""
    eqs, p = rigid
    x0 = np.zeros((1, 6))
    x0[0, 1], x0[0, 0] = 0.05, 0.02
    s = shoot(eqs, p, x0, 0.05, rtol=1e-9)
    with numpy_path:
        r = shoot(eqs, p, x0, 0.05, rtol=1e-9)
    assert np.max(np.abs(s.monodromy - r.monodromy)) <= 1e-8
    assert np.max(np.abs(s.x_end - r.x_end)) <= 1e-8
    # Liouville: det Phi = exp(integral of tr J) (an invariant of the variational equations)
    assert abs(np.linalg.det(s.monodromy[0]) - np.exp(s.trace_integral[0])) <= 1e-8


def test_each_kernel_compiles_once_however_the_arrays_come(rigid):
    """numba types a read-only array apart from a writable one (and compiles the kernel again, 15-40 s of CPU
    on a cold cache): a scalar e, an (N,) e, read-only states, anomalies and limits, and a read-only packed
    design all reach the kernels as one type (compiled._arg), with the same numbers."""
    eqs, p = rigid
    x0 = np.zeros((1, 6))
    x0[0, 1] = 0.1
    t = np.linspace(0.0, 1.0, 5)

    def ro(a):
        a = np.array(a, float)
        a.flags.writeable = False
        return a

    lim = np.full(3, 1.5)
    ref = compiled.integrate(eqs, p, x0, np.array([0.1]), t, rtol=1e-8, atol=1e-11, lim=lim)
    design = tuple(ro(a) for a in compiled.pack_design(eqs, p))
    for e in (0.1, ro([0.1])):
        got = compiled.integrate(eqs, p, ro(x0), e, ro(t), rtol=1e-8, atol=1e-11, lim=ro(lim), design=design)
        np.testing.assert_array_equal(got[0], ref[0])
        compiled.jacobian(eqs, p, e)(0.3, ro(x0))
        compiled.rhs(eqs, p, e)(0.3, ro(x0))
        compiled.shoot(eqs, p, ro(x0), e, rtol=1e-6, design=design)
    assert len(compiled._kernel.signatures) == 1  # the one entry: right-hand side, Jacobian and DOP853


def test_without_numba_the_numpy_path_runs():
    """numba unimportable: the flag says so, no error, and the equations come from the numpy path."""
    code = ("import sys; sys.modules['numba'] = None\n"
            "import numpy as np\n"
            "from ggopt.core.analysis import compiled\n"
            "from ggopt.configs.spacecraft import load_spacecraft\n"
            "from ggopt.core.spacecraft.multibody import nonlinear_equations\n"
            "from ggopt.core.analysis.simulate import state_rhs\n"
            "assert not compiled.AVAILABLE and not compiled.enabled() and compiled.REASON\n"
            "sc = load_spacecraft('rigid-body'); eqs = nonlinear_equations(sc)\n"
            "p = {k: np.array([v]) for k, v in sc.defaults.items()}\n"
            "f = state_rhs(eqs, p, np.array([0.1]))\n"
            "assert f.__module__ == 'ggopt.core.analysis.simulate'\n"
            "print(f(0.3, np.full((1, 6), 0.1)).shape)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(1, 6)"


def test_floquet_linear_start_equals_the_continuation(rigid):
    """Newton from the linear forced motion and the continuation in e find the same periodic solution:
    multipliers to 1e-8 (the same equations, two paths to the fixed point)."""
    from ggopt.core.analysis.floquet import floquet

    eqs, p = rigid
    lin = floquet(eqs, p, 0.05, rtol=1e-9)
    con = floquet(eqs, p, 0.05, rtol=1e-9, start="continuation")
    assert lin.periodic.converged.all() and con.periodic.converged.all()
    assert lin.periodic.iterations < con.periodic.iterations
    assert np.max(np.abs(lin.multipliers - con.multipliers)) <= 1e-8
    assert np.max(np.abs(lin.periodic.x0 - con.periodic.x0)) <= 1e-8


@pytest.mark.parametrize("hub_radius,body_shadow,altitude", [(0.0, False, 6437.0), (0.4, True, 20000.0),
                                                               (0.4, True, 8000.0)])
def test_radiation_forces_equal_the_numpy_path(hub_radius, body_shadow, altitude, numpy_path):
    """SolarEquations (docs/solar.md section 6) through the kernel: f and J to 1e-12 relative, in sunlight
    and in the Earth's shadow, with the hub sphere and its shadow on the rods; radiation 1e3 times the
    typical rod's so that it weighs in the comparison."""
    from dataclasses import replace

    from ggopt.configs.solar import parse_physical
    from ggopt.core.environment.solar import SolarEquations, solar_params

    sc = load_spacecraft("typical-rod")
    ph = replace(parse_physical(sc), hub_radius=hub_radius)
    eqs = SolarEquations(nonlinear_equations(sc), ph)
    d = {k: np.array([v]) for k, v in sc.defaults.items()}
    p = solar_params(d, ph, altitude, beta=0.3, lambda0=0.4, body_shadow=body_shadow, pressure_scale=1e3)
    rng = np.random.default_rng(11)
    e = np.zeros(1)
    fj, _ = rhs_and_jacobian(eqs, p, e)
    f = state_rhs(eqs, p, e)
    with numpy_path:
        f_ref = state_rhs(eqs, p, e)
        j_ref, _ = state_jacobian(eqs, p, e, "complex")
    dark = 0
    for g in np.linspace(0.0, 2 * np.pi, 7)[:-1]:
        X = rng.normal(0.0, 0.1, (1, 2 * eqs.n))
        with numpy_path:
            F_ref, J_ref = f_ref(g, X), j_ref(g, X)
            Q = eqs.radiation_forces(g, X[:, :eqs.n], p)
        dark += not np.any(Q)
        F, J = fj(g, X)
        assert _rel(f(g, X), F_ref) <= 1e-12
        assert _rel(F, F_ref) <= 1e-12
        assert _rel(J, J_ref) <= 1e-12
    assert altitude > 10000 or dark  # at 8000 km and below some samples lie in the Earth's shadow
