"""Every command and library function on every description: one model path (docs/spacecraft.md).

The paper's presets, the shipped descriptions and a user's file written here (unequal booms, tip
masses, sprung and damped universal joints: tests/capabilities.py) go through the same commands with
tiny budgets. Each case ends in a result (exit 0) or a one-line refusal (exit 2) that says why in
physical terms, never a traceback or "unknown key". The paper's presets give the paper's numbers:
the eigenvalues of Eqs. (26)-(27) (docs/model.md section 3, the oracle in core/model.py) and
docs/model.md section 7's t_half of Fig. 10 (1.353 orbits).

The nonlinear equations' plumbing (simulate, check, modes --eccentricity) runs here on the linear
equations (fast, as tests/test_simulate_cli.py does); the nonlinear ones are checked against them in
tests/test_simulate.py and tests/test_floquet.py.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import ggopt
from ggopt.configs.spacecraft import load_spacecraft
from ggopt.core.analysis.modal import solve_modes
from ggopt.core.spacecraft.model import paper_systems

from .capabilities import SHIPPED, USER_FILE, commands, run_case, write_batch
from .paper import as_batch

#: One xdist worker runs this module, so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_every_description")

#: Cases whose refusal is the physics, per (case, description): the words the one line must hold.
REFUSALS = {
    ("solar trim", "*"): "no [physical] table",
    ("optimize steepest-descent", "rigid-body"): "cannot be damped",
    ("optimize epigraph", "rigid-body"): "cannot be damped",
    ("optimize minimax", "rigid-body"): "cannot be damped",
    ("optimize global", "rigid-body"): "cannot be damped",
    ("optimize nlopt:LN_COBYLA", "rigid-body"): "cannot be damped",
    ("optimize --tolerance", "rigid-body"): "cannot be damped",
    ("yield --optimize", "rigid-body"): "cannot be damped",
    ("pareto", "rigid-body"): "cannot be damped",
    ("batch", "rigid-body"): "cannot be damped",
}


@pytest.fixture(scope="module")
def user_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("user") / "my-spacecraft.toml"
    path.write_text(USER_FILE, encoding="utf-8")
    return str(path)


@pytest.fixture
def linear_equations(monkeypatch):
    """The nonlinear commands' plumbing through the linear equations of the same description (fast)."""
    import ggopt.core.analysis.simulate as sim_mod

    real = sim_mod.group_equations
    monkeypatch.setattr(sim_mod, "group_equations", lambda g, p, model="nonlinear", **kw: real(
        g, p, "linear", spacecraft=kw["spacecraft"], damped=kw.get("damped", True)))


def _expected_refusal(case: str, name: str) -> str | None:
    """The words of the one-line refusal expected of ``case`` on ``name`` (None: it runs)."""
    sc = load_spacecraft(name)
    if case == "solar trim":
        return None if sc.physical else REFUSALS[("solar trim", "*")]
    return REFUSALS.get((case, sc.name))


#: The costly cases (a figure, a time integration, a Floquet analysis, a global search, a front): run on
#: one paper preset and the user's file; the table of tests/capabilities.py runs them on every description.
COSTLY = ("plot", "simulate", "check", "modes --eccentricity", "optimize global", "optimize --tolerance", "pareto")


def _check_cases(name, folder, only=None, skip=()):
    write_batch(name, folder, name)
    for case, args in commands(name, folder).items():
        if (only is not None and case not in only) or case in skip:
            continue
        code, out, _ = run_case(args)
        assert "Traceback" not in out and "unknown design key" not in out, (case, out)
        why = _expected_refusal(case, name)
        if why is None:
            assert code == 0, (case, out)
        else:
            lines = out.strip().splitlines()
            assert code == 2 and len(lines) == 1 and why in lines[0], (case, out)


@pytest.mark.parametrize("name", list(SHIPPED) + ["user"])
def test_every_command_runs_or_refuses_in_one_physical_line(name, user_file, tmp_path):
    """modes (--sensitivity, --altitude), forced, linearize, sweep, optimize (steepest-descent, epigraph,
    minimax, nlopt), yield (--optimize), solar trim and batch on every description."""
    _check_cases(user_file if name == "user" else name, tmp_path, skip=COSTLY)


@pytest.mark.parametrize("name", ["etkin-lateral", "user"])
def test_the_costly_commands_run_on_a_preset_and_a_users_file(name, user_file, tmp_path, linear_equations):
    """plot, simulate, check, modes --eccentricity, optimize global and --tolerance, pareto (lateral too)."""
    name = user_file if name == "user" else name
    _check_cases(name, tmp_path, only=("sweep",) + COSTLY)


@pytest.mark.parametrize("name", ["etkin-longitudinal", "etkin-lateral", "three-axis"])
def test_the_paper_path_gives_the_paper_numbers(name, tmp_path):
    """modes on a paper preset: every eigenvalue is a root of Eqs. (26)-(27) (docs/model.md section 3) to
    1e-9, and etkin-lateral's t_half is Fig. 10's 1.353 orbits at i_hat = 0 (docs/model.md section 7)."""
    group = load_spacecraft(name).group
    code, out, _ = run_case(["modes", group, "--preset", name, "--format", "json"])
    assert code == 0, out
    doc = json.loads(out)
    p, _ = as_batch(load_spacecraft(name).defaults)
    oracle = np.concatenate([b.eigenvalues[0] for g in (solve_modes(s) for s in paper_systems(group, p))
                             for b in g.blocks])
    got = [complex(*m["eigenvalue"]) for m in doc["modes"]]
    for s in got:
        assert np.min(np.abs(oracle - s)) <= 1e-9 * max(1.0, abs(s))
    if name == "etkin-lateral":
        assert doc["t_half_orbits"] == pytest.approx(1.353, abs=5e-4)


@pytest.mark.parametrize("name", ["three-axis", "damped-boom", "user"])
def test_library_functions_take_every_description(name, user_file, tmp_path):
    """ggopt.evaluate, optimize, sweep and the pareto and yield functions take a preset, a shipped
    description or a user's file alike (the seams of issue 17: "unknown preset", "unknown design key")."""
    from ggopt.optimizers.pareto import pareto_front
    from ggopt.optimizers.yield_ import design_yield
    from ggopt.optimizers import Constraint

    name = user_file if name == "user" else name
    sc = load_spacecraft(name)
    key = next(k for k in sc.keys if sc.defaults[k] > 0)
    ev = ggopt.evaluate(sc.group, spacecraft=name, **{key: sc.defaults[key] * 1.01})
    assert ev.scalar and np.isfinite(ev.max_real())
    r = ggopt.optimize(sc.group, spacecraft=name, max_evals=4)
    assert set(r.design) == set(sc.keys)
    cols = ggopt.sweep(sc.group, {key: (sc.defaults[key], 1.1 * sc.defaults[key], 2)}, spacecraft=name)
    assert list(cols)[:len(sc.keys)] == list(sc.keys) and len(cols["t_half"]) == 2
    y = design_yield(sc.group, [Constraint("t_half", "<=", 1000.0)], spacecraft=name, relative={key: 0.01}, samples=4)
    assert y.samples == 4 and set(y.nominal) == set(sc.keys)
    if name == user_file:  # the front's plumbing once (it is the CLI's: test_the_costly_commands_run...)
        front = pareto_front(sc.group, objectives=("t_half", "period"), spacecraft=name, points=2, anchor_evals=20,
                             evals_per_point=10)
        assert front.objectives == ("t_half", "period")


def test_a_spacecraft_built_in_python_is_evaluated_and_optimized():
    """Problem takes a spacecraft object and a design (no preset name): the paper's tree from the file,
    its defaults changed in Python, gives the same problem as the preset with --set."""
    from dataclasses import replace

    from ggopt.optimizers import Problem

    sc = load_spacecraft("etkin-lateral")
    mine = replace(sc, name="mine")
    a = Problem("lateral", spacecraft=mine, design={"b_a": 3.5})
    b = Problem("lateral", spacecraft="etkin-lateral", design={"b_a": 3.5})
    assert a.spacecraft is mine and a.free == b.free
    np.testing.assert_array_equal(a.evaluate(a.x0[None, :]).surrogate, b.evaluate(b.x0[None, :]).surrogate)
