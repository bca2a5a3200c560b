"""``ggopt sweep --scheduler``: chunks as tasks on a real Dask LocalCluster.

The invariant (docs/scale.md, "Sweeps"): the file written with a scheduler is
byte-identical (SHA-256) to the in-process run, also when a worker is killed
mid-run, and an interrupted scheduler run resumes -- in-process or on the
cluster -- to the same bytes without recomputing journaled chunks. The
in-process run is the reference: it is the run docs/guide/sweep.md specifies.
"""

from __future__ import annotations

import hashlib
import os
import socket
import subprocess
import sys

import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.execution import executor as exe
from ggopt.execution import SchedulerError, get_executor
from ggopt.studies import DesignList, Grid, SweepSpec, run_sweep, state_paths

from .conftest import DASK

#: The "dask" xdist group (tests/conftest.py): one worker runs this module, so its module-scoped fixtures are
#: computed once (pyproject: --dist loadgroup) and its cluster is the run's shared one.
pytestmark = DASK

pytest.importorskip("distributed")

FORMATS = ["csv", "parquet"]


def grid_spec():
    return SweepSpec("lateral", Grid.parse(["b_a=2:6:6", "bp_a=1:4:5", "gamma2=0.2:1.5:7"]))  # 210 designs


def big_spec():
    """Chunks of 2000 designs take long enough that a killed worker is caught computing one."""
    return SweepSpec("lateral", Grid.parse(["b_a=2:6:20", "bp_a=1:4:20", "gamma2=0.2:1.5:40"]))  # 16000 designs


def sha(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


@pytest.fixture
def cluster(dask_cluster):
    """One LocalCluster (2 single-threaded worker processes), used by its address: the run's shared one."""
    return dask_cluster


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The in-process files, chunk size 16."""
    folder = tmp_path_factory.mktemp("ref")
    out = {}
    for fmt in FORMATS:
        run_sweep(grid_spec(), folder / f"ref.{fmt}", chunk_size=16)
        out[fmt] = sha(folder / f"ref.{fmt}")
    return out


class Stop(KeyboardInterrupt):
    """Ctrl-C after some chunks."""


def interrupt(out, after_chunks, chunk=16, **kw):
    def progress(done, total):
        if done >= after_chunks * chunk:
            raise Stop
    with pytest.raises(Stop):
        run_sweep(grid_spec(), out, chunk_size=chunk, progress=progress, **kw)


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_cluster_run_is_byte_identical(tmp_path, cluster, reference, fmt):
    out = tmp_path / f"d.{fmt}"
    res = run_sweep(grid_spec(), out, chunk_size=16, scheduler=cluster.address)
    assert sha(out) == reference[fmt]
    assert (res.rows, res.chunks, res.resumed_rows) == (210, 14, 0)
    assert not any(p.exists() for p in state_paths(out))


def test_a_design_list_is_byte_identical(tmp_path, cluster):
    src = tmp_path / "designs.csv"
    src.write_text("b_a,gamma2\n" + "".join(f"{2 + i / 7},{0.3 + i / 50}\n" for i in range(40)))
    s = SweepSpec("lateral", DesignList.read(src))
    run_sweep(s, tmp_path / "a.csv", chunk_size=7)
    run_sweep(s, tmp_path / "b.csv", chunk_size=7, scheduler=cluster.address)
    assert sha(tmp_path / "a.csv") == sha(tmp_path / "b.csv")


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("resume_on", ["in-process", "cluster"])
def test_an_interrupted_cluster_run_resumes_identically(tmp_path, cluster, reference, fmt, resume_on):
    out = tmp_path / f"i.{fmt}"
    interrupt(out, 5, scheduler=cluster.address)
    part, state = state_paths(out)
    assert part.exists() and state.exists() and not out.exists()
    res = run_sweep(grid_spec(), out, resume=True, scheduler=None if resume_on == "in-process" else cluster.address)
    assert sha(out) == reference[fmt]
    assert res.resumed_rows == 5 * 16  # the journaled chunks are not recomputed


@pytest.mark.parametrize("fmt", FORMATS)
def test_an_interrupted_in_process_run_resumes_on_the_cluster(tmp_path, cluster, reference, fmt):
    out = tmp_path / f"j.{fmt}"
    interrupt(out, 3)
    res = run_sweep(grid_spec(), out, resume=True, scheduler=cluster.address)
    assert sha(out) == reference[fmt] and res.resumed_rows == 3 * 16


def test_a_killed_worker_leaves_the_file_identical(tmp_path, reference):
    """SIGKILL of a worker that holds chunk tasks: they are rerun elsewhere; same bytes.

    On a cluster of its own, so that the module's cluster never sees a kill."""
    with get_executor("local", workers=2) as own:
        killed = []
        progress = worker_killer(own.client, killed, after=0)

        out = tmp_path / "k.parquet"
        run_sweep(big_spec(), out, chunk_size=2000, progress=progress, scheduler=own.address)
    assert killed  # a worker holding tasks was killed
    assert sha(out) == sha(_in_process(tmp_path, "parquet", 2000))



def worker_killer(client, killed: list, after: int):
    """A sweep progress callback that SIGKILLs one worker holding chunk tasks, once, after ``after``
    rows are done; the killed worker's address goes into ``killed``."""
    pids = client.run(os.getpid)

    def progress(done, total):
        busy = [w for w, keys in client.processing().items() if keys and w in pids]
        if done >= after and busy and not killed:
            os.kill(pids[busy[0]], 9)
            killed.append(busy[0])

    return progress

def _in_process(tmp_path, fmt, chunk):
    ref = tmp_path / f"ref{chunk}.{fmt}"
    run_sweep(big_spec(), ref, chunk_size=chunk)
    return ref


def test_an_evaluation_error_on_a_worker_names_its_row_and_leaves_nothing(tmp_path, cluster):
    # row 1 of linspace(1, 1e308, 3) is 5e307, beyond what the model evaluates in float64 (test_qa);
    # row 2 (1e308) fails too, maybe first on the cluster: the error is still row 1's, as in-process
    s = SweepSpec("lateral", Grid.parse(["b_a=1:1e308:3"]))
    with pytest.raises(Exception) as info:
        run_sweep(s, tmp_path / "e.csv", chunk_size=1, scheduler=cluster.address)
    assert str(info.value).startswith("b_a = 5e+307 (design 1) cannot be evaluated")
    assert str(info.value).endswith("(no output written)")
    assert list(tmp_path.iterdir()) == []


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_nothing_listening_is_a_one_line_exit_2(tmp_path, monkeypatch):
    monkeypatch.setattr(exe, "CONNECT_TIMEOUT", 0.5)
    address = f"tcp://127.0.0.1:{free_port()}"
    r = CliRunner().invoke(cli, ["sweep", "lateral", "--grid", "b_a=2:4:3", "-o", str(tmp_path / "x.csv"),
                                 "--scheduler", address])
    assert r.exit_code == 2
    lines = r.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"Error: scheduler '{address}': cannot connect"), r.output
    assert list(tmp_path.iterdir()) == []  # checked before any file is touched


@pytest.mark.parametrize("args, words", [
    (["--scheduler", "nowhere"], ["scheduler 'nowhere'", "tcp://"]),
    (["--workers", "2"], ["--workers 2", "--scheduler local"]),
    (["--scheduler", "local", "--workers", "0"], ["--workers", "0"]),
])
def test_bad_scheduler_options_are_one_line_exit_2(tmp_path, args, words):
    r = CliRunner().invoke(cli, ["sweep", "lateral", "--grid", "b_a=2:4:3", "-o", str(tmp_path / "x.csv"), *args])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert all(w in r.output for w in words), r.output
    assert list(tmp_path.iterdir()) == []


def test_library_refuses_a_bad_scheduler_before_writing(tmp_path):
    with pytest.raises(SchedulerError, match="'nowhere'"):
        run_sweep(grid_spec(), tmp_path / "x.csv", scheduler="nowhere")
    assert list(tmp_path.iterdir()) == []


def test_cli_scheduler_local_is_byte_identical(tmp_path):
    """The whole path: ggopt sweep --scheduler local --workers 2 starts its own cluster."""
    args = ["sweep", "lateral", "--grid", "b_a=2:4:5", "--grid", "gamma2=0.5:1:9", "--chunk-size", "8", "-q"]
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert CliRunner().invoke(cli, [*args, "-o", str(a)]).exit_code == 0
    r = CliRunner().invoke(cli, [*args, "-o", str(b), "--scheduler", "local", "--workers", "2"])
    assert r.exit_code == 0, r.output
    assert sha(a) == sha(b)


def test_an_in_process_sweep_never_imports_dask(tmp_path):
    """Nor scipy.stats, which only a Latin-hypercube sample needs (studies/sampling.py imports it there), nor
    scipy.integrate, which only simulations and Floquet shots need: importing them cost every grid sweep's
    process about 0.9 s of CPU."""
    code = ("import sys; from ggopt.studies import Grid, SweepSpec, run_sweep; "
            f"run_sweep(SweepSpec('lateral', Grid.parse(['b_a=2:4:3'])), {str(tmp_path / 'n.csv')!r}); "
            "print('distributed' in sys.modules, 'dask' in sys.modules, 'scipy.stats' in sys.modules, "
            "'scipy.integrate' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False False False False"


def test_a_chunk_given_up_by_dask_keeps_the_state_for_resume(tmp_path):
    """With allowed-failures 0, one killed worker makes Dask give up its chunks (KilledWorker):
    a one-line SchedulerError, the journaled chunks kept, and --resume gives the same bytes."""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        with get_executor("local", workers=2) as own:
            killed = []
            progress = worker_killer(own.client, killed, after=4000)

            out = tmp_path / "g.csv"
            with pytest.raises(SchedulerError) as info:
                run_sweep(big_spec(), out, chunk_size=2000, progress=progress, scheduler=own.address)
    msg = str(info.value)
    assert "too many times" in msg and msg.endswith("rerun with --resume to continue") and "\n" not in msg
    assert all(p.exists() for p in state_paths(out))
    res = run_sweep(big_spec(), out, resume=True)
    assert sha(out) == sha(_in_process(tmp_path, "csv", 2000)) and res.resumed_rows >= 4000
