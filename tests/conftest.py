"""Shared fixtures: designs of MODEL.md section 7, built from the shipped presets."""

from __future__ import annotations

import pytest

from ggopt.configs import load_preset


def design(preset: str, **overrides) -> dict[str, float]:
    """A full design: a shipped preset with overrides."""
    d = dict(load_preset(preset).design)
    d.update(overrides)
    return d


@pytest.fixture
def longitudinal_fig5():
    """etkin-longitudinal, b_a 5, gamma1 0.4 (MODEL.md section 7, rows 1-4)."""
    return design("etkin-longitudinal", b_a=5.0, gamma1=0.4)


@pytest.fixture
def point_a():
    """Start point A, reconstructed (MODEL.md section 7)."""
    return design("etkin-lateral", b_a=3.0, bp_a=2.5, gamma2=0.73, i_hat=0.185)
