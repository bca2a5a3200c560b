"""The exact elliptic orbit's objectives (docs/simulate.md, "Objectives"): Floquet analysis of the
nonlinear equations (:mod:`ggopt.core.analysis.floquet`), at an eccentricity ``NAME@e``.

Each carries its continuous forms, as the circular orbit's do: t_half_elliptic works on
:func:`~ggopt.core.analysis.floquet.floquet_rate` (t_half <= V  <=>  rate <= -ln2/(2 pi V)), and
pitch_amplitude on the amplitude itself, capped at :data:`NO_PERIODIC_DEG` where no stable
periodic motion exists. Both are ``expensive``: asked for by name only.
"""

from __future__ import annotations

import numpy as np

from ..analysis.floquet import ELLIPTIC_E, floquet_rate, pitch_amplitude, t_half_elliptic
from ..analysis.modal import LN2
from .registry import ALL_GROUPS, Parameter, positive, register, sign

__all__ = ["ECCENTRICITY", "NO_PERIODIC_DEG"]

#: The eccentricity parameter of the exact-orbit objectives (docs/simulate.md, "Objectives").
ECCENTRICITY = Parameter("e", "-", 0.0, 1.0, ELLIPTIC_E, "orbit eccentricity")

#: The pitch amplitude (deg) the optimizers see where no stable periodic motion exists.
NO_PERIODIC_DEG = 180.0


def _t_half_g(ev, op, limit, e):
    return sign(op) * (floquet_rate(ev, e) + LN2 / (2.0 * np.pi * limit))


def _pitch_form(ev, e):
    a = pitch_amplitude(ev, e)
    return np.where(np.isfinite(a), a, NO_PERIODIC_DEG)


register("t_half_elliptic", "orbits", ALL_GROUPS,
         "t_half of the periodic motion in an exact orbit of e = {value:g} (Floquet, nonlinear equations); "
         "inf unless asymptotically stable", parameter=ECCENTRICITY, expensive=True,
         form=floquet_rate, constraint_form=_t_half_g, limit_range=positive)(t_half_elliptic)

register("pitch_amplitude", "deg", ("longitudinal", "three-axis"),
         "steady pitch amplitude of the periodic motion at e = {value:g}, degrees (nonlinear, exact orbit); "
         "inf unless stable", parameter=ECCENTRICITY, expensive=True, form=_pitch_form,
         constraint_form=lambda ev, op, limit, e: sign(op) * (_pitch_form(ev, e) - limit),
         limit_range=positive)(pitch_amplitude)
