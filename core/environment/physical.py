"""The ``[physical]`` table of a spacecraft description (docs/solar.md section 5).

A pure mapping -> :class:`~ggopt.core.environment.solar.Physical` parser (no file I/O), in core so that the
registry objectives ``trim_angle`` and ``pointing_error`` can read an Evaluation's spacecraft;
``ggopt.configs.solar`` re-exports it.

::

    [physical]
    body_mass  = 32.5        # m_b, kg
    length     = 5.08        # a, m
    spring     = "k_h"       # optional: the design key that is the hinge spring
    hub_radius = 0.0         # optional: a sphere at the root's origin that catches light, m
    rod = { diameter = 0.0127, absorbed = 1.0, specular = 0.0, diffuse = 0.0 }   # every rod part
    [physical.bodies."upper rod"]   # optional: other values for the rod parts of one body
    diameter = 0.0127

Optics default to a black surface (absorbed = 1). Errors name the field, the value and the
valid range, and subclass :class:`ggopt.core.errors.ConfigError`.
"""

from __future__ import annotations

import math

from ..errors import ConfigError, DesignError
from .radiation import ABSORBING, Optics
from .solar import Physical, RodSurface, SolarError

__all__ = ["parse_physical", "physical_of"]

_FIELDS = ("body_mass", "length", "spring", "hub_radius", "hub_optics", "rod", "bodies")
_ROD = ("diameter", "absorbed", "specular", "diffuse")
_OPTICS = ("absorbed", "specular", "diffuse")


def _number(v, where, *, positive=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise ConfigError(f"{where} = {v!r} is out of range; valid: a finite number {'> 0' if positive else '>= 0'}")
    return float(v)


def _optics(table, where, default: Optics) -> Optics:
    vals = {}
    for k in _OPTICS:
        if k in table:
            v = table[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= 1:
                raise ConfigError(f"{where}.{k} = {v!r} is out of range; valid: a fraction in [0, 1]")
            vals[k] = float(v)
    if not vals:
        return default
    opt = {k: vals.get(k, 0.0) for k in _OPTICS}
    try:
        return Optics(**opt)
    except DesignError:
        total = sum(opt.values())
        raise ConfigError(f"{where}: absorbed + specular + diffuse = {total:g}; valid: fractions that sum to 1") from None


def _rod_table(t, where):
    if not isinstance(t, dict):
        raise ConfigError(f"{where} must be a table of {', '.join(_ROD)}")
    for k in t:
        if k not in _ROD:
            raise ConfigError(f"{where}: unknown field '{k}'; valid: {', '.join(_ROD)}")
    return t


def parse_physical(sc) -> Physical:
    """The :class:`~ggopt.core.environment.solar.Physical` scale of a description from its raw ``[physical]`` table.

    Parameters
    ----------
    sc : ggopt.core.spacecraft.description.Spacecraft

    Raises
    ------
    ConfigError
        A malformed table: unknown field, non-positive mass or length, negative diameter,
        fractions negative or not summing to 1, an unknown body or spring key.
    SolarError
        No ``[physical]`` table (a radiation command needs the physical scale).
    """
    raw = sc.physical
    w = f"{sc.name}: physical"
    if raw is None or (isinstance(raw, dict) and not raw):
        raise SolarError(f"{sc.name}: no [physical] table; valid: a description with [physical] body_mass, length "
                         "and rod diameter (e.g. the shipped typical-rod)")
    if not isinstance(raw, dict):
        raise ConfigError(f"{w} must be a table")
    for k in raw:
        if k not in _FIELDS:
            raise ConfigError(f"{w}: unknown field '{k}'; valid: {', '.join(_FIELDS)}")
    for k in ("body_mass", "length"):
        if k not in raw:
            raise SolarError(f"{w}: missing field '{k}'; valid: {k} in {'kg' if k == 'body_mass' else 'm'}, a finite number > 0")
    mb = _number(raw["body_mass"], f"{w}.body_mass", positive=True)
    a = _number(raw["length"], f"{w}.length", positive=True)
    spring = raw.get("spring")
    if spring is not None and spring not in sc.parameters:
        raise ConfigError(f"{w}.spring = {spring!r} is not a design key; valid: {', '.join(sc.keys)}")
    hub_r = _number(raw.get("hub_radius", 0.0), f"{w}.hub_radius")
    hub_opt = _optics(_rod_table(raw.get("hub_optics", {}), f"{w}.hub_optics"), f"{w}.hub_optics", ABSORBING)
    default = _rod_table(raw.get("rod", {}), f"{w}.rod")
    bodies = raw.get("bodies", {})
    if not isinstance(bodies, dict):
        raise ConfigError(f"{w}.bodies must be a table of body name = {{ diameter, optics }}")
    names = [b.name for b in sc.bodies]
    for bname in bodies:
        if bname not in names:
            raise ConfigError(f"{w}.bodies: unknown body '{bname}'; valid: {', '.join(names)}")
    rods = []
    for i, body in enumerate(sc.bodies):
        own = _rod_table(bodies.get(body.name, {}), f"{w}.bodies.{body.name}")
        for part in body.parts:
            if part.kind != "rod":
                continue
            t = {**default, **own}
            where = f"{w}.bodies.{body.name}" if own else f"{w}.rod"
            if "diameter" not in t:
                raise SolarError(f"{where}: missing field 'diameter' for the rod parts of body '{body.name}'; "
                                 "valid: a diameter in m, a finite number >= 0")
            d = _number(t["diameter"], f"{where}.diameter")
            base = _optics(default, f"{w}.rod", ABSORBING)
            opt = _optics(own, f"{w}.bodies.{body.name}", base) if any(k in own for k in _OPTICS) else base
            rods.append(RodSurface(i, part.a, part.b, d, opt))
    return Physical(mb, a, tuple(rods), hub_r, hub_opt, spring)


def physical_of(sc) -> Physical:
    """:func:`parse_physical`, the error's name for radiation commands (a missing table is a usage error)."""
    return parse_physical(sc)
