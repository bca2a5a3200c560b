"""Benchmark of ``ggopt sweep --scheduler local``: a sweep on Dask workers against in-process.

A 10^6-point lateral grid (b_a x bp_a x gamma2, 100 x 100 x 100) is swept
with :func:`ggopt.studies.run_sweep` in this process, then on a
``LocalCluster`` of ``--workers`` single-threaded worker processes started
in the same process (``scheduler="local"``), end to end: evaluation, encoding,
the transfer of each chunk's bytes back, writing, journal, fsyncs and rename.
The in-process run is the baseline run in the same process; the ratio of the
rates is the speed-up. The cluster's start-up and shutdown are timed apart
(``get_executor`` alone) and reported, since they are in the end-to-end time.
The two files are compared by SHA-256. The load average is printed: on a
shared machine the ratio means more than the rates.

In this process the evaluator already splits a large batch's eigenvalue
solves over one thread per CPU (``core/analysis/modal.py``, LAPACK releases the GIL),
so on 2 cores the in-process baseline already uses both cores for the
dominant part; 2 local workers can only add the parts that run on one thread
in-process (design columns, objectives, CSV encoding), and each worker's
chunk bytes travel back to this process.

    python benchmarks/bench_scale.py [--n 1000000] [--workers 2] [--formats csv,parquet] [--chunk-size N]
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
import time


def grid(n: int) -> list[str]:
    """A lateral grid of n = k^3 designs."""
    k = round(n ** (1 / 3))
    assert k**3 == n, f"n must be a cube, got {n}"
    return [f"b_a=1:10:{k}", f"bp_a=0:10:{k}", f"gamma2=0.01:3:{k}"]


def sha(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def one(spec, path: str, chunk, scheduler, workers) -> float:
    """Wall seconds of one sweep."""
    from ggopt.studies import run_sweep

    t0 = time.perf_counter()
    run_sweep(spec, path, chunk_size=chunk, scheduler=scheduler, workers=workers)
    return time.perf_counter() - t0


def startup(workers: int) -> float:
    """Seconds to start and stop a LocalCluster of ``workers`` (no task)."""
    from ggopt.execution import get_executor

    t0 = time.perf_counter()
    with get_executor("local", workers):
        pass
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="designs (a cube)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--formats", default="csv,parquet", help="comma-separated: csv, parquet")
    ap.add_argument("--chunk-size", type=int, default=None, help="designs per chunk (default: the sweep's)")
    args = ap.parse_args()
    from ggopt.studies import Grid, SweepSpec

    spec = SweepSpec("lateral", Grid.parse(grid(args.n)))
    print(f"lateral grid {args.n} designs, chunk {args.chunk_size or 'default'}, {os.cpu_count()} CPUs, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    up = startup(args.workers)
    print(f"LocalCluster({args.workers} workers) start + stop alone: {up:.2f} s")
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in args.formats.split(","):
            a, b = os.path.join(tmp, f"in.{fmt}"), os.path.join(tmp, f"dask.{fmt}")
            t_in = one(spec, a, args.chunk_size, None, None)
            t_dk = one(spec, b, args.chunk_size, "local", args.workers)
            same = sha(a) == sha(b)
            os.unlink(a)
            os.unlink(b)
            print(f"{fmt:8s} in-process {args.n / t_in:9.0f} designs/s ({t_in:6.2f} s)   "
                  f"local x{args.workers} {args.n / t_dk:9.0f} designs/s ({t_dk:6.2f} s, incl. start-up)   "
                  f"ratio {t_in / t_dk:.2f}x   excl. start-up {t_in / max(t_dk - up, 1e-9):.2f}x   "
                  f"sha256 identical: {same}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
