"""Spacecraft descriptions: parameters and a tree of rigid bodies (docs/spacecraft.md).

Pure data and pure numerics. Strings stay at the edge: the TOML loader in
:mod:`ggopt.configs.spacecraft` parses the file (expressions with ``ast``) into
the typed objects of this module; here expressions are already-parsed trees
that evaluate vectorized over N designs.

Frame and units are those of docs/model.md section 1: the orbiting frame Oxyz
(x flight direction, y normal to the orbit, z towards the Earth), masses in
m_b, lengths in a, inertias in m_b a^2, omega_0 = 1. At rest every body's axes
are parallel to the frame's.

Expression trees (:data:`Expr`) are nested tuples:

- ``("num", value)``
- ``("name", parameter)``
- ``("neg", expr)``
- ``("+" | "-" | "*" | "/" | "**", left, right)``
- ``("sqrt", expr)``

A plain ``float`` is accepted wherever an expression is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Union

import numpy as np

from .tape import sqrt

__all__ = [
    "Expr",
    "evaluate_expr",
    "expr_names",
    "Parameter",
    "Part",
    "Body",
    "Spacecraft",
    "JOINT_DOF",
    "HUB_COORDINATES",
]

Expr = Union[float, tuple]

#: Number of rotation axes of each joint type.
JOINT_DOF = {"fixed": 0, "revolute": 1, "universal": 2, "ball": 3}

#: The root body's coordinates: roll (x), pitch (y), yaw (z), docs/spacecraft.md.
HUB_COORDINATES = ("phi", "theta", "psi")


def evaluate_expr(expr: Expr, params: Mapping[str, np.ndarray]):
    """Evaluate an expression tree for N designs at once.

    Parameters
    ----------
    expr : float or tuple
        A number or a parsed tree (see the module docstring).
    params : mapping of str to ndarray, shape (N,)
        The parameter values of N designs (real or complex, for complex-step
        derivatives).

    Returns
    -------
    float or ndarray, shape (N,)
        Scalars stay scalars (broadcast by the caller).
    """
    if not isinstance(expr, tuple):
        return float(expr)
    op = expr[0]
    if op == "num":
        return float(expr[1])
    if op == "name":
        return params[expr[1]]
    if op == "neg":
        return -evaluate_expr(expr[1], params)
    if op == "sqrt":
        x = evaluate_expr(expr[1], params)
        return sqrt(x)
    a, b = evaluate_expr(expr[1], params), evaluate_expr(expr[2], params)
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return a / b
    if op == "**":
        return a**b
    raise ValueError(f"unknown expression node {op!r}")


def expr_names(expr: Expr) -> set[str]:
    """The parameter names an expression uses."""
    if not isinstance(expr, tuple):
        return set()
    if expr[0] == "name":
        return {expr[1]}
    if expr[0] == "num":
        return set()
    out: set[str] = set()
    for sub in expr[1:]:
        out |= expr_names(sub)
    return out


@dataclass(frozen=True)
class Parameter:
    """One design key of a description.

    Attributes
    ----------
    name : str
    value : float
        The default.
    lo, hi : float
        Valid range (``-inf``/``inf`` when open); ``lo_open`` excludes ``lo``.
    description : str
        Its meaning.
    unit : str
        Its unit or normalization (``"b/a"``, ``"m_b a^2"``), for tables and column metadata.
    bounds : (float, float) or None
        The optimizer's default bounds when the key is free; None: from the range
        (:func:`ggopt.optimizers.problem.description_bounds`).
    free : tuple of str or None
        The groups in which the key is free by default (where it enters the
        equations); None: the description does not say (a rule decides).
    kind : str
        The physical kind (``"rod length"``); keys of different kinds cannot be tied.
    si_unit : str
        The SI unit its value was given in (``"m"``, ``"N m s/rad"``; docs/spacecraft.md, "Units"),
        "" for a number in model units.
    si_per_unit : float
        The value in ``si_unit`` of one model unit (the model value times it is the value in ``si_unit``).
    si_dims : tuple of 3 int or None
        Exponents of kg, m, s of ``si_unit``; None for a number in model units.
    """

    name: str
    value: float
    lo: float = -np.inf
    hi: float = np.inf
    description: str = ""
    lo_open: bool = False
    unit: str = ""
    bounds: tuple | None = None
    free: tuple | None = None
    kind: str = ""
    si_unit: str = ""
    si_per_unit: float = 1.0
    si_dims: tuple | None = None

    @property
    def range_text(self) -> str:
        """The valid range in words, e.g. ``"> 0 and finite"`` (as :class:`ggopt.core.spacecraft.params.Param`)."""
        lo = "" if not np.isfinite(self.lo) else f"{'>' if self.lo_open else '>='} {self.lo:g}"
        hi = "" if not np.isfinite(self.hi) else f"<= {self.hi:g}"
        return " and ".join(x for x in (lo, hi, "finite") if x)

    def ok(self, value: np.ndarray) -> np.ndarray:
        """Boolean array: where ``value`` is inside the valid range."""
        value = np.asarray(value, dtype=float)
        with np.errstate(invalid="ignore"):
            inside = (value > self.lo if self.lo_open else value >= self.lo) & (value <= self.hi)
        return np.isfinite(value) & inside


@dataclass(frozen=True)
class Part:
    """One mass element of a body, in the body's axes from its origin (the hinge).

    Attributes
    ----------
    kind : {"rod", "point", "solid"}
        ``rod``: thin uniform rod from ``a`` to ``b`` with ``mass`` per unit
        length; ``point``: ``mass`` at ``a``; ``solid``: ``mass`` at ``a`` with
        principal moments ``inertia`` (about ``a``, along the body's axes).
    a, b : tuple of 3 Expr
    mass : Expr
        Mass (m_b), or mass per unit length (m_b / a) for a rod.
    inertia : tuple of 3 Expr
        Principal moments (m_b a^2); zeros for rods and points.
    """

    kind: str
    a: tuple
    b: tuple = (0.0, 0.0, 0.0)
    mass: Expr = 0.0
    inertia: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Body:
    """One rigid body of the tree.

    Attributes
    ----------
    name : str
    parent : str or None
        None for the root (the hub).
    hinge : tuple of 3 Expr
        The joint's position in the parent's axes from the parent's origin (a).
    joint : {"fixed", "revolute", "universal", "ball"}
        The root is free: its coordinates are the hub's phi, theta, psi.
    axes : tuple of 3-vectors (floats), unit length
        Rotation axes in the parent's axes at rest, applied in order (the
        second turns with the first: a universal joint's cross).
    coordinates : tuple of str
        One name per axis (rad), the rotation relative to the parent.
    damping, stiffness : tuple of Expr
        Per axis: viscous torque per unit relative rate (m_b a^2 omega_0) and
        spring torque per radian (m_b a^2 omega_0^2).
    parts : tuple of Part
    """

    name: str
    parent: str | None
    hinge: tuple = (0.0, 0.0, 0.0)
    joint: str = "fixed"
    axes: tuple = ()
    coordinates: tuple = ()
    damping: tuple = ()
    stiffness: tuple = ()
    parts: tuple = ()


@dataclass(frozen=True)
class Spacecraft:
    """A spacecraft description: design parameters and a tree of bodies.

    Attributes
    ----------
    name : str
        Its name (a preset's name, or a file's path).
    description : str
    parameters : dict of str to Parameter
        The design keys, in order.
    bodies : tuple of Body
        Parents before children; the first is the root (the hub).
    group : str
        The default group of equations (``"three-axis"`` unless stated).
    """

    name: str
    description: str
    parameters: dict
    bodies: tuple
    group: str = "three-axis"
    source: str = field(default="", compare=False)
    #: The ``[physical]`` table parsed once at load (a ``ggopt.core.solar.Physical``, docs/solar.md
    #: section 5), or None without one.
    physical: object = field(default=None, compare=False)
    #: Its scale m_b, a and orbit (a :class:`ggopt.core.units.Scale`, docs/spacecraft.md "Units"), or None.
    scale: object = field(default=None, compare=False)
    #: The start point the optimizing commands (optimize, pareto, yield) begin from without ``--start``
    #: (the paper's presets: its point A); None: the defaults.
    start: str | None = field(default=None, compare=False)

    @property
    def keys(self) -> tuple[str, ...]:
        """The design keys, in the file's order."""
        return tuple(self.parameters)

    @property
    def declares_free(self) -> bool:
        """True when some parameter says in which groups it is free by default (``free = ...``)."""
        return any(p.free is not None for p in self.parameters.values())

    @property
    def defaults(self) -> dict[str, float]:
        """Every design key to its default value."""
        return {k: p.value for k, p in self.parameters.items()}

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The generalized coordinates: the hub's phi, theta, psi, then each joint's."""
        out = list(HUB_COORDINATES)
        for b in self.bodies[1:]:
            out.extend(b.coordinates)
        return tuple(out)


#: (kind, id of the description) -> (the description, what was derived from it).
_DERIVED: dict[tuple[str, int], tuple[object, object]] = {}


def derived(spacecraft, kind: str, build):
    """What ``build(spacecraft)`` derives from a description, computed once per description, in memory.

    Parameters
    ----------
    spacecraft : Spacecraft
    kind : str
        What is derived (``"linear"``, ``"nonlinear"``): one cache entry each.
    build : callable
        Spacecraft -> the derived object.
    """
    hit = _DERIVED.get((kind, id(spacecraft)))
    if hit is not None and hit[0] is spacecraft:  # the same object, not a new one at a reused id
        return hit[1]
    out = build(spacecraft)
    _DERIVED[(kind, id(spacecraft))] = (spacecraft, out)
    return out
