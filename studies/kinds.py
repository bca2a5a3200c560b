"""The kinds of batch study (modes, forced, sweep, optimize): their keys, fields and runners."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ggopt.core import evaluate
from ggopt.configs.documents import forced_document, modes_document
from ggopt.core.objectives import compute, objectives_for
from ggopt.core.spacecraft.params import GROUPS, suggest
from ggopt.configs.files import write_json



from typing import TYPE_CHECKING

from .expectations import BatchError

if TYPE_CHECKING:
    from .batch import Study


COMMON_KEYS = ("name", "kind", "description", "group", "preset", "start", "set", "expect")


@dataclass(frozen=True)
class Kind:
    """One kind of study.

    Attributes
    ----------
    name : str
    keys : tuple of str
        Its own keys, besides :data:`COMMON_KEYS`.
    groups : tuple of str
        The groups it applies to.
    prepare : callable(Study) -> object
        Validates the kind-specific keys (raising GGoptError) and returns what
        ``run`` needs. Called for every study before any runs.
    fields : callable(Study, prepared) -> set of str
        The measurable field names (lower case) for the expectations.
    run : callable(Study, prepared, Path) -> (dict, list of Path)
        Runs the study, writes its outputs in the folder, returns the
        measured values (field -> scalar) and the files written.
    description : str
    """

    name: str
    keys: tuple[str, ...]
    groups: tuple[str, ...]
    prepare: Callable
    fields: Callable
    run: Callable
    description: str


def _objective_fields(group: str) -> set[str]:
    return {o.name for o in objectives_for(group)}


def _design_fields(study: "Study") -> set[str]:
    return {k.lower() for k in study.resolved.spacecraft.keys}


def _measure_design(group: str, design: Mapping[str, float], spacecraft) -> dict[str, Any]:
    ev = evaluate(group, design, spacecraft=spacecraft)
    vals = {}
    for o in objectives_for(group):  # a description may lack the paper's blocks or forcing: those that apply
        try:
            vals.update(compute(ev, [o.name]))
        except ValueError:
            continue
    out: dict[str, Any] = {k: float(v[0]) for k, v in vals.items()}
    out["stable"] = bool(ev.stable()[0])
    out["stability"] = str(ev.stability()[0])
    out.update({k.lower(): float(design[k]) for k in spacecraft.keys})
    return out


# -- modes ------------------------------------------------------------------

_MODES_FIELDS = {"t_half_orbits", "period_orbits", "stability", "n_modes"}


def _modes_prepare(study: "Study") -> None:
    return None


def _modes_fields(study: "Study", prepared) -> set[str]:
    return _objective_fields(study.group) | _design_fields(study) | _MODES_FIELDS


def _modes_run(study: "Study", prepared, folder: Path):
    r = study.resolved
    ev = evaluate(study.group, r.design, vectors=True, spacecraft=r.spacecraft)
    doc = modes_document(ev, r.preset, study.start_label)
    path = write_json(folder / "modes.json", doc)
    measured = _measure_design(study.group, r.design, r.spacecraft)
    measured.update({"t_half_orbits": doc["t_half_orbits"], "period_orbits": doc["period_orbits"],
                     "n_modes": len(doc["modes"])})
    return measured, [path]


# -- forced -----------------------------------------------------------------

def _forced_fields(study: "Study", prepared) -> set[str]:
    r = study.resolved
    coords = evaluate(study.group, r.design, spacecraft=r.spacecraft).forced.coords
    return (_objective_fields(study.group) | _design_fields(study) | {"stability"}
            | {f"amplitude_{c}" for c in coords} | {f"phase_{c}" for c in coords})


def _forced_run(study: "Study", prepared, folder: Path):
    r = study.resolved
    ev = evaluate(study.group, r.design, spacecraft=r.spacecraft)
    doc = forced_document(ev, r.preset, study.start_label)
    amp, ph = doc["amplitude_over_e"], doc["phase_deg"]
    path = write_json(folder / "forced.json", doc)
    measured = _measure_design(study.group, r.design, r.spacecraft)
    measured.update({f"amplitude_{c}": v for c, v in amp.items()})
    measured.update({f"phase_{c}": v for c, v in ph.items()})
    return measured, [path]


# -- sweep ------------------------------------------------------------------

_SWEEP_KEYS = ("grid", "list", "random", "seed", "bounds", "objectives", "format")
_AGGREGATES = ("min", "max", "mean")


def _sweep_prepare(study: "Study"):
    from ggopt.studies import SweepSpec

    data = {k: v for k, v in study.table.items() if k in _SWEEP_KEYS and k != "format"}
    data["group"] = study.group
    for k in ("preset", "start"):
        if study.table.get(k) is not None:
            data[k] = study.table[k]
    data["set"] = dict(study.sets)
    fmt = study.table.get("format", "csv")
    if fmt not in ("csv", "parquet"):
        raise BatchError(f"format = {fmt!r} is not valid; valid: csv, parquet")
    spec = SweepSpec.from_study(data, source="kind sweep", base_dir=study.base_dir)
    return spec, fmt


def _sweep_fields(study: "Study", prepared) -> set[str]:
    spec, _ = prepared
    cols = [c.lower() for c in spec.columns]
    return {"rows"} | {f"{a}({c})" for a in _AGGREGATES for c in cols}


def _sweep_run(study: "Study", prepared, folder: Path):
    from ggopt.studies import SweepStateError, discard_state, run_sweep

    spec, fmt = prepared
    path = folder / f"sweep.{fmt}"
    try:  # the study's folder is the batch's own: continue a killed run's sweep, or start it over
        result = run_sweep(spec, path, resume=True)
    except SweepStateError:
        discard_state(path)
        result = run_sweep(spec, path)
    wanted = {e.field for e in study.expectations if "(" in e.field}
    canon = {c.lower(): c for c in spec.columns}
    columns = sorted({canon[f[f.index("(") + 1:-1]] for f in wanted})
    if fmt == "csv":
        import pyarrow.csv as pacsv

        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(include_columns=columns))
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(path, columns=columns)
    measured: dict[str, Any] = {"rows": int(result.rows)}
    for c in columns:
        x = np.asarray(table.column(c).to_numpy(zero_copy_only=False), dtype=float)
        measured[f"min({c.lower()})"] = float(np.min(x)) if x.size else None
        measured[f"max({c.lower()})"] = float(np.max(x)) if x.size else None
        measured[f"mean({c.lower()})"] = float(np.mean(x)) if x.size else None
    return measured, [result.path]


# -- optimize ---------------------------------------------------------------

_OPTIMIZE_KEYS = ("method", "objective", "constraint", "free", "bounds", "tie", "max_evals", "max_iter",
                  "max_time", "seed")
_OPTIMIZE_FIELDS = {"objective", "t_half_orbits", "success", "status", "evaluations", "iterations"}


def _strings(value: Any, key: str, sep: str | None = None) -> list[str]:
    """A list of strings from a string (split on ``sep``) or a list of strings."""
    if value is None:
        return []
    if isinstance(value, str):
        return [v.strip() for v in value.split(sep)] if sep else [value]
    if isinstance(value, list) and all(isinstance(v, str) for v in value):
        return list(value)
    raise BatchError(f"'{key}' must be a string or a list of strings, got {value!r}")


def _count(table: Mapping, key: str, minimum: int = 1) -> int | None:
    v = table.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
        raise BatchError(f"{key} = {v!r} is out of range; valid: an integer >= {minimum}")
    return v


def _optimize_prepare(study: "Study"):
    from ggopt.optimizers import Problem, get_method
    from ggopt.optimizers.text import parse_bounds, parse_constraint, parse_tie

    t = study.table
    bounds = t.get("bounds")
    if isinstance(bounds, Mapping):
        typed = {}
        for k, v in bounds.items():
            if (not isinstance(v, list) or len(v) != 2
                    or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
                raise BatchError(f"bounds.{k} = {v!r} is not valid; valid: [LO, HI] numbers")
            typed[k] = (float(v[0]), float(v[1]))
        bounds = typed
    else:
        bounds = {k: (lo, hi) for k, lo, hi in (parse_bounds(b) for b in _strings(bounds, "bounds"))} or None
    free = [k for k in _strings(t.get("free"), "free", ",") if k] or None
    objective = t.get("objective", "t_half")
    if not isinstance(objective, str):
        raise BatchError(f"objective = {objective!r} must be a string, e.g. \"t_half\"")
    method = t.get("method", "steepest-descent")
    if not isinstance(method, str):
        raise BatchError(f"method = {method!r} must be a string, e.g. \"steepest-descent\"")
    get_method(method)
    max_time = t.get("max_time")
    if max_time is not None and (isinstance(max_time, bool) or not isinstance(max_time, (int, float))
                                 or not (0 < max_time < math.inf)):
        raise BatchError(f"max_time = {max_time!r} is out of range; valid: seconds > 0")
    seed = t.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise BatchError(f"seed = {seed!r} is out of range; valid: an integer >= 0")
    problem = Problem(study.group, t.get("preset"), study.sets, start=t.get("start"),
                      objective=objective,
                      constraints=[parse_constraint(c) for c in _strings(t.get("constraint"), "constraint")],
                      free=free, bounds=bounds, ties=[parse_tie(x) for x in _strings(t.get("tie"), "tie")])
    budget = {"max_evals": _count(t, "max_evals"), "max_iter": _count(t, "max_iter"),
              "max_time": None if max_time is None else float(max_time), "seed": seed}
    return problem, method, budget


def _optimize_fields(study: "Study", prepared) -> set[str]:
    return _objective_fields(study.group) | _design_fields(study) | _OPTIMIZE_FIELDS | {"stability"}


def _optimize_run(study: "Study", prepared, folder: Path):
    from ggopt.optimizers import minimize
    from ggopt.optimizers.result import STATUS

    problem, method, budget = prepared
    history = folder / "history.csv"
    result = minimize(problem, method, history=history, **budget)
    path = write_json(folder / "result.json", result.document())
    if STATUS.get(int(result.status)) == "interrupted":
        # The optimizer turns Ctrl-C into "best point so far"; in a batch (a CI gate) an interrupted
        # study must not pass as a normal one: stop the batch (exit 130, or 143 for SIGTERM), its files are complete.
        from ggopt.core.errors import Interrupted

        raise Interrupted(result.get("signal") or 2, f"study {study.name} was cut short; its files are complete")
    measured = _measure_design(study.group, result.design, problem.spacecraft)
    measured.update({"objective": result.objective_value, "t_half_orbits": result.t_half,
                     "success": bool(result.success), "status": int(result.status),
                     "evaluations": int(result.evaluations), "iterations": int(result.iterations)})
    files = [path] + ([history] if history.exists() else [])
    return measured, files


# -- pareto -----------------------------------------------------------------

_PARETO_KEYS = ("objectives", "constraint", "free", "bounds", "points", "resolution", "seed", "evals_per_point",
                "anchor_evals", "at")
_PARETO_FIELDS = {"hypervolume", "n_points", "evaluations", "f1_at", "n_dropped", "n_budget"}


def _pareto_prepare(study: "Study"):
    t = study.table
    names = _strings(t.get("objectives", "t_half,forced_pitch"), "objectives", ",")
    at = t.get("at")
    if at is not None and (isinstance(at, bool) or not isinstance(at, (int, float)) or not math.isfinite(at)):
        raise BatchError(f"at = {at!r} is out of range; valid: a finite number (a level of the second objective)")
    seed = t.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise BatchError(f"seed = {seed!r} is out of range; valid: an integer >= 0")
    kw = {"objectives": names, "start": t.get("start"), "preset": t.get("preset"), "sets": study.sets,
          "constraints": _strings(t.get("constraint"), "constraint"),
          "free": _strings(t.get("free"), "free", ",") or None, "bounds": _strings(t.get("bounds"), "bounds") or None,
          "seed": seed}
    from ggopt.optimizers.pareto import DEFAULT_LEVEL_EVALS, DEFAULT_POINTS, DEFAULT_RESOLUTION

    for key, default in (("points", DEFAULT_POINTS), ("evals_per_point", DEFAULT_LEVEL_EVALS), ("anchor_evals", None)):
        kw[key] = _count(t, key, 2) or default
    res = t.get("resolution", DEFAULT_RESOLUTION)
    if isinstance(res, bool) or not isinstance(res, (int, float)) or not (math.isfinite(res) and res > 0):
        raise BatchError(f"resolution = {res!r} is out of range; valid: a number > 0 (normalized objective space)")
    kw["resolution"] = float(res)
    return kw, (None if at is None else float(at))


def _pareto_fields(study: "Study", prepared) -> set[str]:
    return set(_PARETO_FIELDS)


def _pareto_run(study: "Study", prepared, folder: Path):
    from ggopt.optimizers.pareto import best_at, pareto_front

    kw, at = prepared
    front = pareto_front(study.group, **kw)
    path = write_json(folder / "front.json", front.document())
    # f1_at: the least first objective with the second <= at, one more solve warm-started from the front
    f1_at = math.inf
    if at is not None and front.points:
        f1_at = best_at(front, at, start=kw["start"], preset=kw["preset"], sets=kw["sets"],
                        constraints=kw["constraints"], free=kw["free"], bounds=kw["bounds"], seed=kw["seed"],
                        max_evals=kw["evals_per_point"])
    measured = {"hypervolume": front.hypervolume, "n_points": len(front.points), "evaluations": front.evaluations,
                "f1_at": f1_at, "n_dropped": len(front.dropped), "n_budget": sum(not p.converged for p in front.points)}
    return measured, [path]


KINDS: dict[str, Kind] = {
    k.name: k
    for k in (
        Kind("modes", (), GROUPS, _modes_prepare, _modes_fields, _modes_run,
             "the characteristic modes of one design (as ggopt modes); writes modes.json"),
        Kind("forced", (), ("longitudinal", "three-axis"), _modes_prepare, _forced_fields, _forced_run,
             "the steady pitch oscillation forced by eccentricity (as ggopt forced); writes forced.json"),
        Kind("sweep", _SWEEP_KEYS, GROUPS, _sweep_prepare, _sweep_fields, _sweep_run,
             "a parameter study (as ggopt sweep); writes sweep.csv or sweep.parquet"),
        Kind("optimize", _OPTIMIZE_KEYS, GROUPS, _optimize_prepare, _optimize_fields, _optimize_run,
             "an optimization (as ggopt optimize); writes result.json and history.csv"),
        Kind("pareto", _PARETO_KEYS, GROUPS, _pareto_prepare, _pareto_fields, _pareto_run,
             "a Pareto front of two objectives (as ggopt pareto); writes front.json; f1_at is the best first "
             "objective with the second <= at (one more solve)"),
    )
}


def get_kind(name: str) -> Kind:
    """Look a kind up by name (case-insensitive)."""
    key = str(name).strip().lower()
    if key not in KINDS:
        raise BatchError(f"unknown kind '{name}'{suggest(key, KINDS)}; valid: {', '.join(KINDS)}")
    return KINDS[key]


# ---------------------------------------------------------------------------
# Parsing and validating a whole file
# ---------------------------------------------------------------------------

