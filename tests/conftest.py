"""Shared fixtures: designs of docs/model.md section 7, built from the shipped presets."""

from __future__ import annotations

from pathlib import Path

import pytest

import ggopt
from ggopt.configs import load_preset

#: The checkout these tests belong to: the folder above ``tests/``.
CHECKOUT = Path(__file__).resolve().parent.parent

#: The tests that run the compiled kernels (core/analysis/compiled.py) form one xdist group, so they run on
#: one worker: on a cold numba cache (a fresh clone, as CI's) only that worker compiles them (about 45 s of
#: CPU), not every worker; the other workers then never touch the compiled path. A test that integrates the
#: nonlinear equations, shoots an orbit (Floquet, pitch_amplitude, pointing_error, ceiling_km) or asks for
#: their compiled Jacobian carries this mark (a test without it still passes; it only compiles twice).
COMPILED = pytest.mark.xdist_group("compiled")


def pytest_configure(config):
    """Refuse to test any copy of ggopt but this checkout's (an installed wheel can be stale)."""
    found = Path(ggopt.__file__).resolve().parent
    if found != CHECKOUT:
        raise pytest.UsageError(
            f"the tests would import ggopt from {found}, not from this checkout {CHECKOUT}; "
            f"install the checkout in editable mode: pip install -e \".[test]\"")


def design(preset: str, **overrides) -> dict[str, float]:
    """A full design: a shipped preset with overrides."""
    d = dict(load_preset(preset).design)
    d.update(overrides)
    return d


@pytest.fixture
def longitudinal_fig5():
    """etkin-longitudinal, b_a 5, gamma1 0.4 (docs/model.md section 7, rows 1-4)."""
    return design("etkin-longitudinal", b_a=5.0, gamma1=0.4)


@pytest.fixture
def point_a():
    """Start point A, reconstructed (docs/model.md section 7)."""
    return design("etkin-lateral", b_a=3.0, bp_a=2.5, gamma2=0.73, i_hat=0.185)
