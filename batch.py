"""Batches of design studies with expectations, for gating CI on a design.

The library behind ``ggopt batch``::

    from ggopt.batch import load_batch, run_batch
    batch = load_batch("configs/ci.toml")       # validates the whole file first
    summary = run_batch(batch, "out/ci")        # writes summary.json, summary.csv
    summary.ok, summary.exit_code               # True, 0

A batch file is TOML with an array of ``[[study]]`` tables::

    [[study]]
    name = "lateral-from-A"            # unique; names the study's output folder
    kind = "modes"                     # modes | forced | sweep | optimize
    group = "lateral"
    preset = "etkin-lateral"           # optional, as on the command line
    start = "A"                        # optional
    set = { gamma2 = 0.73 }            # optional overrides (or ["gamma2=0.73"])
    expect = ["t_half <= 0.5", "stable == true"]

Kind-specific keys mirror the command's options (see :data:`KINDS`).

Expectations are ``FIELD OP VALUE`` with OP one of ``<=``, ``>=``, ``==``; an
``==`` on a number may carry an absolute tolerance, ``"t_half == 0.4680 +- 5e-4"``
(``±`` works too). FIELD is an objective of the registry (evaluated at the
study's design; for ``optimize`` at the best design), a result field of the
kind (``stability``, ``t_half_orbits``, ``success``, ``iterations``...), a
design key, or for ``sweep`` an aggregate ``min(NAME)``, ``max(NAME)``,
``mean(NAME)`` of an output column, or ``rows``. Values are numbers, ``inf``,
``true``/``false`` or a word (``stability == stable``). Field names are
case-insensitive.

Every problem with the file -- a TOML syntax error (with its line), an unknown
key (named, with the nearest valid one), a bad value, an unknown field in an
expectation -- raises :class:`BatchError` before anything runs.
"""

from __future__ import annotations

import csv
import io
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ggopt import __version__
from ggopt.configs import config_path, read_toml, resolve_design
from ggopt.core.errors import GGoptError
from ggopt.core import evaluate
from ggopt.core.objectives import compute, objectives_for
from ggopt.core.params import GROUPS, KEYS, check_group, suggest
from ggopt.files import ensure_dir, write_json, write_text_atomic

__all__ = [
    "BatchError",
    "Expectation",
    "Study",
    "Batch",
    "StudyResult",
    "BatchSummary",
    "Kind",
    "KINDS",
    "COMMON_KEYS",
    "parse_expectation",
    "load_batch",
    "parse_batch",
    "run_batch",
]


class BatchError(GGoptError, ValueError):
    """An invalid batch file: syntax, an unknown key, a bad value or expectation."""


# ---------------------------------------------------------------------------
# Expectations
# ---------------------------------------------------------------------------

OPERATORS = ("<=", ">=", "==")

_EXPECT = re.compile(
    r"^\s*(?P<field>[A-Za-z_][A-Za-z0-9_]*(?:\s*\(\s*[A-Za-z_][A-Za-z0-9_]*\s*\))?)\s*"
    r"(?P<op><=|>=|==|=<|=>|<|>|!=|=)\s*"
    r"(?P<value>\"[^\"]*\"|'[^']*'|[^\s<>=!]\S*)"
    r"(?:\s*(?:\+-|\+/-|±)\s*(?P<tol>[^\s]+))?\s*$"
)


@dataclass(frozen=True)
class Expectation:
    """One check of a measured value: ``field op value [+- tolerance]``.

    Attributes
    ----------
    text : str
        As written in the file.
    field : str
        The canonical field name, e.g. ``t_half`` or ``min(t_half)``.
    op : {"<=", ">=", "=="}
    value : float, bool or str
    tolerance : float
        Absolute, for ``==`` on numbers (0 for exact).
    """

    text: str
    field: str
    op: str
    value: float | bool | str
    tolerance: float = 0.0

    def check(self, measured: Any) -> bool:
        """True when ``measured`` satisfies the expectation (None and NaN never do)."""
        if measured is None:
            return False
        if isinstance(self.value, bool):
            if isinstance(measured, str):
                return False
            return bool(measured) == self.value if self.op == "==" else False
        if isinstance(self.value, str):
            return str(measured).lower() == self.value.lower()
        if isinstance(measured, str):
            return False
        x = float(measured)
        if math.isnan(x):
            return False
        if self.op == "<=":
            return x <= self.value
        if self.op == ">=":
            return x >= self.value
        if math.isinf(self.value) or self.tolerance == 0:
            return x == self.value
        return abs(x - self.value) <= self.tolerance


def _value(text: str, where: str) -> float | bool | str:
    t = text.strip()
    if t[:1] in "\"'" and t[-1:] == t[:1] and len(t) >= 2:
        return t[1:-1]
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        x = float(t)
    except ValueError:
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_-]*", t):
            return t
        raise BatchError(f"{where}: value '{text}' is not a number, true/false or a word") from None
    if math.isnan(x):
        raise BatchError(f"{where}: value '{text}' is not a number; valid: a finite number or inf")
    return x


def parse_expectation(text: str, where: str = "expect") -> Expectation:
    """Parse ``"FIELD OP VALUE [+- TOL]"`` (the field is checked later, per kind).

    Parameters
    ----------
    text : str
        The expectation, e.g. ``"t_half == 0.468 +- 0.001"``.
    where : str
        Where it comes from, for the error message (``"study 'x': expect"``).

    Raises
    ------
    BatchError
        Naming the expectation and what is wrong with it.
    """
    if not isinstance(text, str):
        raise BatchError(f"{where}: each expectation must be a string like \"t_half <= 0.5\", got {text!r}")
    m = _EXPECT.match(text)
    if not m:
        raise BatchError(f"{where}: malformed expectation '{text}'; expected FIELD OP VALUE with OP one of "
                         f"{', '.join(OPERATORS)}, e.g. \"t_half <= 0.5\" or \"t_half == 0.468 +- 0.001\"")
    op = m["op"]
    if op not in OPERATORS:
        raise BatchError(f"{where}: operator '{op}' in '{text}' is not supported; valid: {', '.join(OPERATORS)}")
    fld = re.sub(r"\s+", "", m["field"]).lower()
    value = _value(m["value"], f"{where} '{text}'")
    tol = 0.0
    if m["tol"] is not None:
        if op != "==" or isinstance(value, (bool, str)):
            raise BatchError(f"{where}: a tolerance (+-) goes with '==' on a number, not in '{text}'")
        try:
            tol = float(m["tol"])
        except ValueError:
            raise BatchError(f"{where}: tolerance '{m['tol']}' in '{text}' is not a number") from None
        if not (math.isfinite(tol) and tol >= 0):
            raise BatchError(f"{where}: tolerance {m['tol']} in '{text}' is out of range; valid: >= 0 and finite")
    if isinstance(value, (bool, str)) and op != "==":
        raise BatchError(f"{where}: '{op}' needs a number in '{text}'; true/false and words go with '=='")
    return Expectation(text, fld, op, value, tol)


# ---------------------------------------------------------------------------
# Kinds
# ---------------------------------------------------------------------------

#: Keys every study may have.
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


def _design_fields() -> set[str]:
    return {k.lower() for k in KEYS}


def _measure_design(group: str, design: Mapping[str, float]) -> dict[str, Any]:
    ev = evaluate(group, design)
    vals = compute(ev, [o.name for o in objectives_for(group)])
    out: dict[str, Any] = {k: float(v[0]) for k, v in vals.items()}
    out["stable"] = bool(ev.stable()[0])
    out["stability"] = str(ev.stability()[0])
    out.update({k.lower(): float(design[k]) for k in KEYS})
    return out


# -- modes ------------------------------------------------------------------

_MODES_FIELDS = {"t_half_orbits", "period_orbits", "stability", "n_modes"}


def _modes_prepare(study: "Study") -> None:
    return None


def _modes_fields(study: "Study", prepared) -> set[str]:
    return _objective_fields(study.group) | _design_fields() | _MODES_FIELDS


def _modes_document(ev, preset: str, start: str | None) -> dict:
    """The same fields as ``ggopt modes --format json``."""
    modes = ev.modes(0)
    return {
        "group": ev.group,
        "preset": preset,
        "start": start,
        "design": ev.design(0),
        "stable": bool(ev.stable()[0]),
        "stability": ev.stability()[0],
        "t_half_orbits": float(ev.t_half()[0]),
        "period_orbits": modes[0].period_orbits,
        "modes": [
            {"group": m.group, "symmetry": m.symmetry, "eigenvalue": m.eigenvalue,
             "t_half_orbits": m.t_half_orbits, "period_orbits": m.period_orbits,
             "oscillatory": m.oscillatory, "shape": m.shape}
            for m in modes
        ],
    }


def _modes_run(study: "Study", prepared, folder: Path):
    r = study.resolved
    ev = evaluate(study.group, r.design, vectors=True)
    doc = _modes_document(ev, r.preset, study.start_label)
    path = write_json(folder / "modes.json", doc)
    measured = _measure_design(study.group, r.design)
    measured.update({"t_half_orbits": doc["t_half_orbits"], "period_orbits": doc["period_orbits"],
                     "n_modes": len(doc["modes"])})
    return measured, [path]


# -- forced -----------------------------------------------------------------

def _forced_fields(study: "Study", prepared) -> set[str]:
    coords = ("theta", "alpha", "beta")
    return (_objective_fields(study.group) | _design_fields() | {"stability"}
            | {f"amplitude_{c}" for c in coords} | {f"phase_{c}" for c in coords})


def _forced_run(study: "Study", prepared, folder: Path):
    r = study.resolved
    ev = evaluate(study.group, r.design)
    resp = ev.forced
    stable = bool(ev.stable(group="longitudinal")[0])
    amp = {c: (float(a) if stable else None) for c, a in zip(resp.coords, resp.amplitude[0])}
    ph = {c: (float(p) if stable else None) for c, p in zip(resp.coords, resp.phase_deg[0])}
    doc = {"group": study.group, "preset": r.preset, "start": study.start_label, "design": r.design,
           "stable": stable, "amplitude_over_e": amp, "phase_deg": ph}
    path = write_json(folder / "forced.json", doc)
    measured = _measure_design(study.group, r.design)
    measured.update({f"amplitude_{c}": v for c, v in amp.items()})
    measured.update({f"phase_{c}": v for c, v in ph.items()})
    return measured, [path]


# -- sweep ------------------------------------------------------------------

_SWEEP_KEYS = ("grid", "list", "random", "seed", "bounds", "objectives", "format")
_AGGREGATES = ("min", "max", "mean")


def _sweep_prepare(study: "Study"):
    from ggopt.sweep import SweepSpec

    data = {k: v for k, v in study.table.items() if k in _SWEEP_KEYS and k != "format"}
    data["group"] = study.group
    for k in ("preset", "start"):
        if study.table.get(k) is not None:
            data[k] = study.table[k]
    data["set"] = [f"{k}={v!r}" for k, v in study.sets]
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
    from ggopt.sweep import SweepStateError, discard_state, run_sweep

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

    t = study.table
    bounds = t.get("bounds")
    if isinstance(bounds, Mapping):
        pairs = []
        for k, v in bounds.items():
            if (not isinstance(v, list) or len(v) != 2
                    or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
                raise BatchError(f"bounds.{k} = {v!r} is not valid; valid: [LO, HI] numbers")
            pairs.append(f"{k}={float(v[0])!r}:{float(v[1])!r}")
        bounds = pairs
    else:
        bounds = _strings(bounds, "bounds") or None
    free = _strings(t.get("free"), "free", ",") or None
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
    problem = Problem(study.group, start=t.get("start"), preset=t.get("preset"), sets=study.sets,
                      objective=objective, constraints=_strings(t.get("constraint"), "constraint"),
                      free=free, bounds=bounds, ties=_strings(t.get("tie"), "tie"))
    budget = {"max_evals": _count(t, "max_evals"), "max_iter": _count(t, "max_iter"),
              "max_time": None if max_time is None else float(max_time), "seed": seed}
    return problem, method, budget


def _optimize_fields(study: "Study", prepared) -> set[str]:
    return _objective_fields(study.group) | _design_fields() | _OPTIMIZE_FIELDS | {"stability"}


def _optimize_run(study: "Study", prepared, folder: Path):
    from ggopt.optimizers import minimize
    from ggopt.optimizers.result import STATUS

    problem, method, budget = prepared
    history = folder / "history.csv"
    result = minimize(problem, method, history=history, **budget)
    path = write_json(folder / "result.json", result.document())
    if STATUS.get(int(result.status)) == "interrupted":
        # The optimizer turns Ctrl-C into "best point so far"; in a batch (a CI gate) an interrupted
        # study must not pass as a normal one: stop the batch (exit 130), its files are complete.
        raise KeyboardInterrupt
    measured = _measure_design(study.group, result.design)
    measured.update({"objective": result.objective_value, "t_half_orbits": result.t_half,
                     "success": bool(result.success), "status": int(result.status),
                     "evaluations": int(result.evaluations), "iterations": int(result.iterations)})
    files = [path] + ([history] if history.exists() else [])
    return measured, files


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

_NAME = re.compile(r"^[^\W_][\w.-]*$")  # letters of any script, digits, . _ -; a letter or digit first


@dataclass
class Study:
    """One validated study of a batch.

    Attributes
    ----------
    index : int
        1-based position in the file.
    name, kind, group : str
    table : dict
        The raw TOML table.
    resolved : ggopt.configs.ResolvedDesign
        The study's design (preset, start, set), validated.
    sets : list of (str, float)
    expectations : list of Expectation
    prepared : object
        What the kind's ``prepare`` returned.
    base_dir : Path
        The batch file's folder (relative paths in the study are from here).
    """

    index: int
    name: str
    kind: str
    group: str
    table: dict
    resolved: Any
    sets: list
    expectations: list
    prepared: Any
    base_dir: Path
    description: str = ""

    @property
    def start_label(self) -> str | None:
        """The start point's name, marked when it is reconstructed."""
        return self.resolved.start_label


@dataclass
class Batch:
    """A validated batch file."""

    path: Path
    description: str
    studies: list[Study]


def _sets(value: Any, where: str) -> list[tuple[str, float]]:
    if value is None:
        return []
    if isinstance(value, Mapping):
        out = []
        for k, v in value.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise BatchError(f"{where}: set.{k} = {v!r} is not a number")
            out.append((k, float(v)))
        return out
    if isinstance(value, list) and all(isinstance(x, str) for x in value):
        from ggopt.configs import parse_set
        from ggopt.configs import check_unique_sets

        check_unique_sets(value, f"{where}: set")
        return [parse_set(x) for x in value]
    raise BatchError(f"{where}: 'set' must be a table {{ key = number }} or a list of \"KEY=VALUE\"")


def _text(table: Mapping, key: str, where: str, required: bool = False) -> str | None:
    v = table.get(key)
    if v is None:
        if required:
            raise BatchError(f"{where}: '{key}' is required")
        return None
    if not isinstance(v, str):
        raise BatchError(f"{where}: '{key}' must be a string, got {v!r}")
    return v


def _study(index: int, table: Any, base_dir: Path, source: str) -> Study:
    where = f"{source}: study #{index}"
    if not isinstance(table, Mapping):
        raise BatchError(f"{where}: each [[study]] must be a table")
    name = _text(table, "name", where, required=True)
    if not _NAME.match(name):
        raise BatchError(f"{where}: name '{name}' is not valid; valid: letters, digits, '.', '_', '-', "
                         "starting with a letter or digit (it names the output folder)")
    if name.lower() in ("summary.json", "summary.csv"):
        raise BatchError(f"{where}: name '{name}' is reserved for the batch's own summary; choose another")
    where = f"{source}: study '{name}'"
    try:
        kind = get_kind(_text(table, "kind", where, required=True) or "")
    except BatchError as exc:
        msg = str(exc)
        raise BatchError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    allowed = COMMON_KEYS + kind.keys
    for key in table:
        if key not in allowed:
            raise BatchError(f"{where}: unknown key '{key}'{suggest(key, allowed)}; "
                             f"valid for kind {kind.name}: {', '.join(allowed)}")
    group = _text(table, "group", where, required=True)
    try:
        check_group(group)
        if group not in kind.groups:
            raise BatchError(f"group '{group}' does not apply to kind {kind.name}; valid: {', '.join(kind.groups)}")
        sets = _sets(table.get("set"), where)
        resolved = resolve_design(group, _text(table, "preset", where), _text(table, "start", where), sets)
        expect = table.get("expect", [])
        if isinstance(expect, str):
            expect = [expect]
        if not isinstance(expect, list):
            raise BatchError(f"'expect' must be a list of strings like \"t_half <= 0.5\", got {expect!r}")
        expectations = [parse_expectation(e, "expect") for e in expect]
        study = Study(index, name, kind.name, group, dict(table), resolved, sets, expectations, None, base_dir,
                      str(table.get("description", "")))
        study.prepared = kind.prepare(study)
        fields = kind.fields(study, study.prepared)
        for e in expectations:
            if e.field not in fields:
                raise BatchError(
                    f"expectation '{e.text}': unknown field '{e.field}'{suggest(e.field, fields)}; "
                    f"valid for kind {kind.name}, group {group}: {', '.join(sorted(fields))}")
    except GGoptError as exc:
        msg = str(exc)
        raise BatchError(msg if msg.startswith(where) else f"{where}: {msg}") from None
    return study


def parse_batch(data: Mapping, source: str = "batch", base_dir: str | Path = ".") -> Batch:
    """Validate a parsed batch table (every study) and return the :class:`Batch`.

    Parameters
    ----------
    data : mapping
        The parsed TOML: ``description`` and a list of ``study`` tables.
    source : str
        The file's name, for error messages.
    base_dir : str or Path
        The folder that relative paths in the studies (a sweep's ``list``) are relative to.

    Raises
    ------
    BatchError
        An unknown key by name, a bad value, a duplicate study name.
    """
    for key in data:
        if key not in ("description", "study"):
            raise BatchError(f"{source}: unknown top-level key '{key}'{suggest(key, ('description', 'study'))}; "
                             "valid: description, study (as [[study]] tables)")
    studies = data.get("study")
    if not isinstance(studies, list) or not studies:
        raise BatchError(f"{source}: no studies; add at least one [[study]] table")
    out, seen = [], set()
    for i, table in enumerate(studies, 1):
        s = _study(i, table, Path(base_dir), source)
        if s.name in seen:
            raise BatchError(f"{source}: study name '{s.name}' is used twice; names must be unique")
        seen.add(s.name)
        out.append(s)
    return Batch(Path(source), str(data.get("description", "")), out)


def load_batch(path: str | Path) -> Batch:
    """Read and validate a batch file: a path, or the name of a shipped one (``ci``).

    Raises
    ------
    BatchError, ConfigError
        A missing file, a TOML syntax error (with its line and column), an
        unknown key, a bad value: before any study runs.
    """
    path = Path(path)
    if not path.is_file() and path.suffix == "" and config_path(f"{path.name}.toml").is_file():
        path = config_path(f"{path.name}.toml")  # a shipped batch by name: ``ggopt batch ci``
    elif path.is_dir():
        raise BatchError(f"batch file '{path}' is a directory; valid: a FILE.toml, or a shipped name (ci)")
    elif not path.exists():
        raise BatchError(f"batch file not found: {path}; valid: a FILE.toml, or a shipped name (ci)")
    data = read_toml(path)
    batch = parse_batch(data, str(path), path.parent)
    batch.path = path
    return batch


# ---------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------


@dataclass
class StudyResult:
    """The outcome of one study.

    Attributes
    ----------
    status : {"passed", "failed", "error"}
        passed: every expectation holds; failed: one does not; error: the
        study could not run (``message`` says why).
    checks : list of (Expectation, measured, holds)
    measured : dict
    outputs : list of Path
    elapsed : float
        Seconds.
    """

    study: Study
    status: str
    checks: list
    measured: dict
    outputs: list
    elapsed: float
    message: str = ""


@dataclass
class BatchSummary:
    """The outcome of a batch, as written to summary.json and summary.csv."""

    batch: Batch
    out: Path
    results: list[StudyResult]
    elapsed: float
    files: list[Path] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every study passed."""
        return all(r.status == "passed" for r in self.results)

    @property
    def exit_code(self) -> int:
        """0 when every expectation holds, 1 otherwise."""
        return 0 if self.ok else 1

    def counts(self) -> dict[str, int]:
        return {s: sum(r.status == s for r in self.results) for s in ("passed", "failed", "error")}

    def document(self) -> dict:
        """The content of summary.json."""
        return {
            "file": str(self.batch.path),
            "description": self.batch.description,
            "ggopt_version": __version__,
            "ok": self.ok,
            "exit_code": self.exit_code,
            "counts": self.counts(),
            "elapsed_s": self.elapsed,
            "studies": [
                {
                    "name": r.study.name,
                    "kind": r.study.kind,
                    "group": r.study.group,
                    "preset": r.study.resolved.preset,
                    "start": r.study.start_label,
                    "status": r.status,
                    "message": r.message,
                    "elapsed_s": r.elapsed,
                    "expectations": [
                        {"expect": e.text, "field": e.field, "op": e.op, "value": e.value,
                         "tolerance": e.tolerance, "measured": m, "holds": ok}
                        for e, m, ok in r.checks
                    ],
                    "measured": r.measured,
                    "outputs": [_rel(p, self.out) for p in r.outputs],
                }
                for r in self.results
            ],
        }

    def csv_text(self) -> str:
        """The content of summary.csv: one row per expectation (one per study without any)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["name", "kind", "group", "status", "expectation", "measured", "holds", "elapsed_s", "message"])
        for r in self.results:
            rows = r.checks or [(None, None, None)]
            for e, m, ok in rows:
                w.writerow([r.study.name, r.study.kind, r.study.group, r.status, e.text if e else "",
                            _cell(m), "" if ok is None else str(ok).lower(), repr(float(r.elapsed)), r.message])
        return buf.getvalue()


def _rel(p: Path, root: Path) -> str:
    try:
        return str(Path(p).relative_to(root))
    except ValueError:
        return str(p)


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)
    return str(v)


def run_study(study: Study, out: Path) -> StudyResult:
    """Run one validated study; its outputs go to ``out/<name>/``."""
    t0 = time.perf_counter()
    folder = out / study.name
    try:
        folder.mkdir(parents=True, exist_ok=True)
        measured, outputs = KINDS[study.kind].run(study, study.prepared, folder)
    except (GGoptError, OSError, ArithmeticError, ValueError, RuntimeError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        checks = [(e, None, False) for e in study.expectations]
        return StudyResult(study, "error", checks, {}, [], time.perf_counter() - t0, msg)
    measured = {k: _scalar(v) for k, v in measured.items()}
    checks = [(e, measured.get(e.field), e.check(measured.get(e.field))) for e in study.expectations]
    status = "passed" if all(ok for _, _, ok in checks) else "failed"
    return StudyResult(study, status, checks, measured, outputs, time.perf_counter() - t0)


def _scalar(v: Any) -> Any:
    if isinstance(v, (np.bool_, bool)):
        return bool(v)
    if isinstance(v, (np.integer, int)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        return float(v)
    return v


def run_batch(batch: Batch, out: str | Path, progress: Callable[[StudyResult], None] | None = None
              ) -> BatchSummary:
    """Run every study of a validated batch and write the summaries.

    Parameters
    ----------
    batch : Batch
        From :func:`load_batch` (already validated).
    out : str or Path
        The output folder: ``summary.json``, ``summary.csv`` and one folder per study.
    progress : callable(StudyResult), optional
        Called after each study.

    Returns
    -------
    BatchSummary
        ``exit_code`` 0 when every expectation holds, else 1.
    """
    t0 = time.perf_counter()
    out = ensure_dir(out, BatchError)
    results = []
    for study in batch.studies:
        r = run_study(study, out)
        results.append(r)
        if progress:
            progress(r)
    summary = BatchSummary(batch, out, results, time.perf_counter() - t0)
    summary.files.append(write_json(out / "summary.json", summary.document()))
    summary.files.append(write_text_atomic(out / "summary.csv", summary.csv_text()))
    return summary
