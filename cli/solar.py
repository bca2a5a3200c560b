"""``ggopt solar trim`` and ``ggopt solar ceiling``: solar radiation pressure (docs/solar.md).

A thin layer over :mod:`ggopt.core.environment.solar`: parse the options, run, print or write
atomically. The spacecraft must have a ``[physical]`` table (docs/solar.md section 5);
the default is the shipped ``typical-rod``.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import click
import numpy as np

from ggopt.configs import resolve_design
from ggopt.configs.files import write_json
from ggopt.configs.solar import physical_of
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.units import ALTITUDE_RANGE_TEXT, MAX_ALTITUDE_KM, MIN_ALTITUDE_KM
from ggopt.core.environment.solar import (SolarEquations, ceiling as solar_ceiling, orbit_rate, pointing_error, solar_params,
                              trim as solar_trim, worst_trim)

from .errors import UsageError
from .options import FiniteFloat, Integer, OutputPath, check_number, design_options, out_option, scheduler_option
from .progress import Ticker
from .tasks import check_resume

#: The solar commands need a description with a [physical] table: the paper's presets have none.
_solar_design = design_options(
    preset_help="A spacecraft description with a [physical] table (default: the shipped typical-rod), or a "
    "description FILE.toml (docs/solar.md section 5). The paper's presets have no physical scale.",
    start_help="A TOML file with a [design] table laid over the description's defaults.")
from .output import design_line, dumps_json, fmt_num, format_option, table

DEFAULT_PRESET = "typical-rod"

_ECCENTRICITY_HELP = ("Orbit eccentricity, 0 <= E < 1: its forced pitch E |theta0|/e (linear model) is added to "
                      "the simulated pitch peak (docs/solar.md section 8).")


def _fixed(x, places: int) -> str:
    """A number with ``places`` decimals for the tables (altitudes in km, angles in deg); '-', 'inf', 'nan'."""
    if x is None:
        return "-"
    x = float(x)
    return fmt_num(x) if not math.isfinite(x) else f"{x + 0.0:.{places}f}"


def body_shadow_option(f):
    """``--body-shadow`` of trim, pointing and ceiling (docs/solar.md section 6)."""
    return click.option("--body-shadow", is_flag=True, default=False,
                        help="The body's shadow on the rods: the hub sphere of [physical] hub_radius shades the rod "
                             "parts behind it along the sun line (default off; nothing without a hub sphere).")(f)


def eccentricity_option(f):
    """``--eccentricity E`` of pointing and ceiling (docs/solar.md section 8)."""
    return click.option("--eccentricity", type=FiniteFloat(0.0, 1.0, hi_open=True, metavar="E"), default=0.0,
                        show_default=True, help=_ECCENTRICITY_HELP)(f)


def parse_altitudes(text: str, option: str = "--altitude") -> np.ndarray:
    """``KM``, ``LO:HI:N`` (N altitudes evenly spaced, linearly, from LO to HI) or ``LO:HI:N:log``
    (evenly in log, as the ceiling's scan) -> an (N,) array, each in the one altitude range
    (core/environment/units.py, 100 <= KM < 1e6)."""
    parts = [x.strip() for x in text.split(":")]
    if len(parts) not in (1, 3, 4) or (len(parts) == 4 and parts[3].lower() not in ("lin", "log")):
        raise UsageError(f"{option} '{text}' is not KM, LO:HI:N or LO:HI:N:log; valid: e.g. 6437, 500:36000:8 "
                         "(linear) or 500:36000:8:log")
    label = option if len(parts) == 1 else f"{option} '{text}':"
    nums = [check_number(x, label, MIN_ALTITUDE_KM, MAX_ALTITUDE_KM, hi_open=True, metavar="KM")
            for x in parts[:2]]
    if len(parts) == 1:
        return np.array(nums)
    lo, hi = nums
    n = check_number(parts[2], f"{option} '{text}': N", 2, metavar="N", integer=True)
    if not hi > lo:
        raise UsageError(f"{option} '{text}': LO {lo:g} >= HI {hi:g}; valid: LO < HI")
    if len(parts) == 4 and parts[3].lower() == "log":
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


#: ``--beta DEG``: the sun's elevation above the orbit plane, -90 to 90; ``--spring NM_PER_RAD``: a finite
#: stiffness >= 0; ``--budget DEG``: 0 < DEG < 45 (the search stops a case at twice the budget, under the
#: Euler angles' 90 deg; the same range as ``ceiling_km@BUDGET``).
_ANGLE = FiniteFloat(-90.0, 90.0, metavar="DEG")
_SPRING = FiniteFloat(0.0, metavar="NM_PER_RAD")
_BUDGET = FiniteFloat(0.0, 45.0, lo_open=True, hi_open=True, metavar="DEG")


def _setup(preset, start, sets, spring=None):
    from ggopt.core.environment.solar import SolarError

    r = resolve_design("three-axis", preset or DEFAULT_PRESET, start, sets)
    if not r.spacecraft.physical:
        raise SolarError(f"{r.preset}: no [physical] table (a nondimensional description: no size, so no solar "
                         "pressure); valid: a description with [physical] body_mass, length and rod diameter "
                         "(e.g. the shipped typical-rod)")
    ph = physical_of(r.spacecraft)
    given = {str(item).split("=", 1)[0].strip() for item in sets}
    asked = spring is not None and not (isinstance(spring, (tuple, list)) and len(spring) == 0)
    if asked and ph.spring is not None and ph.spring in given:
        raise UsageError(f"--spring and --set {ph.spring} both set the hinge spring; valid: one of them "
                         f"(--spring in N m/rad, --set {ph.spring} nondimensional)")
    return r, ph, SolarEquations(nonlinear_equations(r.spacecraft), ph)


@click.group(short_help="Solar radiation pressure: rod trim and the altitude ceiling.")
def solar():
    """Solar radiation pressure on the rods (docs/solar.md): the static trim
    of the rods against altitude and the ceiling above which the pointing
    error exceeds a budget. The spacecraft needs a [physical] table (default
    preset: typical-rod)."""


def _altitude_tasks(name: str):
    """``--out DIR`` (DIR/``name``), ``--resume`` and ``--scheduler`` of trim and pointing: one task per altitude."""
    def options(f):
        f = scheduler_option(f)
        f = click.option("--resume", is_flag=True, help="With --out DIR: continue the interrupted run in DIR (its "
                         "finished altitudes are loaded, not recomputed).")(f)
        return out_option(f"Write the result to DIR/{name} after it is printed, and keep each finished altitude "
                          "in DIR/.tasks (for --resume after Ctrl-C).")(f)
    return options


def _per_altitude(command, setup, h, options, task, identity, out, resume, scheduler, workers, text):
    """Each altitude a task (:func:`ggopt.cli.tasks.run_tasks`); the result document's rows, written to
    DIR/NAME.json with --out (the journal cleared after)."""
    from .tasks import run_tasks

    preset, start, sets = setup[3]
    items = [(preset, start, tuple(sets), float(a), options) for a in h]
    identity = {"command": command, **identity, "options": options, "altitudes_km": [float(a) for a in h]}
    return run_tasks(command, "altitude", items, task, identity, out, resume, scheduler, workers, text,
                     local=functools.partial(task, setup=setup[:3]))


def _trim_task(item, setup=None) -> dict:
    """One altitude's trim (a task: the same row in this process or on a Dask worker)."""
    preset, start, sets, h, o = item
    r, ph, eqs = setup if setup is not None else _setup(preset, start, sets, o["spring"])
    p = solar_params(r.design, ph, np.array([h]), beta=math.radians(o["beta"]), shadow=False, spring_si=o["spring"],
                     body_shadow=o["body_shadow"])
    ang = solar_trim(eqs, p).angle if o["sun"] == "across" else worst_trim(eqs, p)[1]
    x = float(ang[0])
    return {"altitude_km": h, "omega0_rad_s": float(orbit_rate(h)[0]),
            "trim_deg": None if not math.isfinite(x) else math.degrees(x), "blown_over": not math.isfinite(x)}


@solar.command(short_help="Static trim of the rods against altitude.")
@_solar_design
@click.option("--altitude", required=True, metavar="KM|LO:HI:N", help="Circular-orbit altitude(s), km: KM, LO:HI:N (N evenly spaced, linear) or LO:HI:N:log "
              f"(evenly in log); {ALTITUDE_RANGE_TEXT}.")
@click.option("--sun", type=click.Choice(["across", "worst"]), default="across", show_default=True,
              help="across: the light across the undeflected rods along the flight direction (the paper's trim); "
                   "worst: the largest trim over 24 in-plane sun directions (blown over if one has none).")
@click.option("--beta", type=_ANGLE, default=0.0, show_default=True,
              help="The sun's elevation above the orbit plane, deg.")
@click.option("--spring", type=_SPRING, default=None, metavar="NM_PER_RAD",
              help="Hinge spring in N m/rad (sets the description's spring key per altitude).")
@body_shadow_option
@_altitude_tasks("trim.json")
@format_option(("table", "json"))
def trim(preset, start, sets, altitude, sun, beta, spring, body_shadow, out, resume, scheduler, workers, fmt):
    """Static equilibrium of the rods under gravity gradient, radiation and
    hinge springs, the hub held in the orbiting frame, large angles
    (docs/solar.md section 7). The trim is each rod's angle from its rest
    direction, deg; "blown over" where no equilibrium exists below 90 deg.

    Each altitude is a task, solved on its own (the same row whatever other
    altitudes are asked): on a terminal the altitudes done and the elapsed
    time are shown on stderr; Ctrl-C prints the altitudes done; with --out
    DIR they are kept in DIR/.tasks for --resume and the result is written
    to DIR/trim.json; --scheduler runs them on Dask (docs/scale.md)."""
    h = parse_altitudes(altitude)
    check_resume(out, resume)
    r, ph, eqs = _setup(preset, start, sets, spring)
    options = {"sun": sun, "beta": beta, "spring": spring, "body_shadow": body_shadow}

    def render(rows, as_json=fmt == "json"):
        if as_json:
            return dumps_json({"preset": r.preset, "design": r.design, "sun": sun, "beta_deg": beta,
                               "spring_N_m_per_rad": spring, "body_shadow": body_shadow, "trim": rows})
        lines = [f"solar trim   preset {r.preset}   sun {sun}   beta {_fixed(beta, 2)} deg"
                 + (f"   spring {spring:g} N m/rad" if spring is not None else ""),
                 "design  " + design_line(r.design), ""]
        lines.append(table(["altitude km", "trim deg"],
                           [[_fixed(x["altitude_km"], 0), "blown over" if x["trim_deg"] is None else _fixed(x["trim_deg"], 2)]
                            for x in rows], right=[True, True]))
        return "\n".join(lines)

    rows, journal = _per_altitude("solar trim", (r, ph, eqs, (preset, start, sets)), h, options, _trim_task,
                                  {"preset": r.preset, "design": r.design}, out, resume, scheduler, workers, render)
    _finish(render(rows), render(rows, True), out, "trim.json", journal)


def _finish(printed: str, doc_json: str, out, name: str, journal) -> None:
    """Print the result, then write DIR/NAME.json (atomically) and clear the journal: a failing write
    cannot lose the printed result."""
    click.echo(printed)
    sys.stdout.flush()
    if out is not None:
        import json

        write_json(Path(out) / name, json.loads(doc_json))
        if journal is not None:
            journal.clear()


def _pointing_task(item, setup=None) -> dict:
    """One altitude's steady pointing error (a task: the same row in this process or on a Dask worker)."""
    preset, start, sets, h, o = item
    r, ph, eqs = setup if setup is not None else _setup(preset, start, sets, o["spring"])
    p = solar_params(r.design, ph, np.array([h]), beta=math.radians(o["beta"]), shadow=o["shadow"],
                     spring_si=o["spring"], body_shadow=o["body_shadow"])
    pe = pointing_error(eqs, p, orbits=float(o["orbits"]), shoot=o["shoot"], eccentricity=o["eccentricity"])
    pk, per, fp = pe.peak[0], float(pe.periodicity[0]), float(pe.forced_pitch[0])
    return {"altitude_km": h, "tumbled": bool(pe.tumbled[0]),
            **{f"peak_{n}_deg": (None if not np.isfinite(v) else math.degrees(float(v)))
               for n, v in zip(("roll", "pitch", "yaw"), pk)},
            "forced_pitch_deg": None if not math.isfinite(fp) else math.degrees(fp),
            "periodicity": None if not math.isfinite(per) else per}


@solar.command(short_help="Peak body roll, pitch, yaw over an orbit under the turning sun.")
@_solar_design
@click.option("--altitude", required=True, metavar="KM|LO:HI:N", help="Circular-orbit altitude(s), km: KM, LO:HI:N (N evenly spaced, linear) or LO:HI:N:log "
              f"(evenly in log); {ALTITUDE_RANGE_TEXT}.")
@click.option("--beta", type=_ANGLE, default=0.0, show_default=True,
              help="The sun's elevation above the orbit plane, deg.")
@click.option("--spring", type=_SPRING, default=None, metavar="NM_PER_RAD",
              help="Hinge spring in N m/rad (sets the description's spring key per altitude).")
@click.option("--shadow/--no-shadow", default=True, show_default=True, help="The Earth's cylindrical shadow.")
@click.option("--orbits", type=Integer(2, 50), default=3, show_default=True,
              help="Orbits simulated before shooting (the last one is measured).")
@click.option("--shoot", type=Integer(0, 10), default=2, show_default=True,
              help="Newton iterations of shooting for the periodic motion after the simulation (0: none).")
@eccentricity_option
@body_shadow_option
@_altitude_tasks("pointing.json")
@format_option(("table", "json"))
def pointing(preset, start, sets, altitude, beta, spring, shadow, orbits, shoot, eccentricity, body_shadow, out,
             resume, scheduler, workers, fmt):
    """The steady motion under the sun turning once per orbit, from the
    nonlinear simulation with radiation (docs/solar.md section 8): the peak
    |roll|, |pitch|, |yaw| of the body over the last of --orbits orbits, deg,
    and how far that orbit is from periodic.

    Each altitude is a task, simulated on its own (the same row whatever
    other altitudes are asked): on a terminal the altitudes done and the
    elapsed time are shown on stderr; Ctrl-C prints the altitudes done; with
    --out DIR they are kept in DIR/.tasks for --resume and the result is
    written to DIR/pointing.json; --scheduler runs them on Dask
    (docs/scale.md). One altitude is one simulation: nothing partial to keep."""
    h = parse_altitudes(altitude)
    check_resume(out, resume)
    r, ph, eqs = _setup(preset, start, sets, spring)
    options = {"beta": beta, "spring": spring, "shadow": shadow, "orbits": orbits, "shoot": shoot,
               "eccentricity": eccentricity, "body_shadow": body_shadow}

    def render(rows, as_json=fmt == "json"):
        if as_json:
            return dumps_json({"preset": r.preset, "design": r.design, "beta_deg": beta, "shadow": shadow,
                               "spring_N_m_per_rad": spring, "orbits": orbits, "eccentricity": eccentricity,
                               "body_shadow": body_shadow, "pointing": rows})
        lines = [f"solar pointing   preset {r.preset}   beta {_fixed(beta, 2)} deg   shadow {'on' if shadow else 'off'}"
                 + (f"   eccentricity {eccentricity:g} (pitch includes its forced pitch)" if eccentricity else ""),
                 "design  " + design_line(r.design), ""]
        lines.append(table(["altitude km", "roll deg", "pitch deg", "yaw deg", "periodicity"],
                           [[_fixed(x["altitude_km"], 0)] + (["tumbled"] * 3 if x["tumbled"] else
                            [fmt_num(x[f"peak_{n}_deg"], 3) for n in ("roll", "pitch", "yaw")])
                            + [fmt_num(x["periodicity"], 6)] for x in rows], right=[True] * 5))
        return "\n".join(lines)

    rows, journal = _per_altitude("solar pointing", (r, ph, eqs, (preset, start, sets)), h, options, _pointing_task,
                                  {"preset": r.preset, "design": r.design}, out, resume, scheduler, workers, render)
    _finish(render(rows), render(rows, True), out, "pointing.json", journal)


@solar.command(short_help="The altitude above which the pointing error exceeds a budget.")
@_solar_design
@click.option("--budget", type=_BUDGET, required=True, metavar="DEG", help="Peak pointing error allowed, deg (0 < DEG < 45).")
@click.option("--spring", "springs", type=_SPRING, multiple=True, metavar="NM_PER_RAD",
              help="Hinge spring in N m/rad; repeat for a table of ceiling against spring (default: the design's own).")
@click.option("--beta", type=_ANGLE, default=0.0, show_default=True,
              help="The sun's elevation above the orbit plane, deg.")
@click.option("--shadow/--no-shadow", default=True, show_default=True, help="The Earth's cylindrical shadow.")
@click.option("--range", "hrange", default="500:40000", show_default=True, metavar="LO:HI",
              help="Altitudes searched, km.")
@click.option("--orbits", type=Integer(2, 50), default=3, show_default=True,
              help="Orbits simulated per altitude before shooting.")
@click.option("--shoot", type=Integer(0, 10), default=2, show_default=True,
              help="Newton iterations of shooting for the periodic motion after the simulation (0: none).")
@click.option("--points", type=Integer(3, 64), default=8, show_default=True,
              help="Altitudes of the first scan, evenly in log over --range (every crossing of the budget is "
                   "detected on it).")
@click.option("--rounds", type=Integer(0, 10), default=2, show_default=True,
              help="Refinement rounds of each crossing (3 altitudes inside each bracket per round).")
@click.option("--figure", type=OutputPath("file", "figure"), default=None, metavar="FILE.png|.svg|.pdf",
              help="Also draw the ceiling figure; its format follows the extension (PNG at 300 dpi, SVG, PDF).")
@eccentricity_option
@body_shadow_option
@out_option("Write DIR/ceiling.json after the result is printed, and keep each finished spring in DIR/.tasks "
            "(for --resume after Ctrl-C).")
@click.option("--resume", is_flag=True, help="With --out DIR: continue the interrupted search in DIR (its finished "
              "springs are loaded, not recomputed).")
@scheduler_option
@format_option(("table", "json"))
def ceiling(preset, start, sets, budget, springs, beta, shadow, hrange, orbits, shoot, points, rounds, figure,
            eccentricity, body_shadow, out, resume, scheduler, workers, fmt):
    """The ceiling: the altitude above which the peak body roll, pitch or yaw
    of the periodic motion under the turning sun (nonlinear simulation, with
    the Earth's shadow) exceeds --budget deg and stays over it up to the
    top of --range (docs/solar.md section 8). Every crossing of the budget
    is reported; windows below the ceiling where the error exceeds the
    budget are listed.
    With --spring, each spring's ceiling beside what it costs: t_half
    (orbits) and the forced pitch per unit eccentricity, at 500 km and at
    the ceiling.

    Each spring is a task: --scheduler runs them on Dask (docs/scale.md); with --out DIR the finished
    ones are kept in DIR/.tasks, so that Ctrl-C prints the springs done and --resume continues; the
    result is also written to DIR/ceiling.json. On a terminal the progress (springs done, altitudes
    simulated, elapsed) is shown on stderr."""
    parts = hrange.split(":")
    if len(parts) != 2:
        raise UsageError(f"--range '{hrange}' is not LO:HI; valid: LO:HI km, {ALTITUDE_RANGE_TEXT}, LO < HI")
    lo, hi = (check_number(x, f"--range '{hrange}':", MIN_ALTITUDE_KM, MAX_ALTITUDE_KM, hi_open=True, metavar="KM")
              for x in parts)
    if not lo < hi:
        raise UsageError(f"--range '{hrange}': LO {lo:g} >= HI {hi:g}; valid: LO < HI")
    r, ph, eqs = _setup(preset, start, sets, springs)
    if springs and ph.spring is None:
        raise UsageError(f"--spring: {r.preset} names no spring key in [physical]; valid: a description with physical.spring")
    check_resume(out, resume)  # before the search
    cases = list(springs) if springs else [None]
    search = {"budget": budget, "lo_km": lo, "hi_km": hi, "beta": beta, "shadow": shadow, "orbits": float(orbits),
              "shoot": shoot, "points": points, "rounds": rounds, "eccentricity": eccentricity,
              "body_shadow": body_shadow}
    items = [(preset, start, tuple(sets), k, search) for k in cases]
    identity = {"command": "solar ceiling", "preset": r.preset, "design": r.design, "search": search,
                "springs": [None if k is None else float(k) for k in cases]}
    head = {"preset": r.preset, "design": r.design, "budget_deg": budget, "beta_deg": beta, "shadow": shadow,
            "eccentricity": eccentricity, "body_shadow": body_shadow, "range_km": [lo, hi], "orbits": orbits,
            "shoot": shoot, "points": points, "rounds": rounds}

    def render(done):  # the result, or on Ctrl-C the springs done, in the format asked
        if fmt == "json":
            return dumps_json({**head, "ceilings": done})
        return _ceiling_text(r, budget, beta, shadow, eccentricity, done)

    rows, journal = _search_springs((r, ph, eqs), items, identity, out, resume, scheduler, workers, render)
    doc = {**head, "ceilings": rows}
    click.echo(render(rows))
    sys.stdout.flush()
    if figure:  # after the result: a failing write (a full disk) cannot lose the table
        _figure(figure, rows, budget)
    if out is not None:
        write_json(Path(out) / "ceiling.json", doc)
        if journal is not None:
            journal.clear()


def _search_springs(setup, items, identity, out, resume, scheduler, workers, text):
    """Every spring's ceiling as a task (:func:`ggopt.cli.tasks.run_tasks`: journaled in ``out``, on Ctrl-C
    ``text(rows done)`` is printed); the progress line also counts the current search's altitudes.
    Returns (rows, journal or None)."""
    from .tasks import run_tasks

    rounds = items[0][4]["rounds"]
    ticker = Ticker("solar ceiling")
    done = [0]

    def status(k, n):
        done[0] = k
        return _ceiling_status({"done": k}, n, 0 if k == 0 else None, 0, rounds)

    def on_altitudes(n, round_):
        ticker.update(_ceiling_status({"done": done[0]}, len(items), n, round_, rounds), force=True)

    local = functools.partial(_ceiling_task, setup=setup, progress=on_altitudes if ticker.active else None)
    return run_tasks("solar ceiling", "spring", items, _ceiling_task, identity, out, resume, scheduler, workers,
                     text, local=local, status=status, ticker=ticker)


def _ceiling_status(state, n_cases, altitudes, round_, rounds) -> str:
    """``spring 1 of 3: 11 altitudes simulated (refinement 1 of 2)`` for the progress line."""
    head = f"{state['done']} of {n_cases} spring{'s' if n_cases > 1 else ''} done"
    if altitudes is None or state["done"] >= n_cases:
        return head
    stage = "scan" if not round_ else f"refinement {round_} of {rounds}"
    return f"{head}; this one: {altitudes} altitudes simulated ({stage})"


def _ceiling_task(item, setup=None, progress=None) -> dict:
    """One spring's ceiling and its t_half and forced pitch at 500 km and at the ceiling (a task: the same
    result in this process or on a Dask worker, where the description is loaded again)."""
    from ggopt.core.analysis.evaluate import evaluate

    preset, start, sets, k, sch = item
    r, ph, eqs = setup if setup is not None else _setup(preset, start, sets)
    c = solar_ceiling(eqs, r.design, ph, math.radians(sch["budget"]), lo_km=sch["lo_km"], hi_km=sch["hi_km"],
                      beta=math.radians(sch["beta"]), shadow=sch["shadow"], spring_si=k, orbits=sch["orbits"],
                      shoot=sch["shoot"], points=sch["points"], rounds=sch["rounds"],
                      eccentricity=sch["eccentricity"], body_shadow=sch["body_shadow"], progress=progress)
    row = _ceiling_row(k, c)
    for label, alt in (("500km", 500.0), ("ceiling", c.ceiling_km)):
        if not (math.isfinite(alt) and MIN_ALTITUDE_KM <= alt < MAX_ALTITUDE_KM):
            row[f"t_half_{label}"] = row[f"forced_pitch_{label}"] = None
            continue
        d = dict(r.design)
        if k is not None:
            d[ph.spring] = float(ph.spring_value(k, orbit_rate(alt))[0])
        ev = evaluate("three-axis", d, spacecraft=r.spacecraft)
        row[f"t_half_{label}"] = float(ev.t_half()[0])
        row[f"forced_pitch_{label}"] = float(ev.forced_pitch()[0])
    return row


def _ceiling_text(r, budget, beta, shadow, eccentricity, rows) -> str:
    """The ceiling table and its windows, as printed."""
    lines = [f"solar ceiling   preset {r.preset}   budget {_fixed(budget, 2)} deg   beta {_fixed(beta, 2)} deg   "
             f"shadow {'on' if shadow else 'off'}" + (f"   eccentricity {eccentricity:g}" if eccentricity else ""),
             "design  " + design_line(r.design), ""]
    lines.append(table(["spring N m/rad", "ceiling km", "bracket km", "t_half 500 km", "t_half ceiling",
                        "forced pitch/e 500 km"],
                       [["design's" if x["spring_N_m_per_rad"] is None else f"{x['spring_N_m_per_rad']:g}",
                         _fixed(x["ceiling_km"], 0),
                         f"{_fixed(x['bracket_km'][0], 0)}-{_fixed(x['bracket_km'][1], 0)}",
                         fmt_num(x["t_half_500km"], 3), fmt_num(x["t_half_ceiling"], 3),
                         fmt_num(x["forced_pitch_500km"], 3)] for x in rows],
                       right=[True] * 6))
    for x in rows:
        if x["windows_km"]:
            lines.append(("design's spring" if x["spring_N_m_per_rad"] is None else f"spring {x['spring_N_m_per_rad']:g}")
                         + ": over budget below the ceiling at "
                         + ", ".join(f"{_fixed(w0, 0)}-{_fixed(w1, 0)} km" for w0, w1 in x["windows_km"]))
    return "\n".join(lines)


def _ceiling_row(spring, c):
    """One spring's ceiling, its crossings and windows, and the grid (:func:`ggopt.reproduce.plots.ceiling_row`)."""
    from ggopt.reproduce.plots import ceiling_row

    return ceiling_row(spring, c)


def _figure(path, rows, budget):
    """The ceiling figure (:func:`ggopt.reproduce.plots.ceiling_figure`) in the extension's format (PNG at 300
    dpi, SVG, PDF), written atomically."""
    from ggopt.reproduce.plots import ceiling_figure
    from ggopt.reproduce.style import save_figure

    return save_figure(ceiling_figure(rows, budget), path, option="--figure")
