"""The study layer: parameter sweeps and batches of studies.

Parameter sweeps: many designs evaluated in chunks and streamed to CSV or Parquet.

The library behind ``ggopt sweep`` (and ``ggopt batch``)::

    from ggopt.studies import Grid, SweepSpec, run_sweep
    spec = SweepSpec("lateral", Grid.parse(["b_a=2:4:21", "gamma2=0.1:2:191"]))
    result = run_sweep(spec, "out.csv")          # SweepResult(rows=4011, ...)

A sweep is a base design (preset, start point, ``--set`` overrides, resolved
by :func:`ggopt.configs.resolve_design`) and a *sampling* that varies some of
its keys:

* :class:`Grid` -- a full factorial of ``numpy.linspace(START, STOP, NUM)``
  axes, in C order: the **last axis varies fastest**. Row ``i`` is the design
  ``numpy.unravel_index(i, (NUM_1, ..., NUM_k))``.
* :class:`DesignList` -- the rows of a CSV file whose header names design keys.
* :class:`LatinHypercube` -- N points in a box, one in each of the N strata of
  every axis, reproducible from a seed and addressable by row index.

Each design row holds every key of the spacecraft description (its ``[parameters]``), in that
order, then the objectives (from :mod:`ggopt.core.objectives`).

Integrity. Rows are produced chunk by chunk, by index range, so memory does not
grow with the number of designs. While a sweep runs, two siblings of the output
exist: ``OUT.sweep-part`` (the data written so far) and ``OUT.sweep-state`` (a
journal: a header with the sweep spec, its SHA-256, the ggopt version, the
format and chunk size, then one line per finished chunk with its byte range and
SHA-256). Data is fsynced before its journal line, and the journal line is
fsynced before the next chunk, so after a kill at any moment the journal
describes a verified prefix of the part file. ``run_sweep(..., resume=True)``
checks the version, the spec and every chunk's checksum, drops the unjournaled
tail (a chunk that was being written when the process died), and continues.
The output itself appears only at the end, by ``os.replace`` of a complete,
fsynced sibling.
"""

from .errors import DEFAULT_CHUNK_SIZE, STUDY_KEYS, SweepError, SweepStateError
from .sampling import DesignList, Grid, GridAxis, LatinHypercube
from .spec import SweepSpec, evaluate_designs, load_study, study_names
from .store import discard_state, output_format, state_paths
from .run import SweepResult, run_sweep

__all__ = [
    "SweepError",
    "SweepStateError",
    "discard_state",
    "GridAxis",
    "Grid",
    "DesignList",
    "LatinHypercube",
    "SweepSpec",
    "SweepResult",
    "load_study",
    "study_names",
    "evaluate_designs",
    "run_sweep",
    "output_format",
    "state_paths",
    "DEFAULT_CHUNK_SIZE",
    "STUDY_KEYS",
]
