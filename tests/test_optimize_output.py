"""``ggopt optimize``'s table says each thing once and exactly (issue 20 item 10).

Before: on a description the start was printed as the scaled round trip (``L2 3.9999999999999996``
for a start of 4.0), the result line said "converged: converged: ...", a best value on its bound was
not flagged, and the implicit constraint row ("pitch stable (implicit) 0.7844 VIOLATED") did not
say what its number is.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli


@pytest.fixture(scope="module")
def boom_run():
    """damped-boom, L free in 0.3:4.7 from 4.0 (whose scaled round trip is not 4.0), c_hinge in 0.01:0.9."""
    args = ["optimize", "three-axis", "--preset", "damped-boom", "--set", "L=4.0", "--free", "L,c_hinge",
            "--bounds", "L=0.3:4.7", "--bounds", "c_hinge=0.01:0.9"]
    r = CliRunner().invoke(cli, args)
    assert r.exit_code == 0, r.output
    return r.stdout


def _row(text, key):
    return next(line for line in text.splitlines() if line.startswith(key + " ") or line.startswith(key + "  "))


def test_the_start_is_printed_as_given(boom_run):
    lo, hi = 0.3, 4.7
    assert lo + (4.0 - lo) / (hi - lo) * (hi - lo) != 4.0  # the round trip the table printed before
    assert _row(boom_run, "L *").split()[2] == "4.0"


def test_converged_is_said_once(boom_run):
    line = next(x for x in boom_run.splitlines() if x.startswith("result"))
    assert line.startswith("result   converged: ") and line.count("converged") == 1, line


def test_a_best_value_on_its_bound_is_flagged(boom_run):
    """The damper runs to its upper bound 0.9 here (a stiffer hinge damps the boom better); L does not."""
    row = _row(boom_run, "c_hinge *")
    assert row.endswith("0.9 (upper bound)"), row
    assert "bound" not in _row(boom_run, "L *") and "bound" not in _row(boom_run, "mu")


def test_bound_note_lower_upper_and_tied():
    from types import SimpleNamespace

    from ggopt.cli.optimize import _bound_note

    p = SimpleNamespace(free=("b_a", "gamma1"), ties={"gamma2": "gamma1"}, lower=np.array([1.0, 0.01]),
                        upper=np.array([10.0, 3.0]))
    assert _bound_note(p, "b_a", 1.0) == " (lower bound)"
    assert _bound_note(p, "gamma1", 3.0) == " (upper bound)"
    assert _bound_note(p, "gamma2", 3.0) == " (upper bound)"  # follows its key
    assert _bound_note(p, "b_a", 5.0) == "" and _bound_note(p, "mu", 0.0) == ""


def test_the_implicit_constraint_row_names_its_number():
    """forced_pitch presumes pitch stability: its row is max Re s of pitch against the margin; at
    start A the pitch group is unstable (max Re s > 0), which the row shows as VIOLATED."""
    r = CliRunner().invoke(cli, ["optimize", "longitudinal", "--start", "A", "--method", "epigraph",
                                 "--constraint", "forced_pitch<=2.5", "--max-evals", "20"])
    row = next(x for x in r.stdout.splitlines() if x.startswith("pitch stable (implicit)"))
    assert row.startswith("pitch stable (implicit): max Re s <= -1e-06 "), row
    from ggopt.configs import resolve_design
    from ggopt.core import evaluate

    r = resolve_design("longitudinal", None, "A", ())
    start_max_re = float(evaluate("longitudinal", r.design, spacecraft=r.spacecraft).max_real()[0])
    assert start_max_re > 0 and f"{start_max_re:.4f} VIOLATED" in row
