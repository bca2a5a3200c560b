"""The lanes kernel (core/analysis/lanes.py: many designs side by side) against the design-by-design kernel.

Two formulations of the same equations and integrator: compiled._kinematics/_forces/_dop853 per design and
lanes._kin/_frc/_dop853_lanes with the designs as the innermost axis, written separately. Each design in a
lane is integrated as if alone, so the step sequence is the same (the same right-hand side counts) and the
states agree to rounding; against scipy's solve_ivp on the numpy path the series agree to 1e-8 rad
(docs/simulate.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from ggopt.configs.spacecraft import load_spacecraft
from ggopt.core.analysis import compiled, lanes
from ggopt.core.analysis.simulate import SimulationError, simulate
from ggopt.core.spacecraft.multibody import nonlinear_equations

from .conftest import COMPILED

pytestmark = [pytest.mark.skipif(not compiled.AVAILABLE, reason="numba is not installed"), COMPILED]


@pytest.fixture(scope="module")
def three():
    """A multibody description (hub, two rods with their dampers), three designs and starts: one tumbles."""
    sc = load_spacecraft("etkin-tip-masses")
    eqs = nonlinear_equations(sc)
    p = {k: np.full(3, float(v)) for k, v in sc.defaults.items()}
    p["b_a"] = np.array([2.0, 3.0, 4.0])
    x0 = np.zeros((3, 2 * eqs.n))
    x0[:, 1] = [0.2, 0.1, 1.4]  # pitch; the third start goes past the tumbling limit
    x0[:, eqs.n + 1] = [0.0, 0.1, 1.0]
    x0[0, 3] = 0.3
    return eqs, p, x0


def test_lanes_take_the_same_steps_as_one_design_at_a_time(three):
    """Status, samples written and right-hand sides per design equal; states and the tumble to 1e-10."""
    eqs, p, x0 = three
    e = np.array([0.1, 0.0, 0.2])
    t = np.linspace(0.0, 0.6 * np.pi, 13)
    lim = np.full(eqs.n, 1.5)
    for cap in (compiled.UNLIMITED, 100):
        one = compiled.integrate(eqs, p, x0, e, t, rtol=1e-9, atol=1e-12, lim=lim, max_nfev=cap)
        side = compiled.integrate(eqs, p, x0, e, t, rtol=1e-9, atol=1e-12, lim=lim, max_nfev=cap, lanes=True)
        np.testing.assert_array_equal(side[1], one[1])
        np.testing.assert_array_equal(side[2], one[2])
        np.testing.assert_array_equal(side[4], one[4])
        assert np.array_equal(np.isnan(side[0]), np.isnan(one[0]))
        assert np.nanmax(np.abs(side[0] - one[0])) <= 1e-10
        assert np.nanmax(np.abs(side[3] - one[3]), initial=0.0) <= 1e-10
    assert list(one[1]) == [-2, -2, 1]  # 100 evaluations stop the two that do not tumble (230, 164 without)


def test_simulated_batch_equals_solve_ivp(three):
    """simulate on the lanes path against solve_ivp on the numpy equations: series to 1e-8 rad, same tumble."""
    eqs, p, x0 = three
    sim = simulate(eqs, p, x0, 0.2, 0.1)
    prev = compiled.use(False)
    try:
        ref = simulate(eqs, p, x0, 0.2, 0.1)
    finally:
        compiled.use(prev)
    np.testing.assert_array_equal(sim.tumbled, ref.tumbled)
    assert sim.tumbled[2]
    assert np.array_equal(np.isnan(sim.x), np.isnan(ref.x))
    assert np.nanmax(np.abs(sim.x[:, :, :eqs.n] - ref.x[:, :, :eqs.n])) <= 1e-8


def test_sincos_within_two_ulp_of_libm():
    """lanes._sincos (fdlibm's polynomials, vectorizable) against numpy's: 2 ulp, or 1e-20 absolute at a zero
    (cos of the double nearest pi/2 is 6.1e-17; the two-part pi/2 leaves 4e-27 there); libm's own beyond 1e5."""
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-4.0, 4.0, 400), rng.uniform(-1e3, 1e3, 100), [0.0, np.pi / 4, -np.pi / 2]])
    s, c = np.zeros_like(x), np.zeros_like(x)
    lanes._sincos(x, s, c)
    assert np.all(np.abs(s - np.sin(x)) <= np.maximum(2 * np.spacing(np.abs(np.sin(x))), 1e-20))
    assert np.all(np.abs(c - np.cos(x)) <= np.maximum(2 * np.spacing(np.abs(np.cos(x))), 1e-20))
    big = np.array([2e5, -3e7])
    sb, cb = np.zeros(2), np.zeros(2)
    lanes._sincos(big, sb, cb)
    np.testing.assert_array_equal(sb, np.sin(big))
    np.testing.assert_array_equal(cb, np.cos(big))


def test_threads_give_the_same_numbers(three):
    """The batch in two groups, each in its own thread (lanes.integrate_lanes' threads): every output equal to
    one group's, bit for bit, since each design is integrated as if alone; a bad count is a one-line error."""
    eqs, p, x0 = three
    p4 = {k: np.concatenate([v, v[:1]]) for k, v in p.items()}
    x4 = np.concatenate([x0, x0[:1] * 0.5])
    e = np.array([0.1, 0.0, 0.2, 0.05])
    t = np.linspace(0.0, 0.4 * np.pi, 9)
    lim = np.full(eqs.n, 1.5)
    one = compiled.integrate(eqs, p4, x4, e, t, rtol=1e-9, atol=1e-12, lim=lim, lanes=True)
    two = compiled.integrate(eqs, p4, x4, e, t, rtol=1e-9, atol=1e-12, lim=lim, lanes=True, threads=2)
    for a, b in zip(one, two):
        assert np.array_equal(a, b, equal_nan=True)
    assert one[1][2] == 1  # the third tumbles, in its group as in the whole batch
    for bad in (0, True, 1.5, "2"):
        with pytest.raises(SimulationError, match=f"threads={bad!r}: valid: an integer >= 1, or None"):
            simulate(eqs, p, x0, 0.1, 0.1, threads=bad)


def test_automatic_threads_follow_the_documented_rule():
    """simulate's default (docs/simulate.md): the CPUs this process may use, one per 32 designs at most, and
    one thread outside the main thread (a pool or a Dask worker already runs tasks side by side)."""
    from concurrent.futures import ThreadPoolExecutor

    from ggopt.core.analysis.modal import default_threads
    from ggopt.core.analysis.simulate import THREAD_MIN_DESIGNS, batch_threads

    cpus = default_threads()
    assert THREAD_MIN_DESIGNS == 32
    assert batch_threads(None, 63) == 1
    assert batch_threads(None, 100) == min(cpus, 3)
    assert batch_threads(None, 10_000) == cpus
    assert batch_threads(3, 10) == 3  # a count given is kept
    with ThreadPoolExecutor(1) as pool:
        assert pool.submit(batch_threads, None, 10_000).result() == 1


def test_the_suites_warm_up_compiles_the_kernel_the_library_loads(three):
    """tests/conftest.py compiles the lanes kernel in a process of its own while the tests start (a cold cache
    costs about 40 s of CPU); that pays only if its call reaches the kernel with the types the library's calls
    pass, and if the tests wait for that kernel by its name: after the warm-up's code and a call on these
    designs (no tumbling limit, three designs), the kernel has one signature."""
    from ggopt.core.analysis import lanes

    from .conftest import _WARM_LANES, _WARMED

    exec(compile(_WARM_LANES, "_WARM_LANES", "exec"), {})
    eqs, p, x0 = three
    out = compiled.integrate(eqs, p, x0, np.array([0.1, 0.0, 0.2]), np.linspace(0.0, 0.1, 3), rtol=1e-9,
                             atol=1e-12, lanes=True)
    assert list(out[1]) == [0, 0, 0]
    f = lanes._dop853_lanes.py_func
    assert (f.__module__, f.__name__) in _WARMED
    assert len(lanes._dop853_lanes.signatures) == 1
