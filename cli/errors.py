"""Exit codes, decided in one place.

0 success; 1 a result that fails what was asked of it (a batch expectation);
2 a usage error (bad option, bad design, bad file); 70 an internal error (a
bug, or an I/O failure such as a full disk: one line naming the file, never a
traceback); 130 interrupted by SIGINT (Ctrl-C); 143 terminated by SIGTERM; 141
stdout closed by its reader (``ggopt ... | head``), as a shell reports a process
killed by SIGPIPE. docs/conventions.md, "Exit codes".
"""

from __future__ import annotations

import click

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 70
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
EXIT_BROKEN_PIPE = 141


class UsageError(click.ClickException):
    """A one-line usage error with exit code 2 (no usage banner)."""

    exit_code = EXIT_USAGE


def one_line(message: str) -> str:
    """Fold a message to one line."""
    return " ".join(str(message).split())
