"""The solar radiation objectives (docs/solar.md, "Objectives"): the trim angle and the pointing
error at a circular altitude ``NAME@ALT`` (km), and the ceiling for a pointing budget
``ceiling_km@BUDGET`` (deg), from :mod:`ggopt.core.environment.solar`.

trim_angle's value is inf where the rods are blown over; its continuous form and constraint form
(``trim_angle <= V`` is ``angle - V <= 0``) use the angle capped at ``BLOWN_OVER_DEG`` there.
pointing_error (a nonlinear simulation, seconds per design) has forms that use the error capped at
the simulator's tumble limit, 90 deg. ceiling_km is larger-better: its continuous form (minimized)
is minus the ceiling clipped to the search's range (inf -> its top, NaN -> its bottom), and
``ceiling_km >= V`` is ``V - clipped <= 0``. All three need a ``[physical]`` table, which the
paper's presets lack, so they are ``expensive`` (asked for by name only, never in a group's
"every objective").
"""

from __future__ import annotations

import numpy as np

from ..environment import solar as _solar
from ..environment.solar import (BLOWN_OVER_DEG, CEILING_BUDGET_DEG, CEILING_MAX_BUDGET_DEG, CEILING_MIN_BUDGET_DEG,
                                 CEILING_OBJECTIVE, MIN_ALTITUDE_KM, OBJECTIVE_ALTITUDE_KM,
                                 OBJECTIVE_MAX_ALTITUDE_KM, pointing_error_deg, trim_angle_deg)
from .registry import ALL_GROUPS, Parameter, positive, register, sign

__all__ = ["ALTITUDE", "BUDGET"]

#: The altitude parameter of trim_angle and pointing_error (docs/solar.md, "Objectives").
ALTITUDE = Parameter("ALT", "km", MIN_ALTITUDE_KM, OBJECTIVE_MAX_ALTITUDE_KM, OBJECTIVE_ALTITUDE_KM,
                     "circular orbit altitude")
#: The budget parameter of ceiling_km (docs/solar.md, "Objectives").
BUDGET = Parameter("BUDGET", "deg", CEILING_MIN_BUDGET_DEG, CEILING_MAX_BUDGET_DEG, CEILING_BUDGET_DEG,
                   "peak pointing error budget")

_LO, _HI = CEILING_OBJECTIVE["lo_km"], CEILING_OBJECTIVE["hi_km"]


def _trim_form(ev, altitude_km):
    a = trim_angle_deg(ev, altitude_km)
    return np.where(np.isfinite(a), a, BLOWN_OVER_DEG)


def _point_form(ev, altitude_km):
    a = pointing_error_deg(ev, altitude_km)
    return np.where(np.isfinite(a), np.minimum(a, 90.0), 90.0)


def _ceiling(ev, budget_deg):
    """The ceiling search of :func:`ggopt.core.environment.solar.ceiling_km`, looked up at call time (so the
    value, its form and its constraint form are one function, which a test may replace by an analytic law)."""
    return _solar.ceiling_km(ev, budget_deg)


def _clipped_ceiling(ev, budget_deg):
    c = _ceiling(ev, budget_deg)
    return np.clip(np.where(np.isnan(c), _LO, c), _LO, _HI)


@register("trim_angle", "deg", ALL_GROUPS,
          "largest rod trim angle at {value:g} km, light across the rods (solar trim, docs/solar.md); "
          "inf where blown over; needs a [physical] table", parameter=ALTITUDE, expensive=True,
          form=_trim_form, constraint_form=lambda ev, op, v, h: sign(op) * (_trim_form(ev, h) - v),
          limit_range=positive)
def trim_angle(ev, altitude_km):
    a = trim_angle_deg(ev, altitude_km)
    return np.where(np.isfinite(a), a, np.inf)


register("pointing_error", "deg", ALL_GROUPS,
         "peak body roll/pitch/yaw over an orbit at {value:g} km under the turning sun "
         "(nonlinear simulation, docs/solar.md section 8); inf where it tumbles; needs a [physical] table",
         parameter=ALTITUDE, expensive=True, form=_point_form,
         constraint_form=lambda ev, op, v, h: sign(op) * (_point_form(ev, h) - v),
         limit_range=positive)(pointing_error_deg)

register("ceiling_km", "km", ALL_GROUPS,
         "altitude above which the peak pointing error exceeds {value:g} deg, searched over "
         f"{_LO:g}-{_HI:g} km (solar ceiling, docs/solar.md section 8); inf if never, nan if always; "
         "needs a [physical] table", parameter=BUDGET, sense="max", expensive=True,
         form=lambda ev, b: -_clipped_ceiling(ev, b),
         constraint_form=lambda ev, op, v, b: sign(op) * (_clipped_ceiling(ev, b) - v),
         limit_range=positive)(_ceiling)
