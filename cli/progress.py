"""Progress on a terminal only (stderr), quiet otherwise, and human-readable sizes and durations.

docs/conventions.md, "Progress": a long run shows what it has done (evaluations,
best so far, elapsed) on stderr when stderr is a terminal, at most a few
times a second; in a pipe or a file nothing is printed.
"""

from __future__ import annotations

import sys
import time


def human_bytes(n: float) -> str:
    """``1.4 GB`` (powers of 1000)."""
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if abs(n) < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000.0
    return f"{n:.3g} PB"  # pragma: no cover


def human_seconds(s: float) -> str:
    """``42 s``, ``3.5 min``, ``2.1 h``, ``4.0 days``."""
    if s < 90:
        return f"{s:.2g} s" if s < 10 else f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


class Ticker:
    """One self-overwriting status line on stderr, only when stderr is a terminal.

    Parameters
    ----------
    label : str
        The line's first word, e.g. ``optimize``.
    interval : float
        Seconds between redraws.
    stream : file, optional
        Default ``sys.stderr``; nothing is written unless it is a TTY.
    """

    def __init__(self, label: str, interval: float = 0.2, stream=None):
        import threading

        self.stream = stream or sys.stderr
        self.active = bool(getattr(self.stream, "isatty", lambda: False)())
        self.label = label
        self.interval = interval
        self.t0 = time.perf_counter()
        self.last = 0.0
        self.width = 0
        self.text = ""
        self._lock = threading.Lock()
        self._stop = None

    def update(self, text: str, force: bool = False, _beat=None) -> None:
        """Redraw ``label  text  (elapsed)`` if the interval has passed."""
        if not self.active:
            return
        with self._lock:
            if _beat is not None and _beat.is_set():  # the heartbeat, after close(): draw nothing
                return
            self.text = text
            now = time.perf_counter()
            if not force and now - self.last < self.interval:
                return
            self.last = now
            line = f"{self.label}  {text}  ({human_seconds(now - self.t0)})"
            self.stream.write("\r" + line.ljust(self.width))
            self.stream.flush()
            self.width = len(line)

    def heartbeat(self, every: float = 1.0) -> "Ticker":
        """Redraw the last text with the elapsed time every ``every`` s from a daemon thread, so that
        one long library call (a Floquet shooting, a simulation) still shows that it runs; stopped
        by :meth:`close`. Returns the ticker."""
        if not self.active or self._stop is not None:
            return self
        import threading

        self._stop = threading.Event()

        def beat(stop=self._stop):
            while not stop.wait(every):
                self.update(self.text, force=True, _beat=stop)

        threading.Thread(target=beat, name=f"ggopt-{self.label}-progress", daemon=True).start()
        return self

    def close(self) -> None:
        """Stop the heartbeat and erase the line."""
        if self._stop is not None:
            self._stop.set()
            self._stop = None
        with self._lock:
            if self.active and self.width:
                self.stream.write("\r" + " " * self.width + "\r")
                self.stream.flush()
                self.width = 0

    def __enter__(self) -> "Ticker":
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False
