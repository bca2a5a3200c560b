"""``ggopt linearize``: the linear equations of a spacecraft description (docs/spacecraft.md)."""

from __future__ import annotations

import click
import numpy as np

from ggopt.configs import resolve_design
from ggopt.core.errors import GroupError
from ggopt.core.spacecraft.linear import GROUP_NAMES, groups, linearize as linearize_design

from .errors import UsageError
from .options import design_options
from .output import design_line, dumps_json, fmt_num, format_option, table
from .units import echo_conversions, orbit_of, si_lines, units_options


@click.command(short_help="M, D, G, K and the eccentricity forcing of a spacecraft, linearized.")
@click.argument("group", required=False, default="three-axis",
                type=click.Choice(GROUP_NAMES, case_sensitive=False), metavar="[" + "|".join(GROUP_NAMES) + "]")
@design_options
@units_options
@format_option(("table", "json"))
def linearize(group, preset, start, sets, orbit_min, altitude_km, fmt):
    """The linear equations about the equilibrium in a circular orbit:

    M q'' + (D + G) q' + K q = e (f_sin sin(gamma) + f_cos cos(gamma)),

    primes d/d(orbit angle); M inertia, D hinge damping, G gyroscopic
    (skew), K stiffness (gravity gradient, centrifugal, springs), in
    m_b a^2 (omega_0 = 1). The trim is the equilibrium (rad) where q = 0 is
    not one. GROUP picks the pitch-plane (longitudinal) or roll-yaw (lateral)
    coordinates where they decouple. Where the description has a [physical]
    scale, the matrices are also printed in SI, with the time of its orbit
    (or of --altitude / --orbit-period).
    """
    r = resolve_design(group, preset, start, sets)
    echo_conversions(r)
    sc = r.spacecraft
    lin = linearize_design(sc, {k: np.array([v]) for k, v in r.design.items()})
    gr = groups(lin)
    found = {k: list(v) for k, v in gr.names(lin.coordinates).items()}
    if group not in found:
        raise GroupError(f"{sc.name}: the {group} group does not exist: {gr.coupling} couples pitch and roll-yaw; "
                         "valid: three-axis")
    idx = [lin.coordinates.index(c) for c in found[group]]
    coords = found[group]

    def mat(X):
        return [[float(X[0, i, j]) for j in idx] for i in idx]

    doc = {
        "preset": r.preset,
        "group": group,
        "design": r.design,
        "coordinates": coords,
        "groups": found,
        "trim": {c: float(lin.trim[0, lin.coordinates.index(c)]) for c in lin.coordinates},
        "M": mat(lin.M), "D": mat(lin.D), "G": mat(lin.G), "K": mat(lin.K),
        "forcing_sin": [float(lin.forcing_sin[0, i]) for i in idx],
        "forcing_cos": [float(lin.forcing_cos[0, i]) for i in idx],
    }
    si = _si_matrices(r, doc, orbit_min, altitude_km)
    if si is not None:
        doc["si"] = si
    if fmt == "json":
        click.echo(dumps_json(doc))
        return
    lines = [f"linearize {group}   preset {r.preset}", "design  " + design_line(r.design),
             *si_lines(r.spacecraft, r.design),
             "groups  " + "   ".join(f"{g}: {', '.join(c)}" for g, c in found.items())]
    if not gr.decoupled:
        lines.append(f"        pitch and roll-yaw are coupled ({gr.coupling})")
    trim = {c: v for c, v in doc["trim"].items() if v != 0.0}
    lines.append("trim    " + ("q = 0 is the equilibrium" if not trim else
                               "  ".join(f"{c}={fmt_num(v, 6)} rad" for c, v in trim.items())))
    for name in ("M", "D", "G", "K"):
        lines += ["", f"{name}:", table([""] + coords, [[c] + [fmt_num(x, 6) for x in row]
                                                     for c, row in zip(coords, doc[name])],
                                         right=[False] + [True] * len(coords))]
    lines += ["", "forcing per unit e:", table(["", "sin(gamma)", "cos(gamma)"],
                                              [[c, fmt_num(a, 6), fmt_num(b, 6)]
                                               for c, a, b in zip(coords, doc["forcing_sin"], doc["forcing_cos"])],
                                              right=[False, True, True])]
    click.echo("\n".join(lines + _si_text(si, coords)))


def _si_text(si: dict | None, coords) -> list[str]:
    """The SI matrices as text lines (none without a [physical] scale)."""
    if si is None:
        return []
    lines = ["", f"in SI (time in s: d/dt = omega_0 d/d(gamma), omega_0 = {si['omega_0_rad_s']:.6g} rad/s):"
             if "omega_0_rad_s" in si else "in SI (no orbit in [physical] or --altitude: M only):"]
    for name, unit in _SI_UNITS.items():
        if name in si:
            lines += ["", f"{name} [{unit}]:", table([""] + coords, [[c] + [fmt_num(x, 6) for x in row]
                                                                  for c, row in zip(coords, si[name])],
                                                      right=[False] + [True] * len(coords))]
    return lines


#: The SI unit of each matrix: coordinates are angles (rad), so M is an inertia, D and G a torque per
#: unit rate, K a torque per angle and the forcing a torque per unit e (docs/model.md section 1).
_SI_UNITS = {"M": "kg m^2", "D": "N m s/rad", "G": "N m s/rad", "K": "N m/rad"}


def _si_matrices(r, doc: dict, orbit_min, altitude_km) -> dict | None:
    """M, D, G, K and the forcing in SI from the description's [physical] scale (None without one).

    M is in m_b a^2, D and G in m_b a^2 omega_0, K and the forcing in m_b a^2 omega_0^2
    (the equation M q'' + (D + G) q' + K q = e f in the orbit angle, times omega_0^2, is the
    one in time, docs/model.md section 1).
    """
    scale = r.spacecraft.scale
    if scale is None:
        if orbit_min is not None or altitude_km is not None:
            raise UsageError(f"--{'altitude' if altitude_km is not None else 'orbit-period'}: {r.preset} has no "
                             "[physical] scale (m_b, a) to put its matrices in SI; valid: a description with "
                             "[physical] body_mass and length (docs/spacecraft.md, \"Units\")")
        return None
    orbit = orbit_of(orbit_min, altitude_km, r.spacecraft)
    inertia = scale.body_mass * scale.length ** 2
    out = {"body_mass_kg": scale.body_mass, "length_m": scale.length, "units": dict(_SI_UNITS),
           "M": [[x * inertia for x in row] for row in doc["M"]]}
    if orbit is not None:
        w = orbit.rate
        out["omega_0_rad_s"] = w
        for name, f in (("D", w), ("G", w), ("K", w * w)):
            out[name] = [[x * inertia * f for x in row] for row in doc[name]]
        out["forcing_sin_N_m"] = [x * inertia * w * w for x in doc["forcing_sin"]]
        out["forcing_cos_N_m"] = [x * inertia * w * w for x in doc["forcing_cos"]]
    return out
