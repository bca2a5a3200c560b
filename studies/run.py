"""Running a sweep: chunked evaluation streamed to CSV or Parquet, resumable."""

from __future__ import annotations

import fcntl
import hashlib
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ggopt import __version__
from ggopt.configs.files import versions
from ggopt.core.errors import GGoptError
from ggopt.execution import append_record, header_line

from .errors import DEFAULT_CHUNK_SIZE, SweepError, SweepStateError, SweepWriteError
from .spec import SweepSpec, evaluate_designs
from .store import (_chunk_bytes, _difference, _fsync_dir, _libraries, _names, _read_state,
                    _write_parquet, output_format, state_paths)


# writing, journal, resume
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    path : Path
        The output file (complete).
    format : str
        ``"csv"`` or ``"parquet"``.
    rows : int
        Designs in the file.
    chunks : int
    chunk_size : int
    resumed_rows : int
        Rows found done in a previous run's state (0 for a fresh run).
    elapsed : float
        Wall time of this call, s.
    """

    path: Path
    format: str
    rows: int
    chunks: int
    chunk_size: int
    resumed_rows: int
    elapsed: float

    @property
    def rate(self) -> float:
        """Designs evaluated by this call per second."""
        return (self.rows - self.resumed_rows) / self.elapsed if self.elapsed > 0 else math.inf



def run_sweep(
    spec: SweepSpec,
    out_path: str | os.PathLike,
    *,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
) -> SweepResult:
    """Evaluate every design of ``spec`` and write them to ``out_path``.

    Parameters
    ----------
    spec : SweepSpec
        The designs and objectives to evaluate.
    out_path : path
        ``.csv`` (pyarrow CSV, floats round-trip, inf as ``inf``) or
        ``.parquet``/``.pq`` (float64 columns, one row group per chunk).
        Written atomically: it appears only when complete.
    resume : bool
        Continue the interrupted sweep whose state is beside ``out_path``,
        after checking the ggopt version, the spec and every chunk's
        checksum. Without a state, start fresh.
        Without ``resume``, an existing state is an error (it is never
        clobbered or mixed): resume it, or delete it to start over.
    chunk_size : int, optional
        Designs per chunk (default :data:`DEFAULT_CHUNK_SIZE`, or on resume
        the interrupted run's; a different one is refused, as Parquet row
        groups depend on it).
    progress : callable(done, total), optional
        Called with the rows done so far, at the start and after each chunk.
    scheduler : str, optional
        Where the chunks are evaluated and encoded (docs/scale.md): None (the
        default) in this process without Dask, ``"local"`` a Dask LocalCluster,
        or the address of a running Dask scheduler (``tcp://HOST:8786``). Each
        chunk is a task; this process writes and journals them in order, so
        the output is byte-identical to the in-process run.
    workers : int, optional
        Worker processes of a ``"local"`` cluster (default: one per core).

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        A busy output, a bad path; :class:`SweepStateError` (a SweepError)
        for a refused resume or a corrupt state.
    SchedulerError
        A scheduler that cannot be used (checked before any file is touched).
    """
    t0 = time.perf_counter()
    out = Path(out_path)
    fmt = output_format(out)
    _check_output(out, chunk_size)
    from ggopt.execution import check_scheduler, get_executor  # lazily: ggopt.optimizers is not needed otherwise

    check_scheduler(scheduler)
    with get_executor(scheduler, workers) as executor:
        return _run_sweep(spec, out, fmt, resume, chunk_size, progress, executor, t0)


def _run_sweep(spec: SweepSpec, out: Path, fmt: str, resume: bool, chunk_size, progress, executor,
               t0: float) -> SweepResult:
    """:func:`run_sweep` once the output is checked and the executor is up."""
    part, state = state_paths(out)
    n = spec.n_designs
    header = {"version": __version__, "libraries": _libraries(),
              "spec_sha256": spec.digest(), "spec": spec.to_dict(), "format": fmt, "n_designs": n}
    fd = _open_locked(out, part)
    try:
        chunks: list[dict] = []
        if state.exists() and not resume:
            _refuse_unresumed(out, part, state)
        if state.exists():
            chunks, chunk_size, finished = _resume_state(out, part, state, fd, header, chunk_size)
            if finished:
                os.close(fd)
                fd = -1
                _discard(out, part, state)
                rows = sum(c["rows"] for c in chunks)
                if progress:
                    progress(rows, n)
                return SweepResult(out, fmt, rows, len(chunks), chunk_size, rows, time.perf_counter() - t0)
        else:
            chunk_size = int(chunk_size or DEFAULT_CHUNK_SIZE)
            header["chunk_size"] = chunk_size
            _start_state(out, state, fd, header)
        header["chunk_size"] = chunk_size
        resumed = sum(c["rows"] for c in chunks)
        if progress:
            progress(resumed, n)
        _write_chunks(spec, fmt, fd, part, state, chunks, chunk_size, progress, executor)
        _finish(spec, out, fmt, part, state, chunks)
        return SweepResult(out, fmt, n, len(chunks), chunk_size, resumed, time.perf_counter() - t0)
    except OSError as exc:  # disk full, permissions: the journaled prefix stays resumable
        state.with_name(state.name + ".tmp").unlink(missing_ok=True)
        if _nothing_journaled(state):  # nothing to resume: leave no 0-byte part or bare state behind
            part.unlink(missing_ok=True)
            state.unlink(missing_ok=True)
            raise SweepWriteError(f"cannot write '{out}' or its sweep state: {exc.strerror or exc}; nothing was "
                                  "written") from None
        raise SweepWriteError(f"cannot write '{out}' or its sweep state: {exc.strerror or exc}; what was finished "
                              "is kept, rerun with --resume once fixed") from None
    finally:
        if fd >= 0:
            os.close(fd)


def _check_output(out: Path, chunk_size) -> None:
    """Refuse a bad chunk size or an output path that cannot be written."""
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer))
                                   or chunk_size < 1):
        raise SweepError(f"--chunk-size {chunk_size!r} must be an integer >= 1")
    if out.is_dir():
        raise SweepError(f"output '{out}' is a directory")
    if not out.parent.is_dir():
        why = "is not a directory" if out.parent.exists() else "does not exist"
        raise SweepError(f"output directory '{out.parent}' {why}")


def _open_locked(out: Path, part: Path) -> int:
    """Open the partial output ``part`` and take its exclusive lock (one writer per output)."""
    try:
        fd = os.open(part, os.O_RDWR | os.O_CREAT, 0o666)  # the umask applies, as to write_bytes_atomic
    except OSError as exc:
        raise SweepError(f"cannot write beside '{out}': {exc.strerror or exc}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise SweepError(f"another ggopt sweep is writing '{out}' (its {part.name} is locked)") from None
    return fd


def _refuse_unresumed(out: Path, part: Path, state: Path) -> None:
    """An interrupted sweep's state exists and ``resume`` was not asked: never clobber it."""
    try:
        done = sum(c["rows"] for c in _read_state(state)[1])
    except SweepError:
        done = "?"
    raise SweepError(f"an interrupted sweep into '{out}' exists ({done} of its designs written, state "
                     f"{state.name}): pass --resume to continue it, or delete {state.name} and "
                     f"{part.name} to start over")


def _check_compatible(out: Path, part: Path, state: Path, old: dict, header: dict, chunk_size) -> None:
    """Refuse to resume a state made by another version, libraries, spec, format or chunk size."""
    start_over = f"delete {state.name} and {part.name} to start over"
    if old.get("version") != __version__:
        raise SweepStateError(f"cannot resume '{out}': its partial sweep was made by ggopt "
                              f"{old.get('version')}, this is ggopt {__version__}; {start_over}")
    if old.get("libraries") != header["libraries"]:
        raise SweepStateError(f"cannot resume '{out}': its partial sweep was made with "
                              f"{_names(old.get('libraries'))}, this run has {_names(header['libraries'])} "
                              f"(the bytes could differ); {start_over}")
    if old.get("spec_sha256") != header["spec_sha256"] or old.get("spec") != header["spec"]:
        raise SweepStateError(f"cannot resume '{out}': the sweep spec differs from the interrupted run's "
                              f"({_difference(old.get('spec') or {}, header['spec'])}); rerun it unchanged, "
                              f"or {start_over}")
    if old.get("format") != header["format"] or old.get("n_designs") != header["n_designs"]:
        raise SweepStateError(f"cannot resume '{out}': the state's format/size differ; {start_over}")
    if chunk_size is not None and chunk_size != old.get("chunk_size"):
        raise SweepStateError(f"cannot resume '{out}': --chunk-size {chunk_size} differs from the interrupted "
                              f"run's {old.get('chunk_size')} (it changes the output bytes)")


def _resume_state(out: Path, part: Path, state: Path, fd: int, header: dict,
                  chunk_size) -> tuple[list[dict], int, bool]:
    """Check and load an interrupted run's journal.

    Returns its chunks, its chunk size, and whether the output is already
    complete (a CSV sweep that died after its final rename).
    """
    old, chunks, valid = _read_state(state)
    _check_compatible(out, part, state, old, header, chunk_size)
    chunk_size = int(old["chunk_size"])
    n = header["n_designs"]
    data_path = part
    if (header["format"] == "csv" and os.fstat(fd).st_size == 0 and chunks
            and chunks[-1]["lo"] + chunks[-1]["rows"] == n and out.exists()):
        data_path = out
    _verify_chunks(out, part, state, data_path, chunks)
    if data_path == out:
        return chunks, chunk_size, True
    end = chunks[-1]["end"] if chunks else 0
    os.ftruncate(fd, end)  # drop the unjournaled tail of a killed run
    os.fsync(fd)
    with open(state, "r+b") as f:  # drop a torn journal line
        f.truncate(valid)
        f.flush()
        os.fsync(f.fileno())
    return chunks, chunk_size, False


def _verify_chunks(out: Path, part: Path, state: Path, data_path: Path, chunks: list[dict]) -> None:
    """Every journaled chunk of ``data_path`` must match its SHA-256."""
    with open(data_path, "rb") as f:
        for c in chunks:
            f.seek(c["start"])
            blob = f.read(c["end"] - c["start"])
            if len(blob) != c["end"] - c["start"] or hashlib.sha256(blob).hexdigest() != c["sha256"]:
                raise SweepStateError(f"corrupt sweep state for '{out}': chunk {c['chunk']} of "
                                      f"{data_path.name} fails its checksum; delete {state.name} and "
                                      f"{part.name} to start over")


def _discard(out: Path, part: Path, state: Path) -> None:
    """Remove a finished run's partial file and journal."""
    part.unlink(missing_ok=True)
    state.unlink()
    _fsync_dir(out.parent)


def _start_state(out: Path, state: Path, fd: int, header: dict) -> None:
    """A fresh run: empty the partial file, write the journal's header atomically."""
    os.ftruncate(fd, 0)
    os.fsync(fd)
    tmp = state.with_name(state.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(header_line("sweep", header))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, state)
    _fsync_dir(out.parent)


def _write_chunks(spec: SweepSpec, fmt: str, fd: int, part: Path, state: Path, chunks: list[dict],
                  chunk_size: int, progress, executor) -> None:
    """Evaluate and append the chunks after those in ``chunks``, journaling each (``chunks`` grows).

    The chunks are tasks on ``executor``; they come back in order (its
    reorder buffer holds at most its window) and are written one by one.
    """
    from ggopt.execution import SchedulerError
    n = spec.n_designs
    sfd = os.open(state, os.O_WRONLY | os.O_APPEND)
    try:
        pos = chunks[-1]["end"] if chunks else 0
        os.lseek(fd, pos, os.SEEK_SET)
        lo = sum(c["rows"] for c in chunks)
        try:
            for blob in executor.map(evaluate_chunk, chunk_jobs(spec, fmt, lo, chunk_size), name="sweep-chunk"):
                view = memoryview(blob)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
                hi = min(n, lo + chunk_size)
                rec = {"chunk": len(chunks), "lo": lo, "rows": hi - lo, "start": pos, "end": pos + len(blob),
                       "sha256": hashlib.sha256(blob).hexdigest()}
                append_record(sfd, rec)
                chunks.append(rec)
                pos, lo = rec["end"], hi
                if progress:
                    progress(lo, n)
        except SchedulerError as exc:  # the cluster, not the spec: what is journaled stays resumable
            raise SchedulerError(f"{exc}; {lo} of {n} designs are kept beside {part.name}, rerun with --resume "
                                 "to continue") from None
        except GGoptError as exc:
            # Deterministic: a rerun fails the same way, and a fixed spec cannot resume
            # this state, so keeping it would only block the next run.
            os.close(sfd)
            sfd = -1
            state.unlink(missing_ok=True)
            part.unlink(missing_ok=True)
            raise type(exc)(f"{exc} (no output written)") from None
    finally:
        if sfd >= 0:
            os.close(sfd)


@dataclass(frozen=True)
class ChunkJob:
    """One chunk of a sweep as a task: everything :func:`evaluate_chunk` needs, picklable.

    Attributes
    ----------
    spec : SweepSpec or None
        The sweep, for samplings computed by row index (a grid, a hypercube):
        the worker makes the chunk's designs itself.
    columns : dict or None
        The chunk's design columns, for a design list (sent instead of the whole list).
    group, objectives, spacecraft
        As for :func:`evaluate_designs`.
    fmt : str
        ``"csv"`` or ``"parquet"``.
    lo, hi : int
        The chunk's rows, ``lo <= i < hi``.
    """

    group: str
    objectives: tuple
    spacecraft: object
    fmt: str
    lo: int
    hi: int
    spec: SweepSpec | None = None
    columns: dict | None = None


def chunk_jobs(spec: SweepSpec, fmt: str, lo: int, chunk_size: int):
    """The :class:`ChunkJob` of every chunk from row ``lo`` on, lazily (a huge grid is never listed).

    Parameters
    ----------
    spec : SweepSpec
    fmt : str
        ``"csv"`` or ``"parquet"``.
    lo : int
        The first row (a chunk boundary).
    chunk_size : int
        Rows per chunk.
    """
    n = spec.n_designs
    by_index = spec.sampling.kind == "grid"  # a grid row is computed where it runs; list and hypercube rows are sent
    for a in range(lo, n, chunk_size):
        b = min(n, a + chunk_size)
        yield ChunkJob(spec.group, spec.objective_names, spec.base.spacecraft, fmt, a, b,
                       spec if by_index else None, None if by_index else spec.design_columns(a, b))


def evaluate_chunk(job: ChunkJob) -> bytes:
    """One chunk's bytes in the part file: its designs evaluated and encoded (a pure task).

    The same job gives the same bytes in this process or on any worker, which
    is what makes a sweep on a cluster byte-identical to the in-process run.

    Parameters
    ----------
    job : ChunkJob
    """
    cols = job.columns if job.spec is None else job.spec.design_columns(job.lo, job.hi)
    values = evaluate_designs(job.group, cols, job.objectives, row_offset=job.lo, spacecraft=job.spacecraft)
    return _chunk_bytes(job.fmt, values, first=(job.lo == 0))


def _finish(spec: SweepSpec, out: Path, fmt: str, part: Path, state: Path, chunks: list[dict]) -> None:
    """The output appears complete, by one rename; then the journal goes."""
    if fmt == "csv":
        os.replace(part, out)
    else:
        tmp = out.with_name(out.name + ".sweep-tmp")
        meta = {"version": __version__, "spec": spec.to_dict(), "versions": versions()}
        _write_parquet(part, tmp, spec.columns, chunks, meta)
        os.replace(tmp, out)
    _fsync_dir(out.parent)
    state.unlink()
    part.unlink(missing_ok=True)
    _fsync_dir(out.parent)


def _nothing_journaled(state: Path) -> bool:
    """True when ``state`` is missing or holds no finished chunk (a header line at most)."""
    try:
        return state.read_bytes().count(b"\n") <= 1
    except OSError:
        return True
