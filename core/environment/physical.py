"""The ``[physical]`` table of a spacecraft description (docs/solar.md section 5).

A pure mapping -> :class:`~ggopt.core.environment.solar.Physical` parser (no file I/O), in core so that the
registry objectives ``trim_angle`` and ``pointing_error`` can read an Evaluation's spacecraft;
``ggopt.configs.solar`` re-exports it.

::

    [physical]
    body_mass  = 32.5        # m_b, kg (or "32.5 kg")
    length     = 5.08        # a, m (or "5.08 m")
    altitude   = 700         # optional: a circular Earth orbit, km (or orbit_period, min), for values with units
    spring     = "k_h"       # optional: the design key that is the hinge spring
    hub_radius = 0.0         # optional: a sphere at the root's origin that catches light, m
    rod = { diameter = 0.0127, absorbed = 1.0, specular = 0.0, diffuse = 0.0 }   # every rod part
    [physical.bodies."upper rod"]   # optional: other values for the rod parts of one body
    diameter = 0.0127

Parsed once, when the description is loaded (:func:`parse_scale`, :func:`read_physical`); the
Spacecraft carries the result. Optics default to a black surface (absorbed = 1). Errors name the field, the value and the
valid range, and subclass :class:`ggopt.core.errors.ConfigError`.
"""

from __future__ import annotations

import math

from ..errors import ConfigError, DesignError
from .radiation import ABSORBING, Optics
from .solar import Physical, RodSurface, SolarError
from .units import Scale, orbit_from_altitude, orbit_from_period, si_number

__all__ = ["parse_physical", "physical_of", "parse_scale", "read_physical"]

_FIELDS = ("body_mass", "length", "altitude", "orbit_period", "spring", "hub_radius", "hub_optics", "rod", "bodies")
_ROD = ("diameter", "absorbed", "specular", "diffuse")
_OPTICS = ("absorbed", "specular", "diffuse")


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


def parse_scale(raw, where: str) -> Scale | None:
    """The scale m_b, a and orbit of a raw ``[physical]`` table (docs/spacecraft.md, "Units"), None without one.

    ``body_mass`` (kg), ``length`` (a, m), and optionally ``altitude`` (km, a circular Earth orbit)
    or ``orbit_period`` (min): bare numbers in those units, or values with units (``"32.5 kg"``).

    Parameters
    ----------
    raw : dict or None
        The table as read.
    where : str
        The start of an error message (the file, ``: physical``).
    """
    if raw is None or (isinstance(raw, dict) and not raw):
        return None
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a table")
    for k in raw:
        if k not in _FIELDS:
            raise ConfigError(f"{where}: unknown field '{k}'; valid: {', '.join(_FIELDS)}")
    for k in ("body_mass", "length"):
        if k not in raw:
            raise SolarError(f"{where}: missing field '{k}'; valid: {k} in {'kg' if k == 'body_mass' else 'm'}, a finite number > 0")
    mb = si_number(raw["body_mass"], "mass", "kg", f"{where}.body_mass", positive=True)
    a = si_number(raw["length"], "length", "m", f"{where}.length", positive=True)
    if "altitude" in raw and "orbit_period" in raw:
        raise ConfigError(f"{where}: altitude and orbit_period are both given; valid: one of them")
    orbit = None
    try:
        if "altitude" in raw:
            orbit = orbit_from_altitude(si_number(raw["altitude"], "length", "km", f"{where}.altitude"))
        elif "orbit_period" in raw:
            orbit = orbit_from_period(si_number(raw["orbit_period"], "time", "min", f"{where}.orbit_period",
                                                positive=True))
    except DesignError as exc:  # the range of an altitude or a period, named with the file
        raise ConfigError(f"{where}: {exc}") from None
    return Scale(mb, a, orbit)


def read_physical(raw, sc, scale: Scale) -> Physical:
    """The :class:`~ggopt.core.environment.solar.Physical` model of a raw ``[physical]`` table, once, at load.

    Rod diameters are needed by the radiation commands only: without them the result's
    ``missing`` says so (and :func:`parse_physical` raises it), so a table that gives only the
    scale (for values with units) loads.

    Parameters
    ----------
    raw : dict
        The table as read (checked by :func:`parse_scale`, which gave ``scale``).
    sc : ggopt.core.spacecraft.description.Spacecraft
        The description (its parameters and bodies).
    scale : Scale
    """
    w = f"{sc.name}: physical"
    spring = raw.get("spring")
    if spring is not None and spring not in sc.parameters:
        raise ConfigError(f"{w}.spring = {spring!r} is not a design key; valid: {', '.join(sc.keys) or 'none (no [parameters] table)'}")
    hub_r = si_number(raw.get("hub_radius", 0.0), "length", "m", f"{w}.hub_radius")
    hub_opt = _optics(_rod_table(raw.get("hub_optics", {}), f"{w}.hub_optics"), f"{w}.hub_optics", ABSORBING)
    default = _rod_table(raw.get("rod", {}), f"{w}.rod")
    bodies = raw.get("bodies", {})
    if not isinstance(bodies, dict):
        raise ConfigError(f"{w}.bodies must be a table of body name = {{ diameter, optics }}")
    names = [b.name for b in sc.bodies]
    for bname in bodies:
        if bname not in names:
            raise ConfigError(f"{w}.bodies: unknown body '{bname}'; valid: {', '.join(names)}")
    rods, missing = [], ""
    for i, body in enumerate(sc.bodies):
        own = _rod_table(bodies.get(body.name, {}), f"{w}.bodies.{body.name}")
        for part in body.parts:
            if part.kind != "rod":
                continue
            t = {**default, **own}
            where = f"{w}.bodies.{body.name}" if own else f"{w}.rod"
            if "diameter" not in t:
                missing = missing or (f"{where}: missing field 'diameter' for the rod parts of body '{body.name}'; "
                                      "valid: a diameter in m, a finite number >= 0")
                continue
            d = si_number(t["diameter"], "length", "m", f"{where}.diameter")
            base = _optics(default, f"{w}.rod", ABSORBING)
            opt = _optics(own, f"{w}.bodies.{body.name}", base) if any(k in own for k in _OPTICS) else base
            rods.append(RodSurface(i, part.a, part.b, d, opt))
    return Physical(scale.body_mass, scale.length, tuple(rods), hub_r, hub_opt, spring, missing=missing)


def parse_physical(sc) -> Physical:
    """The :class:`~ggopt.core.environment.solar.Physical` scale of a description, as parsed when it was loaded.

    Parameters
    ----------
    sc : ggopt.core.spacecraft.description.Spacecraft

    Raises
    ------
    ConfigError
        A malformed table (for a Spacecraft built in code with a raw table).
    SolarError
        No ``[physical]`` table, or one without the rod diameters (a radiation command needs them).
    """
    ph = sc.physical
    if isinstance(ph, dict):  # a Spacecraft built in code with the raw table
        scale = parse_scale(ph, f"{sc.name}: physical")
        ph = None if scale is None else read_physical(ph, sc, scale)
    if ph is None:
        raise SolarError(f"{sc.name} has no [physical] table; valid: a description with [physical] body_mass, length "
                         "and rod diameter (e.g. the shipped typical-rod)")
    if ph.missing:
        raise SolarError(ph.missing)
    return ph


def physical_of(sc) -> Physical:
    """:func:`parse_physical`, the error's name for radiation commands (a missing table is a usage error)."""
    return parse_physical(sc)
