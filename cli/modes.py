"""``ggopt modes``, ``ggopt forced``, ``ggopt objectives`` and ``ggopt presets``."""

from __future__ import annotations


import math

import click

from ggopt.configs import DEFAULT_PRESETS, load_preset, load_start, preset_names, resolve_design, start_names
from ggopt.core import GROUPS, OBJECTIVES, evaluate
from ggopt.configs.documents import forced_document, modes_document, objectives_document, parameter_text
from ggopt.core.analysis.evaluate import Evaluation

__all__ = ["modes", "forced", "objectives", "presets", "modes_document"]

from .errors import UsageError
from .options import FiniteFloat, design_options
from .units import echo_conversions, orbit_line, orbit_of, si_document, si_lines, units_options
from .output import csv_text, design_line, dumps_json, fmt_num, format_option, table

group_argument = click.argument("group", type=click.Choice(GROUPS, case_sensitive=False),
                                metavar="{" + "|".join(GROUPS) + "}")


def _header(command: str, r, ev: Evaluation) -> list[str]:
    lines = [f"{command} {r.group}   preset {r.preset}" + (f"   start {r.start_label}" if r.start else "")]
    lines.append("design  " + design_line(r.design))
    return lines + si_lines(r.spacecraft, r.design)


def mode_rows(modes, coords=(), orbit=None, label=None):
    """Table cells of modes: Re s, Im s, zeta, omega_n, t_half, period (and SI with an orbit).

    Returns (headers, rows, notes). A growing mode shows its time to double;
    a near-real pair (amplitude changes > 1000x in one period) shows its
    period as ``~P`` with a note (docs/conventions.md, "Numbers").
    """
    from .units import NEAR_REAL_FACTOR, mode_figures, time_unit

    figs = [mode_figures(m.eigenvalue, orbit) for m in modes]
    growing = any(f["t_double_orbits"] is not None for f in figs)
    headers = ([] if label is None else ["design"]) + ["group", "symmetry", "Re s [1/rad]", "Im s [1/rad]", "zeta",
                                                       "omega_n [omega_0]", "t_half [orbits]", "period [orbits]"]
    if growing:
        headers.append("t_double [orbits]")
    if orbit is not None:
        unit, per = time_unit(orbit)
        headers += [f"t_half [{unit}]", f"period [{unit}]"] + ([f"t_double [{unit}]"] if growing else [])
        headers += ["omega_n [rad/s]"]
    headers += [f"|{c}|" for c in coords]
    rows, notes = [], []
    for m, f in zip(modes, figs):
        period = fmt_num(m.period_orbits)
        if f["near_real"]:
            period = "~" + period
            if not notes:
                notes.append(f"~ near-real pair: its amplitude changes more than {NEAR_REAL_FACTOR:g}x within "
                             "one period, so the period is not observable")
        row = ([] if label is None else [label]) + [m.group, m.symmetry, fmt_num(m.eigenvalue.real, 5),
                                                    fmt_num(m.eigenvalue.imag, 5), fmt_num(f["damping_ratio"], 3),
                                                    fmt_num(f["natural_frequency"]), fmt_num(m.t_half_orbits), period]
        if growing:
            row.append(fmt_num(f["t_double_orbits"]))
        if orbit is not None:
            row += [fmt_num(None if not math.isfinite(m.t_half_orbits) else m.t_half_orbits * orbit.period_s / per),
                    ("~" if f["near_real"] else "") + fmt_num(None if m.period_orbits is None
                                                              else m.period_orbits * orbit.period_s / per)]
            if growing:
                row.append(fmt_num(None if f["t_double_orbits"] is None else f["t_double_orbits"] * orbit.period_s / per))
            row.append(fmt_num(f["si"]["natural_frequency_rad_s"]))
        row += [fmt_num(abs(m.shape[c]), 3) if m.shape and c in m.shape else "" for c in coords]
        rows.append(row)
    return headers, rows, notes




@click.command(short_help="Eigenvalues, t_half, period and shapes of one design's modes.")
@group_argument
@design_options
@units_options
@click.option("--sensitivity", is_flag=True,
              help="Also print d t_half / d key and d (max Re s) / d key for each design key of the group.")
@click.option("--eccentricity", "-e", "ecc", type=FiniteFloat(0, 1, hi_open=True, metavar="E"), metavar="E",
              help="Floquet analysis of the periodic motion in an exact orbit of eccentricity E (docs/simulate.md).")
@format_option()
def modes(group, preset, start, sets, orbit_min, altitude_km, sensitivity, fmt, ecc=None):
    """Characteristic modes of one design: eigenvalues, t_half, period and shapes.

    Eigenvalues s are per radian of orbit angle; t_half = ln2/(2 pi sigma)
    orbits to half amplitude; period = 1/Im s orbits; zeta = -Re s/|s|;
    omega_n = |s| in units of the orbit rate. A growing mode shows its time
    to double, ln2/(2 pi Re s). The least-damped mode comes first. A design
    with a growing mode is reported as unstable (t_half inf), not as an
    error. With --orbit-period or --altitude (or a description's [physical]
    orbit), times are also in min or h and rates in rad/s; a description
    with a [physical] scale also shows its keys in the SI units it gives.

    With -e (Floquet, seconds) a terminal shows the orbits integrated and the
    elapsed time on stderr; one design's shooting is one calculation, so
    Ctrl-C leaves nothing partial to print or resume. Many designs or
    eccentricities: ggopt sweep --objective t_half_elliptic@E (chunked,
    resumable, --scheduler).
    """
    r = resolve_design(group, preset, start, sets)
    orbit = orbit_of(orbit_min, altitude_km, r.spacecraft)  # else the description's [physical] orbit
    echo_conversions(r)
    if ecc is not None:  # Floquet (ggopt.cli.simulate)
        from .simulate import floquet_document, floquet_text

        from .progress import Ticker

        from ggopt.core.errors import Interrupted

        with Ticker("modes").heartbeat() as tick:  # seconds per design: show that it runs (a TTY only)
            stage = f"Floquet at e = {ecc:g}: the periodic motion by Newton shooting, then its monodromy"
            tick.update(stage, force=True)
            try:
                fdoc = floquet_document(group, r, ecc, progress=(lambda k: tick.update(
                    f"{stage}: {k} orbits integrated")) if tick.active else None)
            except KeyboardInterrupt as exc:
                raise Interrupted(getattr(exc, "signum", 2), "one design's Floquet analysis is one calculation: "
                                  "nothing partial to print or resume") from None
        click.echo(dumps_json(fdoc) if fmt == "json" else floquet_text(fdoc))
        return
    ev = evaluate(group, r.design, vectors=True, spacecraft=r.spacecraft)
    doc = modes_document(ev, r.preset, r.start_label, orbit=orbit)
    if si_document(r.spacecraft, r.design) is not None:
        doc["si"] = si_document(r.spacecraft, r.design)
    if sensitivity:
        from ggopt.optimizers.sensitivity import design_sensitivity

        doc["sensitivity"] = design_sensitivity(group, r.design, spacecraft=r.spacecraft)
    if fmt == "json":
        click.echo(dumps_json(doc))
        return
    coords = [c for g in ev.groups for c in g.coords]
    if fmt == "csv":
        click.echo(_modes_csv(ev, doc, orbit, coords), nl=False)
        return
    click.echo(_modes_table(r, ev, doc, orbit, coords, sensitivity))


def _modes_csv(ev, doc: dict, orbit, coords) -> str:
    """The modes as CSV: one row per mode, SI columns with an orbit, the shape as re/im pairs."""
    headers = ["group", "symmetry", "re", "im", "t_half_orbits", "period_orbits", "damping_ratio",
               "natural_frequency", "t_double_orbits", "near_real"]
    if orbit is not None:
        headers += ["re_per_s", "im_rad_s", "natural_frequency_rad_s", "t_half_s", "period_s", "t_double_s"]
    headers += [f"shape_{c}_{part}" for c in coords for part in ("re", "im")]
    rows = []
    for m, dm in zip(ev.modes(0), doc["modes"]):
        row = [m.group, m.symmetry, m.eigenvalue.real, m.eigenvalue.imag, m.t_half_orbits, m.period_orbits,
               dm["damping_ratio"], dm["natural_frequency"], dm["t_double_orbits"], str(dm["near_real"]).lower()]
        if orbit is not None:
            row += [dm["si"][k] for k in ("re_per_s", "im_rad_s", "natural_frequency_rad_s", "t_half_s",
                                          "period_s", "t_double_s")]
        for c in coords:
            z = m.shape.get(c) if m.shape else None
            row += [None, None] if z is None else [z.real, z.imag]
        rows.append(row)
    return csv_text(headers, rows)


def _modes_table(r, ev, doc: dict, orbit, coords, sensitivity: bool) -> str:
    """The modes as text: the header, the verdict per group, the mode table and the sensitivities."""
    lines = _header("modes", r, ev)
    if orbit is not None:
        lines.append(orbit_line(orbit))
    verdict = doc["stability"]
    lines.append(f"stable  {'yes' if doc['stable'] else 'no (' + verdict + ')'}   "
                 f"t_half {fmt_num(doc['t_half_orbits'])} orbits (least-damped mode)")
    if len(ev.groups) > 1:
        for g, s in doc["groups"].items():
            lines.append(f"        {g}: {s['stability']}, t_half {fmt_num(s['t_half_orbits'])} orbits")
    lines.append("")
    headers, rows, notes = mode_rows(ev.modes(0), coords, orbit)
    lines.append(table(headers, rows, right=[False, False] + [True] * (len(headers) - 2)))
    lines += notes
    if sensitivity:
        sens = doc["sensitivity"]
        lines.append("")
        lines.append("sensitivity (central differences, step 1e-6 x max(|value|, 1))")
        lines.append(table(["key", "value", "d t_half / d key [orbits/unit]", "d max Re s / d key [1/rad/unit]"],
                           [[k, fmt_num(r.design[k]), fmt_num(sens["t_half_orbits"][k]), fmt_num(sens["max_real"][k])]
                            for k in sens["max_real"]], right=[False, True, True, True]))
    return "\n".join(lines)


@click.command(short_help="Steady pitch forced by orbit eccentricity, per unit e.")
@click.argument("group", type=click.Choice(["longitudinal", "three-axis"], case_sensitive=False),
                default="longitudinal", metavar="[longitudinal|three-axis]")
@design_options
@click.option("--eccentricity", "-e", "ecc", type=FiniteFloat(0, 1, hi_open=True, metavar="E"), metavar="E",
              help="Also give the amplitudes in degrees for this orbit eccentricity (first order in e, "
              "so for e << 1; e.g. 0.012 for 100 miles between apogee and perigee of a low orbit).")
@format_option()
def forced(group, preset, start, sets, ecc, fmt):
    """Steady pitch oscillation forced by orbit eccentricity, per unit e.

    theta = (amplitude) e sin(gamma + phase), gamma the orbit angle, with the
    rods' relative pitch alpha, beta likewise. Amplitudes are rad per unit
    eccentricity; the paper's best is about 2. No steady state exists when
    pitch is not asymptotically stable: the amplitudes are then null.
    """
    r = resolve_design(group, preset, start, sets)
    echo_conversions(r)
    ev = evaluate(group, r.design, spacecraft=r.spacecraft)
    resp = ev.forced
    doc = forced_document(ev, r.preset, r.start_label, eccentricity=ecc)
    stable, amp, ph, deg = doc["stable"], doc["amplitude_over_e"], doc["phase_deg"], doc.get("amplitude_deg")
    if fmt == "json":
        click.echo(dumps_json(doc))
        return
    rows = [[c, amp[c], ph[c]] + ([deg[c]] if deg else []) for c in resp.coords]
    if fmt == "csv":
        click.echo(csv_text(["coordinate", "amplitude_over_e", "phase_deg"] + (["amplitude_deg"] if deg else []),
                            rows), nl=False)
        return
    lines = _header("forced", r, ev)
    if stable:
        lines.append(f"forced pitch |theta0|/e = {fmt_num(amp['theta'], 5)} rad per unit eccentricity")
        if deg:
            lines.append(f"at e = {ecc:g}: theta0 = {fmt_num(amp['theta'] * ecc, 3)} rad = {fmt_num(deg['theta'], 4)} deg")
    else:
        lines.append("pitch is not asymptotically stable: no steady forced oscillation")
    lines.append("")
    headers = ["coordinate", "amplitude/e [rad]", "phase [deg]"] + ([f"amplitude at e={ecc:g} [deg]"] if deg else [])
    lines.append(table(headers, [[r_[0], fmt_num(r_[1]), fmt_num(r_[2], 2)] + [fmt_num(x, 3) for x in r_[3:]]
                                 for r_ in rows], right=[False] + [True] * (len(headers) - 1)))
    click.echo("\n".join(lines))


@click.command()
@format_option()
def objectives(fmt):
    """List the objectives, with their units, groups, parameter and meaning.

    An objective with a parameter takes it as NAME@VALUE (e.g. t_half_elliptic@0.1);
    the plain NAME is at the default shown.
    """
    rows = [[o.name, o.unit, o.sense, ",".join(o.groups), parameter_text(o.parameter), o.description]
            for o in OBJECTIVES.values()]
    headers = ["name", "unit", "sense", "groups", "parameter", "description"]
    if fmt == "csv":
        click.echo(csv_text(headers, rows), nl=False)
        return
    if fmt == "json":
        click.echo(dumps_json(objectives_document()))
        return
    # the same field names in the table, the CSV and the JSON (docs/conventions.md, "Commands")
    click.echo(table(headers, [r[:4] + [r[4] or "-"] + r[5:] for r in rows]))
    click.echo("\nNAME@VALUE sets the parameter, e.g. t_half_elliptic@0.1 (docs/guide/objectives.md).")


def _value(v) -> str:
    """A design value as typed in a file: shortest round-trip (0.0025, 3.0); '-' when not set."""
    return "-" if v is None else repr(float(v) + 0.0)


@click.command(short_help="List the shipped presets and start points.")
@format_option()
def presets(fmt):
    """List the shipped presets and start points (design keys in the units of --set)."""
    ps = [load_preset(n) for n in preset_names()]
    ss = [load_start(n) for n in start_names()]
    paper_keys = list(ps[0].design)  # the paper's design keys (configs/presets: every preset has them)
    if fmt == "csv":  # one row each; a start point leaves the keys it does not set empty
        rows = [["preset", p.name, p.group, "", p.description] + [p.design.get(k) for k in paper_keys] for p in ps]
        rows += [["start", s.name, "", str(s.reconstructed).lower(), s.description]
                 + [s.design.get(k) for k in paper_keys] for s in ss]
        click.echo(csv_text(["type", "name", "group", "reconstructed", "description", *paper_keys], rows), nl=False)
        return
    if fmt == "json":
        click.echo(dumps_json({
            "presets": [{"name": p.name, "group": p.group, "description": p.description,
                         "default_for": [g for g, d in DEFAULT_PRESETS.items() if d == p.name],
                         "design": p.design} for p in ps],
            "starts": [{"name": s.name, "reconstructed": s.reconstructed, "description": s.description,
                        "design": s.design} for s in ss],
            "descriptions": [{"name": d.name, "description": d.description, "design": d.defaults}
                             for d in _descriptions()],
        }))
        return
    # one row each, every design key in its column (as the CSV); a start point's keys it does not set: "-"
    keys = paper_keys
    click.echo(table(["preset", "group"] + keys,
                     [[p.name, p.group] + [_value(p.design[k]) for k in keys] for p in ps],
                     right=[False, False] + [True] * len(keys)))
    click.echo("")
    click.echo(table(["start"] + keys + ["reconstructed"],
                     [[s.name] + [_value(s.design.get(k)) for k in keys] + [str(s.reconstructed).lower()]
                      for s in ss], right=[False] + [True] * len(keys) + [False]))
    click.echo("")
    for p in ps:
        click.echo(f"{p.name}: {p.description}")
    for s in ss:
        click.echo(f"{s.name}: {s.description}")
    click.echo("")  # spacecraft descriptions with keys of their own (docs/spacecraft.md): --preset NAME
    click.echo(table(["description", "design keys", "what"],
                     [[d.name, " ".join(d.keys), d.description] for d in _descriptions()]))


def _descriptions():
    from ggopt.configs.spacecraft import description_names, load_spacecraft

    return [load_spacecraft(n) for n in description_names()]
