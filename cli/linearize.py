"""``ggopt linearize``: the linear equations of a spacecraft description (docs/spacecraft.md)."""

from __future__ import annotations

import click
import numpy as np

from ggopt.configs import resolve_design
from ggopt.core.errors import GroupError
from ggopt.core.linear import GROUP_NAMES, groups, linearize as linearize_design

from .options import design_options
from .output import design_line, dumps_json, fmt_num, format_option, table


@click.command(short_help="M, D, G, K and the eccentricity forcing of a spacecraft, linearized.")
@click.argument("group", required=False, default="three-axis",
                type=click.Choice(GROUP_NAMES, case_sensitive=False), metavar="[" + "|".join(GROUP_NAMES) + "]")
@design_options
@format_option(("table", "json"))
def linearize(group, preset, start, sets, fmt):
    """The linear equations about the equilibrium in a circular orbit:

    M q'' + (D + G) q' + K q = e (f_sin sin(gamma) + f_cos cos(gamma)),

    primes d/d(orbit angle); M inertia, D hinge damping, G gyroscopic
    (skew), K stiffness (gravity gradient, centrifugal, springs), in
    m_b a^2 (omega_0 = 1). The trim is the equilibrium (rad) where q = 0 is
    not one. GROUP picks the pitch-plane (longitudinal) or roll-yaw (lateral)
    coordinates where they decouple.
    """
    r = resolve_design(group, preset, start, sets)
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
    if fmt == "json":
        click.echo(dumps_json(doc))
        return
    lines = [f"linearize {group}   preset {r.preset}", "design  " + design_line(r.design),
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
    click.echo("\n".join(lines))
