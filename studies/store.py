"""The sweep's files: output formats, the part file and the fsynced journal that makes a sweep resumable.

The journal ``OUT.sweep-state`` has the one journal format of every resumable run
(:mod:`ggopt.execution.journal`): a header of kind ``"sweep"``, then one record per chunk.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Sequence

import numpy as np



from .errors import _FORMATS, SweepError, SweepStateError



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


def bool_columns(columns: Sequence[str]) -> set[str]:
    """The columns written as booleans: objectives whose unit is 0/1 (``stable``)."""
    from ggopt.core.objectives import OBJECTIVES

    return {c for c in columns if c in OBJECTIVES and OBJECTIVES[c].unit == "0/1"}


def _csv_floats(values: np.ndarray):
    """A float64 column as CSV text that always reads back as float: ``3.0``, never ``3``; ``0.0`` for -0.0."""
    import pyarrow as pa
    import pyarrow.compute as pc

    text = pc.cast(pa.array(np.asarray(values, dtype=float) + 0.0), pa.string())
    return pc.if_else(pc.match_substring_regex(text, r"^-?[0-9]+$"), pc.binary_join_element_wise(text, ".0", ""),
                      text)


def _chunk_bytes(fmt: str, cols: dict[str, np.ndarray], first: bool) -> bytes:
    """One chunk's bytes in the part file (CSV text, or raw float64 columns).

    CSV: floats always with a decimal point or exponent (``3.0``, ``inf``),
    booleans as ``true``/``false`` (docs/conventions.md, "Sweep columns").
    """
    if fmt == "csv":
        import pyarrow as pa
        import pyarrow.csv as pacsv

        flags = bool_columns(cols)
        table = pa.table({k: (pa.array(np.asarray(v) != 0) if k in flags else _csv_floats(v)) for k, v in cols.items()})
        buf = io.BytesIO()
        pacsv.write_csv(table, buf, pacsv.WriteOptions(include_header=first, quoting_style="none"))
        return buf.getvalue()
    return b"".join(np.ascontiguousarray(v, dtype="<f8").tobytes() for v in cols.values())


def _write_parquet(part: Path, tmp: Path, columns: Sequence[str], chunks: list[dict], meta: dict) -> None:
    import pyarrow as pa

    flags = bool_columns(columns)
    schema = pa.schema([(c, pa.bool_() if c in flags else pa.float64()) for c in columns],
                       metadata={"ggopt.studies": json.dumps(meta, sort_keys=True)})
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
            writer.write_table(pa.Table.from_arrays([pa.array(a != 0) if f.type == pa.bool_() else pa.array(a + 0.0)
                                                     for a, f in zip(arr, schema)], schema=schema),
                               row_group_size=max(1, c["rows"]))
        writer.close()
        dst.flush()
        os.fsync(dst.fileno())


def _read_state(state: Path) -> tuple[dict, list[dict], int]:
    """Header, journaled chunks and the byte length of the valid journal (:func:`ggopt.execution.read_journal`)."""
    from ggopt.execution import JournalError, read_journal

    try:
        header, records, valid = read_journal(state, "sweep")
    except JournalError as exc:
        if exc.line == 1:
            raise SweepStateError(f"corrupt sweep state {state}: unreadable header; delete it and its "
                                  f"{state.name.replace('.sweep-state', '.sweep-part')} to start over") from None
        raise SweepStateError(f"corrupt sweep state {state}: bad journal line {exc.line}; delete it and its "
                              "part file to start over") from None
    chunks: list[dict] = []
    for j, rec in enumerate(records):
        prev = chunks[-1] if chunks else {"end": 0, "lo": 0, "rows": 0}
        ok = (rec.get("chunk") == len(chunks)
              and all(isinstance(rec.get(k), int) for k in ("start", "end", "rows", "lo"))
              and isinstance(rec.get("sha256"), str) and rec["start"] == prev["end"]
              and rec["lo"] == prev["lo"] + prev["rows"] and rec["end"] >= rec["start"] and rec["rows"] > 0)
        if not ok:
            raise SweepStateError(f"corrupt sweep state {state}: bad journal line {j + 2}; delete it and its "
                                  "part file to start over")
        chunks.append(rec)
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


