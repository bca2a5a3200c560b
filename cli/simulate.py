"""``ggopt simulate`` and ``ggopt check``; the Floquet report of ``ggopt modes --eccentricity``.

A thin layer over :mod:`ggopt.core.analysis.simulate` and :mod:`ggopt.core.analysis.floquet`
(docs/simulate.md): parse the options, run, write the files atomically, print.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import click
import numpy as np

from ggopt.configs import resolve_design
from ggopt.configs.files import ensure_dir, write_bytes_atomic, write_json, write_text_atomic
from ggopt.core import GROUPS
from ggopt.core.analysis.simulate import METHODS, MODELS, design_params, run as run_simulation

from .errors import EXIT_FAILED, UsageError
from .options import FiniteFloat, Integer, OutputPath, check_number, design_options
from .output import design_line, dumps_json, fmt_num, format_option, table
from .progress import Ticker

group_argument = click.argument("group", type=click.Choice(GROUPS, case_sensitive=False),
                                metavar="{" + "|".join(GROUPS) + "}")

_VALUE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)('|_rate)?\s*=\s*([^\s]+?)\s*(deg|rad)?\s*$")


def parse_initial(items) -> dict[str, float]:
    """``theta=10deg``, ``alpha=-0.1rad``, ``theta'=2deg`` (a rate, per rad of orbit angle) -> rad values.

    The unit defaults to deg. Each name once.
    """
    out: dict[str, float] = {}
    for item in items:
        m = _VALUE.match(item)
        if not m:
            raise UsageError(f"--initial '{item}' is not NAME=VALUE; valid: e.g. theta=10deg, theta'=0.5deg, alpha=-0.1rad")
        name, rate, num, unit = m.groups()
        v = check_number(num, f"--initial '{item}':", metavar="VALUE[deg|rad]")
        key = name + ("'" if rate else "")
        if key in out:
            raise UsageError(f"--initial {key} is given twice; valid: each coordinate once")
        out[key] = v if unit == "rad" else math.radians(v)
    return out


def _mode_index(mode, n_modes) -> int:
    if not 1 <= mode <= n_modes:
        raise UsageError(f"--mode {mode} is out of range; valid: 1 to {n_modes}")
    return mode - 1


class _progress:
    """Progress on stderr, on a TTY only: ``simulate: orbit 2.3 of 5``; cleared at the end."""

    def __init__(self, orbits):
        import sys
        import time

        self.orbits, self.tty, self.time, self.last = orbits, sys.stderr.isatty(), time.monotonic, 0.0

    def __enter__(self):
        return self.tick if self.tty else None

    def tick(self, frac):
        now = self.time()
        if now - self.last > 0.5:
            self.last = now
            click.echo(f"\rsimulate: orbit {frac * self.orbits:.2f} of {self.orbits:g}", err=True, nl=False)

    def __exit__(self, *exc):
        if self.tty and self.last:
            click.echo("\r" + " " * 40 + "\r", err=True, nl=False)
        return False


# -- ggopt simulate ------------------------------------------------------------

@click.command(short_help="The nonlinear motion in an exact elliptic orbit, against the linear theory.")
@group_argument
@design_options
@click.option("--orbits", type=FiniteFloat(0, lo_open=True, metavar="N"), default=5.0, show_default=True, metavar="N",
              help="Length of the run in orbits.")
@click.option("--eccentricity", "-e", "ecc", type=FiniteFloat(0, 1, hi_open=True, metavar="E"), default=0.0,
              show_default=True, metavar="E", help="Orbit eccentricity, 0 <= E < 1 (the exact Keplerian orbit).")
@click.option("--mode", type=Integer(metavar="K"), metavar="K", help="Start on the K-th linear mode, least damped first (default 1).")
@click.option("--amplitude", type=FiniteFloat(metavar="DEG"), metavar="DEG",
              help="The mode's largest angle at the start, degrees (default 1).")
@click.option("--initial", multiple=True, metavar="NAME=VALUE[deg|rad]",
              help="Start from named angles (theta=10deg) and rates (theta'=0.5deg, per rad of orbit angle); "
              "repeatable; others zero.")
@click.option("--steady", is_flag=True, help="Start on the forced periodic motion (needs --eccentricity > 0).")
@click.option("--method", type=click.Choice(METHODS), default="DOP853", show_default=True,
              help="solve_ivp's integrator; Radau for stiff dampers.")
@click.option("--rtol", type=FiniteFloat(1e-14, 1e-2, metavar="RTOL"), default=1e-10, show_default=True, metavar="RTOL",
              help="Relative tolerance.")
@click.option("--model", type=click.Choice(MODELS), default="nonlinear", show_default=True,
              help="nonlinear: the multibody equations of the spacecraft; rigid: hinges locked; "
              "linear: the paper's equations.")
@click.option("--out", metavar="DIR", type=OutputPath(), help="Write series.csv (or .parquet), simulate.png and summary.json here.")
@click.option("--series", type=click.Choice(["csv", "parquet"]), default="csv", show_default=True,
              help="Format of the time series in --out.")
@format_option(("table", "json"))
def simulate(group, preset, start, sets, orbits, ecc, mode, amplitude, initial, steady, method, rtol, model, out,
             series, fmt):
    """Simulate one design's nonlinear motion in an exact elliptic orbit.

    The equations of the whole spacecraft (finite rotations, hinge dampers,
    gravity gradient on every body, the orbit's exact variation in true
    anomaly), restricted to the group's coordinates. The start is the
    least-damped linear mode at 1 degree unless --mode/--amplitude, --initial
    or --steady says otherwise. Prints the measured t_half and period (at
    E = 0) or the steady pitch amplitude (E > 0) beside the linear theory,
    and a self-check: the Jacobi integral's drift with the dampers removed
    at E = 0. A tumble is a result (reported with its time), not an error.
    """
    if sum([mode is not None or amplitude is not None, bool(initial), steady]) > 1:
        raise UsageError("--mode/--amplitude, --initial and --steady are exclusive; valid: one of them")
    if steady and ecc == 0:  # a circular orbit has no forced motion: the "steady" start is the rest state
        raise UsageError("--steady needs --eccentricity > 0 (a circular orbit forces no periodic motion); "
                         "valid: --eccentricity E with 0 < E < 1")
    r = resolve_design(group, preset, start, sets)
    params = design_params(r.design, r.spacecraft)
    outdir = ensure_dir(out, UsageError) if out else None
    values = parse_initial(initial) if initial else None
    k = None
    if mode is not None:
        from ggopt.core.analysis.simulate import _pair_index, group_equations

        eqs, p = group_equations(group, params, model, spacecraft=r.spacecraft)
        k = _mode_index(mode, _pair_index(eqs.linearize(p).eigenvalues).shape[1])
    with _progress(orbits) as tick:
        res = run_simulation(group, params, orbits=orbits, e=ecc, model=model, mode=k,
                             amplitude=None if amplitude is None else math.radians(amplitude),
                             initial=values, steady=steady, method=method, rtol=rtol, spacecraft=r.spacecraft,
                             progress=tick)
    doc = summary_document(res, r, orbits, method, rtol)
    if outdir is not None:  # the files it will write; the result is printed first, so a failing write
        doc["files"] = [str(outdir / n) for n in (f"series.{series}", "simulate.png", "summary.json")]
    click.echo(dumps_json(doc) if fmt == "json" else summary_text({**doc, "files": None}, r))
    if outdir is not None:  # (a full disk) cannot lose it
        written = write_outputs(res, outdir, series, doc, steady)
        if fmt != "json":
            click.echo("files   " + "  ".join(str(p) for p in written))


def summary_document(res, r, orbits, method, rtol) -> dict:
    """The JSON summary of a run (``ggopt simulate --format json`` and summary.json)."""
    sim = res.sim
    n = len(sim.coordinates)
    x0 = res.x0
    diff = {}
    for key in ("t_half_orbits", "period_orbits", "pitch_over_e"):
        a, b = res.measured.get(key), res.linear.get(key)
        if a is not None and b is not None and math.isfinite(a) and math.isfinite(b) and b:
            diff[key] = (a - b) / b
    return {
        "group": res.group, "preset": r.preset, "start": r.start_label, "design": r.design, "model": res.model,
        "eccentricity": res.e, "orbits": orbits, "method": method, "rtol": rtol,
        "coordinates": list(sim.coordinates),
        "initial_deg": {c: math.degrees(x0[i]) for i, c in enumerate(sim.coordinates)},
        "initial_rate_deg": {c: math.degrees(x0[n + i]) for i, c in enumerate(sim.coordinates)},
        "tumbled": bool(sim.tumbled[0]), "tumble_deg": sim.tumble_deg,
        "tumble_orbit": None if not sim.tumbled[0] else float(sim.tumble_orbit[0]),
        "measured": res.measured, "linear": res.linear, "relative_difference": diff,
        "self_check": res.check, "rhs_evaluations": int(sim.nfev),
    }


def summary_text(doc: dict, r) -> str:
    lines = [f"simulate {doc['group']}   preset {doc['preset']}" + (f"   start {doc['start']}" if doc["start"] else "")
             + f"   model {doc['model']}", "design  " + design_line(doc["design"]),
             f"orbit   e = {doc['eccentricity']:g}, {doc['orbits']:g} orbits, {doc['method']} rtol {doc['rtol']:g}",
             "start   " + "  ".join(f"{c}={v:.4g}deg" for c, v in doc["initial_deg"].items() if v)
             + "".join(f"  {c}'={v:.4g}deg" for c, v in doc["initial_rate_deg"].items() if v)]
    if doc["tumbled"]:
        lines.append(f"TUMBLED  an angle reached {doc['tumble_deg']:g} deg at orbit {doc['tumble_orbit']:.4f}")
    lines.append("")
    names = {"t_half_orbits": "t_half [orbits]", "period_orbits": "period [orbits]",
             "pitch_amplitude_deg": "steady pitch amplitude [deg]", "pitch_over_e": "steady pitch / e [rad]"}
    rows = []
    for key, label in names.items():
        if key in doc["linear"]:
            m = doc["measured"].get(key)
            d = doc["relative_difference"].get(key)
            rows.append([label, fmt_num(m) if m is not None else "-", fmt_num(doc["linear"][key]),
                         "-" if d is None else f"{100 * d:+.3f} %"])
    lines.append(table(["quantity", "simulated", "linear", "difference"], rows, right=[False, True, True, True]))
    if doc["eccentricity"] > 0:
        lines.append("(t_half at e > 0: see ggopt modes --eccentricity, the Floquet analysis; pitch over the last orbit)")
    chk = doc["self_check"]
    drift = chk.get("jacobi_drift")
    lines.append("")
    lines.append(f"self-check  Jacobi integral drift {'-' if drift is None else f'{drift:.2e}'} (relative) over "
                 f"{chk['orbits']:g} orbit, dampers removed, e = 0"
                 + (f"; in this run its largest rise {chk['jacobi_max_rise']:.1e} of J0" if "jacobi_max_rise" in chk else ""))
    if doc.get("files"):
        lines.append("files   " + "  ".join(doc["files"]))
    return "\n".join(lines)


def write_outputs(res, outdir: Path, series: str, doc: dict, steady: bool = False) -> list[Path]:
    """series.csv|parquet, simulate.png and summary.json, each atomically."""
    sim = res.sim
    n = len(sim.coordinates)
    cols = {"orbit": sim.orbits, "true_anomaly_deg": np.degrees(sim.gamma)}
    for i, c in enumerate(sim.coordinates):
        cols[f"{c}_deg"] = np.degrees(sim.x[0, :, i])
    for i, c in enumerate(sim.coordinates):
        cols[f"{c}_rate_deg"] = np.degrees(sim.x[0, :, n + i])
    for i, c in enumerate(sim.coordinates):
        cols[f"{c}_linear_deg"] = np.degrees(res.linear_x[:, i])
    files = []
    if series == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        tbl = pa.table(cols)
        files.append(write_bytes_atomic(outdir / "series.parquet", lambda tmp: pq.write_table(tbl, tmp)))
    else:
        keys = list(cols)
        body = [",".join(keys)]
        arr = np.column_stack([cols[k] for k in keys])
        body += [",".join("" if not np.isfinite(v) else repr(float(v)) for v in row) for row in arr]
        files.append(write_text_atomic(outdir / "series.csv", "\n".join(body) + "\n"))
    files.append(plot_simulation(res, outdir / "simulate.png", steady))
    files.append(outdir / "summary.json")
    write_json(outdir / "summary.json", {**doc, "files": [str(f) for f in files]})
    return files


def plot_simulation(res, path: Path, steady: bool = False) -> Path:
    """Angles against orbits, the simulation beside the linear theory (:func:`ggopt.reproduce.plots.simulation_figure`),
    300 dpi PNG, written atomically."""
    from ggopt.reproduce.plots import simulation_figure
    from ggopt.reproduce.style import save_figure

    return save_figure(simulation_figure(res, steady=steady), path)


# -- ggopt check ---------------------------------------------------------------

@click.command(short_help="Linear against nonlinear at a small amplitude and a small e (exit 1 on disagreement).")
@group_argument
@design_options
@click.option("--amplitude", type=FiniteFloat(0, lo_open=True, metavar="DEG"), default=1.0, show_default=True, metavar="DEG",
              help="Start of the free decay: the least-damped mode at this many degrees.")
@click.option("--eccentricity", "-e", "ecc", type=FiniteFloat(0, 1, lo_open=True, hi_open=True, metavar="E"),
              default=0.01, show_default=True, metavar="E", help="Eccentricity of the forced-pitch check.")
@click.option("--orbits", type=FiniteFloat(0, lo_open=True, metavar="N"), default=3.0, show_default=True, metavar="N",
              help="Length of the free decay.")
@click.option("--tolerance", type=FiniteFloat(0, lo_open=True, metavar="REL"), default=0.01, show_default=True, metavar="REL",
              help="Largest relative difference accepted.")
@format_option(("table", "json"))
def check(group, preset, start, sets, amplitude, ecc, orbits, tolerance, fmt):
    """Compare the linear theory with the nonlinear equations, for CI.

    A free decay at e = 0 from the least-damped mode at --amplitude: its
    measured decay rate and frequency against the eigenvalue; for pitch, the
    periodic motion at --eccentricity (Floquet shooting): its amplitude over e
    against the forced response. Exit 1 when a relative difference exceeds
    --tolerance (the decay rate's relative to |s|).

    On a terminal the stage (the free decay's orbit, then the orbits of the
    Floquet shooting) and the elapsed time are shown on stderr. Ctrl-C
    during the Floquet stage prints the free decay's rows, no verdict; one
    design's two calculations leave nothing to resume (run it again).
    """
    from ggopt.core import evaluate

    r = resolve_design(group, preset, start, sets)
    params = design_params(r.design, r.spacecraft)
    ev = evaluate(group, r.design, spacecraft=r.spacecraft)
    tick = Ticker("check").heartbeat()  # on a terminal: the stage and the elapsed time
    tick.update(f"1 of 2: the free decay, {orbits:g} orbits (nonlinear)", force=True)
    try:
        res = run_simulation(group, params, orbits=orbits, amplitude=math.radians(amplitude), spacecraft=r.spacecraft,
                             progress=(lambda f: tick.update(f"1 of 2: the free decay, orbit {f * orbits:.2f} of "
                                                             f"{orbits:g} (nonlinear)")) if tick.active else None)
        tick.update(f"2 of 2: the periodic motion at e = {ecc:g} (Floquet shooting)", force=True)
        return _check_rest(group, r, params, ev, res, ecc, amplitude, tolerance, fmt, tick)
    finally:
        tick.close()


def _check_rest(group, r, params, ev, res, ecc, amplitude, tolerance, fmt, tick):
    """``ggopt check`` after the free decay: the forced pitch by Floquet shooting, the table, the exit code."""
    from ggopt.core.analysis.floquet import floquet
    from ggopt.core.analysis.simulate import group_equations

    s = complex(ev.least_damped()[0])
    if res.decay is not None and not bool(ev.stable()[0]):  # undamped: modes tie, compare the one the start excites
        s = complex(res.lin.eigenvalues[0, int(res.decay.mode[0])])
        s = complex(s.real, abs(s.imag))
    rows = []
    if res.decay is not None:
        sig, w = float(res.decay.sigma[0]), (1.0 / res.decay.period[0] if np.isfinite(res.decay.period[0]) else 0.0)
        rows.append(("decay rate -Re s [1/rad]", sig, -s.real, abs(sig + s.real) / abs(s)))
        rows.append(("frequency Im s [1/rad]", w, abs(s.imag), abs(w - abs(s.imag)) / abs(s)))
    else:
        rows.append(("free decay", float("nan"), -s.real, float("inf")))
    if group != "lateral" and _forced_pitch_stable(ev):
        eqs, p = group_equations(group, params, spacecraft=r.spacecraft)
        stage = f"2 of 2: the periodic motion at e = {ecc:g} (Floquet shooting)"
        try:
            fl = floquet(eqs, p, ecc, strict=True,
                         progress=(lambda k: tick.update(f"{stage}, {k} orbits integrated")) if tick.active else None)
        except KeyboardInterrupt as exc:  # what it has: the free decay's rows
            from ggopt.core.errors import Interrupted

            tick.close()
            _check_print(group, r, rows, tolerance, fmt, amplitude, ecc, partial=True)
            raise Interrupted(getattr(exc, "signum", 2), "the free decay is printed; the Floquet stage did not "
                              "finish (one design: nothing to resume, run it again)") from None
        lin = float(ev.forced_pitch()[0])
        a = float(fl.pitch_amplitude[0]) / ecc
        rows.append((f"pitch amplitude / e at e = {ecc:g} [rad]", a, lin, abs(a - lin) / lin))
    tick.close()  # the progress line is erased before the result
    return 0 if _check_print(group, r, rows, tolerance, fmt, amplitude, ecc) else EXIT_FAILED


def _check_print(group, r, rows, tolerance, fmt, amplitude, ecc, partial=False) -> bool:
    """Print ``ggopt check``'s table (or JSON) of ``rows``; returns whether every difference is within
    ``tolerance``. ``partial``: interrupted before the Floquet stage's row, no verdict."""
    ok = all(d <= tolerance for *_, d in rows)
    doc = {"group": group, "preset": r.preset, "start": r.start_label, "design": r.design, "tolerance": tolerance,
           "amplitude_deg": amplitude, "eccentricity": ecc, "passed": None if partial else ok,
           "rows": [{"quantity": q, "nonlinear": a, "linear": b, "relative_difference": d} for q, a, b, d in rows]}
    if fmt == "json":
        click.echo(dumps_json({**doc, "interrupted": True} if partial else doc))
        return ok
    click.echo(f"check {group}   preset {r.preset}" + (f"   start {r.start_label}" if r.start else ""))
    click.echo("design  " + design_line(r.design))
    click.echo(table(["quantity", "nonlinear", "linear", "rel. difference"],
                     [[q, fmt_num(a, 6), fmt_num(b, 6), f"{d:.2e}"] for q, a, b, d in rows],
                     right=[False, True, True, True]))
    if partial:
        click.echo("INTERRUPTED before the forced-pitch check: no verdict")
    else:
        click.echo(f"{'PASS' if ok else 'FAIL'}: every difference {'within' if ok else 'NOT within'} {tolerance:g}")
    return ok


# -- ggopt modes --eccentricity ------------------------------------------------------

def floquet_document(group: str, r, ecc: float, progress=None) -> dict:
    """The Floquet analysis of one design's periodic motion at eccentricity ``ecc`` (``ggopt modes -e``);
    ``progress`` is called with the orbits integrated so far (floquet's)."""
    from ggopt.core import evaluate
    from ggopt.core.analysis.floquet import floquet
    from ggopt.core.analysis.simulate import group_equations

    params = design_params(r.design, r.spacecraft)
    eqs, p = group_equations(group, params, spacecraft=r.spacecraft)
    fl = floquet(eqs, p, ecc, strict=True, progress=progress)
    ev = evaluate(group, r.design, spacecraft=r.spacecraft)
    rho = fl.multipliers[0]
    return {
        "group": group, "preset": r.preset, "start": r.start_label, "design": r.design, "eccentricity": ecc,
        "stability": fl.stability[0], "t_half_orbits": float(fl.t_half[0]),
        "linear_t_half_orbits": float(ev.t_half()[0]),
        "pitch_amplitude_deg": None if not np.isfinite(fl.pitch_amplitude[0]) else math.degrees(fl.pitch_amplitude[0]),
        "multipliers": [complex(z) for z in rho], "abs_multipliers": [abs(complex(z)) for z in rho],
        "exponents": [complex(z) for z in fl.exponents[0]],
        "det_monodromy": float(fl.det[0]), "exp_trace_integral": float(fl.liouville[0]),
        "periodic_state_deg": {c: math.degrees(fl.periodic.x0[0, i]) for i, c in enumerate(fl.coordinates)},
    }


def floquet_text(doc: dict) -> str:
    lines = [f"modes {doc['group']}   preset {doc['preset']}   e = {doc['eccentricity']:g} (Floquet, exact orbit)",
             "design  " + design_line(doc["design"]),
             f"stability {doc['stability']}   t_half {fmt_num(doc['t_half_orbits'])} orbits (largest |multiplier|; "
             f"circular orbit {fmt_num(doc['linear_t_half_orbits'])})"]
    if doc["pitch_amplitude_deg"] is not None:
        lines.append(f"periodic pitch amplitude {fmt_num(doc['pitch_amplitude_deg'])} deg")
    lines.append(f"Liouville  det Phi = {doc['det_monodromy']:.10g}   exp(int tr J) = {doc['exp_trace_integral']:.10g}")
    lines.append("")
    rows = [[fmt_num(z.real, 6), fmt_num(z.imag, 6), fmt_num(abs(z), 6), fmt_num(x.real, 5), fmt_num(x.imag, 5)]
            for z, x in zip(doc["multipliers"], doc["exponents"])]
    lines.append(table(["Re rho", "Im rho", "|rho|", "Re lambda [1/rad]", "Im lambda [1/rad]"], rows, right=[True] * 5))
    return "\n".join(lines)


def _forced_pitch_stable(ev) -> bool:
    """True when the eccentricity forces pitch and pitch is asymptotically stable (a steady pitch to compare)."""
    try:
        ev.forced  # noqa: B018 - raises where nothing forces the spacecraft
    except ValueError:
        return False
    return bool(ev.stable(ev.pitch_group)[0])
