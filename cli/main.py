"""The ``ggopt`` command: a click group with one place for errors and exit codes."""

from __future__ import annotations

import errno
import importlib
import os
import signal
import sys
import threading
import warnings

import click

import ggopt.cli as _cli_package
from ggopt import __version__

from .errors import (EXIT_BROKEN_PIPE, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_TERMINATED, EXIT_USAGE,
                     UsageError, one_line)

#: (module, command name, one-line help) of every command. A command's module is
#: imported only when it runs (or for its own --help), so that ``ggopt --help`` and
#: ``--version`` do not load numpy, scipy or matplotlib; tests/test_interface.py checks
#: that the help here is the command's own short help.
COMMANDS = (
    ("ggopt.cli.modes", "modes", "Eigenvalues, t_half, period and shapes of one design's modes."),
    ("ggopt.cli.modes", "forced", "Steady pitch forced by orbit eccentricity, per unit e."),
    ("ggopt.cli.modes", "objectives", "List the objectives, with their units, groups, parameter and meaning."),
    ("ggopt.cli.modes", "presets", "List the shipped presets and start points."),
    ("ggopt.cli.optimize", "optimize", "The best design within bounds and constraints."),
    ("ggopt.cli.sweep", "sweep", "Many designs, one row each, to CSV or Parquet (resumable)."),
    ("ggopt.cli.reproduce", "reproduce", "Reproduce the paper's Figs. 4-10, the optimization and a report."),
    ("ggopt.cli.batch", "batch", "Run a batch of design studies and check their expectations."),
    ("ggopt.cli.plot", "plot", "Plot a sweep result (CSV or Parquet) as a PNG, SVG or PDF."),
    ("ggopt.cli.linearize", "linearize", "M, D, G, K and the eccentricity forcing of a spacecraft, linearized."),
    ("ggopt.cli.simulate", "simulate", "The nonlinear motion in an exact elliptic orbit, against the linear theory."),
    ("ggopt.cli.simulate", "check", "Linear against nonlinear at a small amplitude and a small e (exit 1 on disagreement)."),
    ("ggopt.cli.pareto", "pareto", "The Pareto front of two objectives (t_half against forced_pitch)."),
    ("ggopt.cli.yield_", "yield", "The fraction of built spacecraft that meet a requirement."),
    ("ggopt.cli.solar", "solar", "Solar radiation pressure: rod trim and the altitude ceiling."),
    ("ggopt.cli.report", "report", "One design's report: HTML (self-contained) and Markdown, figures and commands."),
)


class _BrokenPipe(Exception):
    """stdout was closed by its reader (``ggopt ... | head``)."""


class _Interrupt(Exception):
    """A KeyboardInterrupt (or :class:`ggopt.core.errors.Interrupted`) carried past click's main."""

    def __init__(self, original: BaseException):
        super().__init__(str(original))
        self.original = original


def _option_name(param: click.Parameter) -> str:
    longs = [o for o in param.opts if o.startswith("--")]
    return (longs or param.opts)[0]


def check_strict(cmd: click.Command, ctx: click.Context, name: str, args: list[str]) -> None:
    """Refuse what click would silently accept: a single-valued option given twice, an empty value.

    click keeps the last of ``--start A --start fig5`` and treats ``--out ""``
    as a value; in a script both are mistakes (a duplicated line, an unset
    variable). ``--help`` always works, and any other parse error is left to
    the real parse, which reports it.
    """
    sub = click.Context(cmd, parent=ctx, info_name=name, resilient_parsing=True)
    try:
        opts, _, order = cmd.make_parser(sub).parse_args(args=list(args))
    except click.ClickException:
        return
    if any(getattr(p, "is_eager", False) for p in order):
        return
    seen: dict[str, int] = {}
    for p in order:
        if isinstance(p, click.Option) and not p.multiple and not p.is_flag and not p.count:
            seen[p.name] = seen.get(p.name, 0) + 1
            if seen[p.name] == 2:
                raise UsageError(f"{_option_name(p)} is given twice; valid: at most once")
    for p in cmd.get_params(sub):
        if p.name not in opts or (isinstance(p, click.Option) and (p.is_flag or p.count)):
            continue
        values = opts[p.name] if isinstance(opts[p.name], (list, tuple)) else [opts[p.name]]
        if any(isinstance(v, str) and not v.strip() for v in values):
            valid = p.metavar or p.make_metavar(sub)
            what = _option_name(p) if isinstance(p, click.Option) else f"argument {p.name.upper()}"
            raise UsageError(f"{what} is empty ('{values[-1]}'); valid: {valid}")


class GGoptGroup(click.Group):
    """A group whose errors are one line on stderr, never a traceback.

    click usage errors and ggopt library errors (``GGoptError``) exit 2; a
    single-valued option given twice or an empty option value is a usage
    error too. Other click exceptions keep their own code; Ctrl-C exits 130
    and SIGTERM 143, each with one line; a closed stdout (``| head``) exits
    141 quietly; a failed write (a full disk) names the file and exits 70;
    any other failure is one line with exit 70 (``GGOPT_TRACEBACK=1`` adds
    the traceback, same exit code). Commands load lazily (see COMMANDS).
    """

    def list_commands(self, ctx):
        return [name for _, name, _ in COMMANDS] + sorted(n for n in self.commands if n not in _NAMES)

    def get_command(self, ctx, cmd_name):
        if cmd_name in self.commands:
            return self.commands[cmd_name]
        for module, name, _ in COMMANDS:
            if name == cmd_name:
                mod = importlib.import_module(module)
                cmd = getattr(mod, name, None) or getattr(mod, name + "_")  # yield_: a Python keyword
                self.add_command(cmd, name)
                return cmd
        return None

    def format_commands(self, ctx, formatter):
        """The command list from COMMANDS: no command module is imported for ``ggopt --help``."""
        rows = [(name, short) for _, name, short in COMMANDS]
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def resolve_command(self, ctx, args):
        cmd_name, cmd, rest = super().resolve_command(ctx, args)
        if cmd is not None and not isinstance(cmd, click.Group) and not ctx.resilient_parsing:
            check_strict(cmd, ctx, cmd_name, rest)
        return cmd_name, cmd, rest

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except OSError as exc:
            if exc.errno == errno.EPIPE:
                raise _BrokenPipe() from None
            raise
        except KeyboardInterrupt as exc:  # past click's main, which would print a blank line and "Aborted!"
            raise _Interrupt(exc) from None

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        restore = _terminate_as_interrupt()
        try:
            with warnings.catch_warnings():
                # numpy's overflow warnings are not errors and not for the user's stderr.
                warnings.simplefilter("ignore", RuntimeWarning)
                rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.exceptions.NoArgsIsHelpError as exc:  # bare ``ggopt``: the help, not folded
            click.echo(exc.format_message(), err=True)
            code = EXIT_USAGE
        except click.ClickException as exc:
            click.echo(f"Error: {one_line(exc.format_message())}", err=True)
            code = exc.exit_code
        except _Interrupt as exc:
            code = _report_interrupt(exc.original)
        except (click.Abort, KeyboardInterrupt) as exc:
            code = _report_interrupt(exc.__cause__ or exc.__context__ or exc)
        except _BrokenPipe:
            _silence_stdout()
            code = EXIT_BROKEN_PIPE
        except Exception as exc:  # never a traceback, unless asked for
            if _is_library_error(exc):  # GGoptError: a usage error, unless it is a failed write (70)
                click.echo(f"Error: {one_line(exc)}", err=True)
                code = EXIT_INTERNAL if getattr(exc, "io_error", False) else EXIT_USAGE
            else:
                code = _unexpected(exc)
        else:
            code = rv if isinstance(rv, int) else 0
        finally:
            restore()
        if standalone_mode:
            sys.exit(code)
        return code


def _is_library_error(exc: BaseException) -> bool:
    """``isinstance(exc, GGoptError)`` without importing ggopt.core for ``--help`` (not loaded: not one)."""
    errors = sys.modules.get("ggopt.core.errors")
    return errors is not None and isinstance(exc, errors.GGoptError)


def _unexpected(exc: Exception) -> int:
    """The traceback when ``GGOPT_TRACEBACK`` is set, then one line; the exit code (70, or 2)."""
    if os.environ.get("GGOPT_TRACEBACK"):
        import traceback

        traceback.print_exc()
    return _report_unexpected(exc)


_NAMES = {name for _, name, _ in COMMANDS}


def _terminate_as_interrupt():
    """SIGTERM raises :class:`Interrupted` (a KeyboardInterrupt), so every command saves its state
    as for Ctrl-C and exits 143; returns a function restoring the previous handler."""
    if not _cli_package._running_the_command() or threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum, frame):
        from ggopt.core.errors import Interrupted

        raise Interrupted(signum)

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except (ValueError, OSError):  # pragma: no cover - not the main thread of the interpreter
        return lambda: None
    return lambda: signal.signal(signal.SIGTERM, old)


def _report_interrupt(exc: BaseException) -> int:
    """One line for SIGINT/SIGTERM (the command's note of what it kept); exit 130 or 143."""
    signum = getattr(exc, "signum", signal.SIGINT)
    name = "SIGTERM" if signum == signal.SIGTERM else "SIGINT"
    note = getattr(exc, "note", "")
    click.echo(f"Interrupted ({name})" + (f": {note}" if note else ""), err=True)
    return EXIT_TERMINATED if signum == signal.SIGTERM else EXIT_INTERRUPTED


def _silence_stdout() -> None:
    """Point fd 1 at /dev/null so that the interpreter's final flush cannot fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # not a real file (CliRunner)
        pass


def _report_unexpected(exc: Exception) -> int:
    """One line for a failure that is not a usage error; returns the exit code (70)."""
    if isinstance(exc, OSError):  # name the file; a path the user gave wrongly is exit 2, a failing disk 70
        where = f"{exc.filename}: " if exc.filename else ("stdout: " if _is_stdout_error(exc) else "")
        click.echo(f"Error: {where}{exc.strerror or one_line(exc)}", err=True)
        return EXIT_USAGE if exc.errno in _USAGE_ERRNOS else EXIT_INTERNAL
    if isinstance(exc, MemoryError):
        click.echo("Error: out of memory; valid: a smaller sweep or --chunk-size", err=True)
        return EXIT_INTERNAL
    import numpy as np

    if isinstance(exc, np.linalg.LinAlgError):
        click.echo(f"Error: the design cannot be evaluated ({one_line(exc)}); valid: values of a size "
                   "the model can evaluate in float64", err=True)
        return EXIT_USAGE
    click.echo(f"Error: internal error, {type(exc).__name__}: {one_line(exc)} "
               "(set GGOPT_TRACEBACK=1 for the traceback)", err=True)
    return EXIT_INTERNAL


#: OSError numbers that mean "a path the user gave cannot be used" (exit 2); any other (a full disk
#: ENOSPC, EIO, EDQUOT) is the environment failing (exit 70). docs/conventions.md, "Exit codes".
_USAGE_ERRNOS = {errno.EACCES, errno.EPERM, errno.ENOENT, errno.EISDIR, errno.ENOTDIR, errno.EEXIST,
                 errno.ENAMETOOLONG, errno.EROFS}


def _is_stdout_error(exc: OSError) -> bool:
    """True when the failed write was to stdout (``ggopt modes > /dev/full``)."""
    tb = exc.__traceback__
    while tb is not None:
        code = tb.tb_frame.f_code
        if code.co_name in ("echo", "flush", "write", "copyfileobj") and (
                "click" in code.co_filename or "shutil" in code.co_filename):
            return True
        tb = tb.tb_next
    return False


@click.group(cls=GGoptGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="ggopt")
def cli():
    """Design optimization of gravity-gradient satellites with damped, hinged booms.

    The model is B. Etkin's two-rod satellite: a body with two universally
    hinged, damped stabilizer rods on the local vertical, yaw stabilizers and
    a roll-yaw coupler. Times are in orbits, eigenvalues per radian of orbit
    angle.

    Exit codes: 0 success; 1 a check failed (a batch expectation); 2 a usage
    error (one line on stderr); 70 an internal or I/O error (a full disk);
    130 interrupted (Ctrl-C); 143 terminated (SIGTERM); 141 stdout closed
    early (| head). Conventions: docs/conventions.md. Shell completion:
    eval "$(_GGOPT_COMPLETE=bash_source ggopt)" (zsh_source, fish_source).
    """
    import importlib.util

    if importlib.util.find_spec("numba") is None:  # the compiled equations need it (ggopt.core.analysis.compiled)
        click.echo("ggopt: note: numba is not installed; the nonlinear equations run on the slower numpy path "
                   "(pip install numba)", err=True)


if _cli_package._PREVIOUS_SIGINT is not None:  # loaded: Ctrl-C is KeyboardInterrupt again (exit 130)
    signal.signal(signal.SIGINT, _cli_package._PREVIOUS_SIGINT)
    _cli_package._PREVIOUS_SIGINT = None


def main() -> None:
    """Console-script entry point."""
    cli()
