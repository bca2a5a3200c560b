"""Journals: how an interrupted run resumes without recomputing what it finished (docs/scale.md).

One format for every run that can resume, the sweeps (:mod:`ggopt.studies.run`) and the task runs
(the global search's stages, Pareto levels, the solar ceilings of several springs): an append-only
file of JSON lines, each written whole and fsynced,

- line 1, the header: ``{"ggopt_journal": 1, "kind": "sweep" | "tasks", ...}`` with what defines
  the run (a sweep's spec and its SHA-256, a task run's identity digest), written atomically;
- then one record per finished unit, in the order they finished: a sweep's chunk (its byte range in
  the part file and the SHA-256 of those bytes), a task (its key, its result's file and that file's
  SHA-256).

A line torn by a kill (no newline yet) is not a record: it is dropped when the run resumes.
:func:`read_journal` reads both kinds; :class:`TaskJournal` keeps a task run's journal and results in
one folder (:func:`journal_path`), the sweep keeps its journal beside its output
(:func:`ggopt.studies.state_paths`).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ggopt.configs.files import write_bytes_atomic
from ggopt.core.errors import GGoptError

from .executor import Executor, SchedulerError

__all__ = ["TaskJournal", "task_key", "JOURNAL_FORMAT", "JournalError", "journal_path", "has_journal",
           "discard_journal", "header_line", "append_record", "read_journal"]

#: The journal format (the header's ``ggopt_journal``).
JOURNAL_FORMAT = 1

#: A task run's folder inside its output folder, and its journal's name there.
_FOLDER, _JOURNAL = ".tasks", "journal.jsonl"


class JournalError(GGoptError, ValueError):
    """An unreadable journal: ``line`` is the 1-based line (1: the header)."""

    def __init__(self, message: str, line: int):
        super().__init__(message)
        self.line = line


def header_line(kind: str, fields: dict) -> bytes:
    """The journal's first line: the format, the kind of run and what defines it.

    Parameters
    ----------
    kind : {"sweep", "tasks"}
    fields : dict
        JSON-able (a sweep's spec, a task run's identity...).
    """
    return (json.dumps({"ggopt_journal": JOURNAL_FORMAT, "kind": kind, **fields}, sort_keys=True, default=repr)
            + "\n").encode()


def append_record(fd: int, record: dict) -> None:
    """Append one record to a journal open for appending (``os.O_APPEND``), whole and fsynced."""
    os.write(fd, (json.dumps(record, sort_keys=True) + "\n").encode())
    os.fsync(fd)


def read_journal(path: str | os.PathLike, kind: str) -> tuple[dict, list[dict], int]:
    """A journal's header, its records and the byte length of its valid part (a torn last line left out).

    Parameters
    ----------
    path : path
    kind : {"sweep", "tasks"}
        The kind of run it must be.

    Raises
    ------
    JournalError
        An unreadable header, another kind or format, or a record that is not a JSON object.
    """
    lines = Path(path).read_bytes().split(b"\n")
    try:
        if len(lines) < 2:
            raise ValueError
        header = json.loads(lines[0])
        if (not isinstance(header, dict) or header.get("ggopt_journal") != JOURNAL_FORMAT
                or header.get("kind") != kind):
            raise ValueError
    except ValueError:
        raise JournalError(f"{path}: unreadable header (not a ggopt {kind} journal, format {JOURNAL_FORMAT})",
                           1) from None
    records, valid = [], len(lines[0]) + 1
    body = lines[1:]
    for j, line in enumerate(body[:-1]):  # the last: "" after the final newline, or a line torn by a kill
        try:
            rec = json.loads(line)
        except ValueError:
            rec = None
        if not isinstance(rec, dict):
            raise JournalError(f"{path}: bad journal line {j + 2}", j + 2)
        records.append(rec)
        valid += len(line) + 1
    return header, records, valid


def journal_path(folder: str | os.PathLike) -> Path:
    """Where a task run with output folder ``folder`` keeps its journal (for messages and tools).

    Parameters
    ----------
    folder : path
        A run's output folder (the ``folder`` of :class:`TaskJournal`).
    """
    return Path(folder) / _FOLDER / _JOURNAL


def has_journal(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds the journal of a task run (finished or interrupted), so that ``resume`` can continue it.

    Parameters
    ----------
    folder : path
        A run's output folder (the ``folder`` of :class:`TaskJournal`).
    """
    return journal_path(folder).is_file()


def discard_journal(folder: str | os.PathLike) -> None:
    """Remove the task journal in ``folder`` and its results, if any (after the run's outputs are written).

    Parameters
    ----------
    folder : path
        A run's output folder.
    """
    journal = Path(folder) / _FOLDER
    if journal.is_dir():
        for p in journal.iterdir():
            p.unlink()
        journal.rmdir()


def task_key(*parts: Any) -> str:
    """A stable key for a task from JSON-able parts (the same inputs give the same key on any machine)."""
    text = json.dumps(parts, sort_keys=True, default=repr, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class TaskJournal:
    """Finished tasks of a run, kept in a folder so that ``--resume`` never recomputes one.

    The journal (:func:`journal_path`, the format of the module docstring) has the run's identity
    (the inputs' digest) in its header, and a resume with different inputs is refused. Each result
    is pickled to ``<key>.pkl`` atomically (written to a temporary name, fsynced, renamed), then
    journaled with its SHA-256.

    Parameters
    ----------
    folder : path
        Created if missing.
    identity : dict
        What defines the run (method, options, seed, design...); JSON-able.
    resume : bool
        Continue a journal with the same identity. Without it, a journal
        holding finished tasks is refused (never clobbered, as a sweep's
        state): resume it or delete it. A journal of a different run is
        refused either way.
    """

    def __init__(self, folder: str | os.PathLike, identity: dict, *, resume: bool = False):
        self.folder = journal_path(folder).parent
        self.path = journal_path(folder)
        self.digest = task_key(identity)
        self._done: dict[str, dict] = {}
        if self.path.exists():
            try:
                head, records, valid = read_journal(self.path, "tasks")
            except JournalError as exc:
                raise SchedulerError(f"out '{folder}': {exc}; delete {self.folder} to start over") from None
            if head.get("digest") != self.digest:
                raise SchedulerError(f"out '{folder}' holds the tasks of a different run; "
                                     "use another folder or delete it")
            if not resume and records:  # as a sweep's state: never clobbered
                raise SchedulerError(f"out '{folder}' holds an interrupted run with finished tasks; continue it "
                                     f"with --resume, or delete {self.folder} to start over")
            with open(self.path, "r+b") as f:  # drop a line torn by a kill
                f.truncate(valid)
            self._done = {r["task"]: r for r in records if isinstance(r.get("task"), str)}
        elif resume:
            raise SchedulerError(f"resume: no interrupted run in '{folder}'")
        else:
            write_bytes_atomic(self.path, header_line("tasks", {"digest": self.digest, "identity": identity}))

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def done(self, key: str) -> bool:
        """Whether the task ``key`` finished in this run or an earlier one."""
        return key in self._done

    def load(self, key: str) -> Any:
        """The result of a finished task (its file checked against the journal's SHA-256)."""
        blob = self._path(key).read_bytes()
        if hashlib.sha256(blob).hexdigest() != self._done[key]["sha256"]:
            raise SchedulerError(f"task {key} in {self.folder} fails its checksum; delete {self.folder} to "
                                 "start over")
        return pickle.loads(blob)

    def record(self, key: str, result: Any) -> None:
        """Keep a finished task's result (atomically), then journal it."""
        blob = pickle.dumps(result, protocol=4)
        write_bytes_atomic(self._path(key), blob)
        rec = {"task": key, "file": self._path(key).name, "sha256": hashlib.sha256(blob).hexdigest()}
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        try:
            append_record(fd, rec)
        finally:
            os.close(fd)
        self._done[key] = rec

    def run(self, executor: Executor, fn: Callable[[Any], Any], items: list, keys: list[str], *,
            name: str = "task", on_result: Callable[[int, Any], None] | None = None) -> list:
        """``[fn(item) for item in items]``: finished tasks loaded, the others run on ``executor``
        and recorded as each finishes; ``on_result(index, result)`` is called for every one."""
        out: list = [None] * len(items)
        todo = []
        for i, key in enumerate(keys):
            if self.done(key):
                out[i] = self.load(key)
                if on_result is not None:
                    on_result(i, out[i])
            else:
                todo.append(i)
        for j, result in executor.map_unordered(fn, [items[i] for i in todo], name=name):
            i = todo[j]
            self.record(keys[i], result)
            out[i] = result
            if on_result is not None:
                on_result(i, result)
        return out

    def clear(self) -> None:
        """Remove the journal (after the run's outputs are written)."""
        discard_journal(self.folder.parent)
