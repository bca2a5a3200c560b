"""The ``ggopt`` command: a click group with one place for errors and exit codes."""

from __future__ import annotations

import importlib
import sys

import click

from ggopt import __version__
from ggopt.core.errors import GGoptError

from .errors import EXIT_INTERRUPTED, EXIT_USAGE, one_line

#: (module, command names) registered on the group. Each command module of
#: ggopt.cli adds itself here.
COMMANDS = (
    ("ggopt.cli.modes", ("modes", "forced", "objectives", "presets")),
    ("ggopt.cli.optimize", ("optimize",)),
    ("ggopt.cli.sweep", ("sweep",)),
    ("ggopt.cli.reproduce", ("reproduce",)),
    ("ggopt.cli.batch", ("batch",)),
)


class GGoptGroup(click.Group):
    """A group whose errors are one line on stderr, never a traceback.

    click usage errors and ggopt library errors (``GGoptError``) exit 2;
    other click exceptions keep their own code; Ctrl-C exits 130.
    """

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        try:
            rv = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.ClickException as exc:
            click.echo(f"Error: {one_line(exc.format_message())}", err=True)
            code = exc.exit_code
        except GGoptError as exc:
            click.echo(f"Error: {one_line(exc)}", err=True)
            code = EXIT_USAGE
        except (click.Abort, KeyboardInterrupt):
            click.echo("Aborted.", err=True)
            code = EXIT_INTERRUPTED
        else:
            code = rv if isinstance(rv, int) else 0
        if standalone_mode:
            sys.exit(code)
        return code


@click.group(cls=GGoptGroup, context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100})
@click.version_option(__version__, prog_name="ggopt")
def cli():
    """Design optimization of gravity-gradient satellites with damped, hinged booms.

    The model is B. Etkin's two-rod satellite: a body with two universally
    hinged, damped stabilizer rods on the local vertical, yaw stabilizers and
    a roll-yaw coupler. Times are in orbits, eigenvalues per radian of orbit
    angle.
    """


for _module, _names in COMMANDS:
    _mod = importlib.import_module(_module)
    for _name in _names:
        cli.add_command(getattr(_mod, _name))


def main() -> None:
    """Console-script entry point."""
    cli()
