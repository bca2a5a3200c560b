"""Descriptions without a [parameters] table, and SI values with units (docs/spacecraft.md, "Units").

A description whose values are all numbers is the same spacecraft as a parametrized one at its
defaults: its eigenvalues must agree to rounding (an invariant: the same expressions evaluated at the
same numbers). Commands that need design keys refuse it with "no [parameters] table".
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.spacecraft import load_spacecraft
from ggopt.core.evaluate import evaluate

#: configs/descriptions/damped-boom.toml at its defaults, every value a number (no [parameters]).
PLAIN_BOOM = '''
description = "damped-boom at its defaults, numbers only"
[[body]]
name  = "body"
parts = [ { solid = { at = [0, 0, 0], mass = 1, inertia = [0.4, 0.6, 0.3] } } ]
[[body]]
name   = "boom"
parent = "body"
hinge  = [0, 0, -1]
joint  = "universal"
axes   = ["y", "x"]
coordinates = ["alpha", "kappa"]
damping   = [0.3, 0.3]
stiffness = [0.5, 0.5]
parts  = [ { rod = { from = [0, 0, 0], to = [0, 0, -6], mass_per_length = 0.005 } },
           { point = { at = [0, 0, -6], mass = 0.05 } } ]
'''


def _eigenvalues(sc, design):
    ev = evaluate("three-axis", {k: np.array([v]) for k, v in design.items()}, spacecraft=sc)
    s = np.asarray(ev.eigenvalues())[0]
    return s[np.lexsort((s.imag, s.real))]


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    f = tmp_path_factory.mktemp("plain") / "plain.toml"
    f.write_text(PLAIN_BOOM)
    return f


def test_a_description_without_parameters_is_its_twin_at_the_defaults(plain):
    sc = load_spacecraft(str(plain))
    assert sc.keys == ()
    boom = load_spacecraft("damped-boom")
    np.testing.assert_allclose(_eigenvalues(sc, {}), _eigenvalues(boom, boom.defaults), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("args", [["modes"], ["linearize"], ["simulate", "--orbits", "0.1", "--rtol", "1e-6"]], ids=lambda a: a[0])
def test_modes_linearize_simulate_run_without_parameters(plain, args):
    r = CliRunner().invoke(cli, [*args, "three-axis", "--preset", str(plain)])
    assert r.exit_code == 0, r.output
    assert "no [parameters] table" in r.output or args[0] == "linearize"  # the design line says why it is empty


@pytest.mark.parametrize("args", [["optimize"], ["modes", "--set", "L=2"], ["sweep", "--grid", "L=1:2:2", "-o", "-"]],
                         ids=lambda a: a[0])
def test_commands_that_need_keys_say_no_parameters_table(plain, args):
    r = CliRunner().invoke(cli, [args[0], "three-axis", "--preset", str(plain), *args[1:]])
    assert r.exit_code == 2, r.output
    assert r.output.startswith("Error: ") and "no [parameters] table" in r.output and "Traceback" not in r.output
    assert len(r.output.strip().splitlines()) == 1
