"""One wording for a bad number, over every numeric option of every command (issue 20, items 3 and 4).

Before: ``ggopt modes lateral -e nan`` said "eccentricity = np.float64(nan) is out of range" (a numpy
repr, from the library after the CLI let nan through click's FloatRange), ``forced -e nan`` "Invalid
value for '--eccentricity' / '-e': 'nan' is not a finite number", ``--set b_a=nan`` "b_a = nan is out
of range", ``--grid b_a=1:nan:3`` "STOP value 'nan' must be finite"; ``solar trim --altitude 1e7`` and
``modes --altitude 0`` were accepted. Now each says ``<option> '<value>' is not a finite number;
valid: <range>`` (exit 2, one line), and every altitude is in the one range of core/environment/units.py.
"""

from __future__ import annotations

import re

import click
import pytest
from click.testing import CliRunner

from ggopt.cli.main import COMMANDS, cli
from ggopt.cli.options import FiniteFloat, Integer

#: The positional arguments each command needs before its options are parsed (none are evaluated:
#: a bad number is refused while the options are converted, before the command runs).
_ARGS = {"plot": ["x.csv"], "batch": ["x.toml"]}


def _commands():
    """(path, command) of every leaf command, subcommands of a group (``solar trim``) included."""
    ctx = click.Context(cli)
    out = []
    for _, name, _ in COMMANDS:
        cmd = cli.get_command(ctx, name)
        if isinstance(cmd, click.Group):
            out += [((name, sub), cmd.commands[sub]) for sub in cmd.commands]
        else:
            out.append(((name,), cmd))
    return out


def _numeric_options():
    rows = []
    for path, cmd in _commands():
        for p in cmd.params:
            if isinstance(p, click.Option) and not p.is_flag and not p.count:
                if isinstance(p.type, (FiniteFloat, Integer)) or isinstance(
                        p.type, (click.types.FloatParamType, click.types.IntParamType)):
                    rows.append((path, p))
    return rows


NUMERIC = _numeric_options()


def test_every_numeric_option_uses_the_shared_validator():
    """No option parses its number with click's own FLOAT/INT/FloatRange/IntRange (nan passes
    FloatRange; their messages differ): each is a FiniteFloat or an Integer (cli/options.py)."""
    assert len(NUMERIC) >= 30  # the meta-test below really covers the commands' options
    plain = [(" ".join(path), p.name) for path, p in NUMERIC if not isinstance(p.type, (FiniteFloat, Integer))]
    assert plain == []


def _flag(p):
    longs = [o for o in p.opts if o.startswith("--")]
    return longs[0]


@pytest.mark.parametrize("path,param", NUMERIC, ids=[f"{' '.join(pa)} {_flag(p)}" for pa, p in NUMERIC])
def test_nan_and_inf_have_one_wording(path, param):
    """nan through the whole command line (the message as printed); inf and -inf through the option's
    type, which is all the command line adds to it (cheaper: one process start-up per option)."""
    for value in ("inf", "-inf"):
        with pytest.raises(click.ClickException) as info:
            param.type.convert(value, param, None)
        assert info.value.format_message() == f"{_flag(param)} '{value}' is not a finite number; valid: " + (
            info.value.format_message().split("; valid: ", 1)[1])
    value = "nan"
    r = CliRunner().invoke(cli, [*path, _flag(param), value, *_ARGS.get(path[0], [])])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    kind = "an integer" if isinstance(param.type, Integer) else "a finite number"
    assert re.fullmatch(rf"Error: {re.escape(_flag(param))} '{re.escape(value)}' is not a finite number; "
                        r"valid: \S.*", lines[0]), lines[0]
    assert "np.float64" not in r.output and "Invalid value" not in r.output, (kind, r.output)


#: Options whose values are parsed from text with a key or a range (KEY=VALUE, LO:HI:N, ...).
TEXT_OPTIONS = [
    (["modes", "lateral", "--set", "b_a=nan"], "b_a = 'nan' is not a finite number; valid: > 0 and finite"),
    (["modes", "three-axis", "--preset", "damped-boom", "--set", "L=inf"], "L = 'inf' is not a finite number"),
    (["sweep", "lateral", "--grid", "b_a=1:nan:3", "-o", "{tmp}/x.csv"], "'nan' is not a finite number"),
    (["sweep", "lateral", "--random", "3", "--bounds", "b_a=1:inf", "-o", "{tmp}/x.csv"],
     "'inf' is not a finite number"),
    (["simulate", "lateral", "--initial", "phi=nandeg"], "--initial 'phi=nandeg': 'nan' is not a finite number"),
    (["yield", "lateral", "--spread", "b_a=nan"], "--spread 'b_a=nan': 'nan' is not a finite number"),
    (["optimize", "lateral", "--start", "A", "--constraint", "forced_pitch<=nan"], "'nan' is not a finite number"),
    (["optimize", "lateral", "--start", "A", "--bounds", "b_a=1:nan"], "'nan' is not a finite number"),
    (["solar", "trim", "--altitude", "nan"], "--altitude 'nan' is not a finite number; valid: 100 <= KM < 1e+06"),
    (["solar", "trim", "--altitude", "500:nan:3"], "--altitude '500:nan:3': 'nan' is not a finite number"),
    (["solar", "ceiling", "--budget", "5", "--range", "500:inf"], "--range '500:inf': 'inf' is not a finite number"),
]


@pytest.mark.parametrize("args,needle", TEXT_OPTIONS, ids=[" ".join(a[:3]) for a, _ in TEXT_OPTIONS])
def test_numbers_inside_option_text_have_the_same_wording(args, needle, tmp_path):
    r = CliRunner().invoke(cli, [a.replace("{tmp}", str(tmp_path)) for a in args])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: ") and needle in lines[0], r.stderr
    assert "np.float64" not in r.output and "must be finite" not in r.output


# -- item 4: one altitude range, 100 <= KM < 1e6 (core/environment/units.py) ----------------------------------

@pytest.mark.parametrize("args", [
    ["modes", "lateral", "--altitude", "0"],        # accepted before: the Earth's surface is no orbit
    ["modes", "lateral", "--altitude", "99.9"],
    ["modes", "lateral", "--altitude", "1e6"],
    ["solar", "trim", "--altitude", "1e7"],         # accepted before, though the objectives stop at 1e6
    ["solar", "pointing", "--altitude", "1e6"],
    ["solar", "trim", "--altitude", "500:2e6:3"],
    ["solar", "ceiling", "--budget", "5", "--range", "500:2e6"],
])
def test_altitudes_outside_the_one_range_are_refused(args):
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 2, r.output
    assert r.stderr.strip().endswith("is out of range; valid: 100 <= KM < 1e+06"), r.stderr


def test_the_range_is_stated_once():
    """The CLI options, the solar library and the objectives' ALT parameter use core/environment/units.py's bounds."""
    from ggopt.core import objectives
    from ggopt.core.environment import solar, units

    assert (solar.MIN_ALTITUDE_KM, solar.OBJECTIVE_MAX_ALTITUDE_KM) == (units.MIN_ALTITUDE_KM, units.MAX_ALTITUDE_KM)
    assert (objectives.ALTITUDE.lo, objectives.ALTITUDE.hi) == (units.MIN_ALTITUDE_KM, units.MAX_ALTITUDE_KM)
    with pytest.raises(solar.SolarError, match=r"altitude = 10000000\.0 km is out of range; valid: 100 <= KM < 1e\+06"):
        solar.check_altitudes([500.0, 1e7])
    with pytest.raises(ggopt_errors().DesignError, match=r"altitude = 0\.0 km is out of range"):
        units.orbit_from_altitude(0.0)


def ggopt_errors():
    from ggopt.core import errors

    return errors


def test_trim_altitude_spacing_is_linear_or_log_as_asked():
    """LO:HI:N is linear (numpy.linspace), LO:HI:N:log geometric (numpy.geomspace), as the help says."""
    import numpy as np

    from ggopt.cli.solar import parse_altitudes

    assert np.array_equal(parse_altitudes("500:1500:3"), [500.0, 1000.0, 1500.0])
    assert np.allclose(parse_altitudes("500:50000:3:log"), [500.0, 5000.0, 50000.0], rtol=1e-14)
