"""Physical units on request, and the per-mode figures every mode table shows.

Nondimensional stays the default (docs/model.md section 1). ``--orbit-period
MIN`` or ``--altitude KM`` (a circular orbit about the Earth) add times in
minutes or hours and rates in rad/s beside the nondimensional columns
(docs/conventions.md, "Units").
"""

from __future__ import annotations


import click

from ggopt.core.environment.units import (MAX_ALTITUDE_KM, MIN_ALTITUDE_KM, NEAR_REAL_FACTOR, Orbit,  # noqa: F401 (re-exported)
                              design_si, mode_figures, near_real, orbit_document, orbit_from_altitude,
                              orbit_from_period)

from .errors import UsageError
from .options import FiniteFloat



#: ``--altitude KM`` of every command: one range (core/environment/units.py), 100 <= KM < 1e6.
ALTITUDE = FiniteFloat(MIN_ALTITUDE_KM, MAX_ALTITUDE_KM, hi_open=True, metavar="KM")


def units_options(f):
    """``--orbit-period MIN`` and ``--altitude KM`` (at most one)."""
    f = click.option("--altitude", "altitude_km", type=ALTITUDE, metavar="KM",
                     help="Also show times and rates for a circular Earth orbit at this altitude, km, "
                     f"{ALTITUDE.range_text()} (mu 398600.4418 km^3/s^2, radius 6378.137 km).")(f)
    f = click.option("--orbit-period", "orbit_min", type=FiniteFloat(0, lo_open=True, metavar="MIN"),
                     metavar="MIN", help="Also show times in minutes/hours and rates in rad/s for this "
                     "orbit period, min.")(f)
    return f


def orbit_of(orbit_min: float | None, altitude_km: float | None, spacecraft) -> Orbit | None:
    """The orbit the user gave, else the description's ``[physical]`` orbit, or None (nondimensional only)."""
    if orbit_min is not None and altitude_km is not None:
        raise UsageError("--orbit-period and --altitude are both given; valid: at most one of them")
    if orbit_min is not None:
        return orbit_from_period(orbit_min)
    if altitude_km is not None:
        return orbit_from_altitude(altitude_km)
    scale = spacecraft.scale
    return None if scale is None else scale.orbit


def si_lines(spacecraft, design) -> list[str]:
    """``scale`` (m_b, a from [physical]) and ``SI`` (the keys given with units, in them) lines, if any."""
    scale = spacecraft.scale
    if scale is None:
        return []
    lines = [f"scale   m_b = {scale.body_mass:g} kg, a = {scale.length:g} m ([physical]): masses in m_b, "
             "lengths in a, inertias in m_b a^2"]
    si = design_si(spacecraft, design)
    if si:
        lines.append("SI      " + "  ".join(f"{k}={v:.6g} {u}" for k, (v, u) in si.items()))
    return lines


def si_document(spacecraft, design) -> dict | None:
    """JSON: the scale and the keys given with units, in them (None without a [physical] table)."""
    scale = spacecraft.scale
    if scale is None:
        return None
    return {"body_mass_kg": scale.body_mass, "length_m": scale.length,
            "design": {k: {"value": v, "unit": u} for k, (v, u) in design_si(spacecraft, design).items()}}






def time_unit(orbit: Orbit) -> tuple[str, float]:
    """(``"min"`` or ``"h"``, seconds per unit): hours for orbits longer than 2 h."""
    return ("h", 3600.0) if orbit.period_s > 7200.0 else ("min", 60.0)




def orbit_line(orbit: Orbit) -> str:
    """``orbit   period 94.62 min (altitude 400 km), orbit rate 1.107e-03 rad/s``."""
    where = f" (altitude {orbit.altitude_km:g} km, circular, Earth)" if orbit.altitude_km is not None else ""
    return (f"orbit   period {orbit.period_s / 60:.4g} min{where}; orbit rate omega_0 {orbit.rate:.4g} rad/s; "
            "1/rad x omega_0 = 1/s, orbits x period = time")


def echo_conversions(resolved) -> None:
    """Print a start file's SI conversions ([units] table) on stderr, one line each."""
    for line in resolved.conversions:
        click.echo(line, err=True)
