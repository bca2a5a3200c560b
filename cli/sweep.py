"""``ggopt sweep``: a thin click layer over :mod:`ggopt.studies`."""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

import click

from ggopt.configs.files import dumps_json, versions, write_json
from ggopt.core import GROUPS
from ggopt.core.errors import Interrupted
from ggopt.studies import DesignList, Grid, LatinHypercube, SweepSpec, load_study, run_sweep, state_paths

from .completion import complete_key_value, complete_objective, complete_study
from .errors import UsageError
from .options import Integer, OutputPath, design_options, out_option, scheduler_option, seed_option, yes_option
from .output import csv_text, format_option
from .progress import human_bytes, human_seconds
from .units import echo_conversions

#: A sweep needs --yes (or a yes on a terminal) above this many designs, bytes or seconds.
CONFIRM_DESIGNS = 1_000_000
CONFIRM_BYTES = 1_000_000_000
CONFIRM_SECONDS = 600.0
#: Above this many designs the size is printed (stderr) before the run.
SHOW_SIZE_DESIGNS = 100_000


class _Progress:
    """A click progress bar on stderr with the rate and the elapsed time; only used on a terminal.

    A daemon thread redraws it every second, so that a chunk of an expensive objective (seconds per
    design: a Floquet shooting, a ceiling search) still shows that it runs."""

    def __init__(self, every: float = 1.0):
        import threading

        self.bar = None
        self.t0 = self.done0 = None
        self.last = 0
        self.every = every
        self._lock = threading.Lock()
        self._stop = threading.Event()

    def _rate(self, _item):
        if self.t0 is None:
            return ""
        dt = time.perf_counter() - self.t0
        r = (self.last - self.done0) / dt if dt > 0 else 0.0
        rate = f"{r:,.0f} designs/s, " if r >= 100 else (f"{r:.2g} designs/s, " if r > 0 else "")
        return f"{rate}{human_seconds(dt)} elapsed"

    def _beat(self):
        while not self._stop.wait(self.every):
            with self._lock:
                if self.bar is not None:
                    self.bar.render_progress()

    def __call__(self, done: int, total: int) -> None:
        with self._lock:
            if self.bar is None:
                import threading

                self.bar = click.progressbar(length=total, label="sweep", file=sys.stderr, show_eta=True,
                                             show_percent=True, show_pos=True, item_show_func=self._rate)
                self.bar.__enter__()
                self.t0, self.done0, self.last = time.perf_counter(), done, done
                self.bar.update(done)
                threading.Thread(target=self._beat, name="ggopt-sweep-progress", daemon=True).start()
                return
            step, self.last = done - self.last, done  # the rate shown counts this chunk
            self.bar.update(step)

    def close(self):
        self._stop.set()
        with self._lock:
            if self.bar is not None:
                self.bar.__exit__(None, None, None)
                self.bar = None


def estimate(spec: SweepSpec, fmt: str, sample: int = 4096) -> dict:
    """Designs, estimated output bytes and seconds, from evaluating and encoding the first ``sample`` designs."""
    from ggopt.studies.spec import evaluate_designs
    from ggopt.studies.store import _chunk_bytes

    n = spec.n_designs
    m = min(n, sample)
    sc = spec.base.spacecraft
    evaluate_designs(spec.group, spec.design_columns(0, min(n, 16)), spec.objective_names, spacecraft=sc)  # warm-up
    t0 = time.perf_counter()
    cols = evaluate_designs(spec.group, spec.design_columns(0, m), spec.objective_names, spacecraft=sc)
    blob = _chunk_bytes(fmt, cols, first=False)
    dt = max(time.perf_counter() - t0, 1e-9)
    return {"designs": n, "columns": len(spec.columns), "bytes": len(blob) / m * n,
            "seconds": dt / m * n, "rate": m / dt}


def size_line(est: dict, fmt: str) -> str:
    return (f"sweep: {est['designs']:,} designs x {est['columns']} columns, about {human_bytes(est['bytes'])} of "
            f"{fmt.upper()}, about {human_seconds(est['seconds'])} at {est['rate']:,.0f} designs/s")


def _check_size(spec: SweepSpec, fmt: str, yes: bool, quiet: bool) -> dict | None:
    if spec.n_designs <= SHOW_SIZE_DESIGNS:
        return None
    est = estimate(spec, fmt)
    large = (est["designs"] > CONFIRM_DESIGNS or est["bytes"] > CONFIRM_BYTES or est["seconds"] > CONFIRM_SECONDS)
    if not quiet or (large and not yes):
        click.echo(size_line(est, fmt), err=True)
    if large and not yes:
        limit = (f"more than {CONFIRM_DESIGNS:,} designs, {human_bytes(CONFIRM_BYTES)} or "
                 f"{human_seconds(CONFIRM_SECONDS)}")
        if sys.stdin.isatty() and sys.stderr.isatty():
            if not click.confirm("run it?", default=False, err=True):
                raise UsageError(f"sweep of {est['designs']:,} designs not started; valid: a smaller sampling, "
                                 "or --yes")
        else:
            raise UsageError(f"sweep of {est['designs']:,} designs is large ({limit}); valid: --yes to run it, "
                             "or a smaller sampling")
    return est


@click.command(short_help="Many designs, one row each, to CSV or Parquet (resumable).")
@click.argument("group", required=False, type=click.Choice(GROUPS, case_sensitive=False),
                metavar="[" + "|".join(GROUPS) + "]")
@design_options
@click.option("--grid", "grids", multiple=True, metavar="KEY=START:STOP:NUM", shell_complete=complete_key_value,
              help="A grid axis, numpy.linspace(START, STOP, NUM) (repeatable): a full factorial "
              "in which the LAST --grid varies fastest. START and STOP are in the key's unit "
              "(see --set).")
@click.option("--list", "list_file", metavar="FILE.csv|FILE.parquet",
              help="Designs as the rows of a CSV or Parquet file (a sweep's own output works): the columns named "
              "by design keys are used, the others are ignored (and named); missing keys come from the base design.")
@click.option("--random", "n_random", type=Integer(metavar="N"), metavar="N",
              help="N designs of a Latin hypercube in the --bounds box (seeded: --seed, or one drawn and printed).")
@seed_option("Seed of --random (the same seed, the same designs); drawn and printed when not given.")
@click.option("--bounds", multiple=True, metavar="KEY=LO:HI", shell_complete=complete_key_value,
              help="A --random axis, LO < HI, in the key's unit (repeatable).")
@click.option("--study", metavar="NAME|FILE.toml", shell_complete=complete_study,
              help="A TOML study holding the whole spec (shipped: fig5 ... fig10). --preset/--start/"
              "--objective replace the study's, --set adds to it.")
@click.option("--objective", "objectives", multiple=True, metavar="NAME", shell_complete=complete_objective,
              help="An output column (repeatable; see 'ggopt objectives'). "
              "Default: t_half, period, stable, decay_rate, and forced_pitch where it applies.")
@out_option("The output file, OUT.csv or OUT.parquet, written atomically (it appears only when complete), "
            "with OUT.json beside it (spec, versions, seed); '-' writes CSV to stdout.",
            metavar="OUT.csv|OUT.parquet|-", kind="file", suffixes=(".csv", ".parquet", ".pq"), stdout=True)
@click.option("--output", "output_alias", hidden=True, metavar="OUT", help="Old name of --out.",
              type=OutputPath("file", (".csv", ".parquet", ".pq"), stdout=True))
@click.option("--resume", is_flag=True,
              help="Continue an interrupted sweep into OUT after verifying its state (version, spec, checksums).")
@click.option("--chunk-size", type=Integer(1), metavar="N",
              help="Designs evaluated and written per chunk (default 16384; on resume, the first run's).")
@scheduler_option
@yes_option
@click.option("--quiet", "-q", is_flag=True, help="No progress bar, no size estimate and no summary.")
@format_option()
def sweep(group, preset, start, sets, grids, list_file, n_random, seed, bounds, study, objectives, out,
          output_alias, resume, chunk_size, scheduler, workers, yes, quiet, fmt):
    """Evaluate many designs and write one row per design to CSV or Parquet.

    Each row holds every design key, then the objectives: floats as floats
    (3.0), stable as a boolean, t_half inf for an unstable design and
    decay_rate (-max Re s, finite, negative when unstable) to sort by.
    Rows are in sampling order: for a grid, the first --grid varies slowest
    and the last fastest. The sweep streams in chunks, and a killed run
    (Ctrl-C, SIGTERM) continues with --resume to a byte-identical file.
    Without --resume, an interrupted sweep's state beside OUT is an error:
    resume it, or delete OUT.sweep-state and OUT.sweep-part to start over.
    Above 1,000,000 designs (or about 1 GB or 10 min) the size is printed
    and --yes is required. With --scheduler the chunks are tasks on a Dask
    cluster and the file is byte-identical to the in-process run.
    """
    out = _output(out, output_alias)
    if workers is not None and (scheduler or "").strip() != "local":
        raise UsageError(f"--workers {workers} belongs with --scheduler local; valid: --scheduler local --workers N, "
                         "or no --workers (a running cluster has its own workers)")
    spec, ignored, drawn = _spec(group, preset, start, sets, grids, list_file, n_random, seed, bounds, study,
                                 objectives)
    if not quiet:
        echo_conversions(spec.base)
        if ignored:
            click.echo(f"--list {list_file}: ignoring {len(ignored)} column{'s' if len(ignored) > 1 else ''} that "
                       f"are not design keys: {', '.join(c or '(unnamed index)' for c in ignored)}", err=True)
        if drawn:
            seed = spec.sampling.seed
            click.echo(f"--random: seed {seed} drawn (pass --seed {seed} to repeat these designs)", err=True)
    to_stdout = out == "-"
    if to_stdout and resume:
        raise UsageError("--resume with --out -: valid: a file to resume into")
    tmpdir = tempfile.mkdtemp(prefix="ggopt-sweep-") if to_stdout else None
    path = Path(tmpdir) / "sweep.csv" if to_stdout else Path(out)
    try:
        if not to_stdout:
            _check_output(path, resume)
        from ggopt.studies.store import output_format

        _check_size(spec, output_format(path), yes, quiet)
        if chunk_size is None and not resume:
            chunk_size = expensive_chunk_size(spec)
        result = _run(spec, path, resume, chunk_size, quiet, to_stdout, (scheduler, workers))
        if to_stdout:
            with open(path, "rb") as fh:
                shutil.copyfileobj(fh, sys.stdout.buffer if hasattr(sys.stdout, "buffer") else sys.stdout)
            sys.stdout.flush()
    finally:
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)
    doc = {"output": None if to_stdout else str(result.path), "format": result.format, "rows": result.rows,
           "columns": list(spec.columns), "resumed_rows": result.resumed_rows, "chunks": result.chunks,
           "elapsed_s": result.elapsed, "seed": getattr(spec.sampling, "seed", None), "seed_drawn": drawn,
           "ignored_columns": list(ignored), "spec": spec.to_dict(), "versions": versions()}
    if not to_stdout:
        write_json(Path(str(result.path) + ".json"), doc)
    if not (quiet or to_stdout):
        _report(doc, result, spec, fmt)


def _output(out, output_alias) -> str:
    """The output path from -o/--out or its old name --output (one of them)."""
    if out is not None and output_alias is not None:
        raise UsageError("--out and --output are both given; valid: one of them (--output is the old name)")
    out = out if out is not None else output_alias
    if out is None:
        raise UsageError("missing -o/--out OUT.csv|OUT.parquet|-; valid: the output file, or - for CSV on stdout")
    return out


def _spec(group, preset, start, sets, grids, list_file, n_random, seed, bounds, study, objectives):
    """(spec, ignored --list columns, whether the seed was drawn) from the options: exactly one sampling."""
    given = [name for name, v in (("--grid", grids), ("--list", list_file), ("--random", n_random is not None),
                                  ("--study", study)) if v]
    if len(given) != 1:
        raise UsageError(
            "choose one sampling: --grid KEY=START:STOP:NUM, --list FILE, "
            "--random N --bounds KEY=LO:HI [--seed N], or --study FILE"
            + (f" (got {' and '.join(given)})" if given else "")
        )
    if n_random is None and (seed is not None or bounds):
        raise UsageError(f"{'--seed' if seed is not None else '--bounds'} belongs with --random N")
    if study:
        spec = load_study(study, preset=preset, start=start, set=tuple(sets), objectives=tuple(objectives))
        if group is not None and group != spec.group:
            raise UsageError(f"GROUP {group} differs from the study's group {spec.group}")
        return spec, (), False
    if group is None:
        raise UsageError(f"missing GROUP: one of {', '.join(GROUPS)}")
    from ggopt.configs.spacecraft import description_table

    table = description_table(preset)  # a spacecraft description's own keys (docs/spacecraft.md)
    ignored, drawn = (), False
    if grids:
        sampling = Grid.parse(grids, table)
    elif list_file:
        sampling = DesignList.read(list_file, table)
        ignored = sampling.ignored
    else:
        if seed is None:
            import numpy as np

            seed, drawn = int(np.random.SeedSequence().generate_state(1)[0]), True
        sampling = LatinHypercube(n_random, seed, tuple(LatinHypercube.parse_bounds(b, table) for b in bounds), table)
    return SweepSpec(group, sampling, preset, start, tuple(sets), tuple(objectives) or None), ignored, drawn


def _run(spec, path: Path, resume: bool, chunk_size, quiet: bool, to_stdout: bool, where=(None, None)):
    """run_sweep with a progress bar on a terminal; an interrupt says what is kept."""
    bar = _Progress() if (not quiet and sys.stderr.isatty()) else None
    done = [0, spec.n_designs]

    def progress(rows: int, total: int) -> None:
        done[:] = [rows, total]
        if bar is not None:
            bar(rows, total)

    try:
        return run_sweep(spec, path, resume=resume, chunk_size=chunk_size, progress=progress, scheduler=where[0],
                         workers=where[1])
    except KeyboardInterrupt as exc:
        if bar is not None:
            bar.close()
        signum = getattr(exc, "signum", 2)
        if to_stdout:
            raise Interrupted(signum, "nothing written to stdout") from None
        raise Interrupted(signum, f"{done[0]} of {done[1]} designs are kept beside {path}; rerun the same "
                          "command with --resume to continue") from None
    finally:
        if bar is not None:
            bar.close()


def _report(doc: dict, result, spec, fmt: str) -> None:
    """The closing summary: a line, or the document as JSON or CSV."""
    if fmt == "json":
        click.echo(dumps_json(doc))
        return
    if fmt == "csv":
        keys = ["output", "format", "rows", "resumed_rows", "elapsed_s", "seed"]
        click.echo(csv_text(keys, [[doc[k] for k in keys]]), nl=False)
        return
    note = f", resumed after {result.resumed_rows}" if result.resumed_rows else ""
    designs = "design" if result.rows == 1 else "designs"
    seed_note = f", seed {doc['seed']}" if doc["seed"] is not None else ""
    click.echo(f"wrote {result.rows} {designs} x {len(spec.columns)} columns to {result.path} "
               f"({result.format}{note}{seed_note}; {result.elapsed:.2f} s)")


#: Chunks of a sweep with an expensive objective (seconds per design: a simulation, a Floquet shooting,
#: a ceiling search) hold at most this many designs, so that its progress bar moves (about 20 steps).
EXPENSIVE_CHUNK_MAX = 64


def expensive_chunk_size(spec) -> int | None:
    """The default chunk of a sweep with an expensive objective: about n/20 designs, 1 to EXPENSIVE_CHUNK_MAX
    (the default 16384 held a small sweep in one chunk, its bar at 0 % to the end); None otherwise."""
    from ggopt.core.objectives import get_objective

    if not any(get_objective(name).expensive for name in spec.objective_names):
        return None
    return max(1, min(EXPENSIVE_CHUNK_MAX, -(-spec.n_designs // 20)))


def _check_output(path: Path, resume: bool) -> None:
    """--resume needs a saved state: it never starts over, nor replaces a complete OUT."""
    _, state = state_paths(path)
    if resume and not state.exists():
        extra = f"; {path} is complete and is left as it is" if path.exists() else ""
        raise UsageError(f"--resume: nothing to resume, no interrupted sweep state beside {path} "
                         f"({state.name}){extra}; valid: the same command without --resume to run it afresh")
