"""ggopt.execution: where independent tasks run, and the journal that lets a run resume.

Between the optimizers and the studies above it and the configs below: the sweeps
(:mod:`ggopt.studies`) and the optimizers' task runs share this one seam. docs/scale.md.
"""

from .executor import (CONNECT_TIMEOUT, DaskExecutor, Executor, InProcess, SchedulerError, check_scheduler,
                       get_executor, ordered)
from .journal import (JOURNAL_FORMAT, JournalError, TaskJournal, append_record, discard_journal, has_journal,
                      header_line, journal_path, read_journal, task_key)

__all__ = ["SchedulerError", "Executor", "InProcess", "DaskExecutor", "get_executor", "check_scheduler", "ordered",
           "CONNECT_TIMEOUT", "TaskJournal", "task_key", "JOURNAL_FORMAT", "JournalError", "journal_path",
           "has_journal", "discard_journal", "header_line", "append_record", "read_journal"]
