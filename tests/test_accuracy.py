"""Ill-conditioned designs are refused, not given a false verdict (issue 20 item 1; core/modal.py accuracy_check).

Before: ``ggopt modes longitudinal --set gamma1=1e12`` said "unstable (Re s 4.88e-04)" and a
description with a massless rod of length 1e-9 (m2 = 0, L2 = 1e-9) said "Re s 4.95e+26, unstable",
with no warning. The eigen solver is backward stable, but the slow roots of a hinge damper of 1e12
lie 1e-13 off the axis, under the rounding of the fast root near -3e12; a rod of inertia 1e-30 is
below the rounding of the inertia matrix. Now such a design is a one-line "cannot be evaluated
accurately" error, as b_a = 1e200 already was, while the extreme designs the model does resolve
keep their (right) answers.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from .paper import evaluate
from ggopt.core.errors import DesignError
from ggopt.core.analysis.modal import LN2, accuracy_check, marginal_tolerance

from .conftest import design

TWO_RODS = """
description = "a body with two damped booms, tip masses m1, m2"
group = "three-axis"

[parameters]
L1 = { value = 5.0, min = 0, min_open = true, description = "upper boom length, a" }
L2 = { value = 4.0, min = 0, min_open = true, description = "lower boom length, a" }
mu = { value = 0.0025, min = 0, description = "boom mass per unit length, m_b/a" }
m1 = { value = 0.02, min = 0, description = "upper tip mass, m_b" }
m2 = { value = 0.02, min = 0, description = "lower tip mass, m_b" }
c_h = { value = 0.3, min = 0, description = "hinge damping, m_b a^2 omega_0" }

[[body]]
name  = "body"
parts = [ { solid = { at = [0, 0, 0], mass = 1, inertia = [0.4, 0.6, 0.3] } } ]

[[body]]
name   = "upper"
parent = "body"
hinge  = [0, 0, -1]
joint  = "universal"
axes   = ["y", "x"]
coordinates = ["alpha", "kappa"]
damping   = ["c_h", "c_h"]
stiffness = [0, 0]
parts  = [ { rod = { from = [0, 0, 0], to = [0, 0, "-L1"], mass_per_length = "mu" } },
           { point = { at = [0, 0, "-L1"], mass = "m1" } } ]

[[body]]
name   = "lower"
parent = "body"
hinge  = [0, 0, 1]
joint  = "universal"
axes   = ["y", "x"]
coordinates = ["beta", "lambda"]
damping   = ["c_h", "c_h"]
stiffness = [0, 0]
parts  = [ { rod = { from = [0, 0, 0], to = [0, 0, "L2"], mass_per_length = "mu" } },
           { point = { at = [0, 0, "L2"], mass = "m2" } } ]
"""


def _one_line(r):
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in r.output, r.output
    return lines[0]


@pytest.mark.parametrize("group,key", [("longitudinal", "gamma1"), ("lateral", "gamma2")])
def test_a_huge_hinge_damper_is_refused(group, key):
    line = _one_line(CliRunner().invoke(cli, ["modes", group, "--set", f"{key}=1e12"]))
    assert line.startswith(f"Error: {key} = 1000000000000.0 cannot be evaluated accurately: its least-damped root")
    assert "valid: >= 0 and finite" in line


def test_a_massless_vanishing_rod_is_refused(tmp_path):
    path = tmp_path / "two.toml"
    path.write_text(TWO_RODS)
    r = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", str(path), "--set", "m2=0", "--set", "L2=1e-9"])
    assert _one_line(r) == ("Error: L2 = 1e-09 cannot be evaluated accurately: its inertia matrix is singular to "
                            "working precision (terms of very different sizes); valid: > 0 and finite, of a size the model "
                            "resolves in float64")
    ok = CliRunner().invoke(cli, ["modes", "three-axis", "--preset", str(path)])  # the same spacecraft, resolved
    assert ok.exit_code == 0 and "stable  yes" in ok.stdout


def test_in_a_batch_the_design_is_named():
    d = design("etkin-longitudinal")
    batch = {k: np.full(3, v) for k, v in d.items()}
    batch["gamma1"] = np.array([0.4, 1e12, 2.0])
    with pytest.raises(DesignError, match=r"^gamma1 = 1000000000000\.0 \(design 1\) cannot be evaluated accurately"):
        evaluate("longitudinal", batch)


def test_large_but_resolved_dampers_keep_the_right_answer():
    """gamma1 1e3 to 1e9 are resolved: with the rods all but locked to the body, the pitch mode's damping
    goes as 1/gamma1 (the damper's dissipation c (d alpha)^2 with d alpha ~ 1/c), so t_half grows as
    gamma1: 1e6 gives 1000 x the t_half of 1e3 (1174 -> 1.174e6 orbits, to 1e-5; the solver's own value,
    not refused). At 1e9 the true Re s, -9.40e-11 by the same scaling, lies inside the marginal band
    (1e-10 |s|): "marginal" is the documented verdict there, and it is given."""
    d = design("etkin-longitudinal")
    s3 = complex(evaluate("longitudinal", {**d, "gamma1": 1e3}).least_damped()[0])
    s6 = complex(evaluate("longitudinal", {**d, "gamma1": 1e6}).least_damped()[0])
    assert s6.real / s3.real == pytest.approx(1e-3, rel=1e-5)
    t6 = float(evaluate("longitudinal", {**d, "gamma1": 1e6}).t_half()[0])
    assert t6 == pytest.approx(LN2 / (2 * np.pi * -s3.real * 1e-3), rel=1e-5) and 1.17e6 < t6 < 1.18e6
    ev9 = evaluate("longitudinal", {**d, "gamma1": 1e9})
    true9 = s3.real * 1e-6
    assert abs(true9) < float(marginal_tolerance(s3)) and ev9.stability()[0] == "marginal"


def test_undamped_designs_stay_marginal():
    """gamma1 = 0: roots on the axis to rounding; the check must not turn the verdict into an error."""
    assert evaluate("longitudinal", design("etkin-longitudinal", gamma1=0.0)).stability()[0] == "marginal"


def test_every_design_within_the_optimizers_bounds_passes():
    """The check never refuses an ordinary design (2000 random designs per group in the default bounds)."""
    rng = np.random.default_rng(1)
    n = 2000
    for group, preset in (("longitudinal", "etkin-longitudinal"), ("lateral", "etkin-lateral"),
                          ("three-axis", "three-axis")):
        d = design(preset)
        d.update(b_a=rng.uniform(1, 10, n), bp_a=rng.uniform(0, 10, n), gamma1=rng.uniform(0.01, 3, n),
                 gamma2=rng.uniform(0.01, 3, n), i_hat=rng.uniform(0, 1, n))
        evaluate(group, {k: np.broadcast_to(v, (n,)) for k, v in d.items()})


def test_accuracy_check_on_systems_with_known_roots():
    """Two uncoupled oscillators, M s^2 + D s + K = 0 per coordinate, roots in closed form: exact roots
    pass; the slow pair moved across the axis (Re -5e-4 -> +1e-7) is reported with its distance as the
    error (the Newton step), on both the cofactor (large batch) and the LAPACK (small batch) paths; moved
    by 1e-3 of its real part it stays decaying either way and passes; a singular M is reported as inf."""
    for n_designs in (1, 300):
        M = np.broadcast_to(np.eye(2), (n_designs, 2, 2)).copy()
        D = np.broadcast_to(np.diag([1e-3, 1e7]), (n_designs, 2, 2)).copy()  # spread > the screen: checked
        K = np.broadcast_to(np.diag([1.0, 1e6]), (n_designs, 2, 2)).copy()
        slow = -5e-4 + 1j * np.sqrt(1 - 25e-8)
        q = -0.5 * (1e7 + np.sqrt(1e14 - 4e6))
        roots = np.array([slow, np.conj(slow), q, 1e6 / q])  # -1e7 and -0.1: the pair is the least damped
        s = np.broadcast_to(roots, (n_designs, 4)).copy()
        bad, err = accuracy_check(M, D, K, s)
        assert not bad.any() and np.all(err < 1e-12)
        s[:, 0] = 1e-7 + 1j * slow.imag  # the verdict would be "unstable"
        s[:, 1] = np.conj(s[:, 0])
        bad, err = accuracy_check(M, D, K, s)
        assert bad.all() and np.allclose(err, abs(slow.real) + 1e-7, rtol=1e-3)
        s[:, 0] = slow + 1e-3 * slow.real  # off by 1e-3 relative: decaying at either end of its error
        s[:, 1] = np.conj(s[:, 0])
        bad, err = accuracy_check(M, D, K, s)
        assert not bad.any() and np.allclose(err, 1e-3 * abs(slow.real), rtol=1e-3)
        M[:, 1, 1] = 1e-30
        bad, err = accuracy_check(M, D, K, s)
        assert bad.all() and np.all(np.isinf(err))
