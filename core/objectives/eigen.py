"""The circular orbit's objectives: from the eigenvalues and the forced response of the linear
equations (docs/model.md sections 1.3, 3 and 5); their continuous forms are in the docstring of
:mod:`.registry`."""

from __future__ import annotations

import numpy as np

from ..analysis.modal import LN2
from .registry import ALL_GROUPS, STABILITY_MARGIN, positive, register, sign


def _t_half(name: str, groups, description: str, group: str | None, symmetry: str | None) -> None:
    """Register a t_half objective of the selected modes, with its max Re s forms."""
    def g(ev, op, limit):  # t_half <= V  <=>  max Re s <= -ln2/(2 pi V)   (docs/model.md section 5)
        return sign(op) * (ev.max_real(group=group, symmetry=symmetry) + LN2 / (2 * np.pi * limit))

    register(name, "orbits", groups, description, form=lambda ev: ev.max_real(group=group, symmetry=symmetry),
             constraint_form=g, limit_range=positive, modes=(group, symmetry))(
        lambda ev: ev.t_half(group=group, symmetry=symmetry))


def _stable_range(op: str, limit: float) -> str | None:
    if op == ">=":
        return None if 0 < limit <= 1 else "0 < VALUE <= 1"
    return None if 0 <= limit < 1 else "0 <= VALUE < 1"


def _stable_g(ev, op, limit):
    m = ev.max_real()
    return m + STABILITY_MARGIN if op == ">=" else -m


def _minus_frequency(ev):
    return -np.abs(np.imag(ev.least_damped()))


def _raw_pitch(ev):
    return ev.forced.amplitude[:, 0]


_t_half("t_half", ALL_GROUPS,
        "orbits to half amplitude of the least-damped mode (three-axis: of both groups); "
        "inf unless every mode decays", None, None)
_t_half("t_half_symmetric", ALL_GROUPS,
        "t_half of the least-damped symmetric mode (rods opposite, body still)", None, "symmetric")
_t_half("t_half_antisymmetric", ALL_GROUPS,
        "t_half of the least-damped antisymmetric mode (rods together, body rotates)", None, "antisymmetric")


@register("period", "orbits", ALL_GROUPS, "period of the least-damped mode, 1/|Im s|; inf if it is aperiodic",
          form=_minus_frequency, constraint_form=lambda ev, op, v: sign(op) * (1.0 / v + _minus_frequency(ev)),
          limit_range=positive)
def period(ev):
    return ev.period()


@register("decay_rate", "1/rad", ALL_GROUPS,
          "-max Re s, the least-damped decay rate per radian of orbit angle; "
          "negative when unstable (continuous across the stability boundary)",
          sense="max", form=lambda ev: ev.max_real(),
          constraint_form=lambda ev, op, v: sign(op) * (-ev.max_real() - v), modes=(None, None))
def decay_rate(ev):
    return -ev.max_real()


@register("stable", "0/1", ALL_GROUPS, "1 when every mode decays (asymptotically stable), else 0",
          sense="max", form=lambda ev: ev.max_real(), constraint_form=_stable_g, limit_range=_stable_range,
          modes=(None, None))
def stable(ev):
    return ev.stable().astype(float)


@register("forced_pitch", "rad/e", ("longitudinal", "three-axis"),
          "steady pitch amplitude forced by orbit eccentricity, |theta0|/e; "
          "inf when pitch is not stable (no steady state)",
          form=_raw_pitch, constraint_form=lambda ev, op, v: sign(op) * (_raw_pitch(ev) - v),
          limit_range=positive, requires_stable="longitudinal")
def forced_pitch(ev):
    return ev.forced_pitch()


_t_half("t_half_longitudinal", ("three-axis",), "t_half of the least-damped pitch mode", "longitudinal", None)
_t_half("t_half_lateral", ("three-axis",), "t_half of the least-damped roll-yaw mode", "lateral", None)
