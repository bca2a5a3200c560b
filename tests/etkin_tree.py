"""Test data: the paper's spacecraft (docs/model.md section 2) as a description, built in code.

An independent typing of the shipped preset files (configs/presets/*.toml,
the production path; tests/test_linearize.py checks they agree): a body with
the roll-yaw coupler and two yaw stabilizers, and two universally hinged,
damped pitch-roll rods, with the design keys of docs/model.md section 4.
"""

from __future__ import annotations

import math

from ggopt.core.spacecraft.description import Body, Parameter, Part, Spacecraft

__all__ = ["etkin_spacecraft", "ETKIN"]

_DEFAULTS = dict(b_a=3.0, bp_a=2.5, gamma1=0.4, gamma2=0.73, i_hat=0.0, mu=0.0025, A_b0=0.4, B_b0=0.4, C_b0=0.4)
#: Each key's valid range (docs/model.md section 4): (min, min excluded).
_RANGES = dict(b_a=(0.0, True), bp_a=(0.0, False), gamma1=(0.0, False), gamma2=(0.0, False), i_hat=(0.0, False),
               mu=(0.0, True), A_b0=(0.0, True), B_b0=(0.0, True), C_b0=(0.0, True))


def _n(s):
    return ("name", s)


def _mul(a, b):
    return ("*", a, b)


def etkin_spacecraft(name: str = "three-axis", defaults: dict | None = None) -> Spacecraft:
    """The paper's Fig. 3 spacecraft (docs/model.md section 2).

    Parameters
    ----------
    name : str
    defaults : dict, optional
        Default design (every key of docs/model.md section 4).
    """
    d = dict(_DEFAULTS if defaults is None else defaults)
    params = {k: Parameter(k, float(d[k]), lo, math.inf, "", lo_open) for k, (lo, lo_open) in _RANGES.items()}
    iA = _mul(_n("i_hat"), _n("A_b0"))
    two_bp = _mul(2.0, _n("bp_a"))
    hub = Body("body", None, parts=(
        Part("solid", (0.0, 0.0, 0.0), mass=1.0, inertia=(_n("A_b0"), _n("B_b0"), _n("C_b0"))),
        Part("solid", (0.0, 0.0, 0.0), mass=0.0, inertia=(iA, 0.0, iA)),  # the roll-yaw coupler
        Part("rod", (1.0, 0.0, 0.0), (("+", 1.0, two_bp), 0.0, 0.0), mass=_n("mu")),  # yaw stabilizers
        Part("rod", (-1.0, 0.0, 0.0), (("-", -1.0, two_bp), 0.0, 0.0), mass=_n("mu")),
    ))
    damp = (_mul(_n("gamma1"), _n("B_b0")), _mul(_n("gamma2"), _n("A_b0")))
    rods = tuple(
        Body(body, "body", (0.0, 0.0, z), "universal", ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)), coords, damp,
             (0.0, 0.0), (Part("rod", (0.0, 0.0, 0.0), (0.0, 0.0, _mul(2.0 * z, _n("b_a"))), mass=_n("mu")),))
        for body, z, coords in (("upper rod", -1.0, ("alpha", "kappa")), ("lower rod", 1.0, ("beta", "lambda")))
    )
    return Spacecraft(name, "Etkin's three-axis spacecraft", params, (hub, *rods))


#: The paper's spacecraft, typed in code.
ETKIN = etkin_spacecraft()
