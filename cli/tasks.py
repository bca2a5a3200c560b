"""A slow command's independent units (springs, altitudes) as tasks: progress on a terminal, the shared
executor (``--scheduler``), the one task journal (``--out DIR/.tasks``, :mod:`ggopt.execution.journal`)
and Ctrl-C that prints the units done (docs/conventions.md, "Progress" and "Signals and interrupts").
Used by ``solar ceiling`` (one task per spring), ``solar pointing`` and ``solar trim`` (one per altitude).
"""

from __future__ import annotations

from collections.abc import Callable

import click

from ggopt.core.errors import Interrupted

from .progress import Ticker


def check_resume(out, resume: bool) -> None:
    """``--resume`` needs ``--out DIR`` holding an interrupted run's journal; DIR is made (before any work).
    One-line usage errors otherwise."""
    from ggopt.configs.files import ensure_dir
    from ggopt.execution import has_journal, journal_path

    from .errors import UsageError

    if resume and out is None:
        raise UsageError("--resume needs --out DIR (the folder of the interrupted run)")
    if resume and not has_journal(out):
        raise UsageError(f"--resume: no interrupted run in '{out}' (no {journal_path(out)}); run without --resume")
    if out is not None:
        ensure_dir(out, UsageError)


def run_tasks(label: str, unit: str, items: list, fn: Callable, identity: dict, out, resume: bool, scheduler,
              workers, text: Callable[[list], str], *, local: Callable | None = None,
              status: Callable[[int, int], str] | None = None, ticker: Ticker | None = None):
    """``[fn(item) for item in items]``, each item a task.

    Parameters
    ----------
    label : str
        The progress line's first words (``solar pointing``).
    unit : str
        What one item is, singular (``altitude``): ``3 of 8 altitudes done``.
    fn : callable
        The task (picklable, for a Dask worker); ``local`` replaces it in this process (a prepared setup,
        a progress hook).
    identity : dict
        What defines the run (the journal's header): a ``--resume`` with other inputs is refused.
    out : path or None
        With a folder, finished tasks are kept in ``out/.tasks`` (:class:`ggopt.execution.TaskJournal`).
    text : callable
        ``text(rows done, in the items' order)`` is printed on Ctrl-C or SIGTERM, then :class:`Interrupted`
        says what is kept.
    status : callable, optional
        ``status(done, total)`` -> the progress text (default ``3 of 8 altitudes done``).
    ticker : Ticker, optional
        The progress line (a command that also draws on it from its tasks passes its own).

    Returns
    -------
    rows : list
        One result per item, in order.
    journal : TaskJournal or None
        To clear once the command's own files are written.
    """
    from ggopt.execution import TaskJournal, get_executor, task_key

    plural = unit + "s"
    total = len(items)
    rows: list = [None] * total
    state = {"done": 0}
    status = status or (lambda done, n: f"{done} of {n} {unit if n == 1 else plural} done")
    ticker = ticker or Ticker(label)
    ticker.heartbeat()

    def on_result(i, row):
        rows[i] = row
        state["done"] += 1
        ticker.update(status(state["done"], total), force=True)

    ticker.update(status(0, total), force=True)
    journal = None
    try:
        with get_executor(scheduler, workers) as executor:
            task = fn if scheduler is not None or local is None else local
            if out is not None:
                journal = TaskJournal(out, identity, resume=resume)
                journal.run(executor, task, items, [task_key(identity, i) for i in range(total)], name=unit,
                            on_result=on_result)
            else:
                for i, row in executor.map_unordered(task, items, name=unit):
                    on_result(i, row)
    except KeyboardInterrupt as exc:
        ticker.close()
        done = [x for x in rows if x is not None]
        if done:  # what it has: the finished units
            click.echo(text(done))
        kept = (f"; the finished {plural} are kept in {out}: run the same command with --resume" if out is not None
                else f" (with --out DIR the finished {plural} are kept for --resume)")
        raise Interrupted(getattr(exc, "signum", 2), f"{len(done)} of {total} {plural} done{kept}") from None
    finally:
        ticker.close()
    return rows, journal
