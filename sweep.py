"""Parameter sweeps: many designs evaluated in chunks and streamed to CSV or Parquet.

The library behind ``ggopt sweep`` (and ``ggopt batch``)::

    from ggopt.sweep import Grid, SweepSpec, run_sweep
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

Each design row holds every key of :data:`ggopt.core.params.KEYS`, in that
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

from __future__ import annotations

import csv
import fcntl
import hashlib
import io
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from ggopt import __version__
from ggopt.configs import ResolvedDesign, check_unique_sets, config_path, parse_finite, read_toml, resolve_design
from ggopt.core.errors import GGoptError
from ggopt.core.evaluate import evaluate
from ggopt.core.objectives import compute, default_objectives, get_objective
from ggopt.core.params import GROUP_KEYS, GROUPS, KEYS, PARAMS, check_group, check_keys, suggest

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

#: Designs per chunk when none is given (about 20 MB of working memory).
DEFAULT_CHUNK_SIZE = 16384

#: The most designs a sweep can index (row numbers are int64).
MAX_DESIGNS = 2**63 - 1

#: The keys a study file may hold.
STUDY_KEYS = ("description", "group", "preset", "start", "set", "grid", "list", "random", "seed",
              "bounds", "objectives")

_STATE_FORMAT = 1
_FORMATS = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


class SweepError(GGoptError, ValueError):
    """A sweep spec, study file, design list or partial sweep state is invalid."""


class SweepStateError(SweepError):
    """An interrupted sweep's state cannot be resumed (other versions, spec or chunk size; corrupt)."""


# --------------------------------------------------------------------------
# samplings
# --------------------------------------------------------------------------

def _number(text: str, what: str, key: str) -> float:
    return parse_finite(text, f"{what}: {key} value", SweepError)


def _check_value(key: str, value: float, what: str) -> None:
    if not bool(PARAMS[key].ok(np.asarray([value]))[0]):
        raise SweepError(f"{what}: {key} = {value!r} is out of range; valid: {PARAMS[key].range_text}")


def _check_swept_key(key: str, group: str, option: str) -> None:
    check_keys([key], f"{option} key")
    if key not in GROUP_KEYS[group]:
        raise SweepError(
            f"{option} key '{key}' does not affect the {group} group; "
            f"keys that do: {', '.join(GROUP_KEYS[group])}"
        )


@dataclass(frozen=True)
class GridAxis:
    """One axis of a grid: ``numpy.linspace(start, stop, num)`` values of ``key``.

    Attributes
    ----------
    key : str
        A design key.
    start, stop : float
        First and last value (units of the key, see ``ggopt presets``);
        ``start <= stop``, equal only when ``num == 1``.
    num : int
        Number of values, >= 1.
    """

    key: str
    start: float
    stop: float
    num: int

    def __post_init__(self):
        what = f"--grid {self.text}"
        check_keys([self.key], "--grid key")
        if isinstance(self.num, bool) or not isinstance(self.num, (int, np.integer)) or self.num < 1:
            raise SweepError(f"{what}: NUM = {self.num!r} must be an integer >= 1")
        if not (math.isfinite(self.start) and math.isfinite(self.stop)):
            raise SweepError(f"{what}: START and STOP must be finite")
        if self.start > self.stop:
            raise SweepError(f"{what}: START {self.start!r} > STOP {self.stop!r}; valid: START <= STOP")
        if self.num > 1 and self.start == self.stop:
            raise SweepError(f"{what}: START = STOP with NUM = {self.num} repeats one value; use NUM 1")
        if self.num == 1 and self.start != self.stop:
            raise SweepError(f"{what}: NUM 1 with START != STOP is ambiguous; valid: START = STOP, or NUM >= 2")
        _check_value(self.key, self.start, what)
        _check_value(self.key, self.stop, what)

    @property
    def text(self) -> str:
        """The axis as ``KEY=START:STOP:NUM``."""
        return f"{self.key}={self.start!r}:{self.stop!r}:{self.num}"

    def values(self) -> np.ndarray:
        """The axis values, shape (num,)."""
        return np.linspace(self.start, self.stop, self.num)

    def take(self, j: np.ndarray) -> np.ndarray:
        """``values()[j]`` without building the whole axis (NUM may be huge).

        The same floating-point operations as ``numpy.linspace``, so the values
        are bit-identical to it.
        """
        jf = np.asarray(j, dtype=np.int64).astype(float)
        delta = np.float64(self.stop) - np.float64(self.start)
        if self.num > 1:
            div = self.num - 1
            step = delta / div
            y = (jf / div) * delta if step == 0 else jf * step
        else:
            y = jf * delta
        y = y + self.start
        if self.num > 1:
            y[np.asarray(j) == self.num - 1] = self.stop
        return y

    @classmethod
    def parse(cls, text: str) -> "GridAxis":
        """Parse ``KEY=START:STOP:NUM``."""
        key, sep, rest = str(text).partition("=")
        key = key.strip()
        parts = rest.split(":")
        if not sep or not key or len(parts) != 3 or not all(p.strip() for p in parts):
            raise SweepError(f"malformed --grid '{text}': expected KEY=START:STOP:NUM, e.g. gamma2=0.1:2:191")
        what = f"--grid {text}"
        check_keys([key], "--grid key")
        start = _number(parts[0].strip(), what, "START")
        stop = _number(parts[1].strip(), what, "STOP")
        try:
            num = int(parts[2].strip())
        except ValueError:
            raise SweepError(f"{what}: NUM '{parts[2].strip()}' is not an integer >= 1") from None
        try:
            return cls(key, start, stop, num)
        except SweepError as exc:  # name the axis as the user wrote it
            prefix = f"--grid {key}={start!r}:{stop!r}:{num}"
            raise SweepError(str(exc).replace(prefix, f"--grid {str(text).strip()}", 1)) from None


@dataclass(frozen=True)
class Grid:
    """A full-factorial grid: the last axis varies fastest (C order).

    Attributes
    ----------
    axes : tuple of GridAxis
        Distinct keys.
    """

    axes: tuple[GridAxis, ...]
    kind = "grid"

    def __post_init__(self):
        object.__setattr__(self, "axes", tuple(self.axes))
        if not self.axes:
            raise SweepError("a grid needs at least one --grid KEY=START:STOP:NUM")
        seen = set()
        for a in self.axes:
            if a.key in seen:
                raise SweepError(f"--grid key '{a.key}' is given twice")
            seen.add(a.key)
        if self.n > MAX_DESIGNS:
            raise SweepError(f"the grid {' x '.join(str(a.num) for a in self.axes)} has {self.n:.3g} designs; "
                             f"valid: at most {MAX_DESIGNS} (2**63 - 1)")

    @classmethod
    def parse(cls, texts: Sequence[str]) -> "Grid":
        """A grid from ``KEY=START:STOP:NUM`` strings, slowest axis first."""
        return cls(tuple(GridAxis.parse(t) for t in texts))

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(a.num for a in self.axes)

    @property
    def n(self) -> int:
        """Number of designs, the product of the axis sizes."""
        return math.prod(self.shape)

    def ranges(self) -> dict[str, tuple[float, float]]:
        """(min, max) of each swept key."""
        return {a.key: (a.start, a.stop) for a in self.axes}

    def columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Values of the swept keys for rows ``lo <= i < hi``."""
        idx = np.unravel_index(np.arange(lo, hi, dtype=np.int64), self.shape)
        return {a.key: a.take(j) for a, j in zip(self.axes, idx)}

    def describe(self) -> dict:
        return {"kind": "grid", "axes": [[a.key, a.start, a.stop, a.num] for a in self.axes]}


@dataclass(frozen=True, eq=False)
class DesignList:
    """Designs given as the rows of a CSV file.

    The header names design keys (any subset of KEYS; the rest come from the
    base design); each row is one design. The file is read and checked when
    the object is made: a bad column or value is an error naming its line and
    column.

    Attributes
    ----------
    path : str
    data : dict of str to ndarray, shape (N,)
    sha256 : str
        Of the file's bytes (part of the sweep spec: a changed file cannot be resumed).
    """

    path: str
    data: dict = field(repr=False)
    sha256: str
    kind = "list"

    @classmethod
    def read(cls, path: str | os.PathLike) -> "DesignList":
        """Read and check a CSV design list."""
        p = Path(path)
        try:
            raw = p.read_bytes()
        except FileNotFoundError:
            raise SweepError(f"--list file not found: {p}") from None
        except OSError as exc:
            raise SweepError(f"cannot read --list {p}: {exc.strerror or exc}") from None
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise SweepError(f"--list {p}: not UTF-8 text") from None
        reader = csv.reader(io.StringIO(text))
        header = None
        for row in reader:
            if row and any(c.strip() for c in row):
                header = [c.strip() for c in row]
                break
        if header is None:
            raise SweepError(f"--list {p}: empty file; expected a header of design keys, e.g. b_a,gamma2")
        for col, key in enumerate(header, 1):
            if key not in PARAMS:
                raise SweepError(f"--list {p} line {reader.line_num}, column {col}: unknown design key "
                                 f"'{key}'{suggest(key, KEYS)}; valid: {', '.join(KEYS)}")
            if header.index(key) != col - 1:
                raise SweepError(f"--list {p} line {reader.line_num}, column {col}: '{key}' is given twice")
        cols: list[list[float]] = [[] for _ in header]
        for row in reader:
            if not row or not any(c.strip() for c in row):
                continue
            line = reader.line_num
            if len(row) != len(header):
                raise SweepError(f"--list {p} line {line}: {len(row)} values, expected {len(header)} "
                                 f"({','.join(header)})")
            for j, (key, cell) in enumerate(zip(header, row)):
                try:
                    x = float(cell)
                except ValueError:
                    raise SweepError(f"--list {p} line {line}, column {key}: '{cell.strip()}' is not a number; "
                                     f"valid: {PARAMS[key].range_text}") from None
                if not bool(PARAMS[key].ok(np.asarray([x]))[0]):
                    raise SweepError(f"--list {p} line {line}, column {key}: {key} = {cell.strip()} is out of "
                                     f"range; valid: {PARAMS[key].range_text}")
                cols[j].append(x)
        if not cols or not cols[0]:
            raise SweepError(f"--list {p}: no design rows after the header")
        data = {k: np.asarray(v, dtype=float) for k, v in zip(header, cols)}
        return cls(str(p), data, hashlib.sha256(raw).hexdigest())

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(self.data)

    @property
    def n(self) -> int:
        return len(next(iter(self.data.values())))

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {k: (float(v.min()), float(v.max())) for k, v in self.data.items()}

    def columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        return {k: v[lo:hi] for k, v in self.data.items()}

    def describe(self) -> dict:
        return {"kind": "list", "columns": list(self.keys), "rows": self.n, "sha256": self.sha256}


_MASK64 = (1 << 64) - 1


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finalizer on uint64 arrays: a fast, well-mixed bijection."""
    with np.errstate(over="ignore"):
        x = x ^ (x >> np.uint64(30))
        x = x * np.uint64(0xBF58476D1CE4E5B9)
        x = x ^ (x >> np.uint64(27))
        x = x * np.uint64(0x94D049BB133111EB)
        return x ^ (x >> np.uint64(31))


def _key(seed: int, *words: int) -> np.uint64:
    h = np.asarray([seed & _MASK64], dtype=np.uint64)
    for w in words:
        h = _mix(h ^ np.uint64(w & _MASK64))
    return np.uint64(int(h[0]))


def _permutation(i: np.ndarray, n: int, keys: Sequence[np.uint64]) -> np.ndarray:
    """A keyed pseudo-random permutation of range(n), evaluated at indices ``i``.

    A 4-round balanced Feistel network on 2h bits (2^(2h) >= n), restricted
    to [0, n) by cycle walking: a bijection of range(n) computed per index,
    without storing it.
    """
    bits = max(2, int(n - 1).bit_length())
    h = (bits + 1) // 2
    mask, sh = np.uint64((1 << h) - 1), np.uint64(h)

    def f(x):
        left, right = x >> sh, x & mask
        for k in keys:
            left, right = right, left ^ (_mix(right ^ k) & mask)
        return (left << sh) | right

    out = f(i.astype(np.uint64))
    bad = out >= np.uint64(n)
    while bad.any():
        out[bad] = f(out[bad])
        bad = out >= np.uint64(n)
    return out


@dataclass(frozen=True)
class LatinHypercube:
    """N designs in a box, a Latin hypercube: in each swept key the N values
    fall one in each of N equal strata of [LO, HI).

    Row i, key j is ``LO + (HI - LO) (P_j(i) + U_ij) / N`` where P_j is a
    pseudo-random permutation of range(N) and U_ij a uniform jitter in [0, 1),
    both derived from (seed, j, i) by a counter-based hash, so any range of
    rows is computed without the others (streaming, resumable) and the same
    seed gives the same designs on every machine.

    Attributes
    ----------
    n : int
        Number of designs, >= 1.
    seed : int
        0 <= seed < 2**64.
    bounds : tuple of (key, lo, hi)
        LO < HI, both in the key's valid range.
    """

    n: int
    seed: int
    bounds: tuple[tuple[str, float, float], ...]
    kind = "random"

    def __post_init__(self):
        object.__setattr__(self, "bounds", tuple((str(k), float(lo), float(hi)) for k, lo, hi in self.bounds))
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise SweepError(f"--random N = {self.n!r} must be an integer >= 1")
        if self.n > MAX_DESIGNS:
            raise SweepError(f"--random N = {self.n!r} is too large; valid: 1 to {MAX_DESIGNS} (2**63 - 1)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**64:
            raise SweepError(f"--seed {self.seed!r} must be an integer in [0, 2**64)")
        if not self.bounds:
            raise SweepError("--random needs at least one --bounds KEY=LO:HI")
        seen = set()
        for key, lo, hi in self.bounds:
            what = f"--bounds {key}={lo!r}:{hi!r}"
            check_keys([key], "--bounds key")
            if key in seen:
                raise SweepError(f"--bounds key '{key}' is given twice")
            seen.add(key)
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise SweepError(f"{what}: LO and HI must be finite")
            if lo >= hi:
                raise SweepError(f"{what}: LO {lo!r} >= HI {hi!r}; valid: LO < HI")
            _check_value(key, lo, what)
            _check_value(key, hi, what)

    @staticmethod
    def parse_bounds(text: str) -> tuple[str, float, float]:
        """Parse ``KEY=LO:HI``."""
        key, sep, rest = str(text).partition("=")
        key = key.strip()
        parts = rest.split(":")
        if not sep or not key or len(parts) != 2 or not all(p.strip() for p in parts):
            raise SweepError(f"malformed --bounds '{text}': expected KEY=LO:HI, e.g. i_hat=0:0.4")
        check_keys([key], "--bounds key")
        what = f"--bounds {text}"
        return key, _number(parts[0].strip(), what, "LO"), _number(parts[1].strip(), what, "HI")

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(b[0] for b in self.bounds)

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {k: (lo, hi) for k, lo, hi in self.bounds}

    def unit(self, lo: int, hi: int) -> np.ndarray:
        """The sample in the unit cube for rows ``lo <= i < hi``, shape (hi - lo, d)."""
        i = np.arange(lo, hi, dtype=np.uint64)
        out = np.empty((hi - lo, len(self.bounds)))
        for j in range(len(self.bounds)):
            keys = [_key(self.seed, 1, j, r) for r in range(4)]
            perm = _permutation(i, self.n, keys)
            jit = _mix(_mix(i ^ _key(self.seed, 2, j)))
            u = (jit >> np.uint64(11)).astype(float) * 2.0**-53
            out[:, j] = (perm.astype(float) + u) / self.n
        return out

    def columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        u = self.unit(lo, hi)
        return {k: np.minimum(a + (b - a) * u[:, j], np.nextafter(b, a)) for j, (k, a, b) in enumerate(self.bounds)}

    def describe(self) -> dict:
        return {"kind": "random", "method": "latin-hypercube/feistel-v1", "n": self.n, "seed": self.seed,
                "bounds": [list(b) for b in self.bounds]}


Sampling = Grid | DesignList | LatinHypercube


# --------------------------------------------------------------------------
# the spec
# --------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep: group, base design, sampling and objectives.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
    sampling : Grid, DesignList or LatinHypercube
    preset, start : str, optional
        As for ``ggopt modes`` (default preset: the group's own).
    sets : sequence of "KEY=VALUE" or (key, value)
        Overrides of the base design; swept keys override them in turn.
    objectives : sequence of str, optional
        Names from the objective registry (case-insensitive); default
        :func:`ggopt.core.objectives.default_objectives` of the group.

    Attributes
    ----------
    base : ResolvedDesign
        The validated base design.
    objective_names : tuple of str
    columns : tuple of str
        The output columns: every design key (KEYS order), then the objectives.
    n_designs : int

    Raises
    ------
    SweepError, DesignError, ObjectiveError, ConfigError, GroupError
        All GGoptError: the CLI prints one line and exits 2.
    """

    group: str
    sampling: Sampling
    preset: str | None = None
    start: str | None = None
    sets: tuple = ()
    objectives: tuple[str, ...] | None = None
    source: str | None = None
    base: ResolvedDesign = field(init=False, repr=False)
    objective_names: tuple[str, ...] = field(init=False)

    def __post_init__(self):
        check_group(self.group)
        object.__setattr__(self, "sets", tuple(self.sets))
        if not isinstance(self.sampling, (Grid, DesignList, LatinHypercube)):
            raise SweepError(f"sampling must be a Grid, DesignList or LatinHypercube, got {type(self.sampling).__name__}")
        base = resolve_design(self.group, self.preset, self.start, self.sets)
        object.__setattr__(self, "base", base)
        names = list(self.objectives) if self.objectives else default_objectives(self.group)
        canon = []
        for name in names:
            o = get_objective(str(name), self.group).name
            if o in canon:
                raise SweepError(f"objective '{o}' is given twice")
            canon.append(o)
        object.__setattr__(self, "objective_names", tuple(canon))
        option = {"grid": "--grid", "random": "--bounds"}.get(self.sampling.kind)
        if option:
            for key in self.sampling.keys:
                _check_swept_key(key, self.group, option)
        self._check_inertias()

    def _check_inertias(self) -> None:
        """Every design's body inertias are physical: checked at the box's worst corners."""
        ranges = self.sampling.ranges()
        lo = {k: ranges.get(k, (self.base.design[k],) * 2)[0] for k in ("A_b0", "B_b0", "C_b0")}
        hi = {k: ranges.get(k, (self.base.design[k],) * 2)[1] for k in ("A_b0", "B_b0", "C_b0")}
        for k, (o1, o2) in {"A_b0": ("B_b0", "C_b0"), "B_b0": ("A_b0", "C_b0"), "C_b0": ("A_b0", "B_b0")}.items():
            tol = 1e-12 * (hi[k] + lo[o1] + lo[o2])
            if hi[k] > lo[o1] + lo[o2] + tol:
                raise SweepError(
                    f"the sweep reaches {k} = {hi[k]!r} with {o1} = {lo[o1]!r} and {o2} = {lo[o2]!r}: "
                    "body inertias not physical; valid: each at most the sum of the other two"
                )

    # -- derived ------------------------------------------------------------
    @property
    def n_designs(self) -> int:
        return self.sampling.n

    @property
    def columns(self) -> tuple[str, ...]:
        return KEYS + self.objective_names

    def design_columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Every design key for rows ``lo <= i < hi``: (hi - lo,) float arrays."""
        n = hi - lo
        swept = self.sampling.columns(lo, hi)
        return {k: np.asarray(swept[k], dtype=float) if k in swept else np.full(n, self.base.design[k])
                for k in KEYS}

    def to_dict(self) -> dict:
        """The canonical description hashed into the sweep state."""
        return {
            "group": self.group,
            "preset": self.base.preset,
            "start": self.base.start,
            "base_design": {k: float(self.base.design[k]) for k in KEYS},
            "sampling": self.sampling.describe(),
            "objectives": list(self.objective_names),
            "columns": list(self.columns),
        }

    def digest(self) -> str:
        """SHA-256 of :meth:`to_dict` (canonical JSON)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()

    # -- studies ------------------------------------------------------------
    @classmethod
    def from_study(cls, data: Mapping, source: str = "study", base_dir: str | os.PathLike | None = None) -> "SweepSpec":
        """A spec from a study table (the TOML schema; see ``configs/studies``).

        Keys: ``description``, ``group`` (required), ``preset``, ``start``,
        ``set`` (list of "KEY=VALUE"), exactly one sampling -- ``grid`` (list
        of "KEY=START:STOP:NUM", slowest first), ``list`` (a CSV path,
        relative to ``base_dir``), or ``random`` (N) with ``seed`` and
        ``bounds`` (list of "KEY=LO:HI") -- and ``objectives`` (list).
        Unknown keys are an error naming them.
        """
        if not isinstance(data, Mapping):
            raise SweepError(f"{source}: a study must be a table")
        for key in data:
            if key not in STUDY_KEYS:
                raise SweepError(f"{source}: unknown key '{key}'{suggest(key, STUDY_KEYS)}; "
                                 f"valid: {', '.join(STUDY_KEYS)}")

        def strings(key):
            v = data.get(key, [])
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                raise SweepError(f"{source}: '{key}' must be a list of strings")
            return v

        def text(key):
            v = data.get(key)
            if v is not None and not isinstance(v, str):
                raise SweepError(f"{source}: '{key}' must be a string, got {v!r}")
            return v

        group = text("group")
        if group is None:
            raise SweepError(f"{source}: 'group' is required; valid: {', '.join(GROUPS)}")
        kinds = [k for k in ("grid", "list", "random") if k in data]
        if len(kinds) != 1:
            raise SweepError(f"{source}: give exactly one sampling of grid, list, random; got "
                             f"{', '.join(kinds) if kinds else 'none'}")
        if kinds[0] != "random":
            for k in ("seed", "bounds"):
                if k in data:
                    raise SweepError(f"{source}: '{k}' belongs with 'random', not with '{kinds[0]}'")
        try:
            if kinds[0] == "grid":
                sampling = Grid.parse(strings("grid"))
            elif kinds[0] == "list":
                path = Path(text("list") or "")
                if base_dir is not None and not path.is_absolute():
                    path = Path(base_dir) / path
                sampling = DesignList.read(path)
            else:
                n, seed = data["random"], data.get("seed")
                if seed is None:
                    raise SweepError("'random' needs a 'seed' (an integer, for reproducibility)")
                sampling = LatinHypercube(n, seed, tuple(LatinHypercube.parse_bounds(b) for b in strings("bounds")))
            return cls(group, sampling, text("preset"), text("start"), tuple(strings("set")),
                       tuple(strings("objectives")) or None, source)
        except GGoptError as exc:
            raise type(exc)(f"{source}: {exc}") from None


def study_names() -> list[str]:
    """Names of the studies shipped in ``ggopt/configs/studies``."""
    folder = config_path("studies")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")) if folder.is_dir() else []


def load_study(name_or_path: str | os.PathLike, **overrides) -> SweepSpec:
    """Load a study: a shipped name (``fig10``) or a path to a TOML file.

    Parameters
    ----------
    name_or_path : str or path
        A name of :func:`study_names`, or a TOML file (a ``list`` in it is
        relative to the file's folder).
    **overrides
        Replace keys of the study table before it is validated (``preset``,
        ``start``, ``objectives``; ``set`` is appended to the study's).
        None or empty values are ignored.

    Returns
    -------
    SweepSpec
    """
    names = study_names()
    text = str(name_or_path)
    if text in names:
        path = config_path("studies", f"{text}.toml")
    else:
        path = Path(text)
        if path.is_dir():
            raise SweepError(f"--study '{text}' is a directory; valid: {', '.join(names)}, or a FILE.toml")
        if path.suffix != ".toml" and not path.exists():
            raise SweepError(f"unknown study '{text}'{suggest(text, names)}; valid: {', '.join(names)}, or a FILE.toml")
    data = dict(read_toml(path))
    own = data.get("set", [])
    if isinstance(own, list) and all(isinstance(x, str) for x in own):
        check_unique_sets(own, f"study {path.name}: set")
    for key, value in overrides.items():
        if value is None or value == () or value == []:
            continue
        if key == "set":
            base = data.get("set", [])
            data["set"] = ([base] if isinstance(base, str) else list(base)) + list(value)
        else:
            data[key] = list(value) if isinstance(value, tuple) else value
    return SweepSpec.from_study(data, source=f"study {path.name}", base_dir=path.parent)


# --------------------------------------------------------------------------
# evaluation
# --------------------------------------------------------------------------

def evaluate_designs(group: str, design_columns: Mapping[str, object], objectives: Sequence[str] | None = None,
                     *, row_offset: int = 0) -> dict[str, np.ndarray]:
    """Evaluate N designs to output columns.

    Parameters
    ----------
    group : str
    design_columns : mapping of str to float or (N,) array
        Every design key.
    objectives : sequence of str, optional
        Registry names; default the group's default objectives.
    row_offset : int
        The first design's row in the sweep (for error messages).

    Returns
    -------
    dict of str to ndarray, shape (N,)
        Every key of KEYS (in order), then each objective (float; ``stable``
        is 0/1, t_half inf for unstable designs).
    """
    ev = evaluate(group, design_columns, index_offset=row_offset)
    names = list(objectives) if objectives else default_objectives(group)
    values = compute(ev, names)
    out = {k: np.ascontiguousarray(ev.params[k], dtype=float) for k in KEYS}
    out.update({k: np.ascontiguousarray(v, dtype=float) for k, v in values.items()})
    return out


# --------------------------------------------------------------------------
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


def output_format(path: str | os.PathLike) -> str:
    """``"csv"`` or ``"parquet"`` from the file's suffix.

    Parameters
    ----------
    path : str or path
        The output file: ``.csv``, ``.parquet`` or ``.pq`` (any case).
    """
    name = Path(path).name.lower()
    for suffix, fmt in _FORMATS.items():
        if name.endswith(suffix):  # also a bare ".csv", which has no suffix for pathlib
            return fmt
    raise SweepError(f"output '{path}' must end in .csv, .parquet or .pq")


def state_paths(out_path: str | os.PathLike) -> tuple[Path, Path]:
    """(part file, state journal) beside ``out_path``."""
    out = Path(out_path)
    return out.with_name(out.name + ".sweep-part"), out.with_name(out.name + ".sweep-state")


def discard_state(out_path: str | os.PathLike) -> None:
    """Delete an interrupted sweep's part file and journal beside ``out_path`` (to start over)."""
    for p in state_paths(out_path):
        p.unlink(missing_ok=True)


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _chunk_bytes(fmt: str, cols: dict[str, np.ndarray], first: bool) -> bytes:
    """One chunk's bytes in the part file (CSV text, or raw float64 columns)."""
    if fmt == "csv":
        import pyarrow as pa
        import pyarrow.csv as pacsv

        buf = io.BytesIO()
        pacsv.write_csv(pa.table(cols), buf, pacsv.WriteOptions(include_header=first))
        return buf.getvalue()
    return b"".join(np.ascontiguousarray(v, dtype="<f8").tobytes() for v in cols.values())


def _write_parquet(part: Path, tmp: Path, columns: Sequence[str], chunks: list[dict], meta: dict) -> None:
    import pyarrow as pa

    schema = pa.schema([(c, pa.float64()) for c in columns],
                       metadata={"ggopt.sweep": json.dumps(meta, sort_keys=True)})
    ncol = len(columns)
    try:
        _write_parquet_body(part, tmp, schema, ncol, chunks)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write_parquet_body(part: Path, tmp: Path, schema, ncol: int, chunks: list[dict]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    with open(part, "rb") as src, open(tmp, "wb") as dst:
        writer = pq.ParquetWriter(dst, schema)
        for c in chunks:
            src.seek(c["start"])
            arr = np.frombuffer(src.read(c["end"] - c["start"]), dtype="<f8").reshape(ncol, c["rows"])
            writer.write_table(pa.Table.from_arrays([pa.array(a) for a in arr], schema=schema),
                               row_group_size=max(1, c["rows"]))
        writer.close()
        dst.flush()
        os.fsync(dst.fileno())


def _append_line(fd: int, record: dict) -> None:
    os.write(fd, (json.dumps(record, sort_keys=True) + "\n").encode())
    os.fsync(fd)


def _read_state(state: Path) -> tuple[dict, list[dict], int]:
    """Header, journaled chunks and the byte length of the valid journal."""
    raw = state.read_bytes()
    lines = raw.split(b"\n")
    try:
        if len(lines) < 2:
            raise ValueError
        header = json.loads(lines[0])
        if not isinstance(header, dict) or header.get("ggopt_sweep_state") != _STATE_FORMAT:
            raise ValueError
    except ValueError:
        raise SweepStateError(f"corrupt sweep state {state}: unreadable header; delete it and its "
                              f"{state.name.replace('.sweep-state', '.sweep-part')} to start over") from None
    chunks, valid = [], len(lines[0]) + 1
    body = lines[1:]
    for j, line in enumerate(body):
        last = j == len(body) - 1
        if last:  # "" after the final newline, or a line torn by a kill (no newline yet)
            break
        try:
            rec = json.loads(line)
            prev = chunks[-1] if chunks else {"end": 0, "lo": 0, "rows": 0}
            ok = (isinstance(rec, dict) and rec.get("chunk") == len(chunks)
                  and all(isinstance(rec.get(k), int) for k in ("start", "end", "rows", "lo"))
                  and isinstance(rec.get("sha256"), str) and rec["start"] == prev["end"]
                  and rec["lo"] == prev["lo"] + prev["rows"] and rec["end"] >= rec["start"] and rec["rows"] > 0)
        except ValueError:
            ok = False
        if not ok:
            raise SweepStateError(f"corrupt sweep state {state}: bad journal line {j + 2}; delete it and its "
                                  "part file to start over")
        chunks.append(rec)
        valid += len(line) + 1
    return header, chunks, valid


def _libraries() -> dict[str, str]:
    """Versions of the libraries whose output bytes a sweep depends on."""
    import pyarrow

    return {"numpy": np.__version__, "pyarrow": pyarrow.__version__}


def _names(libs) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted((libs or {}).items())) or "unknown libraries"


def _difference(old: dict, new: dict) -> str:
    keys = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    return ", ".join(keys) or "its hash"


def run_sweep(
    spec: SweepSpec,
    out_path: str | os.PathLike,
    *,
    resume: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Evaluate every design of ``spec`` and write them to ``out_path``.

    Parameters
    ----------
    spec : SweepSpec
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

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        A busy output, a bad path; :class:`SweepStateError` (a SweepError)
        for a refused resume or a corrupt state.
    """
    t0 = time.perf_counter()
    out = Path(out_path)
    fmt = output_format(out)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer))
                                   or chunk_size < 1):
        raise SweepError(f"--chunk-size {chunk_size!r} must be an integer >= 1")
    if out.is_dir():
        raise SweepError(f"output '{out}' is a directory")
    if not out.parent.is_dir():
        why = "is not a directory" if out.parent.exists() else "does not exist"
        raise SweepError(f"output directory '{out.parent}' {why}")
    part, state = state_paths(out)
    n = spec.n_designs
    header = {"ggopt_sweep_state": _STATE_FORMAT, "version": __version__, "libraries": _libraries(),
              "spec_sha256": spec.digest(), "spec": spec.to_dict(), "format": fmt, "n_designs": n}

    try:
        fd = os.open(part, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise SweepError(f"cannot write beside '{out}': {exc.strerror or exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"another ggopt sweep is writing '{out}' (its {part.name} is locked)") from None
        chunks: list[dict] = []
        if state.exists() and not resume:
            try:
                done = sum(c["rows"] for c in _read_state(state)[1])
            except SweepError:
                done = "?"
            raise SweepError(f"an interrupted sweep into '{out}' exists ({done} of its designs written, state "
                             f"{state.name}): pass --resume to continue it, or delete {state.name} and "
                             f"{part.name} to start over")
        if state.exists():
            old, chunks, valid = _read_state(state)
            if old.get("version") != __version__:
                raise SweepStateError(f"cannot resume '{out}': its partial sweep was made by ggopt "
                                      f"{old.get('version')}, this is ggopt {__version__}; delete {state.name} and "
                                      f"{part.name} to start over")
            if old.get("libraries") != header["libraries"]:
                raise SweepStateError(f"cannot resume '{out}': its partial sweep was made with "
                                      f"{_names(old.get('libraries'))}, this run has {_names(header['libraries'])} "
                                      f"(the bytes could differ); delete {state.name} and {part.name} to start over")
            if old.get("spec_sha256") != header["spec_sha256"] or old.get("spec") != header["spec"]:
                raise SweepStateError(f"cannot resume '{out}': the sweep spec differs from the interrupted run's "
                                      f"({_difference(old.get('spec') or {}, header['spec'])}); rerun it unchanged, "
                                      f"or delete {state.name} and {part.name} to start over")
            if old.get("format") != fmt or old.get("n_designs") != n:
                raise SweepStateError(f"cannot resume '{out}': the state's format/size differ; delete {state.name} "
                                      f"and {part.name} to start over")
            if chunk_size is not None and chunk_size != old.get("chunk_size"):
                raise SweepStateError(f"cannot resume '{out}': --chunk-size {chunk_size} differs from the interrupted "
                                      f"run's {old.get('chunk_size')} (it changes the output bytes)")
            chunk_size = int(old["chunk_size"])
            # The state of a CSV sweep that died after its final rename: verify the output instead.
            data_path = part
            if (fmt == "csv" and os.fstat(fd).st_size == 0 and chunks and chunks[-1]["lo"] + chunks[-1]["rows"] == n
                    and out.exists()):
                data_path = out
            with open(data_path, "rb") as f:
                for c in chunks:
                    f.seek(c["start"])
                    blob = f.read(c["end"] - c["start"])
                    if len(blob) != c["end"] - c["start"] or hashlib.sha256(blob).hexdigest() != c["sha256"]:
                        raise SweepStateError(f"corrupt sweep state for '{out}': chunk {c['chunk']} of "
                                              f"{data_path.name} fails its checksum; delete {state.name} and "
                                              f"{part.name} to start over")
            if data_path == out:
                os.close(fd)
                fd = -1
                part.unlink(missing_ok=True)
                state.unlink()
                _fsync_dir(out.parent)
                rows = sum(c["rows"] for c in chunks)
                if progress:
                    progress(rows, n)
                return SweepResult(out, fmt, rows, len(chunks), chunk_size, rows, time.perf_counter() - t0)
            end = chunks[-1]["end"] if chunks else 0
            os.ftruncate(fd, end)  # drop the unjournaled tail of a killed run
            os.fsync(fd)
            with open(state, "r+b") as f:  # drop a torn journal line
                f.truncate(valid)
                f.flush()
                os.fsync(f.fileno())
        else:
            chunk_size = int(chunk_size or DEFAULT_CHUNK_SIZE)
            header["chunk_size"] = chunk_size
            os.ftruncate(fd, 0)
            os.fsync(fd)
            tmp = state.with_name(state.name + ".tmp")
            with open(tmp, "wb") as f:
                f.write((json.dumps(header, sort_keys=True) + "\n").encode())
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, state)
            _fsync_dir(out.parent)
        header["chunk_size"] = chunk_size
        resumed = sum(c["rows"] for c in chunks)
        if progress:
            progress(resumed, n)
        sfd = os.open(state, os.O_WRONLY | os.O_APPEND)
        try:
            pos = chunks[-1]["end"] if chunks else 0
            os.lseek(fd, pos, os.SEEK_SET)
            lo = resumed
            while lo < n:
                hi = min(n, lo + chunk_size)
                try:
                    cols = evaluate_designs(spec.group, spec.design_columns(lo, hi), spec.objective_names,
                                            row_offset=lo)
                except GGoptError as exc:
                    # Deterministic: a rerun fails the same way, and a fixed spec cannot resume
                    # this state, so keeping it would only block the next run.
                    os.close(sfd)
                    sfd = -1
                    state.unlink(missing_ok=True)
                    part.unlink(missing_ok=True)
                    raise type(exc)(f"{exc} (no output written)") from None
                blob = _chunk_bytes(fmt, cols, first=(lo == 0))
                view = memoryview(blob)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
                rec = {"chunk": len(chunks), "lo": lo, "rows": hi - lo, "start": pos, "end": pos + len(blob),
                       "sha256": hashlib.sha256(blob).hexdigest()}
                _append_line(sfd, rec)
                chunks.append(rec)
                pos, lo = rec["end"], hi
                if progress:
                    progress(lo, n)
        finally:
            if sfd >= 0:
                os.close(sfd)
        # finish: the output appears complete, by one rename
        if fmt == "csv":
            os.replace(part, out)
        else:
            tmp = out.with_name(out.name + ".sweep-tmp")
            meta = {"version": __version__, "spec": spec.to_dict()}
            _write_parquet(part, tmp, spec.columns, chunks, meta)
            os.replace(tmp, out)
        _fsync_dir(out.parent)
        state.unlink()
        part.unlink(missing_ok=True)
        _fsync_dir(out.parent)
        return SweepResult(out, fmt, n, len(chunks), chunk_size, resumed, time.perf_counter() - t0)
    except OSError as exc:  # disk full, permissions: the journaled prefix stays resumable
        raise SweepError(f"cannot write '{out}' or its sweep state: {exc.strerror or exc}; what was finished "
                         "is kept, rerun with --resume once fixed") from None
    finally:
        if fd >= 0:
            os.close(fd)
