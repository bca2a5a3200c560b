"""The generated modal code and the small-batch path (ggopt.core.analysis.fastmodal).

Invariants: a design's roots do not depend on the batch it is evaluated in
(one at a time on Python floats, a few, or many on numpy arrays: the same
IEEE operations, then LAPACK per matrix), so they agree to the last bit; and
an independent formulation, the general path (block matrices by a Kronecker
product, the state matrix by BLAS, numpy's eigvals), agrees to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest

from ggopt.core.analysis import fastmodal
from ggopt.core.errors import DesignError
from .paper import PAPER as ETKIN  # the paper's spacecraft (configs/presets/three-axis.toml)
from .paper import evaluate

FREE = ("b_a", "bp_a", "gamma1", "gamma2", "i_hat")
GROUPS = ("longitudinal", "lateral", "three-axis")


@pytest.fixture(scope="module")
def designs():
    rng = np.random.default_rng(7)
    n = 40
    X = np.column_stack([rng.uniform(1.0, 10.0, n), rng.uniform(0.0, 10.0, n), rng.uniform(0.01, 3.0, n),
                         rng.uniform(0.01, 3.0, n), rng.uniform(0.0, 1.0, n)])
    X[0] = [3.0, 2.5, 0.4, 0.73, 0.0]  # the paper's defaults (i_hat = 0: a boundary)
    return X


def _full(X):
    return {**ETKIN.defaults, **{k: X[:, j] for j, k in enumerate(FREE)}}


@pytest.mark.parametrize("group", GROUPS)
def test_roots_do_not_depend_on_the_batch(group, designs):
    space = fastmodal.DesignSpace(ETKIN, group, ETKIN.defaults, FREE)
    batch = space.evaluate(designs)  # numpy arrays
    roots = batch.eigenvalues()
    assert np.array_equal(evaluate(group, _full(designs)).eigenvalues(), roots)
    for i in range(len(designs)):  # one at a time: Python floats
        one = space.evaluate(designs[i:i + 1])
        assert np.array_equal(one.eigenvalues(), roots[i:i + 1])
        # the one-design summaries (Python numbers) are the batch's numbers
        for what in ("t_half", "max_real", "stable", "least_damped"):
            for sel in ({}, {"symmetry": "symmetric"}):
                assert np.array_equal(getattr(one, what)(**sel), getattr(batch, what)(**sel)[i:i + 1]), (what, sel)
    for i in range(0, len(designs), 5):  # a few at a time: floats per design
        assert np.array_equal(space.evaluate(designs[i:i + 5]).eigenvalues(), roots[i:i + 5])
    # overlapping small batches: the designs seen before come from the space's recent outputs, the same bits
    # (-0.0 is not 0.0 there: a key of the row's bits)
    for i in range(0, len(designs) - 8, 3):
        ev = space.evaluate(designs[i:i + 8])
        assert np.array_equal(ev.eigenvalues(), roots[i:i + 8])
        assert all(np.array_equal(ev.params[k], batch.params[k][i:i + 8]) for k in batch.params)
    assert len(space._recent) > 0


@pytest.mark.parametrize("group", GROUPS)
def test_generated_roots_match_the_general_path(group, designs, monkeypatch):
    """An independent formulation: T kron T block matrices, BLAS products, numpy's eigvals."""
    fast = evaluate(group, _full(designs))
    monkeypatch.setattr(fastmodal, "ENABLED", False)
    general = evaluate(group, _full(designs))
    for a, b in zip(fast.groups, general.groups):
        for ba, bb in zip(a.blocks, b.blocks):
            assert ba.symmetry == bb.symmetry
            sa, sb = np.sort_complex(ba.eigenvalues), np.sort_complex(bb.eigenvalues)
            assert np.allclose(sa, sb, rtol=1e-11, atol=1e-13)
    assert np.allclose(fast.max_real(), general.max_real(), rtol=1e-11, atol=1e-13)
    if group != "lateral":
        assert np.allclose(fast.forced_pitch(), general.forced_pitch(), rtol=1e-11)


def test_bad_free_value_gets_the_full_validation_message():
    space = fastmodal.DesignSpace(ETKIN, "lateral", ETKIN.defaults, FREE)
    with pytest.raises(DesignError) as fast:
        space.evaluate(np.array([[-1.0, 2.5, 0.4, 0.73, 0.0]]))
    with pytest.raises(DesignError) as full:
        evaluate("lateral", {**ETKIN.defaults, "b_a": -1.0}, spacecraft=ETKIN)
    assert str(fast.value) == str(full.value)


def test_design_space_pickles_without_its_generated_code(designs):
    cloudpickle = pytest.importorskip("cloudpickle")
    space = fastmodal.DesignSpace(ETKIN, "three-axis", ETKIN.defaults, FREE)
    again = cloudpickle.loads(cloudpickle.dumps(space))
    assert np.array_equal(again.evaluate(designs[:3]).eigenvalues(), space.evaluate(designs[:3]).eigenvalues())


@pytest.mark.parametrize("group", ["lateral", "three-axis"])
def test_mode_gradients_from_generated_state_matrices(group, monkeypatch):
    """The sensitivities from the generated state matrices against the general path's (block products,
    np.linalg.solve): the same eigenvalues to rounding, the same central differences to about h^2."""
    from ggopt.optimizers import Problem
    from ggopt.optimizers.sensitivity import mode_gradients

    p = Problem(group, start="A")
    u = p.to_unit(p.x0)
    s1, g1 = mode_gradients(p, u)
    monkeypatch.setattr(fastmodal, "ENABLED", False)
    s0, g0 = mode_gradients(p, u)
    assert np.allclose(s1, s0, rtol=1e-12, atol=1e-13)
    assert np.abs(g1 - g0).max() <= 1e-8 * np.abs(g0).max()


@pytest.mark.parametrize("group", GROUPS)
def test_library_call_in_a_loop_is_the_batch_to_the_last_bit(group, designs):
    """ggopt.evaluate of numbers (its cached design space from the second call on, the arrays built only
    when asked for) against one batch of the same designs: the same bits, the same lazily built arrays."""
    import ggopt
    from ggopt.configs import spacecraft_of

    sc = spacecraft_of(None, group)
    keys = [k for k in FREE if k in sc.parameters]
    X = designs[:6, [FREE.index(k) for k in keys]]
    batch = evaluate(group, {**sc.defaults, **{k: X[:, j] for j, k in enumerate(keys)}}, spacecraft=sc)
    for i in range(len(X)):
        for _ in range(2):  # the first call builds the design space, the second takes it from the cache
            one = ggopt.evaluate(group, **dict(zip(keys, X[i].tolist())))
            assert isinstance(one, fastmodal._OneEvaluation)  # the one-design path, not the general one
            th = one.t_half()
            assert type(th) is float and (th == batch.t_half()[i] or np.isinf(th) and np.isinf(batch.t_half()[i]))
            if group != "lateral":  # first: the forced system alone (before the systems are built)
                assert one.forced_pitch() == batch.forced_pitch()[i] and "systems" not in vars(one)
            assert one.max_real() == batch.max_real()[i] and one.stable() == batch.stable()[i]
            assert np.array_equal(one.eigenvalues(), batch.eigenvalues()[i])
            assert all(np.array_equal(one.params[k], batch.params[k][i:i + 1]) for k in batch.params)
            for a, b in zip(one.systems, batch.systems):
                assert all(np.array_equal(getattr(a, m), getattr(b, m)[i:i + 1]) for m in ("M", "D", "K"))
            if group != "lateral":
                assert one.forced_pitch() == batch.forced_pitch()[i]
            assert one.pitch_group == batch.pitch_group
            for g in {s.group for s in batch.systems}:  # the roots of one group's blocks, as _blocks selects them
                assert one.max_real(g) == batch.max_real(g)[i] and one.stable(g) == batch.stable(g)[i]
                assert np.array_equal(one.eigenvalues(g), batch.eigenvalues(g)[i])


def test_a_design_evaluated_again_takes_its_kept_outputs_and_roots(designs, monkeypatch):
    """DesignSpace.evaluate of one row keeps the design's outputs, roots and forced response (RECENT_ONES):
    asked again (a Pareto level's final task walks its first restart's designs again), it runs no generated
    code and gives the first evaluation's bits; a consumer changing the first one's arrays changes nothing
    kept."""
    space = fastmodal.DesignSpace(ETKIN, "three-axis", ETKIN.defaults, FREE)
    runs = []
    outputs_row = space._outputs_row
    monkeypatch.setattr(space, "_outputs_row", lambda row: runs.append(1) or outputs_row(row))
    first = [space.evaluate(designs[i:i + 1]) for i in range(len(designs))]
    n = len(runs)
    assert n == len(designs)
    for ev in first:
        ev.eigenvalues()[...] = 0.0  # a consumer's own copy, or the kept roots' array
        ev.forced.amplitude[...] = 0.0  # computed (and kept), then changed by its consumer
        for b in ev.groups[0].blocks:
            b.eigenvalues[...] = np.nan
    again = [space.evaluate(designs[i:i + 1]) for i in range(len(designs))]
    assert len(runs) == n  # none ran again
    fresh = fastmodal.DesignSpace(ETKIN, "three-axis", ETKIN.defaults, FREE)
    for i in range(len(designs)):
        ref = fresh.evaluate(designs[i:i + 1])
        assert np.array_equal(again[i].eigenvalues(), ref.eigenvalues())
        assert all(np.array_equal(a.eigenvalues, b.eigenvalues) for a, b in zip(again[i].groups[0].blocks,
                                                                                 ref.groups[0].blocks))
        for what in ("t_half", "max_real", "stable", "forced_pitch"):
            assert np.asarray(getattr(again[i], what)()).tobytes() == np.asarray(getattr(ref, what)()).tobytes()
        assert again[i].forced.phase_deg.tobytes() == ref.forced.phase_deg.tobytes()
    monkeypatch.setattr(fastmodal, "RECENT_ONES", 4)  # the oldest dropped first
    space._ones.clear()
    for i in range(6):
        space.evaluate(designs[i:i + 1])
    assert len(space._ones) == 4


@pytest.mark.parametrize("free,ties", [(("b_a",), {}), (FREE, {}), (("b_a", "bp_a", "gamma2"), {"gamma1": "gamma2"})])
def test_program_specialized_to_a_design_space_gives_the_same_outputs(designs, free, ties):
    """Invariant: the program specialized to a design space (ModalProgram.row_program: the operations on
    fixed keys done once) gives ModalProgram.outputs_one's outputs of the full design bit for bit, and None
    where it gives None (a division by zero at gamma = 0 outside the ranges, nan, inf), with fewer operations
    where keys are fixed."""
    import struct

    space = fastmodal.DesignSpace(ETKIN, "three-axis", ETKIN.defaults, free, ties)
    cols = [FREE.index(k) for k in free]
    rows = designs[:, cols].tolist() + [[v] + designs[1, cols[1:]].tolist() for v in (0.0, -0.0, np.nan, np.inf)]
    rows += [designs[2, cols].tolist()[:-1] + [v] for v in (0.0, -1e-300, np.nan)]
    for row in rows:
        a, b = space.program.outputs_one(space._values(row)), space._outputs_row(row)
        assert (a is None) == (b is None), row
        if a is not None:
            assert len(a) == len(b) and struct.pack(f"{len(a)}d", *a) == struct.pack(f"{len(b)}d", *b), row
    assert space._row_run.n_ops < space.program.n_ops if len(free) < len(FREE) else True


def test_forced_response_of_one_design_is_the_systems_to_the_last_bit(designs):
    """ModalProgram.forced_one (the forced system's matrices solved without building the system) against
    forced_response of that system (system_one) and of the batch: the same bits, amplitude and phase; a
    singular K - M + iD (an undamped resonance) is left to forced_response (None), which gives inf there."""
    from ggopt.core.analysis.forced import forced_response

    space = fastmodal.DesignSpace(ETKIN, "three-axis", ETKIN.defaults, FREE)
    prog = space.program
    i = next(j for j, info in enumerate(prog.systems) if not info["unforced"])
    batch = space.evaluate(designs).forced
    for k in range(len(designs)):
        out = prog.outputs_one(space._values(designs[k].tolist()))
        fast, ref = prog.forced_one(out, i), forced_response(prog.system_one(out, i))
        assert fast.coords == ref.coords == batch.coords
        for a in (ref, batch):
            amp, ph = (a.amplitude, a.phase_deg) if a is ref else (a.amplitude[k:k + 1], a.phase_deg[k:k + 1])
            assert fast.amplitude.tobytes() == amp.tobytes() and fast.phase_deg.tobytes() == ph.tobytes()
    info = prog.systems[i]
    m, at = info["m"], info["mats"]
    out = list(out)
    out[at + m * m:at + 2 * m * m] = [0.0] * (m * m)  # D = 0
    out[at + 2 * m * m:at + 3 * m * m] = out[at:at + m * m]  # K = M: K - M + iD = 0
    assert prog.forced_one(out, i) is None
    assert np.isinf(forced_response(prog.system_one(out, i)).amplitude).all()


def test_eigenvector_sensitivities_call_numpys_lapack_as_numpy_does():
    """optimizers.sensitivity._eig_inv against numpy.linalg.eig + inv, bit for bit: complex and real
    roots (real vectors then, as numpy chooses), and a defective matrix (numpy's own error)."""
    from ggopt.optimizers.sensitivity import _eig_inv

    rng = np.random.default_rng(5)
    cases = [rng.normal(size=(6, 6)) for _ in range(20)]
    cases += [np.diag([-1.0, -2.0, -3.0, -4.0]) + np.triu(rng.normal(size=(4, 4)), 1)]  # every root real
    for A in cases:
        s, V, Y = _eig_inv(A)
        s0, V0 = np.linalg.eig(A)
        assert s.dtype == s0.dtype and V.dtype == V0.dtype
        assert np.array_equal(s, s0) and np.array_equal(V, V0) and np.array_equal(Y, np.linalg.inv(V0))
    assert _eig_inv(cases[-1])[0].dtype == np.float64
    with pytest.raises(np.linalg.LinAlgError):
        _eig_inv(np.array([[0.0, 1.0], [np.nan, 0.0]]))


def test_t_half_of_one_designs_roots_is_the_batch_formula():
    """core.analysis.evaluate.t_half_of_roots (one design, Python numbers) against the batch's numpy
    operations (docs/model.md section 1: ln 2 / (2 pi sigma) of the least-damped root, inf unless every
    root is left of the marginal band 1e-10 |s| + 1e-14), bit for bit, on the band's edge cases."""
    from ggopt.core.analysis.evaluate import t_half_of_roots
    from ggopt.core.analysis.modal import marginal_tolerance, t_half_orbits

    edge = -(1e-10 * 2.0 + 1e-14)  # exactly on the band of a root at |s| = 2 (to rounding): not stable
    cases = [[-0.1 + 1j, -0.1 - 1j, -0.5 + 0j], [-1e-15 + 1j, -1e-15 - 1j], [0.1 + 0j, -3.0 + 0j],
             [-1e-10 + 0.1j, -1e-10 - 0.1j, -1e-9 + 100j, -1e-9 - 100j],  # the least damped stable, another not
             [complex(edge, 2.0), -1.0 + 0j], [complex(np.nextafter(edge, -1.0), 2.0), -1.0 + 0j], [-0.0 + 0j, -1.0 + 0j], [-2.0 + 0j, -2.0 + 0j, -7e-3 + 3j, -7e-3 - 3j]]
    for roots in cases:
        s = np.array([roots])
        top = s[0, np.argmax(np.real(s), axis=1)]
        stable = np.all(np.real(s) < -marginal_tolerance(s), axis=1)
        ref = np.where(stable, t_half_orbits(np.real(top) + 1j * np.abs(np.imag(top))), np.inf)[0]
        assert t_half_of_roots(roots) == ref, roots
    assert [np.isinf(t_half_of_roots(r)) for r in cases] == [False, True, True, True, True, False, True, False]
