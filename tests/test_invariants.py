"""Invariants of the modal evaluator and the forced response.

Sources: conjugate symmetry of a real system; the exact split of docs/model.md
section 6 (the union of the blocks' spectra is the full spectrum); the
conservative-gyroscopic limit (zero damping, K positive definite: every root on
the imaginary axis); Kelvin-Tait-Chetaev (K positive definite, damping >= 0: no
root to the right); the rigid limit of docs/model.md section 3.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ggopt.core import inertias, lateral_system, longitudinal_system
from .paper import KEYS, as_batch, evaluate, systems
from ggopt.core.analysis.modal import solve_modes
from ggopt.core.errors import DesignError

from .conftest import design

GROUPS = ("longitudinal", "lateral")


def random_designs(n, seed=0, damping=True):
    rng = np.random.default_rng(seed)
    d = design("etkin-lateral")
    d.update(
        b_a=rng.uniform(0.5, 10, n),
        bp_a=rng.uniform(0, 6, n),
        gamma1=rng.uniform(0, 3, n) if damping else np.zeros(n),
        gamma2=rng.uniform(0, 3, n) if damping else np.zeros(n),
        i_hat=rng.uniform(0, 1, n),
        mu=rng.uniform(0.001, 0.01, n),
        A_b0=rng.uniform(0.4, 0.7, n),
        B_b0=rng.uniform(0.4, 0.7, n),
        C_b0=rng.uniform(0.4, 0.7, n),
    )
    return d


def _sorted(s):
    """Sort each row of roots by (real, imag) after rounding noise away."""
    key = np.round(s.real, 9) * 1e6 + np.round(s.imag, 9)
    return np.take_along_axis(s, np.argsort(key, axis=1), axis=1)


@pytest.mark.parametrize("group", GROUPS)
def test_split_spectrum_equals_full(group):
    """docs/model.md section 6: union of the block spectra = the full 6x6 / 8x8 spectrum."""
    p, n = as_batch(random_designs(2000, seed=1))
    (sys,) = systems(group, p)
    split = solve_modes(sys, split=True)
    full = solve_modes(sys, split=False)
    assert [b.symmetry for b in split.blocks] == ["antisymmetric", "symmetric"]
    s_split = np.concatenate([b.eigenvalues for b in split.blocks], axis=1)
    s_full = full.blocks[0].eigenvalues
    assert s_split.shape == s_full.shape == (n, 2 * len(sys.coords))
    # Match every split root to its nearest full root (robust to ordering).
    dist = np.abs(s_split[:, :, None] - s_full[:, None, :]).min(axis=2)
    scale = np.abs(s_full).max(axis=1, keepdims=True)
    assert np.all(dist <= 1e-9 * scale)


@pytest.mark.parametrize("group", GROUPS)
def test_conjugate_pairs(group):
    """A real system's roots are real or come in conjugate pairs (exactly, from LAPACK)."""
    p, _ = as_batch(random_designs(500, seed=2))
    (sys,) = systems(group, p)
    for b in solve_modes(sys).blocks:
        s = b.eigenvalues
        dist = np.abs(np.sort_complex(s) - np.sort_complex(np.conj(s)))
        assert np.all(dist <= 1e-12 * np.abs(s).max())


@pytest.mark.parametrize("group", GROUPS)
def test_zero_damping_positive_definite_K_is_on_imaginary_axis(group):
    """Conservative-gyroscopic system: zero damping with K positive definite puts every
    root on the imaginary axis (docs/model.md section 7, last row)."""
    p, n = as_batch(random_designs(3000, seed=3, damping=False))
    (sys,) = systems(group, p)
    pd = np.all(np.linalg.eigvalsh(sys.K) > 0, axis=1)
    assert pd.sum() > 100  # the sample covers the case
    s = np.concatenate([b.eigenvalues for b in solve_modes(sys).blocks], axis=1)[pd]
    assert np.all(np.abs(s.real) <= 1e-10 * np.abs(s).max(axis=1, keepdims=True))
    ev = evaluate(group, {k: v[pd] for k, v in p.items()})
    assert set(ev.stability()) == {"marginal"}
    assert np.all(np.isinf(ev.t_half())) and not ev.stable().any()


@pytest.mark.parametrize("group", GROUPS)
def test_damping_with_positive_definite_K_never_destabilizes(group):
    """Kelvin-Tait-Chetaev: K positive definite and dissipative damping give Re s <= 0."""
    p, n = as_batch(random_designs(3000, seed=4))
    (sys,) = systems(group, p)
    pd = np.all(np.linalg.eigvalsh(sys.K) > 0, axis=1)
    ev = evaluate(group, {k: v[pd] for k, v in p.items()})
    scale = np.abs(ev.eigenvalues()).max(axis=1)
    assert np.all(ev.max_real() <= 1e-10 * scale)


def test_longitudinal_K_positive_definite_iff_B4_exceeds_2B1():
    """Schur complement of K = 3 [[B4, B1, B1], [B1, B1, 0], [B1, 0, B1]]: PD iff B4 > 2 B1;
    without yaw stabilizers B4 - 2 B1 = 2 m'(1 + b) > 0 (A_b = C_b)."""
    d = random_designs(2000, seed=5)
    p, _ = as_batch(d)
    c = inertias(p)
    pd = np.all(np.linalg.eigvalsh(longitudinal_system(p, c).K) > 0, axis=1)
    assert np.array_equal(pd, c.B4 > 2 * c.B1)
    d0 = design("etkin-longitudinal", b_a=np.linspace(0.5, 10, 50))
    c0 = inertias(as_batch(d0)[0])
    m1 = 2 * 0.0025 * d0["b_a"]
    assert c0.B4 - 2 * c0.B1 == pytest.approx(2 * m1 * (1 + d0["b_a"]), rel=1e-12)


def test_batch_equals_one_by_one():
    """Batching is only vectorization: design i of a batch equals design i alone."""
    d = random_designs(50, seed=6)
    ev = evaluate("three-axis", d)
    for i in (0, 17, 49):
        one = evaluate("three-axis", {k: v[i] for k, v in d.items()})
        assert one.t_half()[0] == ev.t_half()[i]
        assert one.max_real()[0] == pytest.approx(ev.max_real()[i], abs=1e-13)


def test_threads_do_not_change_results():
    """The threaded eig of a large batch is the same computation, chunked: bit-identical."""
    d = random_designs(20000, seed=10)
    one = evaluate("lateral", d, threads=1)
    two = evaluate("lateral", d, threads=2)
    assert np.array_equal(one.eigenvalues(), two.eigenvalues())


def test_three_axis_is_the_union_of_both_groups():
    """docs/model.md section 5: three-axis t_half is the slowest mode of both groups."""
    d = random_designs(400, seed=7)
    ev3 = evaluate("three-axis", d)
    lon, lat = evaluate("longitudinal", d), evaluate("lateral", d)
    assert np.array_equal(ev3.max_real(), np.maximum(lon.max_real(), lat.max_real()))
    assert np.array_equal(ev3.t_half(), np.maximum(lon.t_half(), lat.t_half()))


def test_forced_rigid_limit():
    """docs/model.md section 3: as gamma1 -> infinity, |theta0|/e -> 2 / (3 sigma_p - 1), sigma_p = B4/B."""
    g1 = np.array([1e2, 1e4, 1e6])  # the approach is O(1/gamma1)
    d = design("etkin-longitudinal", b_a=7.0, gamma1=g1)
    ev = evaluate("longitudinal", d)
    c = inertias(as_batch(d)[0])
    limit = 2.0 / (3.0 * c.B4[0] / c.B[0] - 1.0)
    err = np.abs(ev.forced_pitch() - limit)
    assert err[-1] <= 1e-5 * limit
    assert err[0] > err[1] > err[2]  # converging


def test_forced_solves_the_equations():
    """The steady solution satisfies (K - M + iD) Q = -2 M e_1 and is real-periodic."""
    d = random_designs(200, seed=8)
    p, _ = as_batch(d)
    sys = longitudinal_system(p)
    ev = evaluate("longitudinal", d)
    amp = ev.forced.amplitude
    ph = np.radians(ev.forced.phase_deg)
    Q = amp * np.exp(1j * ph)
    resid = np.einsum("nij,nj->ni", sys.K - sys.M + 1j * sys.D, Q) + 2 * sys.M[:, :, 0]
    assert np.all(np.abs(resid) <= 1e-9 * (1 + np.abs(Q).max(axis=1, keepdims=True)))


def test_mode_shapes_are_eigenvectors():
    """Each shape q and root s satisfy (M s^2 + D s + K) q = 0, largest component 1."""
    d = random_designs(20, seed=9)
    p, _ = as_batch(d)
    ev = evaluate("lateral", d, vectors=True)
    sys = lateral_system(p)
    for i in range(20):
        for m in ev.modes(i):
            q = np.array([m.shape[c] for c in ("phi", "psi", "kappa", "lambda")])
            s = m.eigenvalue
            r = (sys.M[i] * s**2 + sys.D[i] * s + sys.K[i]) @ q
            assert np.abs(r).max() <= 1e-8 * (1 + abs(s)) ** 2
            assert np.abs(q).max() == pytest.approx(1.0, abs=1e-14)


finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(
    b_a=st.floats(0.2, 12, **finite),
    bp_a=st.floats(0, 8, **finite),
    gamma1=st.floats(0, 5, **finite),
    gamma2=st.floats(0, 5, **finite),
    i_hat=st.floats(0, 1.5, **finite),
    mu=st.floats(1e-4, 0.05, **finite),
)
def test_properties_over_the_valid_domain(b_a, bp_a, gamma1, gamma2, i_hat, mu):
    """Hypothesis: over the valid domain every root is finite, pairs are conjugate, the
    split equals the full spectrum, and stable <=> finite positive t_half; or the design is refused
    because float64 cannot put its least-damped root on either side of the axis, split or in the
    full 8x8 spectrum (tests/test_accuracy.py: refused, not given a verdict), and then that root is
    on the axis to within 1e-9 of the spectrum's size, by the general linearizer's full spectrum
    without the accuracy check (an independent path)."""
    d = design("three-axis", b_a=b_a, bp_a=bp_a, gamma1=gamma1, gamma2=gamma2, i_hat=i_hat, mu=mu)
    try:
        ev = evaluate("three-axis", d)
        full = evaluate("three-axis", d, split=False)
    except DesignError as exc:  # e.g. b_a 0.2, gamma1 0, i_hat 0, mu 1e-4: Re s 2.95e-11 +- 1.5e-11
        assert "cannot be evaluated accurately: its least-damped root" in str(exc)
        p, _ = as_batch(d)
        s = np.concatenate([b.eigenvalues[0] for sys in systems("three-axis", p)
                            for b in solve_modes(sys, split=False).blocks])
        assert np.abs(s.real).min() <= 1e-9 * np.abs(s).max()
        return
    s, sf = ev.eigenvalues()[0], full.eigenvalues()[0]
    assert np.all(np.isfinite(s))
    scale = np.abs(sf).max()
    assert np.abs(np.sort_complex(s) - np.sort_complex(np.conj(s))).max() <= 1e-12 * scale
    assert np.abs(s[:, None] - sf[None, :]).min(axis=1).max() <= 1e-8 * scale
    th = ev.t_half()[0]
    assert (np.isfinite(th) and th > 0) == bool(ev.stable()[0])
    assert ev.max_real()[0] == pytest.approx(full.max_real()[0], abs=1e-8 * scale)
    assert set(KEYS) == set(ev.design(0))


def test_the_evaluator_takes_any_second_order_system():
    """The model/evaluator seam: a hand-built system with no split plugs into solve_modes.
    Analytic: two uncoupled oscillators m q'' + c q' + k q = 0 have s = (-c +- sqrt(c^2 - 4mk)) / 2m."""
    from ggopt.core import SecondOrderSystem

    m, c, k = np.array([2.0, 1.0]), np.array([0.4, 3.0]), np.array([8.0, 1.0])
    M = np.diag(m)[None]
    sys = SecondOrderSystem("custom", ("x", "y"), M, np.diag(c)[None], np.diag(k)[None])
    (block,) = solve_modes(sys, vectors=True).blocks
    assert block.symmetry == "full"
    expected = np.concatenate([np.roots([mi, ci, ki]) for mi, ci, ki in zip(m, c, k)])
    assert np.sort_complex(block.eigenvalues[0]) == pytest.approx(np.sort_complex(expected), abs=1e-12)


def test_extreme_designs_are_design_errors_not_linalg_errors():
    """Values each in range but beyond float64 (b_a 1e200 overflows the rod inertias; b_a 1e-300
    makes the rods massless and M singular) are a DesignError naming the key and the design."""
    from ggopt.core import DesignError

    d = design("etkin-lateral", b_a=np.array([3.0, 1e200, 2.0]))
    with pytest.raises(DesignError, match=r"^b_a = 1e\+200 \(design 12\) cannot be evaluated"):
        evaluate("lateral", d, index_offset=11)
    with pytest.raises(DesignError, match=r"^b_a = 1e-300 cannot be evaluated"):
        evaluate("three-axis", design("three-axis", b_a=1e-300))


def test_an_undamped_mode_has_infinite_t_half_in_the_mode_list():
    """Zero damping: every mode's root is on the imaginary axis up to rounding, so each mode's
    t_half is inf (not 1/rounding), as the design's is."""
    ev = evaluate("lateral", design("etkin-lateral", gamma2=0.0, i_hat=0.0), vectors=True)
    assert ev.stability()[0] in ("marginal", "unstable")
    lon = evaluate("longitudinal", design("etkin-longitudinal", gamma1=0.0), vectors=True)
    assert lon.stability()[0] == "marginal"
    assert all(m.t_half_orbits == np.inf for m in lon.modes(0))


@pytest.mark.parametrize("b_a", [2.0, 5.0, 9.0])
def test_rigid_forced_pitch_is_the_limit_of_stiff_hinges(b_a):
    """docs/model.md section 3: as gamma1 -> inf, |theta0|/e -> 2/(3 sigma_p - 1), sigma_p = B4/B.

    The full model's forced response at gamma1 = 1e7 is an independent formulation of the limit."""
    from ggopt.core.spacecraft.model import rigid_forced_pitch
    from .paper import as_batch

    d = design("etkin-longitudinal", b_a=b_a, gamma1=1e7)
    full = evaluate("longitudinal", d).forced.amplitude[0, 0]
    assert abs(rigid_forced_pitch(as_batch(d)[0])[0]) == pytest.approx(full, rel=1e-9)
