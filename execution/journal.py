"""The journal of a run's finished tasks, so that ``--resume`` never recomputes one (docs/scale.md).

Used by every task run that can resume (the global search's stages, Pareto levels, the solar
ceilings of several springs): one pickle per finished task, written atomically, and the run's
identity beside them.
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

from .executor import Executor, SchedulerError

__all__ = ["TaskJournal", "task_key", "JOURNAL_FOLDER", "has_journal", "discard_journal"]

#: The journal's folder inside a run's output folder.
JOURNAL_FOLDER = ".tasks"


def has_journal(folder: str | os.PathLike) -> bool:
    """Whether ``folder`` holds the journal of a run (finished or interrupted), so that ``resume`` can continue it.

    Parameters
    ----------
    folder : path
        A run's output folder (the ``folder`` of :class:`TaskJournal`).
    """
    return (Path(folder) / JOURNAL_FOLDER / "run.json").is_file()


def discard_journal(folder: str | os.PathLike) -> None:
    """Remove the journal in ``folder``, if any (after the run's outputs are written).

    Parameters
    ----------
    folder : path
        A run's output folder.
    """
    journal = Path(folder) / JOURNAL_FOLDER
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

    Each result is pickled to ``<key>.pkl`` atomically (written to a temporary
    name, fsynced, renamed); ``run.json`` holds the run's identity (the
    inputs' digest), and a resume with different inputs is refused.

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
        self.folder = Path(folder) / JOURNAL_FOLDER
        self.digest = task_key(identity)
        head = self.folder / "run.json"
        if head.exists():
            old = json.loads(head.read_text())
            if old.get("digest") != self.digest:
                raise SchedulerError(f"out '{folder}' holds the tasks of a different run; "
                                     "use another folder or delete it")
            if not resume and any(self.folder.glob("*.pkl")):  # as a sweep's state: never clobbered
                raise SchedulerError(f"out '{folder}' holds an interrupted run with finished tasks; continue it "
                                     f"with --resume, or delete {self.folder} to start over")
        elif resume:
            raise SchedulerError(f"resume: no interrupted run in '{folder}'")
        self.folder.mkdir(parents=True, exist_ok=True)
        if not head.exists():
            write_bytes_atomic(head, json.dumps({"digest": self.digest, "identity": identity}, sort_keys=True,
                                           default=repr).encode())

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def done(self, key: str) -> bool:
        """Whether the task ``key`` finished in this run or an earlier one."""
        return self._path(key).exists()

    def load(self, key: str) -> Any:
        """The result of a finished task."""
        with open(self._path(key), "rb") as fh:
            return pickle.load(fh)

    def record(self, key: str, result: Any) -> None:
        """Keep a finished task's result (atomically)."""
        write_bytes_atomic(self._path(key), pickle.dumps(result, protocol=4))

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
