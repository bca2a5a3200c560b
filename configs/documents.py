"""The JSON documents of ggopt, built once: pure functions from results to dicts.

The CLI (``--format json``), ``ggopt batch`` (modes.json, forced.json) and
library users get the same keys from here. Values are Python numbers,
complex numbers and ``inf``; the writers at the edge
(:func:`ggopt.configs.files.jsonable`) turn complex into ``[re, im]`` and
non-finite numbers into null. The optimize result's document is
:meth:`ggopt.optimizers.OptimizeResult.document`.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from ggopt.core.analysis.evaluate import Evaluation, Mode
from ggopt.core.objectives import OBJECTIVES, get_objective
from ggopt.core.environment.units import Orbit, mode_figures, orbit_document

__all__ = ["modes_document", "mode_document", "forced_document", "objectives_document", "sweep_row_schema"]


def _row(a, i: int):
    return np.asarray(a)[i]


def _group_summary(ev: Evaluation, i: int) -> dict:
    """Per group of the evaluation: its stability and t_half (three-axis holds two)."""
    return {
        g.group: {
            "stable": bool(_row(ev.stable(group=g.group), i)),
            "stability": str(_row(ev.stability(group=g.group), i)),
            "t_half_orbits": float(_row(ev.t_half(group=g.group), i)),
        }
        for g in ev.groups
    }


def mode_document(m: Mode, orbit: Orbit | None = None) -> dict:
    """One mode: group, symmetry, eigenvalue, t_half, period, shape, zeta, omega_n, t_double.

    Parameters
    ----------
    m : Mode
        One mode of :meth:`Evaluation.modes`.
    orbit : Orbit, optional
        Also give ``si``: rates in 1/s and rad/s, times in s (docs/conventions.md, "Units").

    Returns
    -------
    dict
        ``group``, ``symmetry``, ``eigenvalue`` (per radian of orbit angle), ``t_half_orbits``,
        ``period_orbits``, ``oscillatory``, ``shape``, ``damping_ratio``, ``natural_frequency``
        (units of the orbit rate), ``t_double_orbits`` (None unless growing), ``near_real``.
    """
    doc = {"group": m.group, "symmetry": m.symmetry, "eigenvalue": m.eigenvalue,
           "t_half_orbits": m.t_half_orbits, "period_orbits": m.period_orbits,
           "oscillatory": m.oscillatory, "shape": m.shape}
    f = mode_figures(m.eigenvalue, orbit)
    doc.update({k: f[k] for k in ("damping_ratio", "natural_frequency", "t_double_orbits", "near_real")})
    if orbit is not None:
        td = f["t_double_orbits"]
        doc["si"] = dict(f["si"], t_half_s=m.t_half_orbits * orbit.period_s,
                         period_s=None if m.period_orbits is None else m.period_orbits * orbit.period_s,
                         t_double_s=None if td is None else td * orbit.period_s)
    return doc


def modes_document(ev: Evaluation, preset: str | None = None, start: str | None = None, i: int = 0, *,
                   orbit=None) -> dict:
    """The document of ``ggopt modes --format json`` for design ``i`` of an evaluation.

    Parameters
    ----------
    ev : Evaluation
        Evaluated with ``vectors=True`` for the mode shapes (else ``shape`` is None).
    preset : str, optional
        The preset's name, reported as given.
    start : str, optional
        The start point's label (e.g. ``A (reconstructed)``), reported as given.
    i : int
        Which design of the batch.
    orbit : ggopt.core.environment.units.Orbit, optional
        Also give each mode's times and rates in SI (``si``) and the orbit (``orbit``).

    Returns
    -------
    dict
        ``group``, ``preset``, ``start``, ``design`` (every key), ``stable``,
        ``stability``, ``t_half_orbits`` (inf unless stable), ``period_orbits``
        (of the least-damped mode; None if aperiodic), ``groups`` (per group:
        ``stable``, ``stability``, ``t_half_orbits``) and ``modes`` (least
        damped first, :func:`mode_document`). Units: docs/model.md section 5.
    """
    modes = ev.modes(i)
    doc = {
        "group": ev.group,
        "preset": preset,
        "start": start,
        "design": ev.design(i),
        "stable": bool(_row(ev.stable(), i)),
        "stability": str(_row(ev.stability(), i)),
        "t_half_orbits": float(_row(ev.t_half(), i)),
        "period_orbits": modes[0].period_orbits,
        "groups": _group_summary(ev, i),
        "modes": [mode_document(m, orbit) for m in modes],
    }
    if orbit is not None:
        doc["orbit"] = orbit_document(orbit)
    return doc


def forced_document(ev: Evaluation, preset: str | None = None, start: str | None = None, *,
                    eccentricity: float | None = None, i: int = 0) -> dict:
    """The document of ``ggopt forced --format json``: the steady pitch forced by eccentricity.

    Parameters
    ----------
    ev : Evaluation
        Of the longitudinal or three-axis group (the groups with forcing).
    preset : str, optional
        The preset's name, reported as given.
    start : str, optional
        The start point's label, reported as given.
    eccentricity : float, optional
        Also give ``eccentricity`` and ``amplitude_deg`` (amplitude * e in
        degrees, first order in e; docs/model.md section 3).
    i : int
        Which design of the batch.

    Returns
    -------
    dict
        ``group``, ``preset``, ``start``, ``design``, ``stable`` (pitch),
        ``amplitude_over_e`` and ``phase_deg`` per coordinate (theta, alpha,
        beta): q = amplitude e sin(orbit angle + phase). None where pitch is
        not asymptotically stable: there is no steady state.
    """
    resp = ev.forced
    stable = bool(_row(ev.stable(group=ev.pitch_group), i))  # the coupled system where pitch does not decouple
    amp = {c: (float(a) if stable else None) for c, a in zip(resp.coords, resp.amplitude[i])}
    ph = {c: (float(p) if stable else None) for c, p in zip(resp.coords, resp.phase_deg[i])}
    doc = {"group": ev.group, "preset": preset, "start": start, "design": ev.design(i),
           "stable": stable, "amplitude_over_e": amp, "phase_deg": ph}
    if eccentricity is not None:  # theta0 = (theta0/e) e, small angles
        doc.update(eccentricity=eccentricity,
                   amplitude_deg={c: (None if a is None else math.degrees(a * eccentricity)) for c, a in amp.items()})
    return doc


def objectives_document() -> list[dict]:
    """The document of ``ggopt objectives --format json``: the registry, in order.

    Returns
    -------
    list of dict
        ``name``, ``unit``, ``sense`` (``min`` or ``max``), ``groups``,
        ``parameter`` and ``description``; ``parameter`` is None, or the parameter ``NAME@VALUE`` sets as ``name``, ``unit``,
        ``meaning``, ``default`` (the plain name's value) and the valid range
        ``min <= value < max`` (docs/guide/objectives.md).
    """
    return [{"name": o.name, "unit": o.unit, "sense": o.sense, "groups": list(o.groups),
             "parameter": _parameter_document(o.parameter), "description": o.description}
            for o in OBJECTIVES.values()]


def _parameter_document(par) -> dict | None:
    if par is None:
        return None
    return {"name": par.name, "unit": par.unit, "meaning": par.meaning, "default": par.default,
            "min": par.lo, "max": par.hi}


def parameter_text(par) -> str:
    """An objective parameter as one short text: ``e=0.012 (0 <= e < 1)``; empty when there is none.

    Parameters
    ----------
    par : ggopt.core.objectives.Parameter or None
    """
    return "" if par is None else f"{par.name}={par.default:g} ({par.range_text})"


def sweep_row_schema(group: str, objectives: Iterable[str], spacecraft) -> list[dict]:
    """The columns of a sweep's rows: every design key (the description's order), then each objective.

    Parameters
    ----------
    group : str
        The sweep's group (each objective must apply to it).
    objectives : iterable of str
        Registry names, in column order.
    spacecraft : ggopt.core.spacecraft.Spacecraft
        Whose ``[parameters]`` are the design columns (unit, description).

    Returns
    -------
    list of dict
        Per column: ``name``, ``kind`` (``design`` or ``objective``),
        ``unit`` (the description's, docs/model.md section 4 for the paper's keys) and ``description``;
        every value is a float64 (``stable`` 0/1, t_half inf when unstable).
    """
    cols = [{"name": k, "kind": "design", "unit": p.unit, "description": p.description}
            for k, p in spacecraft.parameters.items()]
    for name in objectives:
        o = get_objective(name, group)
        cols.append({"name": o.name, "kind": "objective", "unit": o.unit, "description": o.description})
    return cols
