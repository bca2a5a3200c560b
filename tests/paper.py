"""The paper's spacecraft for the tests: the shipped presets (configs/presets/*.toml) as descriptions.

The library has one model path (docs/spacecraft.md): every evaluation names its spacecraft. These
helpers give the tests the paper's, with the design keys of docs/model.md section 4.
"""

from __future__ import annotations

from ggopt.configs import spacecraft_of
from ggopt.core.analysis.evaluate import evaluate as core_evaluate
from ggopt.core.spacecraft.linear import design_batch, systems as general_systems

#: The paper's spacecraft (the three-axis preset; the three presets share one tree and differ in defaults).
PAPER = spacecraft_of()
#: The paper's design keys, in order (docs/model.md section 4).
KEYS = PAPER.keys
#: Their parameters: meaning, unit, range, default bounds, free by default.
PARAMS = PAPER.parameters


def evaluate(group, design, **kw):
    """:func:`ggopt.core.evaluate`; the spacecraft defaults to the group's paper preset."""
    sc = kw.pop("spacecraft", None) or spacecraft_of(None, group)
    return core_evaluate(group, design, spacecraft=sc, **kw)


def as_batch(design):
    """A design of the paper's keys as (N,) arrays, ranges not checked; (params, n)."""
    return design_batch(PAPER, design, check_ranges=False)


def validate(params) -> None:
    """Check a design of the paper's keys (ranges, the body's moments)."""
    design_batch(PAPER, params)


def systems(group, params):
    """The SecondOrderSystems of the paper's spacecraft through the general linearizer."""
    return general_systems(PAPER, group, params)
