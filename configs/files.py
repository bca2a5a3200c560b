"""Files a user asked for: written complete or not at all, and JSON that scripts can trust.

Shared by the CLI, sweeps, optimizers, batch and reproduce (never by
``ggopt.core``, which does no I/O).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["jsonable", "dumps_json", "write_bytes_atomic", "write_text_atomic", "write_json", "ensure_dir",
           "check_output_file", "check_output_dir",
           "current_umask", "new_file_mode", "versions"]


def versions() -> dict[str, str | None]:
    """Versions a result depends on: ggopt, Python, numpy, scipy, nlopt (None if not installed).

    Read from the installed distributions' metadata, without importing them
    (fast; recorded in every result file, docs/conventions.md "Reproducibility and seeds").
    """
    import platform
    from importlib import metadata

    from ggopt import __version__

    out: dict[str, str | None] = {"ggopt": __version__, "python": platform.python_version()}
    for name in ("numpy", "scipy", "nlopt"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _read_umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux /proc)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)  # elsewhere: set and restore once, at import (single-threaded then)
    os.umask(old)
    return old


_UMASK_AT_IMPORT = _read_umask()


def current_umask() -> int:
    """The umask new files honour: read from /proc on Linux (no race), else the one at import.

    Returns
    -------
    int
        E.g. ``0o022``.
    """
    if os.path.exists("/proc/self/status"):
        return _read_umask()
    return _UMASK_AT_IMPORT


def new_file_mode() -> int:
    """Permission bits of a new regular file, ``0o666 & ~umask`` (as ``open()`` and shells make them)."""
    return 0o666 & ~current_umask()


def jsonable(obj: Any) -> Any:
    """Plain JSON types: numpy to Python, complex as [re, im], Path as str, inf/nan as None.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars.
    """
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (complex, np.complexfloating)):
        return [jsonable(float(obj.real)), jsonable(float(obj.imag))]
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj) + 0.0  # -0.0 -> 0.0: a signed zero means nothing in a design or a result
        return x if math.isfinite(x) else None
    return obj


def dumps_json(obj: Any) -> str:
    """JSON text: full float precision (repr round-trips), no NaN/Infinity tokens.

    Parameters
    ----------
    obj : object
        Anything :func:`jsonable` converts.
    """
    return json.dumps(jsonable(obj), indent=2, allow_nan=False)


def write_bytes_atomic(path: str | Path, data: bytes | Callable[[Path], None]) -> Path:
    """Write a file so that it appears complete or not at all.

    The content goes to a unique temporary sibling, is fsynced, and replaces
    ``path`` in one ``os.replace``; on any failure the temporary file is
    removed and an existing ``path`` is left untouched. The file's mode is
    ``0o666 & ~umask``, as for any file the user's shell makes (``mkstemp``
    alone would leave it 0600).

    Parameters
    ----------
    path : str or Path
        The final file; its folder is created if missing.
    data : bytes, or callable
        The content, or a function that writes the content to the temporary
        path it is given (e.g. ``lambda tmp: fig.savefig(tmp, format="png")``).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:  # name the file the user asked for, not the temporary sibling
        raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
    tmp = Path(name)
    try:
        os.chmod(tmp, new_file_mode())
        if callable(data):
            os.close(fd)
            data(tmp)
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        else:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename is None:  # a full disk: name the file the user asked for
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """:func:`write_bytes_atomic` for UTF-8 text.

    Parameters
    ----------
    path : str or Path
        The final file.
    text : str
        Its content.
    """
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_json(path: str | Path, doc: Any) -> Path:
    """An atomic JSON file of ``doc`` (see :func:`dumps_json`).

    Parameters
    ----------
    path : str or Path
        The final file.
    doc : object
        Anything :func:`jsonable` converts.
    """
    return write_text_atomic(path, dumps_json(doc) + "\n")


def check_output_file(path: str | Path, error: type[Exception], option: str, suffixes=None,
                      create_folder: bool = False) -> Path:
    """Check, before any work, that the file ``path`` can be written; raise ``error`` in one line otherwise.

    The folder must exist (or, with ``create_folder``, be creatable) and accept a new file: a
    temporary file is made and removed in it, as :func:`write_bytes_atomic` will. Nothing else
    is created, and an existing ``path`` is left untouched.

    Parameters
    ----------
    path : str or Path
        The file a command will write.
    error : type of Exception
        Raised with a one-line message naming ``option`` and ``path``.
    option : str
        The option's name in the message (``--figure``).
    suffixes : sequence of str, optional
        The file name endings accepted (``(".png",)``), case-insensitive.
    create_folder : bool
        Whether a missing folder is made (by the write) rather than an error.
    """
    path = Path(path)
    if suffixes and not any(path.name.lower().endswith(s) for s in suffixes):  # a bare ".csv" too
        raise error(f"{option} {path} is not a {' or '.join(suffixes)} file name; valid: "
                    + " or ".join(f"FILE{s}" for s in suffixes))
    if path.is_dir():
        raise error(f"{option} {path} is a folder; valid: a file name")
    folder = path.parent
    probe_in = folder
    while create_folder and not probe_in.exists() and probe_in != probe_in.parent:
        probe_in = probe_in.parent  # the nearest existing folder must let the write make the rest
    if not probe_in.is_dir():
        if probe_in.exists():
            raise error(f"{option} {path}: {probe_in} is not a folder; valid: a file in a folder")
        raise error(f"{option} {path}: the folder {folder} does not exist; valid: a file in an existing folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".ggopt-write-test.", dir=probe_in)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise error(f"{option} {path}: the folder {probe_in} is not writable ({exc.strerror or exc}); "
                    "valid: a file in a folder you can write to") from None
    return path


def check_output_dir(out: str | Path, error: type[Exception], option: str = "--out") -> Path:
    """Check, before any work and without creating anything, that the folder ``out`` can be made
    (or is there) and written: its nearest existing ancestor must be a writable folder. The
    messages are :func:`ensure_dir`'s.

    Parameters
    ----------
    out : str or Path
        The folder a command will fill.
    error : type of Exception
        Raised with a one-line message naming ``option`` and ``out``.
    option : str
        The option's name in the message.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise error(f"{option} {out} is a file; valid: a folder (created if missing)")
    base = out
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise error(f"{option} {out} cannot be created: {base} is not a folder; valid: a folder (created if "
                    "missing) in a folder you can write to")
    try:
        fd, probe = tempfile.mkstemp(prefix=".ggopt-write-test.", dir=base)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise error(f"{option} {out} is not writable: {exc.strerror or exc}; valid: a folder you can write to") from None
    return out


def ensure_dir(out: str | Path, error: type[Exception], option: str = "--out") -> Path:
    """Create the output folder ``out`` if needed; raise ``error`` with a one-line reason.

    Parameters
    ----------
    out : str or Path
        The folder.
    error : type of Exception
        Raised (with a one-line message) when ``out`` is a file, cannot be
        made, or cannot be written to.
    option : str
        The option's name in the message.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise error(f"{option} {out} is a file; valid: a folder (created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise error(f"{option} {out} cannot be created: {exc.strerror}; valid: a folder (created if missing) in a "
                    "folder you can write to") from None
    try:  # before any work: a read-only folder would only fail at the first file
        fd, probe = tempfile.mkstemp(prefix=".ggopt-write-test.", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise error(f"{option} {out} is not writable: {exc.strerror}; valid: a folder you can write to") from None
    return out


def fmt_num(x: Any, digits: int = 4) -> str:
    """A number for a table: ``digits`` significant digits, 'inf', 'nan', or '-' for None.

    Fixed notation for 1e-3 <= |x| < 1e6, exponent form otherwise, so that
    a small growth rate (Re s = +3e-7) never prints as ``0.00000``; a signed
    zero prints as ``0`` (docs/conventions.md, "Numbers").
    """
    if x is None:
        return "-"
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    e = math.floor(math.log10(abs(x)))
    if -3 <= e < 6:
        e = math.floor(math.log10(abs(float(f"{x:.{digits - 1}e}"))))  # after rounding: 0.99999 is 1.00, not 1.000
        text = f"{x:.{max(digits - 1 - e, 0)}f}"
    else:
        text = f"{x:.{digits - 1}e}"
    return text
