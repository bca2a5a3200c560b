"""Samplings of a design space: grids, design lists and Latin hypercubes, addressable by row."""

from __future__ import annotations

import csv
import hashlib
import io
import math
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Sequence

import numpy as np
import scipy

from ggopt.configs import parse_finite
from ggopt.core.spacecraft.params import suggest
from .errors import MAX_DESIGNS, SweepError

#: The most designs of a Latin hypercube (``--random N``): its sample is drawn whole, 8 bytes per key and design.
MAX_RANDOM = 10**7





def _number(text: str, what: str, key: str) -> float:
    return parse_finite(text, f"{what}: {key} value", SweepError)


def _check_value(key: str, value: float, what: str, table=None) -> None:
    """``value`` inside the range of ``key`` in ``table`` (a description's parameters; None: checked by the spec)."""
    if table is None:
        return
    param = table[key]
    if not bool(param.ok(np.asarray([value]))[0]):
        raise SweepError(f"{what}: {key} = {float(value)!r} is out of range; valid: {param.range_text}")


def _check_key(key: str, what: str, table=None) -> None:
    """A design key of ``table`` (a description's parameters; None: checked by the spec, which knows them)."""
    if table is not None and key not in table:
        raise SweepError(f"unknown {what} '{key}'{suggest(key, list(table))}; valid: {', '.join(table) or 'none (no [parameters] table)'}")


def _check_swept_key(key: str, group: str, option: str, spacecraft) -> None:
    """A swept key: one of the spacecraft's, and one that changes the group's equations."""
    from ggopt.core.spacecraft.linear import linear_model

    _check_key(key, f"{option} key", spacecraft.parameters)
    keys = linear_model(spacecraft).keys_in(group)
    if key not in keys:
        raise SweepError(
            f"{option} key '{key}' does not affect the {group} group; "
            f"keys that do: {', '.join(keys)}"
        )


def _paper_table(table):
    """``table``, or the paper's parameters (configs/presets) when None."""
    if table is not None:
        return table
    from ggopt.configs import spacecraft_of

    return spacecraft_of().parameters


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
    #: The parameters of a spacecraft description (docs/spacecraft.md); None for the paper's keys.
    table: object = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        what = f"--grid {self.text}"
        _check_key(self.key, "--grid key", self.table)
        if isinstance(self.num, bool) or not isinstance(self.num, (int, np.integer)) or self.num < 1:
            raise SweepError(f"{what}: NUM = {self.num!r} must be an integer >= 1")
        if not (math.isfinite(self.start) and math.isfinite(self.stop)):
            bad = self.start if not math.isfinite(self.start) else self.stop
            raise SweepError(f"{what}: '{float(bad)!r}' is not a finite number; valid: finite START <= STOP")
        if self.start > self.stop:
            raise SweepError(f"{what}: START {self.start!r} > STOP {self.stop!r}; valid: START <= STOP")
        if self.num > 1 and self.start == self.stop:
            raise SweepError(f"{what}: START = STOP with NUM = {self.num} repeats one value; use NUM 1")
        if self.num == 1 and self.start != self.stop:
            raise SweepError(f"{what}: NUM 1 with START != STOP is ambiguous; valid: START = STOP, or NUM >= 2")
        _check_value(self.key, self.start, what, self.table)
        _check_value(self.key, self.stop, what, self.table)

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
    def parse(cls, text: str, table=None) -> "GridAxis":
        """Parse ``KEY=START:STOP:NUM`` (keys of ``table``, a description's parameters, if given)."""
        key, sep, rest = str(text).partition("=")
        key = key.strip()
        parts = rest.split(":")
        if not sep or not key or len(parts) != 3 or not all(p.strip() for p in parts):
            raise SweepError(f"malformed --grid '{text}': expected KEY=START:STOP:NUM, e.g. gamma2=0.1:2:191")
        what = f"--grid {text}"
        _check_key(key, "--grid key", table)
        start = _number(parts[0].strip(), what, "START")
        stop = _number(parts[1].strip(), what, "STOP")
        try:
            num = int(parts[2].strip())
        except ValueError:
            raise SweepError(f"{what}: NUM '{parts[2].strip()}' is not an integer >= 1") from None
        try:
            return cls(key, start, stop, num, table)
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
    def parse(cls, texts: Sequence[str], table=None) -> "Grid":
        """A grid from ``KEY=START:STOP:NUM`` strings, slowest axis first (``table``: see GridAxis)."""
        return cls(tuple(GridAxis.parse(t, table) for t in texts))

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
    """Designs given as the rows of a CSV or Parquet file (a sweep's own output reads back).

    The columns named by design keys (any subset of the spacecraft's; the rest come from
    the base design) are used; every other column -- a sweep's objective
    columns, a pandas index column -- is ignored and named in ``ignored``.
    Each row is one design. The file is read and checked when the object is
    made: a bad value is an error naming its line (CSV) or row (Parquet) and
    column.

    Attributes
    ----------
    path : str
    data : dict of str to ndarray, shape (N,)
    sha256 : str
        Of the file's bytes (part of the sweep spec: a changed file cannot be resumed).
    ignored : tuple of str
        The columns that are not design keys, in file order.
    """

    path: str
    data: dict = field(repr=False)
    sha256: str
    ignored: tuple = ()
    kind = "list"

    @classmethod
    def read(cls, path: str | os.PathLike, table=None) -> "DesignList":
        """Read and check a CSV or Parquet design list (Parquet by its ``PAR1`` magic bytes).

        ``table``: a spacecraft description's parameters (docs/spacecraft.md), or None for the paper's keys.
        """
        table = _paper_table(table)
        p = Path(path)
        try:
            raw = p.read_bytes()
        except FileNotFoundError:
            raise SweepError(f"--list file not found: {p}") from None
        except OSError as exc:
            raise SweepError(f"cannot read --list {p}: {exc.strerror or exc}") from None
        if raw[:4] == b"PAR1":
            return cls._read_parquet(p, raw, table)
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError:
            raise SweepError(f"--list {p}: not UTF-8 text; valid: a CSV or Parquet file") from None
        reader = csv.reader(io.StringIO(text))
        header = None
        for row in reader:
            if row and any(c.strip() for c in row):
                header = [c.strip() for c in row]
                break
        if header is None:
            raise SweepError(f"--list {p}: empty file; expected a header of design keys, e.g. b_a,gamma2")
        use = cls._columns(p, header, f"line {reader.line_num}, ", table)
        cols: list[list[float]] = [[] for _ in use]
        for row in reader:
            if not row or not any(c.strip() for c in row):
                continue
            line = reader.line_num
            if len(row) != len(header):
                raise SweepError(f"--list {p} line {line}: {len(row)} values, expected {len(header)} "
                                 f"({','.join(header)})")
            for j, (col, key) in enumerate(use):
                cols[j].append(cls._value(p, f"line {line}", key, row[col].strip(), table))
        if not cols or not cols[0]:
            raise SweepError(f"--list {p}: no design rows after the header")
        data = {k: np.asarray(v, dtype=float) for (_, k), v in zip(use, cols)}
        ignored = tuple(h for i, h in enumerate(header) if i not in {c for c, _ in use})
        return cls(str(p), data, hashlib.sha256(raw).hexdigest(), ignored)

    @staticmethod
    def _columns(p: Path, header: list[str], where: str, table=None) -> list[tuple[int, str]]:
        """(column index, key) of the design-key columns; a key twice or no key at all is an error."""
        params = table
        keys = tuple(table)
        use = []
        for col, key in enumerate(header, 1):
            if key in params:
                if header.index(key) != col - 1:
                    raise SweepError(f"--list {p} {where}column {col}: '{key}' is given twice")
                use.append((col - 1, key))
        if not use:
            near = [f"'{h}'{suggest(h, keys)}" for h in header if h][:3]
            raise SweepError(f"--list {p} {where.rstrip(', ')}: no design-key column (found {', '.join(near) or 'none'});"
                             f" valid: a header naming some of {', '.join(keys)}")
        return use

    @staticmethod
    def _value(p: Path, where: str, key: str, cell, table=None) -> float:
        param = table[key]
        try:
            x = float(cell)
        except (TypeError, ValueError):
            raise SweepError(f"--list {p} {where}, column {key}: '{cell}' is not a number; "
                             f"valid: {param.range_text}") from None
        if not bool(param.ok(np.asarray([x]))[0]):
            raise SweepError(f"--list {p} {where}, column {key}: {key} = {cell} is out of "
                             f"range; valid: {param.range_text}")
        return x + 0.0

    @classmethod
    def _read_parquet(cls, p: Path, raw: bytes, table=None) -> "DesignList":
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            tbl = pq.read_table(pa.BufferReader(raw))
        except (pa.ArrowException, OSError) as exc:
            raise SweepError(f"--list {p}: not a readable Parquet file ({exc})") from None
        header = list(tbl.column_names)
        use = cls._columns(p, header, "", table)
        params = table
        if tbl.num_rows == 0:
            raise SweepError(f"--list {p}: no design rows")
        data = {}
        for _, key in use:
            col = tbl.column(key)
            if not (pa.types.is_floating(col.type) or pa.types.is_integer(col.type)):
                raise SweepError(f"--list {p} column {key}: type {col.type} is not a number; "
                                 f"valid: {params[key].range_text}")
            v = col.to_numpy(zero_copy_only=False).astype(float)
            bad = ~params[key].ok(v) | ~np.isfinite(v)
            if bad.any():
                i = int(np.argmax(bad))
                raise SweepError(f"--list {p} row {i + 1}, column {key}: {key} = {float(v[i])!r} is out of range; "
                                 f"valid: {params[key].range_text}")
            data[key] = v + 0.0
        ignored = tuple(h for h in header if h not in data)
        return cls(str(p), data, hashlib.sha256(raw).hexdigest(), ignored)

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(self.data)

    @property
    def n(self) -> int:
        return len(next(iter(self.data.values())))

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {k: (float(v.min()), float(v.max())) for k, v in self.data.items()}

    def columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Values of the listed keys for rows ``lo <= i < hi``."""
        return {k: v[lo:hi] for k, v in self.data.items()}

    def describe(self) -> dict:
        return {"kind": "list", "columns": list(self.keys), "rows": self.n, "sha256": self.sha256}


@dataclass(frozen=True)
class LatinHypercube:
    """N designs in a box, a Latin hypercube: in each swept key the N values
    fall one in each of N equal strata of [LO, HI).

    Row i, key j is ``LO + (HI - LO) u_ij`` where u is
    :class:`scipy.stats.qmc.LatinHypercube` (one random permutation of the
    strata per key, a uniform jitter in each) drawn with
    ``numpy.random.default_rng(seed)``: the same seed and scipy version give the
    same designs on every machine (the sweep's recorded sampling names the scipy
    version, so a resume under another one is refused rather than mixed). The
    sample is drawn whole, once, on first use: N is at most :data:`MAX_RANDOM`.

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
    #: The parameters of a spacecraft description (docs/spacecraft.md); None for the paper's keys.
    table: object = field(default=None, repr=False, compare=False)
    kind = "random"

    def __post_init__(self):
        object.__setattr__(self, "bounds", tuple((str(k), float(lo), float(hi)) for k, lo, hi in self.bounds))
        if isinstance(self.n, bool) or not isinstance(self.n, (int, np.integer)) or self.n < 1:
            raise SweepError(f"--random N = {self.n!r} must be an integer >= 1")
        if self.n > MAX_RANDOM:
            raise SweepError(f"--random N = {self.n!r} is too large; valid: 1 to {MAX_RANDOM} "
                             "(the hypercube is drawn whole; a larger study is a --grid or several seeds)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or not 0 <= self.seed < 2**64:
            raise SweepError(f"--seed {self.seed!r} must be an integer in [0, 2**64)")
        if not self.bounds:
            raise SweepError("--random needs at least one --bounds KEY=LO:HI")
        seen = set()
        for key, lo, hi in self.bounds:
            what = f"--bounds {key}={lo!r}:{hi!r}"
            _check_key(key, "--bounds key", self.table)
            if key in seen:
                raise SweepError(f"--bounds key '{key}' is given twice")
            seen.add(key)
            if not (math.isfinite(lo) and math.isfinite(hi)):
                bad = lo if not math.isfinite(lo) else hi
                raise SweepError(f"{what}: '{float(bad)!r}' is not a finite number; valid: finite LO < HI")
            if lo >= hi:
                raise SweepError(f"{what}: LO {lo!r} >= HI {hi!r}; valid: LO < HI")
            _check_value(key, lo, what, self.table)
            _check_value(key, hi, what, self.table)

    @staticmethod
    def parse_bounds(text: str, table=None) -> tuple[str, float, float]:
        """Parse ``KEY=LO:HI`` (``table``: a description's parameters, or None)."""
        key, sep, rest = str(text).partition("=")
        key = key.strip()
        parts = rest.split(":")
        if not sep or not key or len(parts) != 2 or not all(p.strip() for p in parts):
            raise SweepError(f"malformed --bounds '{text}': expected KEY=LO:HI, e.g. i_hat=0:0.4")
        _check_key(key, "--bounds key", table)
        what = f"--bounds {text}"
        return key, _number(parts[0].strip(), what, "LO"), _number(parts[1].strip(), what, "HI")

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(b[0] for b in self.bounds)

    def ranges(self) -> dict[str, tuple[float, float]]:
        return {k: (lo, hi) for k, lo, hi in self.bounds}

    @cached_property
    def _sample(self) -> np.ndarray:
        """The whole sample in the unit cube, (n, d), drawn once (scipy.stats.qmc)."""
        from scipy.stats import qmc  # here: importing scipy.stats costs ~0.7 s of CPU; a grid sweep needs none

        return qmc.LatinHypercube(len(self.bounds), rng=np.random.default_rng(self.seed)).random(self.n)

    def unit(self, lo: int, hi: int) -> np.ndarray:
        """The sample in the unit cube for rows ``lo <= i < hi``, shape (hi - lo, d)."""
        return self._sample[lo:hi]

    def columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Values of the swept keys for rows ``lo <= i < hi``."""
        u = self.unit(lo, hi)
        return {k: np.minimum(a + (b - a) * u[:, j], np.nextafter(b, a)) for j, (k, a, b) in enumerate(self.bounds)}

    def describe(self) -> dict:
        return {"kind": "random", "method": f"latin-hypercube/scipy.stats.qmc-{scipy.__version__}", "n": self.n,
                "seed": self.seed, "bounds": [list(b) for b in self.bounds]}


Sampling = Grid | DesignList | LatinHypercube
