"""The global search's sample (docs/optimize-global.md step 1): scipy's Latin-hypercube algorithm, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from ggopt.optimizers.global_ import latin_hypercube


@pytest.mark.parametrize("n, d", [(1, 1), (7, 3), (200, 5)])
def test_one_point_per_stratum_of_every_axis(n, d):
    """The defining invariant of a Latin hypercube: each axis's n strata hold one point each."""
    u = latin_hypercube(np.random.default_rng(3), n, d)
    assert u.shape == (n, d) and np.all((u >= 0) & (u < 1))
    for j in range(d):
        assert np.array_equal(np.sort(np.floor(u[:, j] * n)), np.arange(n))


@pytest.mark.parametrize("seed, n, d", [(11, 40, 4), (0, 200, 5), (3, 1, 1), (5, 160, 4)])
def test_same_seed_same_sample_as_scipy(seed, n, d):
    """An independent implementation: scipy.stats.qmc.LatinHypercube from the same seed, bit for bit."""
    a = latin_hypercube(np.random.default_rng(seed), n, d)
    from scipy.stats import qmc

    assert np.array_equal(a, qmc.LatinHypercube(d=d, rng=np.random.default_rng(seed)).random(n))


def test_same_seed_same_sample():
    a = latin_hypercube(np.random.default_rng(11), 40, 4)
    assert np.array_equal(a, latin_hypercube(np.random.default_rng(11), 40, 4))
    assert not np.array_equal(a, latin_hypercube(np.random.default_rng(12), 40, 4))
