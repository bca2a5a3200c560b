"""Physical units on request: the nondimensional model's times and rates for a real orbit.

The model is nondimensional (docs/model.md section 1): the independent
variable is the orbit angle, so an eigenvalue s is per radian of orbit angle
and times are in orbits. For a circular orbit of period T (s) the orbit rate
is omega_0 = 2 pi / T (rad/s), a rate s becomes s * omega_0 (1/s) and a time
of t orbits becomes t * T seconds. About the Earth (docs/model.md section 8:
mu = 398600.4418 km^3/s^2, equatorial radius 6378.137 km) T = 2 pi
sqrt(r^3 / mu) with r = radius + altitude.

Also the SI form of a design (docs/model.md section 4): masses in m_b,
lengths in a, inertias in m_b a^2, and the hinge dampings normalized as
gamma1 = c1 / (omega_0 B_b), gamma2 = c2 / (omega_0 A_b0), i_hat = I / A_b0.

Pure numerics: no I/O, no printing.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, DesignError

__all__ = ["EARTH_MU_KM3_S2", "EARTH_RADIUS_KM", "MIN_ALTITUDE_KM", "MAX_ALTITUDE_KM", "ALTITUDE_RANGE_TEXT", "Orbit",
           "orbit_from_altitude", "orbit_from_period", "damping_ratio", "natural_frequency", "time_to_double",
           "si_to_design", "SI_KEYS", "Quantity", "Scale", "UnitError", "QUANTITIES", "parse_quantity", "parse_unit",
           "check_fits", "si_number", "design_si", "model_unit"]

#: Earth's gravitational parameter, km^3/s^2 (docs/model.md section 8).
EARTH_MU_KM3_S2 = 398600.4418
#: Earth's equatorial radius, km (docs/model.md section 8).
EARTH_RADIUS_KM = 6378.137
#: The altitudes of a circular Earth orbit that every command and objective accepts, km:
#: MIN_ALTITUDE_KM <= h < MAX_ALTITUDE_KM (docs/conventions.md, "Altitudes"). Below 100 km there is
#: atmosphere, not an orbit; the solar radiation objectives are defined up to 1e6 km.
MIN_ALTITUDE_KM = 100.0
MAX_ALTITUDE_KM = 1e6
#: The range as every message states it.
ALTITUDE_RANGE_TEXT = f"{MIN_ALTITUDE_KM:g} <= KM < {MAX_ALTITUDE_KM:g}"


@dataclass(frozen=True)
class Orbit:
    """A circular orbit, for converting orbits and 1/rad to seconds and rad/s.

    Attributes
    ----------
    period_s : float
        The orbit period T, s.
    altitude_km : float or None
        Above the Earth's equatorial radius, when the orbit was given by it.
    """

    period_s: float
    altitude_km: float | None = None

    @property
    def rate(self) -> float:
        """omega_0 = 2 pi / T, rad/s: one unit of a nondimensional rate (s per radian of orbit angle)."""
        return 2.0 * math.pi / self.period_s

    def seconds(self, orbits):
        """A time in orbits (``orbits``), in seconds (t T); inf stays inf."""
        return np.asarray(orbits, dtype=float) * self.period_s

    def per_second(self, per_radian):
        """A rate ``per_radian`` of orbit angle (Re s, Im s, omega_n), in rad/s or 1/s (x omega_0)."""
        return np.asarray(per_radian) * self.rate


def orbit_from_period(minutes: float) -> Orbit:
    """A circular orbit given its period.

    Parameters
    ----------
    minutes : float
        The period, min; > 0 and finite.
    """
    if not (isinstance(minutes, (int, float)) and math.isfinite(minutes) and minutes > 0):
        raise DesignError(f"orbit period = {minutes!r} min is invalid; valid: a finite number > 0")
    return Orbit(60.0 * float(minutes))


def orbit_from_altitude(km: float) -> Orbit:
    """A circular orbit about the Earth at an altitude: T = 2 pi sqrt(r^3 / mu), r = R + h.

    Parameters
    ----------
    km : float
        Altitude above the equatorial radius, km, MIN_ALTITUDE_KM <= km < MAX_ALTITUDE_KM.
    """
    if not (isinstance(km, (int, float)) and math.isfinite(km) and MIN_ALTITUDE_KM <= km < MAX_ALTITUDE_KM):
        raise DesignError(f"altitude = {float(km)!r} km is out of range; valid: {ALTITUDE_RANGE_TEXT}")
    r = EARTH_RADIUS_KM + float(km)
    return Orbit(2.0 * math.pi * math.sqrt(r ** 3 / EARTH_MU_KM3_S2), float(km))


def damping_ratio(s):
    """zeta = -Re s / |s| of a root s (1 for a decaying real root, negative when it grows).

    A root at 0 has zeta 0 (neutral). Dimensionless, so the same in any units.

    Parameters
    ----------
    s : complex or array of complex
        Roots, per radian of orbit angle (docs/model.md section 1).
    """
    s = np.asarray(s, dtype=complex)
    mag = np.abs(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(mag > 0, -s.real / np.where(mag > 0, mag, 1.0), 0.0)


def natural_frequency(s):
    """omega_n = |s|, in units of the orbit rate (rad per radian of orbit angle; x omega_0 for rad/s).

    Parameters
    ----------
    s : complex or array of complex
        Roots, per radian of orbit angle.
    """
    return np.abs(np.asarray(s, dtype=complex))


def time_to_double(s):
    """Orbits for a growing mode's amplitude to double, ln 2 / (2 pi Re s); inf unless Re s > 0.

    The mirror of t_half = ln 2 / (2 pi sigma) (docs/model.md section 1).

    Parameters
    ----------
    s : complex or array of complex
        Roots, per radian of orbit angle.
    """
    re = np.real(np.asarray(s, dtype=complex))
    with np.errstate(divide="ignore"):
        return np.where(re > 0, math.log(2.0) / (2.0 * math.pi * np.where(re > 0, re, 1.0)), np.inf)


# -- values with units in description files (docs/spacecraft.md, "Units") ---------------------------

#: Unit symbols: (SI value of one unit, exponents of kg, m, s). The radian is 1 (SI); deg is pi/180.
UNIT_SYMBOLS = {
    "kg": (1.0, (1, 0, 0)), "g": (1e-3, (1, 0, 0)),
    "m": (1.0, (0, 1, 0)), "km": (1e3, (0, 1, 0)), "cm": (1e-2, (0, 1, 0)), "mm": (1e-3, (0, 1, 0)),
    "s": (1.0, (0, 0, 1)), "min": (60.0, (0, 0, 1)), "h": (3600.0, (0, 0, 1)),
    "N": (1.0, (1, 1, -2)), "rad": (1.0, (0, 0, 0)), "deg": (math.pi / 180.0, (0, 0, 0)),
}

#: What each field of a description is: (exponents of kg, m, s; the units accepted, in words).
QUANTITIES = {
    "length": ((0, 1, 0), "m, cm, mm, km"),
    "mass": ((1, 0, 0), "kg, g"),
    "mass per length": ((1, -1, 0), "kg/m, g/m"),
    "inertia": ((1, 2, 0), "kg m^2"),
    "damping": ((1, 2, -1), "N m s/rad (torque per unit rate)"),
    "stiffness": ((1, 2, -2), "N m/rad, N m/deg (torque per angle)"),
    "time": ((0, 0, 1), "s, min, h"),
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s+([A-Za-z].*?)\s*$")


class UnitError(ConfigError):
    """A value's unit is unknown, or does not fit the quantity, or needs a scale the file does not give."""


@dataclass(frozen=True)
class Quantity:
    """A value with a unit, as written in a file (``"30.5 m"``).

    Attributes
    ----------
    si : float
        The value in SI base units (kg, m, s; rad = 1).
    dims : tuple of 3 int
        Exponents of kg, m, s.
    text : str
        As written.
    unit : str
        The unit as written (``"N m s/rad"``).
    factor : float
        SI value of one ``unit``.
    """

    si: float
    dims: tuple
    text: str
    unit: str
    factor: float


def parse_unit(unit: str) -> tuple[float, tuple]:
    """(SI value of one unit, exponents of kg, m, s) of a unit such as ``"N m s/rad"`` or ``"kg m^2"``.

    Factors are separated by spaces or ``*``; one ``/`` puts every factor after it in the
    denominator; a factor may carry an integer power (``m^2``, ``m**2``, ``s^-1``).

    Raises
    ------
    UnitError
        An unknown symbol or a malformed unit (the message names the units known).
    """
    num, sep, den = unit.partition("/")
    if "/" in den or not num.strip() or (sep and not den.strip()):
        raise UnitError(f"malformed unit '{unit}'; valid: factors separated by spaces, at most one /, e.g. N m s/rad")
    factor, dims = 1.0, [0, 0, 0]
    for sign, part in ((1, num), (-1, den)):
        for tok in part.replace("*", " ").replace(" ^ ", "^").split():
            sym, power = tok, 1
            for op in ("**", "^"):
                if op in tok:
                    sym, _, p = tok.partition(op)
                    try:
                        power = int(p)
                    except ValueError:
                        raise UnitError(f"malformed unit '{unit}': power '{p}' is not an integer") from None
                    break
            if sym not in UNIT_SYMBOLS:
                raise UnitError(f"unknown unit '{sym}' in '{unit}'; valid: {', '.join(UNIT_SYMBOLS)}")
            f, d = UNIT_SYMBOLS[sym]
            factor *= f ** (sign * power)
            dims = [x + sign * power * y for x, y in zip(dims, d)]
    return factor, tuple(dims)


def parse_quantity(text, where: str = "") -> Quantity | None:
    """A :class:`Quantity` if ``text`` is a string ``"NUMBER UNIT"``, else None (a number or an expression).

    ``"NUMBER NAME"`` is never a valid expression, so the two cannot be confused.

    Parameters
    ----------
    text : object
    where : str
        The key or field, the start of an error message for an unknown unit.
    """
    if not isinstance(text, str):
        return None
    m = _QUANTITY.match(text)
    if m is None:
        return None
    value = float(m.group(1))
    try:
        factor, dims = parse_unit(m.group(2))
    except UnitError as exc:
        raise UnitError(f"{where} = \"{text.strip()}\": {exc}" if where else str(exc)) from None
    return Quantity(value * factor, dims, text.strip(), m.group(2), factor)


def dims_text(dims) -> str:
    """The dimension in words: a quantity's name (``"a length"``) or its SI base units (``"kg m^-1 s"``)."""
    for name, (d, _) in QUANTITIES.items():
        if tuple(d) == tuple(dims):
            return f"{'an' if name[0] in 'aeiou' else 'a'} {name}"
    if not any(dims):
        return "a pure number"
    parts = [f"{u}" if p == 1 else f"{u}^{p:g}" for u, p in zip(("kg", "m", "s"), dims) if p]
    return "a quantity in " + " ".join(parts)


def check_fits(q: Quantity, quantity: str, where: str, bare: str = "a number in model units") -> None:
    """UnitError unless ``q`` has the dimension of ``quantity``.

    Parameters
    ----------
    q : Quantity
    quantity : str
        A key of :data:`QUANTITIES`.
    where : str
        The key or field, the start of the message.
    bare : str
        What a bare number is there, the last valid choice.
    """
    d, accepted = QUANTITIES[quantity]
    if tuple(q.dims) != tuple(d):
        raise UnitError(f"{where} = \"{q.text}\": '{q.unit}' is {dims_text(q.dims)}, not {dims_text(d)}; "
                        f"valid: {accepted}, or {bare}")


def si_number(v, quantity: str, unit: str, where: str, *, positive: bool = False) -> float:
    """A scale's value in ``unit``: a bare number (already in ``unit``) or a quantity that fits ``quantity``.

    Parameters
    ----------
    v : int, float or str
    quantity : str
        A key of :data:`QUANTITIES`.
    unit : str
        The unit a bare number is in (``"kg"``, ``"m"``, ``"km"``, ``"min"``).
    where : str
        The start of an error message.
    positive : bool
        > 0 (else >= 0).
    """
    q = parse_quantity(v, where)
    if q is not None:
        check_fits(q, quantity, where, f"a number in {unit}")
        v = q.si / UNIT_SYMBOLS[unit][0]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or (positive and v == 0):
        raise ConfigError(f"{where} = {v!r} is out of range; valid: a finite number {'> 0' if positive else '>= 0'} "
                          f"in {unit}, or a value with a unit ({QUANTITIES[quantity][1]})")
    return float(v)


def model_unit(dims, body_mass, length, rate=1.0):
    """The SI value of one model unit of a quantity: m_b^M a^L omega_0^-T (docs/model.md sections 1, 4).

    Parameters
    ----------
    dims : tuple of 3 int
        Exponents M, L, T of kg, m, s (a key of :data:`QUANTITIES` gives them).
    body_mass, length : float
        m_b (kg) and a (m).
    rate : float or ndarray
        omega_0, rad/s (an array for several orbits).
    """
    m, n, t = dims
    return body_mass ** m * length ** n * np.asarray(rate, dtype=float) ** (-t)


@dataclass(frozen=True)
class Scale:
    """The physical scale of a description: m_b, a and the orbit (docs/model.md sections 1 and 4).

    One model unit of a quantity with exponents (M, L, T) of kg, m, s is m_b^M a^L omega_0^-T
    in SI: masses in m_b, lengths in a, inertias in m_b a^2, times in 1/omega_0 (a radian of
    orbit angle), so a damping in m_b a^2 omega_0 and a spring in m_b a^2 omega_0^2 per rad.

    Attributes
    ----------
    body_mass : float
        m_b, kg.
    length : float
        a, m.
    orbit : Orbit or None
        Needed for quantities that involve time.
    """

    body_mass: float
    length: float
    orbit: Orbit | None = None

    def unit_si(self, dims, where: str = "") -> float:
        """The SI value of one model unit of dimension ``dims`` (UnitError if it needs a missing orbit)."""
        if dims[2] and self.orbit is None:
            raise UnitError(f"{where}: {dims_text(dims)} needs the orbit rate to be made "
                            "nondimensional; valid: [physical] altitude (km) or orbit_period (min)")
        return float(model_unit(dims, self.body_mass, self.length, self.orbit.rate if dims[2] else 1.0))

    def to_model(self, q: Quantity, where: str = "") -> float:
        """The model value of a quantity: its SI value over one model unit."""
        return q.si / self.unit_si(q.dims, where)


def design_si(spacecraft, design) -> dict[str, tuple[float, str]]:
    """The design keys that the description gave with units, in those units (docs/spacecraft.md, "Units").

    Parameters
    ----------
    spacecraft : ggopt.core.spacecraft.description.Spacecraft
    design : mapping of str to float
        Model values of its keys.

    Returns
    -------
    dict of str to (float, str)
        key -> (value in its unit, the unit as written), in the description's order.
    """
    return {k: (float(design[k]) * p.si_per_unit, p.si_unit) for k, p in spacecraft.parameters.items()
            if p.si_unit and k in design}


#: SI keys of a [si] table -> (design key, description). Dampings need the orbit rate.
SI_KEYS = {
    "b_m": ("b_a", "half-length of a pitch-roll rod, m"),
    "bp_m": ("bp_a", "half-length of a yaw stabilizer rod, m"),
    "mu_kg_per_m": ("mu", "rod mass per unit length, kg/m"),
    "A_b0_kg_m2": ("A_b0", "bare body roll inertia, kg m^2"),
    "B_b0_kg_m2": ("B_b0", "bare body pitch inertia, kg m^2"),
    "C_b0_kg_m2": ("C_b0", "bare body yaw inertia, kg m^2"),
    "c1_N_m_s": ("gamma1", "hinge pitch damping coefficient, N m s/rad"),
    "c2_N_m_s": ("gamma2", "hinge roll damping coefficient, N m s/rad"),
    "I_kg_m2": ("i_hat", "roll-yaw coupler inertia, kg m^2"),
}


def si_to_design(si: dict[str, float], mass_kg: float, a_m: float, base: dict[str, float],
                 orbit: Orbit | None = None) -> dict[str, float]:
    """Nondimensional design keys from SI values (docs/model.md section 4).

    Parameters
    ----------
    si : dict
        Keys of :data:`SI_KEYS` to SI values.
    mass_kg : float
        m_b, the bare body's mass, kg.
    a_m : float
        a, from the body's mass center to a hinge, m.
    base : dict
        The design the others are laid over (for A_b0 and B_b0 when the
        dampings or the coupler are given but the inertias are not).
    orbit : Orbit, optional
        Needed for c1 and c2 (Gamma = c / omega_0).

    Returns
    -------
    dict of str to float
        The converted design keys only.
    """
    for name, v in (("mass_kg", mass_kg), ("a_m", a_m)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise DesignError(f"[units] {name} = {v!r} is invalid; valid: a finite number > 0")
    scale = Scale(float(mass_kg), float(a_m), orbit)
    out: dict[str, float] = {}
    for key, value in si.items():
        if key not in SI_KEYS:
            raise DesignError(f"unknown SI key '{key}'; valid: {', '.join(SI_KEYS)}")
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise DesignError(f"{key} = {value!r} is not a finite number")
    for key in ("b_m", "bp_m", "mu_kg_per_m", "A_b0_kg_m2", "B_b0_kg_m2", "C_b0_kg_m2"):
        if key in si:  # the model value of the quantity (docs/model.md section 4)
            out[SI_KEYS[key][0]] = float(si[key]) / scale.unit_si(QUANTITIES[_SI_QUANTITY[key]][0])
    a_b0 = out.get("A_b0", base.get("A_b0"))
    b_b0 = out.get("B_b0", base.get("B_b0"))
    if "I_kg_m2" in si:  # i_hat = I / A_b0
        out["i_hat"] = float(si["I_kg_m2"]) / scale.unit_si(QUANTITIES["inertia"][0]) / a_b0
    for key, inertia in (("c1_N_m_s", b_b0), ("c2_N_m_s", a_b0)):
        if key in si:  # gamma1 = c1 / (omega_0 B_b), gamma2 = c2 / (omega_0 A_b0)
            if orbit is None:
                raise DesignError(f"{key} needs the orbit (altitude_km or orbit_period_min in [units]) "
                                  "to be made nondimensional, Gamma = c / omega_0")
            out[SI_KEYS[key][0]] = float(si[key]) / scale.unit_si(QUANTITIES["damping"][0]) / inertia
    return out


#: The quantity of each SI key of :data:`SI_KEYS` (the others are per inertia).
_SI_QUANTITY = {"b_m": "length", "bp_m": "length", "mu_kg_per_m": "mass per length", "A_b0_kg_m2": "inertia",
                "B_b0_kg_m2": "inertia", "C_b0_kg_m2": "inertia"}


#: A complex pair whose amplitude changes by more than this factor within one period is
#: "near-real": its period is not observable (shown as ~P).
NEAR_REAL_FACTOR = 1000.0

def near_real(s: complex) -> bool:
    """True for a complex pair that changes amplitude by > NEAR_REAL_FACTOR within one period.

    Over one period 2 pi/|Im s| (radians of orbit angle) the amplitude
    changes by exp(|Re s| 2 pi / |Im s|) (docs/model.md section 1).
    """
    if s.imag == 0:
        return False
    return abs(s.real) * 2.0 * math.pi / abs(s.imag) > math.log(NEAR_REAL_FACTOR)


def mode_figures(s: complex, orbit: Orbit | None = None) -> dict:
    """zeta, omega_n, t_double and the near-real mark of one root; SI values with an orbit.

    Parameters
    ----------
    s : complex
        The root, per radian of orbit angle.
    orbit : Orbit, optional

    Returns
    -------
    dict
        ``damping_ratio``, ``natural_frequency`` (units of the orbit rate),
        ``t_double_orbits`` (None unless growing), ``near_real``; with an
        orbit, ``si`` holding ``re_per_s``, ``im_rad_s``,
        ``natural_frequency_rad_s``.
    """
    td = float(time_to_double(s))
    out = {"damping_ratio": float(damping_ratio(s)) + 0.0, "natural_frequency": float(natural_frequency(s)),
           "t_double_orbits": td if math.isfinite(td) else None, "near_real": near_real(s)}
    if orbit is not None:
        out["si"] = {"re_per_s": float(s.real) * orbit.rate + 0.0, "im_rad_s": float(s.imag) * orbit.rate + 0.0,
                     "natural_frequency_rad_s": out["natural_frequency"] * orbit.rate}
    return out


def orbit_document(orbit: Orbit | None) -> dict | None:
    """The orbit as JSON: period (s, min), rate (rad/s), altitude (km or None)."""
    if orbit is None:
        return None
    return {"period_s": orbit.period_s, "period_min": orbit.period_s / 60.0, "rate_rad_s": orbit.rate,
            "altitude_km": orbit.altitude_km}
