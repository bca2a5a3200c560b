"""Shared fixtures: designs of docs/model.md section 7, built from the shipped presets."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import ggopt
from ggopt.configs import load_preset

#: The checkout these tests belong to: the folder above ``tests/``.
CHECKOUT = Path(__file__).resolve().parent.parent

#: The tests that run the compiled kernels (core/analysis/compiled.py) form one xdist group, so they run on
#: one worker: on a cold numba cache (a fresh clone, as CI's) only that worker compiles them (about 45 s of
#: CPU), not every worker; the other workers then never touch the compiled path. A test that integrates the
#: nonlinear equations, shoots an orbit (Floquet, pitch_amplitude, pointing_error, ceiling_km) or asks for
#: their compiled Jacobian carries this mark (a test without it still passes; it only compiles twice).
COMPILED = pytest.mark.xdist_group("compiled")

#: The tests that run tasks on a Dask LocalCluster they need not own form one xdist group, so one worker
#: runs them, contiguously, on one cluster (:func:`dask_cluster`): each LocalCluster costs about 3-5 s of
#: CPU (two worker processes that import ggopt). Tests that kill a worker, or that check ``--scheduler
#: local`` itself, start their own.
DASK = pytest.mark.xdist_group("dask")

# Dask's own monitoring, off or slower for the test run (set before dask is imported; worker processes and
# child processes inherit it): the workers' statistical profiler samples every 10 ms and the event loops tick
# every 20 ms, which cost an idle LocalCluster about 0.13 s of CPU per second (0.04 without). Neither touches
# a task's result; the tests' claims are about results, files and errors.
# The worker processes start as forks of a server process that has imported distributed and the packages
# it lists (numpy, pandas) once: the "forkserver" method, which distributed's own test suite uses, not
# "spawn" (the default), where each is a fresh interpreter that imports them again. The suite starts five
# LocalClusters of two nannies each, and the nannies restart killed workers. The Dask tests' CPU (every
# process, reaped by a subreaper) 84.7 -> 63.9 s at load 6-8; the tasks run the same code either way.
for _key, _value in (("DASK_DISTRIBUTED__WORKER__MULTIPROCESSING_METHOD", "forkserver"),
                     ("DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED", "False"),
                     ("DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL", "1s"),
                     ("DASK_DISTRIBUTED__ADMIN__SYSTEM_MONITOR__INTERVAL", "5s")):
    os.environ.setdefault(_key, _value)

_CLUSTER: dict = {}


@pytest.fixture
def dask_cluster():
    """A real LocalCluster of 2 single-threaded worker processes (``get_executor("local", workers=2)``),
    shared by the consecutive tests marked :data:`DASK` (closed after the last of them, so it does not idle
    through the rest of the run); none of them kills its workers."""
    pytest.importorskip("distributed")
    if "ex" not in _CLUSTER:
        from ggopt.execution import get_executor

        _CLUSTER["ex"] = get_executor("local", workers=2).__enter__()
    return _CLUSTER["ex"]


def _is_dask(item) -> bool:
    m = item.get_closest_marker("xdist_group")
    return m is not None and m.args[:1] == ("dask",)


def pytest_runtest_teardown(item, nextitem):
    """Close the shared cluster when the next test is not one of the :data:`DASK` group (or there is none)."""
    if "ex" in _CLUSTER and (nextitem is None or not _is_dask(nextitem)):
        _CLUSTER.pop("ex").__exit__(None, None, None)


#: The lanes kernel (core/analysis/lanes.py), compiled in a process of its own while the tests start: on a cold
#: numba cache (a fresh clone, as CI's) it costs about 40 s of CPU, and the "compiled" group's worker would
#: compile it after the one-design kernel (about 25-45 s of CPU since session 6, 40-65 s before), one after
#: the other. It runs the library's own call (compiled.integrate with lanes=True, the arrays as the tests
#: pass them), so numba's cache then holds the
#: kernel the tests load, the users' code; a test that needs it before it is written waits (:func:`_await`).
#: Not done: a lower LLVM level for the test run (NUMBA_OPT). numba's cache key (the signature, the CPU and the
#: bytecode's hash) does not hold the level, so the run would need a cache of its own, and it pays little: the two
#: kernel test files compiled cold in 97 s of CPU at level 3 (the default), 94 s at 1, 77 s at 0, where the
#: files then ran 1.3x slower (warm, the files took 7.3, 6.2 and 9.7 s; one process each, load 1.6-2.7).
_WARM_LANES = """
import numpy as np
from ggopt.configs.spacecraft import load_spacecraft
from ggopt.core.analysis import compiled
from ggopt.core.spacecraft.multibody import nonlinear_equations
sc = load_spacecraft("etkin-tip-masses")
eqs = nonlinear_equations(sc)
p = {k: np.full(2, float(v)) for k, v in sc.defaults.items()}
x0 = np.zeros((2, 2 * eqs.n))
x0[:, 1] = 0.1
compiled.integrate(eqs, p, x0, np.zeros(2), np.linspace(0.0, 0.1, 2), rtol=1e-6, atol=1e-9,
                   lim=np.full(eqs.n, 1.5), lanes=True)
"""

#: The kernels that :data:`_WARM_LANES` compiles (numba dispatchers, by module and name).
_WARMED = {("ggopt.core.analysis.lanes", "_dop853_lanes")}

_WARMUP: dict = {}


def _warm_lock() -> Path:
    """This run's lock file: held (flock) by the warm-up process until it exits."""
    import tempfile

    return Path(tempfile.gettempdir()) / f"ggopt-tests-{os.environ.get('GGOPT_TEST_RUN', os.getppid())}-lanes.lock"


def _runs_compiled(items) -> bool:
    return any(m.args[:1] == ("compiled",) for it in items for m in it.iter_markers("xdist_group"))


def pytest_collection_modifyitems(session, config, items):
    """Start the lanes kernel's compile (:data:`_WARM_LANES`) when this run has compiled tests: in one process
    (the only one, or xdist's first worker), so it compiles beside the tests, not after the other kernel.

    GGOPT_TEST_WARMUP=0 turns it off. Every process that runs tests waits for it before it would compile a
    kernel of :data:`_WARMED` itself (:func:`_await`)."""
    if os.environ.get("GGOPT_TEST_WARMUP", "1") == "0" or not _runs_compiled(items):
        return
    from ggopt.core.analysis import compiled

    if not compiled.AVAILABLE:
        return
    try:
        import fcntl
    except ImportError:  # not POSIX: no warm-up; the tests compile the kernel themselves
        return
    _await()
    worker = getattr(config, "workerinput", {}).get("workerid", "gw0")
    if worker != "gw0" or _cached_lanes():
        return
    import subprocess
    import sys

    lock = _warm_lock()
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # the child inherits the lock; it is released when the child exits
        _WARMUP["proc"] = subprocess.Popen([sys.executable, "-c", _WARM_LANES], pass_fds=(fd,),
                                           stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                           stderr=subprocess.DEVNULL)
        _WARMUP["lock"] = lock
    finally:
        os.close(fd)


def _cached_lanes() -> bool:
    """True when numba's cache already holds a lanes kernel for today's source (then there is nothing to warm:
    loading it costs the warm-up process about 2 s of CPU). Unsure (numba's internals moved): False."""
    try:
        from ggopt.core.analysis import lanes

        return bool(lanes._dop853_lanes._cache._cache_file._load_index())
    except Exception:
        return False


def _await() -> None:
    """Before numba compiles a kernel of :data:`_WARMED` in this process, wait until the warm-up has exited
    (then numba finds it in its cache). Without a warm-up in this run (no lock file) nothing waits."""
    import fcntl
    import functools

    from numba.core.dispatcher import Dispatcher

    if getattr(Dispatcher.compile, "_ggopt_waits", False):
        return
    original = Dispatcher.compile

    @functools.wraps(original)
    def compile(self, sig):
        f = self.py_func
        if (getattr(f, "__module__", None), getattr(f, "__name__", None)) in _WARMED:
            try:
                with open(_warm_lock()) as fh:
                    fcntl.flock(fh, fcntl.LOCK_SH)
            except OSError:
                pass
        return original(self, sig)

    compile._ggopt_waits = True
    Dispatcher.compile = compile


def pytest_unconfigure(config):
    """Stop a warm-up still running (a run cut short) and remove its lock file."""
    proc = _WARMUP.pop("proc", None)
    if proc is not None:
        if proc.poll() is None:
            proc.terminate()
        proc.wait()
        _WARMUP.pop("lock").unlink(missing_ok=True)


def pytest_configure(config):
    """Refuse to test any copy of ggopt but this checkout's (an installed wheel can be stale)."""
    found = Path(ggopt.__file__).resolve().parent
    if found != CHECKOUT:
        raise pytest.UsageError(
            f"the tests would import ggopt from {found}, not from this checkout {CHECKOUT}; "
            f"install the checkout in editable mode: pip install -e \".[test]\"")
    if not hasattr(config, "workerinput"):  # once per run: in the xdist controller, or the only process
        _byte_compile()
        os.environ["GGOPT_TEST_RUN"] = str(os.getpid())  # the workers inherit it (_warm_lock)
    _interruptible()


@pytest.hookimpl(wrapper=True)
def pytest_collection(session):
    """Keep pytest's rewritten test modules (tests/__pycache__/*-pytest-*.pyc) across runs.

    pytest rewrites the asserts of every test module while collecting, in every xdist worker; it caches the
    result only if Python may write bytecode, and PYTHONDONTWRITEBYTECODE is set on this machine (and
    inherited by .ci/run). Rewriting the suite cost each collecting process about 5 s of CPU (collection
    9.9 -> 4.6 s CPU measured); the cache is checked against each source's hash, so an edited test is
    rewritten again. Only collection writes it: test runs and the processes they start keep the variable.
    """
    import sys

    saved, sys.dont_write_bytecode = sys.dont_write_bytecode, False
    try:
        return (yield)
    finally:
        sys.dont_write_bytecode = saved


def _interruptible() -> None:
    """Let the commands the suite starts be interrupted by SIGINT, as on a terminal.

    A shell starts a background job (``cmd &``, ``nohup``) with SIGINT ignored, and an ignored signal stays
    ignored across exec, so every ``ggopt`` subprocess would ignore the Ctrl-C that the interrupt tests
    send (exit 0 instead of 130). Python's own handler here is reset to the default in each child.
    """
    import signal

    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _byte_compile() -> None:
    """Write the checkout's bytecode (__pycache__) once, before the run, if Python would not.

    With PYTHONDONTWRITEBYTECODE set, every process the suite starts (xdist workers, Dask workers, the CLI
    and example subprocesses) compiled ggopt's sources again, about 0.8 s of CPU each (import 2.0 -> 1.15 s
    measured); Python still reads bytecode that exists. Without the variable Python writes it itself.
    """
    import sys

    if not sys.dont_write_bytecode:
        return
    import compileall
    import re

    compileall.compile_dir(str(CHECKOUT), quiet=1, rx=re.compile(r"[\\/](\.venv|\.git|docs|benchmarks|build)([\\/]|$)"))


def design(preset: str, **overrides) -> dict[str, float]:
    """A full design: a shipped preset with overrides."""
    d = dict(load_preset(preset).design)
    d.update(overrides)
    return d


@pytest.fixture
def longitudinal_fig5():
    """etkin-longitudinal, b_a 5, gamma1 0.4 (docs/model.md section 7, rows 1-4)."""
    return design("etkin-longitudinal", b_a=5.0, gamma1=0.4)


@pytest.fixture
def point_a():
    """Start point A, reconstructed (docs/model.md section 7)."""
    return design("etkin-lateral", b_a=3.0, bp_a=2.5, gamma2=0.73, i_hat=0.185)
