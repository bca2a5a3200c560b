"""``ggopt report``: one design on one page, HTML (self-contained) and its Markdown twin.

A thin layer over the library: :func:`ggopt.core.evaluate` (modes, forced
pitch, margins), :func:`ggopt.optimizers.sensitivity.design_sensitivity`,
:func:`ggopt.core.analysis.simulate.run` (a short free decay beside the linear
prediction), :func:`ggopt.core.analysis.floquet.floquet` (t_half in an elliptic
orbit) and :mod:`ggopt.core.environment.solar` (trim and ceiling, for a description with
a ``[physical]`` table). Every section names the ``ggopt`` command that
reproduces its numbers. Nothing here computes physics of its own.

Library use::

    from ggopt.reproduce.design_report import build_report, write_report
    rep = build_report("three-axis", preset="typical-rod", sections=("design", "modes"))
    write_report(rep, "out/")        # out/report.html, out/report.md, out/figures/*.svg
"""

from __future__ import annotations

import base64
import html
import math
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ggopt.core.errors import GGoptError

#: Every section, in page order. ``ceiling`` is off by default (a search of nonlinear periodic motions).
SECTIONS = ("drawing", "design", "modes", "forced", "margins", "sensitivity", "simulation", "floquet", "solar",
            "ceiling")
DEFAULT_SECTIONS = tuple(s for s in SECTIONS if s != "ceiling")

#: Altitudes of the solar trim table, km (as ``ggopt solar trim --altitude LO:HI:N``).
TRIM_ALTITUDES = (500.0, 40000.0, 12)


class ReportError(GGoptError, ValueError):
    """A report that cannot be made as asked (an unknown section)."""


@dataclass
class Section:
    """One section of one design: a table and/or a figure, and the command that reproduces it."""

    key: str
    title: str
    command: str = ""
    headers: list = field(default_factory=list)
    rows: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    figure: bytes | None = None  # SVG
    caption: str = ""
    rows2: tuple | None = None  # a second table (headers, rows) after the notes
    seconds: float = 0.0


@dataclass
class DesignPage:
    """The sections of one design, and what it is."""

    label: str
    group: str
    preset: str
    args: list
    sections: dict
    summary: dict
    seconds: float


@dataclass
class Report:
    """A report of one design or two side by side (``compare``)."""

    pages: list
    sections: tuple
    options: dict
    seconds: float

    @property
    def figures(self) -> list[tuple[str, bytes]]:
        """(file name, SVG bytes) of every figure, in page order."""
        out = []
        for key in self.sections:
            for k, page in enumerate(self.pages):
                s = page.sections.get(key)
                if s is not None and s.figure is not None:
                    out.append((f"{key}{'' if len(self.pages) == 1 else '-' + str(k + 1)}.svg", s.figure))
        return out


def parse_sections(text: str | None) -> tuple[str, ...]:
    """``"modes,simulation"`` or ``"all"`` -> section keys in page order (None: the default)."""
    if text is None:
        return DEFAULT_SECTIONS
    if text.strip() == "all":
        return SECTIONS
    asked = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in asked if s not in SECTIONS]
    if bad or not asked:
        raise ReportError(f"--sections '{text}': unknown section {', '.join(bad) or '(none)'}; valid: all or a "
                          f"comma-separated list of {', '.join(SECTIONS)}")
    return tuple(s for s in SECTIONS if s in asked)


def _num(x, digits: int = 4) -> str:
    """A number as the commands print it (:func:`ggopt.configs.files.fmt_num`, docs/conventions.md "Numbers")."""
    from ggopt.configs.files import fmt_num

    return fmt_num(x, digits)


def _cmd(command: str, args: list, *extra: str) -> str:
    return " ".join(["ggopt", command] + [shlex.quote(a) for a in args] + list(extra))


def _design_args(group: str, preset: str | None, start: str | None, sets) -> list:
    args = [group]
    if preset:
        args += ["--preset", preset]
    if start:
        args += ["--start", start]
    for s in sets:
        args += ["--set", s]
    return args


def build_report(group: str, preset: str | None = None, start: str | None = None, sets=(), *,
                 sections=DEFAULT_SECTIONS, eccentricity: float = 0.01, orbits: float = 2.0,
                 budget: float = 5.0, compare: dict | None = None, progress=None) -> Report:
    """Compute every section of the report of one design (and of ``compare``, side by side).

    Parameters
    ----------
    group : str
    preset, start, sets
        As :func:`ggopt.configs.resolve_design` (descriptions accepted).
    sections : sequence of str
        Of :data:`SECTIONS`.
    eccentricity : float
        Of the Floquet section, 0 < e < 1.
    orbits : float
        Length of the free decay of the simulation section.
    budget : float
        Pointing budget of the ceiling section, deg.
    compare : dict, optional
        ``preset``, ``start``, ``sets`` of a second design, drawn beside the first.
    progress : callable, optional
        ``progress(text)`` before each section.
    """
    sections = tuple(s for s in SECTIONS if s in sections)
    t0 = time.perf_counter()
    opts = {"eccentricity": eccentricity, "orbits": orbits, "budget": budget}
    pages = [_page(group, preset, start, tuple(sets), sections, opts, progress)]
    if compare is not None:
        pages.append(_page(group, compare.get("preset"), compare.get("start"), tuple(compare.get("sets", ())),
                           sections, opts, progress))
    return Report(pages, sections, opts, time.perf_counter() - t0)


def _page(group, preset, start, sets, sections, opts, progress) -> DesignPage:
    from ggopt.configs import resolve_design
    from ggopt.core import evaluate

    t0 = time.perf_counter()
    r = resolve_design(group, preset, start, sets)
    sc = r.spacecraft
    ev = evaluate(group, r.design, spacecraft=r.spacecraft)
    args = _design_args(group, preset, start, sets)
    label = (preset or r.preset) + (f" + {start}" if start else "") + "".join(f", {s}" for s in sets)
    ctx = {"group": group, "r": r, "sc": sc, "ev": ev, "args": args, "opts": opts, "label": label}
    out = {}
    for key in sections:
        if progress:
            progress(f"{label}: {key}")
        t1 = time.perf_counter()
        try:
            sec = _BUILDERS[key](ctx)
        except GGoptError as exc:  # a section the library refuses for this design says so, the rest stands
            sec = Section(key, _TITLES[key], notes=[f"not computed: {' '.join(str(exc).split())}"])
        if sec is not None:
            sec.seconds = time.perf_counter() - t1
            out[key] = sec
    summary = {"stability": str(ev.stability()[0]), "t_half": float(ev.t_half()[0])}
    if ev.pitch_group is not None and bool(ev.stable("longitudinal")[0]):
        summary["forced_pitch"] = float(ev.forced_pitch()[0])
    return DesignPage(label, group, r.preset, args, out, summary, time.perf_counter() - t0)


_TITLES = {"drawing": "The spacecraft, to scale", "design": "Design", "modes": "Modes",
           "forced": "Forced pitch (orbit eccentricity)", "margins": "Stability margins",
           "sensitivity": "Sensitivity of t_half", "simulation": "Free decay: simulation against the linear theory",
           "floquet": "Elliptic orbit (Floquet)", "solar": "Solar radiation: rod trim",
           "ceiling": "Solar radiation: altitude ceiling"}


def _drawing(ctx) -> Section:
    from .plots import spacecraft_figure
    from .style import figure_bytes

    sc, r = ctx["sc"], ctx["r"]
    fig = spacecraft_figure(sc, r.design)
    return Section("drawing", _TITLES["drawing"], "",
                   figure=figure_bytes(fig, "svg"),
                   caption=f"{sc.description or r.preset}. Drawn at rest from the description's bodies and parts, "
                   "lengths in a (the hinge radius); the description: " + (sc.source or r.preset) + ".")


def _design(ctx) -> Section:
    sc, r = ctx["sc"], ctx["r"]
    rows = []
    for k, v in r.design.items():
        p = sc.parameters.get(k)
        desc = p.description if p is not None else ""
        rows.append([k, repr(float(v)), desc, "" if p is None else p.range_text])  # as the design line prints it
    notes = []
    ph = sc.physical  # the [physical] table, parsed at load (docs/solar.md section 5), or None
    if ph is not None:
        notes.append(f"physical scale ([physical]): body mass m_b = {ph.body_mass:g} kg, a = {ph.length:g} m"
                     + (f", hinge spring key {ph.spring}" if ph.spring else "")
                     + (f", {len(ph.rods)} rods with their diameters" if ph.rods else ""))
    if r.overrides:
        notes.append("overridden: " + ", ".join(f"{k} = {v:g}" for k, v in r.overrides.items()))
    return Section("design", _TITLES["design"], _cmd("modes", ctx["args"], "--format", "json"),
                   ["key", "value", "meaning, unit", "valid"], rows, notes)


def _modes(ctx) -> Section:
    from ggopt.configs.documents import modes_document

    ev = ctx["ev"]
    doc = modes_document(ev)
    rows = [[m["group"], m["symmetry"], _num(m["eigenvalue"].real, 5), _num(m["eigenvalue"].imag, 5),
             _num(m["damping_ratio"], 3), _num(m["t_half_orbits"]), _num(m["period_orbits"])] for m in doc["modes"]]
    notes = [f"{g}: {d['stability']}, t_half {_num(d['t_half_orbits'])} orbits" for g, d in doc["groups"].items()]
    return Section("modes", _TITLES["modes"], _cmd("modes", ctx["args"]),
                   ["group", "symmetry", "Re s [1/rad]", "Im s [1/rad]", "damping ratio", "t_half [orbits]",
                    "period [orbits]"], rows,
                   [f"least-damped mode first; {doc['stability']}, t_half {_num(doc['t_half_orbits'])} orbits"]
                   + (notes if len(notes) > 1 else []))


def _forced(ctx) -> Section | None:
    from ggopt.configs.documents import forced_document

    ev = ctx["ev"]
    if ev.pitch_group is None:
        return None
    doc = forced_document(ev)
    if not doc["stable"]:
        return Section("forced", _TITLES["forced"], _cmd("forced", ctx["args"]),
                       notes=["pitch is not asymptotically stable: no steady state"])
    rows = [[c, _num(a), _num(doc["phase_deg"][c], 3)] for c, a in doc["amplitude_over_e"].items()]
    return Section("forced", _TITLES["forced"], _cmd("forced", ctx["args"]),
                   ["coordinate", "amplitude / e [rad]", "phase [deg]"], rows,
                   [f"forced pitch |theta0|/e = {_num(float(ev.forced_pitch()[0]), 5)} rad per unit eccentricity "
                    "(first order in e; q = amplitude e sin(orbit angle + phase))"])


def _sensitivity_of(ctx) -> dict:
    if "sens" not in ctx:
        from ggopt.optimizers.sensitivity import design_sensitivity

        r = ctx["r"]
        ctx["sens"] = design_sensitivity(ctx["group"], r.design, spacecraft=r.spacecraft)
    return ctx["sens"]


#: The stability-limit search: each key scaled by factors 1e-3 .. 1e3 (a key at 0: 0 .. 1e2), then refined.
_SCAN = np.geomspace(1e-3, 1e3, 61)
_REFINE = (16, 3)  # points per bracket, rounds


def _stable_batch(ctx, rows: list[dict]) -> np.ndarray:
    """Stable per row; a row beyond the physical limits (a body's moment above the sum of the other two)
    takes the design's own verdict, so no limit is bracketed there."""
    from ggopt.core import evaluate
    from ggopt.core.spacecraft.linear import physical_rows

    sc = ctx["r"].spacecraft
    batch = {k: np.array([r[k] for r in rows], float) for k in ctx["r"].design}
    ok = physical_rows(sc, batch)
    out = np.full(len(rows), bool(ctx["ev"].stable()[0]))
    if ok.any():
        out[ok] = np.asarray(evaluate(ctx["group"], {k: v[ok] for k, v in batch.items()}, spacecraft=sc).stable(), bool)
    return out


def _physical(ctx, row: dict) -> bool:
    """The row's bodies are physical: each principal moment at most the sum of the other two."""
    from ggopt.core.spacecraft.linear import physical_rows

    return bool(physical_rows(ctx["r"].spacecraft, {k: np.array([v], float) for k, v in row.items()})[0])


def stability_limits(ctx) -> dict:
    """Per key: the nearest values below and above the design where it stops being asymptotically stable.

    Each key alone is moved (the others held): scaled by the factors
    :data:`_SCAN` within its valid range, every key in one batch of
    :func:`ggopt.core.evaluate`; each first change of stability is then
    bracketed by :data:`_REFINE` rounds of a uniform grid. None where the
    design stays stable over the whole scan (or the key is outside the
    valid range there). For an unstable design, where it becomes stable.
    """
    r, sc = ctx["r"], ctx["sc"]
    base = {k: float(v) for k, v in r.design.items()}
    keys = [k for k in base if sc.parameters.get(k) is not None]
    here = bool(ctx["ev"].stable()[0])
    cand = {}
    for k in keys:
        x, p = base[k], sc.parameters[k]
        vals = (x * _SCAN) if x != 0 else np.concatenate([-_SCAN[::-1] * 0.1, _SCAN * 0.1])
        vals = vals[np.asarray(p.ok(vals), bool) & (vals != x)]
        cand[k] = (np.sort(vals[vals < x])[::-1], np.sort(vals[vals > x]))
    for k in keys:  # only physical bodies (the scan stops at the triangle inequality)
        cand[k] = tuple(np.array([v for v in seq if _physical(ctx, {**base, k: float(v)})]) for seq in cand[k])
    rows, where = [], []
    for k in keys:
        for side in (0, 1):
            for v in cand[k][side]:
                rows.append({**base, k: float(v)})
                where.append((k, side, float(v)))
    st = _stable_batch(ctx, rows) if rows else np.zeros(0, object)
    brackets, stopped = {}, set()
    for (k, side, v), ok in zip(where, st):
        if (k, side) in brackets or (k, side) in stopped:
            continue
        if ok is None:  # the model refuses this value: the scan on this side ends here
            stopped.add((k, side))
        elif ok != here:
            brackets[(k, side)] = v
    # the bracket of each change: from the last value still like the design to the first that differs
    out = {k: [None, None] for k in keys}
    todo = {}
    for (k, side), v in brackets.items():
        seq = cand[k][side]
        i = int(np.flatnonzero(seq == v)[0])
        todo[(k, side)] = (base[k] if i == 0 else float(seq[i - 1]), v)
    n, rounds = _REFINE
    for _ in range(rounds):
        rows, where = [], []
        for (k, side), (a, b) in todo.items():
            for v in np.linspace(a, b, n + 2)[1:-1]:
                rows.append({**base, k: float(v)})
                where.append((k, side, float(v)))
        if not rows:
            break
        st = _stable_batch(ctx, rows)
        new = {}
        for (k, side), (a, b) in todo.items():
            grid = [(v, ok) for (kk, ss, v), ok in zip(where, st) if (kk, ss) == (k, side)]
            lo = a
            for v, ok in grid:
                if ok is not None and ok != here:
                    new[(k, side)] = (lo, v)
                    break
                lo = v
            else:
                new[(k, side)] = (lo, b)
        todo = new
    for (k, side), (a, b) in todo.items():
        out[k][side] = 0.5 * (a + b), abs(b - a) / 2
    return {"stable": here, "limits": out, "keys": keys}


def _limit_text(v) -> str:
    if v is None:
        return "none found"
    mid, err = v
    return f"{_num(mid)} (+-{_num(err, 2)})"


def _margins(ctx) -> Section:
    ev = ctx["ev"]
    rows = []
    for g in ev.groups:
        mr = float(ev.max_real(group=g.group)[0])
        rows.append([g.group, str(ev.stability(group=g.group)[0]), _num(-mr, 5), _num(float(ev.t_half(group=g.group)[0]))])
    lim = stability_limits(ctx)
    word = "stops being" if lim["stable"] else "becomes"
    krows = [[k, _num(ctx["r"].design[k]), _limit_text(lim["limits"][k][0]), _limit_text(lim["limits"][k][1])]
             for k in lim["keys"]]
    notes = ["decay rate sigma = -max Re s per radian of orbit angle: the distance of the least-damped root from "
             "the stability boundary (docs/model.md section 1)",
             f"below: the nearest value of each key, the others held, at which the design {word} asymptotically "
             f"stable (scan x {_SCAN[0]:g} to x {_SCAN[-1]:g} within the valid range, then {_REFINE[1]} rounds of "
             f"{_REFINE[0]} points; 'none found' when it never does)"]
    sec = Section("margins", _TITLES["margins"], _cmd("modes", ctx["args"]) + "   # and --set KEY=LIMIT on either side of a limit",
                  ["group", "stability", "decay rate sigma [1/rad]", "t_half [orbits]"], rows, notes)
    sec.rows2 = (["key", "value", "limit below", "limit above"], krows)
    return sec


def _sensitivity(ctx) -> Section:
    r = ctx["r"]
    sens = _sensitivity_of(ctx)
    t = float(ctx["ev"].t_half()[0])
    rows = []
    for k, d in sens["t_half_orbits"].items():
        el = None if d is None or not math.isfinite(t) or t == 0 else d * r.design[k] / t
        rows.append([k, _num(r.design[k]), _num(d), _num(el, 3), _num(sens["max_real"][k])])
    notes = ["central differences of the eigenvalues (one-sided at a bound), step 1e-6 x max(|x|, 1); "
             "elasticity = (x / t_half) d t_half / dx: the % change of t_half per % of the key"]
    if not math.isfinite(t):
        notes.append("t_half is infinite (not asymptotically stable): only d(max Re s)/dx is defined")
    return Section("sensitivity", _TITLES["sensitivity"], _cmd("modes", ctx["args"], "--sensitivity"),
                   ["key", "value", "d t_half / dx [orbits per unit]", "elasticity", "d max Re s / dx"], rows, notes)


def _simulation(ctx) -> Section:
    from ggopt.core.analysis.simulate import design_params, run

    from .plots import simulation_figure
    from .style import figure_bytes

    r, orbits = ctx["r"], ctx["opts"]["orbits"]
    res = run(ctx["group"], design_params(r.design, r.spacecraft), orbits=orbits, spacecraft=r.spacecraft)
    rows = []
    for key, name in (("t_half_orbits", "t_half [orbits]"), ("period_orbits", "period [orbits]")):
        a, b = res.measured.get(key), res.linear.get(key)
        diff = "-" if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or not b \
            else f"{100 * (a - b) / b:+.3f} %"
        rows.append([name, _num(a), _num(b), diff])
    notes = ["start: the least-damped linear mode at 1 deg, e = 0; measured from the simulated decay"]
    if bool(res.sim.tumbled[0]):
        notes.append(f"TUMBLED: an angle reached {res.sim.tumble_deg:g} deg at orbit {float(res.sim.tumble_orbit[0]):.4f}")
    fig = simulation_figure(res, size=(7.2, 3.6), title=f"{ctx['label']}: {orbits:g} orbits from the least-damped mode")
    return Section("simulation", _TITLES["simulation"], _cmd("simulate", ctx["args"], "--orbits", f"{orbits:g}"),
                   ["quantity", "simulated", "linear", "difference"], rows, notes, figure_bytes(fig, "svg"),
                   "Angles of the nonlinear simulation (wide, light) and the linear theory from the same start "
                   "(thin, dashed).")


def _floquet(ctx) -> Section:
    from ggopt.core.analysis.floquet import floquet
    from ggopt.core.analysis.simulate import design_params, group_equations

    r, e = ctx["r"], ctx["opts"]["eccentricity"]
    eqs, p = group_equations(ctx["group"], design_params(r.design, r.spacecraft), spacecraft=r.spacecraft)
    fl = floquet(eqs, p, e, strict=True)
    amp = float(fl.pitch_amplitude[0])
    rows = [["stability", str(fl.stability[0]), "-"],
            ["t_half [orbits]", _num(float(fl.t_half[0])), _num(float(ctx["ev"].t_half()[0]))],
            ["largest |multiplier|", _num(float(np.max(np.abs(fl.multipliers[0]))), 6), "-"]]
    notes = ["t_half from the largest Floquet multiplier of the periodic motion (docs/simulate.md)"]
    if math.isfinite(amp):
        fp = float(ctx["ev"].forced_pitch()[0]) if ctx["ev"].pitch_group else float("nan")
        rows.append(["periodic pitch amplitude [deg]", _num(math.degrees(amp)),
                     _num(math.degrees(fp * e)) if math.isfinite(fp) else "-"])
        if str(fl.stability[0]) == "marginal":
            notes.append("the periodic motion is marginal: motions near it neither decay nor grow (no damping)")
        elif str(fl.stability[0]) != "stable":
            notes.append("the periodic motion exists but is unstable: the spacecraft does not stay on it")
        if ctx["ev"].pitch_group and not math.isfinite(fp):
            notes.append("first order in e: no steady state (pitch is not asymptotically stable)")
    return Section("floquet", _TITLES["floquet"], _cmd("modes", ctx["args"], "--eccentricity", f"{e:g}"),
                   ["quantity", f"e = {e:g} (Floquet, exact orbit)", "circular orbit / first order in e"], rows,
                   notes)


def _solar_setup(ctx):
    from ggopt.configs.solar import physical_of
    from ggopt.core.spacecraft.multibody import nonlinear_equations
    from ggopt.core.environment.solar import SolarEquations

    sc = ctx["sc"]
    if not sc.physical:
        return None
    ph = physical_of(sc)
    return ph, SolarEquations(nonlinear_equations(sc), ph)


def _solar_args(ctx) -> list:
    return [a for a in ctx["args"][1:]]  # solar commands take no group (three-axis)


def _solar(ctx) -> Section | None:
    from ggopt.core.environment.solar import solar_params, trim

    from .style import figure_bytes, new_figure

    setup = _solar_setup(ctx)
    if setup is None:
        return None
    ph, eqs = setup
    lo, hi, n = TRIM_ALTITUDES
    h = np.linspace(lo, hi, int(n))
    t = trim(eqs, solar_params(ctx["r"].design, ph, h, beta=0.0, shadow=False))
    ang = np.degrees(np.asarray(t.angle, float))
    rows = [[f"{a:.0f}", "blown over" if not np.isfinite(x) else f"{x:.2f}"] for a, x in zip(h, ang)]
    fig = new_figure((6.0, 3.2))
    ax = fig.subplots()
    ax.plot(h, np.where(np.isfinite(ang), ang, np.nan), "o-", color="#0072B2", ms=4)
    ax.set_xlabel("altitude [km]")
    ax.set_ylabel("rod trim angle [deg]")
    ax.grid(True, which="both", alpha=0.3)
    return Section("solar", _TITLES["solar"],
                   _cmd("solar", ["trim"] + _solar_args(ctx), "--altitude", f"{lo:g}:{hi:g}:{int(n)}"),
                   ["altitude [km]", "trim [deg]"], rows,
                   ["static equilibrium of the rods under gravity gradient, radiation and hinge springs, the light "
                    "across the rods along the flight direction (docs/solar.md section 7)"], figure_bytes(fig, "svg"),
                   "The rods' trim angle against altitude.")


def _ceiling(ctx) -> Section | None:
    from ggopt.core.environment.solar import ceiling

    setup = _solar_setup(ctx)
    if setup is None:
        return None
    ph, eqs = setup
    budget = ctx["opts"]["budget"]
    c = ceiling(eqs, ctx["r"].design, ph, math.radians(budget))
    rows = [["ceiling [km]", f"{c.ceiling_km:.0f}" if math.isfinite(c.ceiling_km) else _num(c.ceiling_km)],
            ["bracket [km]", f"{c.bracket[0]:.0f}-{c.bracket[1]:.0f}"]]
    notes = [f"peak body roll, pitch or yaw of the periodic motion under the turning sun exceeds {budget:g} deg above "
             "the ceiling (docs/solar.md section 8)"]
    if c.windows:
        notes.append("over budget below the ceiling at " + ", ".join(f"{a:.0f}-{b:.0f} km" for a, b in c.windows))
    from .plots import ceiling_figure, ceiling_row
    from .style import figure_bytes

    fig = ceiling_figure([ceiling_row(None, c)], budget, size=(6.4, 3.8))
    return Section("ceiling", _TITLES["ceiling"],
                   _cmd("solar", ["ceiling"] + _solar_args(ctx), "--budget", f"{budget:g}"),
                   ["quantity", "value"], rows, notes, figure_bytes(fig, "svg"),
                   "The peak pointing error of the periodic motion at the simulated altitudes, the budget, the "
                   "ceiling and its bracket.")


_BUILDERS = {"drawing": _drawing, "design": _design, "modes": _modes, "forced": _forced, "margins": _margins,
             "sensitivity": _sensitivity, "simulation": _simulation, "floquet": _floquet, "solar": _solar,
             "ceiling": _ceiling}


# -- rendering ------------------------------------------------------------------------------------

_CSS = """body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:2em auto;max-width:1200px;
color:#222;line-height:1.4;padding:0 1em}h1{font-size:1.5em}h2{font-size:1.15em;border-bottom:1px solid #ccc;
margin-top:1.6em}table{border-collapse:collapse;font-size:.88em;margin:.4em 0}td,th{border:1px solid #ccc;
padding:.15em .5em}td.n{text-align:right;font-variant-numeric:tabular-nums}th{background:#f3f3f3}
code{background:#f5f5f5;padding:.1em .3em;font-size:.85em}.cmd{font-size:.85em;color:#555}
.cols{display:grid;grid-template-columns:repeat(var(--n),minmax(0,1fr));gap:1.5em}
figure{margin:.5em 0}figure img{max-width:100%;height:auto}figcaption{font-size:.85em;color:#444}
.note{font-size:.88em;color:#333;margin:.2em 0}"""

#: Sets the document title to "... (N figures shown)" once every figure has been decoded: a browser test reads it.
_SCRIPT = """window.addEventListener('load',function(){var im=document.querySelectorAll('figure img'),k=0;
for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)k++;}
document.body.setAttribute('data-figures-shown',k);document.title=document.title+' ('+k+' figures shown)';});"""


def _is_num(text: str) -> bool:
    try:
        float(str(text).replace("%", "").replace("+", "").strip())
        return True
    except ValueError:
        return str(text) in ("inf", "-inf", "-", "nan")


def _html_table(headers, rows) -> str:
    e = html.escape
    out = ["<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in headers) + "</tr>"]
    for row in rows:
        out.append("<tr>" + "".join(f'<td class="{"n" if _is_num(c) else ""}">{e(str(c))}</td>' for c in row) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _html_section(s: Section, name: str) -> str:
    e = html.escape
    out = []
    if s.command:
        out.append(f'<p class="cmd">reproduce: <code>{e(s.command)}</code></p>')
    if s.headers:
        out.append(_html_table(s.headers, s.rows))
    for n in s.notes:
        out.append(f'<p class="note">{e(n)}</p>')
    if s.rows2:
        out.append(_html_table(*s.rows2))
    if s.figure is not None:
        uri = "data:image/svg+xml;base64," + base64.b64encode(s.figure).decode("ascii")
        out.append(f'<figure><img alt="{e(s.title)}" src="{uri}"><figcaption>{e(s.caption)} '
                   f'(figures/{e(name)})</figcaption></figure>')
    return "\n".join(out)


def _header_lines(rep: Report) -> list[tuple[str, str]]:
    """(label, value) rows of the summary at the top."""
    rows = []
    for k, p in enumerate(rep.pages):
        fp = p.summary.get("forced_pitch")
        rows.append((p.label, f"{p.group}; {p.summary['stability']}, t_half {_num(p.summary['t_half'])} orbits"
                     + (f", forced pitch {_num(fp)} rad per unit e" if fp is not None else "")))
    return rows


def _title(rep: Report) -> str:
    return "ggopt report: " + " vs ".join(p.label for p in rep.pages)


def _figure_names(rep: Report) -> dict:
    names, it = {}, iter(rep.figures)
    for key in rep.sections:
        for k, page in enumerate(rep.pages):
            s = page.sections.get(key)
            if s is not None and s.figure is not None:
                names[(key, k)] = next(it)[0]
    return names


def render_html(rep: Report, version: str = "") -> str:
    """The page: one file, every figure embedded (SVG data URIs), no external resources."""
    e = html.escape
    names = _figure_names(rep)
    n = len(rep.pages)
    body = [f"<h1>{e(_title(rep))}</h1>",
            "<table>" + "".join(f"<tr><th>{e(a)}</th><td>{e(b)}</td></tr>" for a, b in _header_lines(rep)) + "</table>",
            f'<p class="note">Times in orbits, eigenvalues per radian of orbit angle (docs/model.md section 1). '
            f'Each section names the command that reproduces its numbers. Made by ggopt {e(version)} in '
            f'{rep.seconds:.1f} s.</p>']
    for key in rep.sections:
        present = [(k, p.sections[key]) for k, p in enumerate(rep.pages) if key in p.sections]
        if not present:
            continue
        body.append(f'<section id="{key}"><h2>{e(present[0][1].title)}</h2>')
        if n > 1:
            body.append(f'<div class="cols" style="--n:{n}">')
            for k, p in enumerate(rep.pages):
                s = p.sections.get(key)
                body.append(f"<div><h3>{e(p.label)}</h3>"
                            + (_html_section(s, names.get((key, k), "")) if s else '<p class="note">not applicable</p>')
                            + "</div>")
            body.append("</div>")
        else:
            body.append(_html_section(present[0][1], names.get((key, 0), "")))
        body.append("</section>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\"><title>{e(_title(rep))}</title>"
            f"<style>{_CSS}</style><script>{_SCRIPT}</script></head>\n<body>\n" + "\n".join(body) + "\n</body></html>\n")


def _md_escape(text: str) -> str:
    return str(text).replace("|", "\\|")


def _md_table(headers, rows) -> list[str]:
    out = ["| " + " | ".join(_md_escape(h) for h in headers) + " |",
           "|" + "|".join("---:" if rows and _is_num(rows[0][i]) else "---" for i in range(len(headers))) + "|"]
    out += ["| " + " | ".join(_md_escape(c) for c in row) + " |" for row in rows]
    return out + [""]


def _md_section(s: Section, name: str) -> list[str]:
    out = []
    if s.command:
        out += [f"reproduce: `{s.command}`", ""]
    if s.headers:
        out += _md_table(s.headers, s.rows)
    out += [f"{_md_escape(n)}" + "\n" for n in s.notes]
    if s.rows2:
        out += _md_table(*s.rows2)
    if s.figure is not None:
        out += [f"![{s.title}](figures/{name})", "", f"*{s.caption}*", ""]
    return out


def render_markdown(rep: Report, version: str = "") -> str:
    """The Markdown twin: the same tables and notes, the figures as figures/*.svg beside it."""
    names = _figure_names(rep)
    lines = [f"# {_title(rep)}", ""]
    lines += [f"- **{_md_escape(a)}**: {_md_escape(b)}" for a, b in _header_lines(rep)]
    lines += ["", "Times in orbits, eigenvalues per radian of orbit angle (docs/model.md section 1). Each section "
              f"names the command that reproduces its numbers. Made by ggopt {version} in {rep.seconds:.1f} s.", ""]
    for key in rep.sections:
        present = [(k, p) for k, p in enumerate(rep.pages) if key in p.sections]
        if not present:
            continue
        lines += [f"## {present[0][1].sections[key].title}", ""]
        for k, p in present:
            if len(rep.pages) > 1:
                lines += [f"### {p.label}", ""]
            lines += _md_section(p.sections[key], names.get((key, k), ""))
    return "\n".join(lines).rstrip() + "\n"


def write_report(rep: Report, out, version: str = "") -> list[Path]:
    """report.html, report.md and figures/*.svg in ``out`` (an existing folder), each file atomically.

    The figures come first and the page last, so a page on disk always has its figures.
    """
    from ggopt.configs.files import write_bytes_atomic, write_text_atomic

    out = Path(out)
    html_text, md_text = render_html(rep, version), render_markdown(rep, version)
    files = []
    figs = out / "figures"
    if rep.figures:
        figs.mkdir(exist_ok=True)
    for name, data in rep.figures:
        files.append(write_bytes_atomic(figs / name, data))
    files.append(write_text_atomic(out / "report.md", md_text))
    files.append(write_text_atomic(out / "report.html", html_text))
    return files
