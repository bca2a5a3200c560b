"""The vector products of the kinematics, written once (core/spacecraft/vectors.py)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np

import ggopt.core
from ggopt.core.spacecraft.vectors import cross, skew

CORE = Path(ggopt.core.__file__).parent


def test_skew_and_cross_agree_with_numpy():
    """[u x] v = u x v = numpy.cross(u, v) (an independent formulation), batched and for one vector, to 1e-15."""
    rng = np.random.default_rng(7)
    u, v = rng.normal(size=(2, 4, 5, 3))
    np.testing.assert_allclose(cross(u, v), np.cross(u, v), rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", skew(u), v), np.cross(u, v), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(skew(u[0, 0]), -skew(u[0, 0]).T)  # antisymmetric
    np.testing.assert_allclose(skew(u[0, 0]) @ v[0, 0], np.cross(u[0, 0], v[0, 0]), rtol=0, atol=1e-15)


def test_no_second_definition_in_core():
    """One skew and one cross in the numpy code: no other module of core/ defines a function of that name.
    (compiled.py's scalar ``_cross`` is the numba kernel's, on six floats; it is the compiled twin, not a copy.)"""
    names = {"skew", "_skew", "cross", "_cross"}
    found = []
    for path in sorted(CORE.rglob("*.py")):
        rel = path.relative_to(CORE).as_posix()
        if rel in ("spacecraft/vectors.py", "analysis/compiled.py"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and node.name in names:
                found.append(f"{rel}:{node.lineno} {node.name}")
    assert not found, found
