"""ggopt.cli: the thin click layer over the library (ggopt.core, ggopt.optimizers)."""

import os as _os
import signal as _signal
import sys as _sys
import threading as _threading


def _interrupted_while_loading(signum, frame):  # pragma: no cover - timing dependent
    _sys.stderr.write("Interrupted (SIGINT)\n")  # as every command says it (docs/conventions.md)
    _sys.stderr.flush()
    _os._exit(130)


def _running_the_command() -> bool:
    """True in the ``ggopt`` console script or ``python -m ggopt``, not when imported by a program."""
    spec = getattr(_sys.modules.get("__main__"), "__spec__", None)
    argv0 = _sys.argv[0] if _sys.argv else ""
    return _os.path.basename(argv0) == "ggopt" or getattr(spec, "name", None) == "ggopt.__main__"


#: Ctrl-C while the commands' libraries load (about a second) exits 130 without a
#: traceback; ggopt.cli.main restores Python's handler once it is loaded.
_PREVIOUS_SIGINT = None
if (_running_the_command() and _threading.current_thread() is _threading.main_thread()
        and _signal.getsignal(_signal.SIGINT) is _signal.default_int_handler):
    _PREVIOUS_SIGINT = _signal.signal(_signal.SIGINT, _interrupted_while_loading)
