"""Physical units on request, and the per-mode figures every mode table shows.

Nondimensional stays the default (docs/model.md section 1). ``--orbit-period
MIN`` or ``--altitude KM`` (a circular orbit about the Earth) add times in
minutes or hours and rates in rad/s beside the nondimensional columns
(docs/conventions.md, "Units").
"""

from __future__ import annotations


import click

from ggopt.core.units import (NEAR_REAL_FACTOR, Orbit, mode_figures, near_real, orbit_document,  # noqa: F401 (re-exported)
                              orbit_from_altitude, orbit_from_period)

from .errors import UsageError
from .options import FiniteFloat



def units_options(f):
    """``--orbit-period MIN`` and ``--altitude KM`` (at most one)."""
    f = click.option("--altitude", "altitude_km", type=FiniteFloat(0, metavar="KM"), metavar="KM",
                     help="Also show times and rates for a circular Earth orbit at this altitude, km "
                     "(mu 398600.4418 km^3/s^2, radius 6378.137 km).")(f)
    f = click.option("--orbit-period", "orbit_min", type=FiniteFloat(0, lo_open=True, metavar="MIN"),
                     metavar="MIN", help="Also show times in minutes/hours and rates in rad/s for this "
                     "orbit period, min.")(f)
    return f


def orbit_of(orbit_min: float | None, altitude_km: float | None) -> Orbit | None:
    """The orbit the user gave, or None (nondimensional only)."""
    if orbit_min is not None and altitude_km is not None:
        raise UsageError("--orbit-period and --altitude are both given; valid: at most one of them")
    if orbit_min is not None:
        return orbit_from_period(orbit_min)
    if altitude_km is not None:
        return orbit_from_altitude(altitude_km)
    return None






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
    for line in getattr(resolved, "conversions", ()) or ():
        click.echo(line, err=True)
