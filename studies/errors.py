"""Errors and constants of the study layer (sweeps and batches)."""

from __future__ import annotations



from ggopt.core.errors import GGoptError





#: Designs per chunk when none is given (about 20 MB of working memory).
DEFAULT_CHUNK_SIZE = 16384

#: The most designs a sweep can index (row numbers are int64).
MAX_DESIGNS = 2**63 - 1

#: The keys a study file may hold.
STUDY_KEYS = ("description", "group", "preset", "start", "set", "grid", "list", "random", "seed",
              "bounds", "objectives")

_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


class SweepError(GGoptError, ValueError):
    """A sweep spec, study file, design list or partial sweep state is invalid."""


class SweepWriteError(SweepError):
    """The output or the sweep state cannot be written (a full disk, a device error): not a usage
    error, so the command line exits 70 (``io_error``)."""

    io_error = True


class SweepStateError(SweepError):
    """An interrupted sweep's state cannot be resumed (other versions, spec or chunk size; corrupt)."""


# --------------------------------------------------------------------------
# samplings
# --------------------------------------------------------------------------
