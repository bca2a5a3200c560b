"""Batches of design studies with expectations, for gating CI on a design."""

from __future__ import annotations

import csv
import io
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ggopt import __version__
from ggopt.configs import config_path, read_toml, resolve_design
from ggopt.core.errors import GGoptError
from ggopt.core.spacecraft.params import check_group, suggest
from ggopt.configs.files import ensure_dir, versions, write_json, write_text_atomic



from .expectations import BatchError, Expectation, parse_expectation
from .kinds import COMMON_KEYS, KINDS, Kind, get_kind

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


def _sets(value: Any, where: str, table=None) -> list[tuple[str, float]]:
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
        return [parse_set(x, table) for x in value]
    raise BatchError(f"{where}: 'set' must be a table {{ key = number }} or a list of \"KEY=VALUE\"")


def _file(name: str | None, base_dir: Path | None) -> str | None:
    """A study's preset or start: a FILE.toml relative to the batch file's folder, or a shipped name as is."""
    if name is None or base_dir is None or not name.endswith(".toml") or Path(name).is_absolute():
        return name
    return str(Path(base_dir) / name)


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
        from ggopt.configs.spacecraft import description_table

        preset = _file(_text(table, "preset", where), base_dir)
        start = _file(_text(table, "start", where), base_dir)
        sets = _sets(table.get("set"), where, description_table(preset, group))
        resolved = resolve_design(group, preset, start, sets)  # docs/spacecraft.md
        expect = table.get("expect", [])
        if isinstance(expect, str):
            expect = [expect]
        if not isinstance(expect, list):
            raise BatchError(f"'expect' must be a list of strings like \"t_half <= 0.5\", got {expect!r}")
        expectations = [parse_expectation(e, "expect") for e in expect]
        own = dict(table)  # the kinds read preset and start from it: the files relative to the batch file
        own.update({k: v for k, v in (("preset", preset), ("start", start)) if v is not None})
        study = Study(index, name, kind.name, group, own, resolved, sets, expectations, None, base_dir,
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
    if not path.is_file() and path.suffix == "" and config_path(f"{path.name.lower()}.toml").is_file():
        path = config_path(f"{path.name.lower()}.toml")  # a shipped batch by name, any case: ``ggopt batch CI``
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
            "versions": versions(),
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
