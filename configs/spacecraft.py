"""Spacecraft description files (TOML) into :class:`ggopt.core.spacecraft.description.Spacecraft`.

The format is documented in docs/spacecraft.md. Strings end here: expressions
are parsed with :mod:`ast` (numbers, parameter names, ``+ - * / **``, unary
minus, parentheses and ``sqrt``; nothing is ever ``eval``-ed) into the trees
that :func:`ggopt.core.spacecraft.description.evaluate_expr` evaluates for N designs.
Every error is a :class:`~ggopt.core.errors.ConfigError` naming the file, the
body and the field.
"""

from __future__ import annotations

import ast
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from ggopt.core.errors import ConfigError
from ggopt.core.environment.physical import parse_scale, read_physical
from ggopt.core.spacecraft.description import (
    HUB_COORDINATES,
    JOINT_DOF,
    Body,
    Parameter,
    Part,
    Spacecraft,
    evaluate_expr,
    expr_names,
)
from ggopt.core.environment.units import QUANTITIES, UnitError, check_fits, dims_text, parse_quantity

__all__ = ["parse_expression", "spacecraft_from_dict", "load_spacecraft", "description_names", "find_description"]

_TOP = ("description", "group", "start", "parameters", "body", "physical")
_BODY = ("name", "parent", "hinge", "joint", "axes", "coordinates", "damping", "stiffness", "parts", "description")
_ROOT = ("name", "parts", "description")
_PARTS = {"rod": ("from", "to", "mass_per_length"), "point": ("at", "mass"), "solid": ("at", "mass", "inertia")}
_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class _Names(dict):
    """The parameters an expression may use (name -> Parameter), and the file's physical scale."""

    def __init__(self, params: dict, scale=None):
        super().__init__(params)
        self.scale = scale


def parse_expression(text, names, where: str, quantity: str | None = None):
    """Parse a number, a value with a unit or an expression string into an expression tree.

    Parameters
    ----------
    text : int, float or str
        A TOML number (model units), a value with a unit (``"30.5 m"``, made nondimensional by the
        file's ``[physical]`` scale), or an expression of the parameters.
    names : collection of str
        The parameter names it may use (with their units and the scale when a ``_Names``).
    where : str
        The start of an error message (file, body, field).
    quantity : str, optional
        What the field is (a key of :data:`ggopt.core.environment.units.QUANTITIES`): a unit or parameters
        with units that do not fit it are an error.

    Returns
    -------
    float or tuple
        See :mod:`ggopt.core.spacecraft.description`.
    """
    if isinstance(text, bool):
        raise ConfigError(f"{where}: {text!r} is not a number or an expression")
    if isinstance(text, (int, float)):
        if not math.isfinite(text):
            raise ConfigError(f"{where}: '{float(text)!r}' is not a finite number; valid: a finite number")
        return float(text)
    if not isinstance(text, str):
        raise ConfigError(f"{where}: {text!r} is not a number or an expression")
    q = parse_quantity(text, where)
    if q is not None:
        return _model_value(q, getattr(names, "scale", None), where, quantity)
    try:
        tree = ast.parse(text.strip(), mode="eval").body
    except SyntaxError:
        raise ConfigError(f"{where}: cannot parse expression '{text}'") from None

    def conv(node):
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return ("num", float(node.value))
        if isinstance(node, ast.Name):
            if node.id not in names:
                valid = ", ".join(names) or "none"
                raise ConfigError(f"{where}: unknown name '{node.id}' in '{text}'; valid: {valid}")
            return ("name", node.id)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            inner = conv(node.operand)
            return ("neg", inner) if isinstance(node.op, ast.USub) else inner
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return (_BINOPS[type(node.op)], conv(node.left), conv(node.right))
        if isinstance(node, ast.Call):
            if isinstance(node.func, ast.Name) and node.func.id == "sqrt" and len(node.args) == 1 and not node.keywords:
                return ("sqrt", conv(node.args[0]))
            raise ConfigError(f"{where}: call in '{text}' is not allowed; valid: sqrt(x) only")
        if isinstance(node, ast.Attribute):
            raise ConfigError(f"{where}: attribute in '{text}' is not allowed; valid: numbers, names, + - * / **, sqrt")
        raise ConfigError(f"{where}: '{text}' is not allowed; valid: numbers, names, + - * / **, sqrt")

    out = conv(tree)
    if quantity is not None and isinstance(names, _Names):
        _check_dims(out, names, where, quantity, text)
    return out[1] if out[0] == "num" else out


def _model_value(q, scale, where: str, quantity: str | None) -> float:
    """The model value of a value with a unit in a field of ``quantity`` (docs/spacecraft.md, "Units")."""
    if quantity is None:
        raise UnitError(f"{where} = \"{q.text}\": a value with a unit is not allowed here; valid: a number")
    check_fits(q, quantity, where)
    if scale is None:
        raise UnitError(f"{where} = \"{q.text}\": a value with a unit needs the physical scale; valid: a "
                        "[physical] table with body_mass (kg) and length (a, m), and altitude or orbit_period "
                        "for dampings and springs")
    return scale.to_model(q, where)


_LIT = "numbers"  # the dimension of a literal: a pure number in products, the other side's in sums


def _dims(e, params):
    """The dimension of an expression: exponents of kg, m, s; None where it uses a key in model units."""
    if not isinstance(e, tuple) or e[0] == "num":
        return _LIT
    op = e[0]
    if op == "name":
        return params[e[1]].si_dims
    if op == "neg":
        return _dims(e[1], params)
    a = _dims(e[1], params)
    if op == "sqrt":
        return a if a in (None, _LIT) else tuple(x / 2 for x in a)
    b = _dims(e[2], params)
    if op in ("+", "-"):
        if a is _LIT or a is None:
            return b if b is not _LIT else a
        if b is _LIT or b is None or tuple(a) == tuple(b):
            return a
        raise _Mismatch(f"it adds {dims_text(a)} and {dims_text(b)}")
    if op == "**":
        if b is not _LIT:
            return a if a is _LIT or a is None or not any(a) else None
        if a in (None, _LIT):
            return a
        return tuple(x * float(evaluate_expr(e[2], {})) for x in a)
    if a is None or b is None:
        return None
    if a is _LIT and b is _LIT:
        return _LIT
    a, b = (0, 0, 0) if a is _LIT else a, (0, 0, 0) if b is _LIT else b
    return tuple(x + y if op == "*" else x - y for x, y in zip(a, b))


class _Mismatch(Exception):
    pass


def _check_dims(tree, names, where: str, quantity: str, text: str) -> None:
    """A UnitError if the parameters with units in ``tree`` do not make a ``quantity``."""
    want, accepted = QUANTITIES[quantity]
    used = [names[n] for n in sorted(expr_names(tree)) if names[n].si_dims is not None]
    if not used:
        return
    given = ", ".join(f"{p.name} in {p.si_unit}" for p in used)
    try:
        d = _dims(tree, names)
    except _Mismatch as exc:
        raise UnitError(f"{where} = '{text}': {exc} ({given}); valid: {dims_text(want)}, {accepted}") from None
    if d not in (None, _LIT) and tuple(d) != tuple(want):
        raise UnitError(f"{where} = '{text}' is {dims_text(d)} ({given}), not {dims_text(want)}; "
                        f"valid: {accepted}")


def _parameters(table, where: str, scale=None) -> dict:
    """The [parameters] table ({} when the file has none: every value is then a number)."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: [parameters] must be a table of name = value or name = {{ value = ... }}")
    from ggopt.core.objectives import OBJECTIVES

    outputs = {o.lower(): o for o in OBJECTIVES}
    out = {}
    folded: dict[str, str] = {}
    for name, spec in table.items():
        w = f"{where}: parameter '{name}'"
        if not name.isascii() or not name.isidentifier() or name == "sqrt":
            raise ConfigError(f"{w}: not a valid name; valid: ASCII letters, digits and _, not starting with a "
                              "digit, not sqrt")
        if name.lower() in folded:  # batch fields and summaries name keys case-insensitively
            raise ConfigError(f"{w}: differs from '{folded[name.lower()]}' only by case; "
                              "valid: names unique regardless of case")
        if name.lower() in outputs:  # a sweep's table has a column per key, then per objective
            raise ConfigError(f"{w}: is the name of the objective '{outputs[name.lower()]}' (a column of every "
                              "sweep); valid: a name that is no objective's, regardless of case")
        folded[name.lower()] = name
        extra = {}
        if isinstance(spec, dict):
            for key in spec:
                if key not in _PARAMETER_FIELDS:
                    raise ConfigError(f"{w}: unknown field '{key}'; valid: {', '.join(_PARAMETER_FIELDS)}")
            if "value" not in spec:
                raise ConfigError(f"{w}: missing field 'value'")
            value = spec["value"]
            lo, hi = spec.get("min", -math.inf), spec.get("max", math.inf)
            desc = str(spec.get("description", ""))
            lo_open = bool(spec.get("min_open", False))
            extra = _parameter_extras(spec, w)
        else:
            value, lo, hi, desc, lo_open = spec, -math.inf, math.inf, "", False
        value, lo, hi, unit, per_unit, dims = _with_units(value, lo, hi, w, scale)
        for field, v in (("value", value), ("min", lo), ("max", hi)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or (field == "value" and not math.isfinite(v)):
                raise ConfigError(f"{w}: {field} = {v!r} is not a finite number, or a value with a unit "
                                  "(\"30.5 m\")")
        if not lo <= value <= hi or (lo_open and value == lo):
            raise ConfigError(f"{w}: value = {value!r} is outside min..max = {lo!r}..{hi!r}")
        b = extra.get("bounds")
        if b is not None and (b[0] < lo or b[1] > hi or (lo_open and b[0] == lo)):
            raise ConfigError(f"{w}: bounds = [{b[0]:g}, {b[1]:g}] leave min..max = {lo!r}..{hi!r}; "
                              "valid: bounds inside the parameter's range")
        out[name] = Parameter(name, float(value), float(lo), float(hi), desc, lo_open, **extra,
                              si_unit=unit, si_per_unit=per_unit, si_dims=dims)
    return out


#: The fields of a parameter's table (docs/spacecraft.md "Parameters").
_PARAMETER_FIELDS = ("value", "min", "max", "min_open", "description", "unit", "bounds", "free", "kind")
_GROUPS = ("longitudinal", "lateral", "three-axis")


def _parameter_extras(spec: dict, w: str) -> dict:
    """The optional metadata of a parameter: unit, kind (text), bounds [lo, hi], free (true or a list of groups)."""
    out = {}
    for key in ("unit", "kind"):
        if key in spec:
            if not isinstance(spec[key], str):
                raise ConfigError(f"{w}: {key} = {spec[key]!r} is not a string")
            out[key] = spec[key]
    if "bounds" in spec:
        b = spec["bounds"]
        if (not isinstance(b, list) or len(b) != 2
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in b)
                or not b[0] < b[1]):
            raise ConfigError(f"{w}: bounds = {b!r} is not [lo, hi] with lo < hi, both finite")
        out["bounds"] = (float(b[0]), float(b[1]))
    if "free" in spec:
        f = spec["free"]
        if isinstance(f, bool):
            out["free"] = _GROUPS if f else ()
        elif isinstance(f, list) and all(isinstance(g, str) and g in _GROUPS for g in f):
            out["free"] = tuple(f)
        else:
            raise ConfigError(f"{w}: free = {f!r}; valid: true, false or a list of groups ({', '.join(_GROUPS)})")
    return out


def _with_units(value, lo, hi, w: str, scale):
    """(value, min, max) in model units, and (unit, per_unit, dims) of a parameter given with a unit."""
    unit, per_unit, dims = "", 1.0, None
    q = parse_quantity(value, f"{w}: value")
    if q is not None:  # a value with a unit (docs/spacecraft.md, "Units")
        if scale is None:
            raise UnitError(f"{w}: value = \"{q.text}\" has a unit, which needs the physical scale; valid: a "
                            "[physical] table with body_mass (kg) and length (a, m), and altitude or "
                            "orbit_period for quantities with time")
        unit, dims = q.unit, q.dims
        per_unit = scale.unit_si(dims, f"{w}: value = \"{q.text}\"") / q.factor
        value = q.si / q.factor / per_unit
    bounds = []
    for field, v in (("min", lo), ("max", hi)):
        qb = parse_quantity(v, f"{w}: {field}")
        if qb is not None:
            if dims is None or tuple(qb.dims) != tuple(dims):
                raise UnitError(f"{w}: {field} = \"{qb.text}\" is {dims_text(qb.dims)}, but value is "
                                f"{'a number in model units' if dims is None else dims_text(dims)}; "
                                f"valid: {field} in the value's units{' (' + unit + ')' if unit else ''}, "
                                "or a number in model units")
            v = qb.si / qb.factor / per_unit
        bounds.append(v)
    return value, bounds[0], bounds[1], unit, per_unit, dims


def _vector(v, names, where, n=3, quantity=None):
    if not isinstance(v, list) or len(v) != n:
        raise ConfigError(f"{where}: {v!r} must be a list of {n} numbers or expressions")
    return tuple(parse_expression(x, names, f"{where}[{i}]", quantity) for i, x in enumerate(v))


def _axis(v, where):
    if isinstance(v, str):
        if v.strip().lower() not in _AXES:
            raise ConfigError(f"{where}: unknown axis '{v}'; valid: x, y, z or a vector [a, b, c]")
        return _AXES[v.strip().lower()]
    if (not isinstance(v, list) or len(v) != 3
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
        raise ConfigError(f"{where}: {v!r} is not an axis; valid: x, y, z or a vector of 3 numbers")
    a = np.array(v, float)
    norm = float(np.sqrt(a @ a))
    if not np.isfinite(a).all() or norm == 0.0:
        raise ConfigError(f"{where}: axis {v!r} is zero or not finite; valid: a nonzero finite vector")
    return tuple(a / norm)


def _part(spec, names, where):
    if not isinstance(spec, dict) or len(spec) != 1:
        raise ConfigError(f"{where}: a part is one of {{ rod = ... }}, {{ point = ... }}, {{ solid = ... }}")
    kind, body = next(iter(spec.items()))
    if kind not in _PARTS:
        raise ConfigError(f"{where}: unknown part type '{kind}'; valid: {', '.join(_PARTS)}")
    where = f"{where} ({kind})"
    if kind == "point" and isinstance(body, list):
        body = {"at": body}
    if not isinstance(body, dict):
        raise ConfigError(f"{where}: must be a table with {', '.join(_PARTS[kind])}")
    for key in body:
        if key not in _PARTS[kind]:
            raise ConfigError(f"{where}: unknown field '{key}'; valid: {', '.join(_PARTS[kind])}")
    for key in _PARTS[kind]:
        if key not in body and key != "mass" or (key == "mass" and kind == "point" and key not in body):
            raise ConfigError(f"{where}: missing field '{key}'")
    if kind == "rod":
        return Part("rod", _vector(body["from"], names, f"{where}: from", quantity="length"),
                    _vector(body["to"], names, f"{where}: to", quantity="length"),
                    parse_expression(body["mass_per_length"], names, f"{where}: mass_per_length", "mass per length"))
    at = _vector(body["at"], names, f"{where}: at", quantity="length")
    mass = parse_expression(body.get("mass", 0.0), names, f"{where}: mass", "mass")
    if kind == "point":
        return Part("point", at, mass=mass)
    return Part("solid", at, mass=mass, inertia=_vector(body["inertia"], names, f"{where}: inertia", quantity="inertia"))


def _list(v, where, n=None):
    if not isinstance(v, list):
        raise ConfigError(f"{where}: {v!r} must be a list")
    if n is not None and len(v) != n:
        raise ConfigError(f"{where}: has {len(v)} entries; valid: {n} (one per axis of the joint)")
    return v


def _check_values(sc: Spacecraft, source: str) -> None:
    """Evaluate every expression at the default design: finite, masses and lengths >= 0, moments physical."""
    p = {k: np.array([v]) for k, v in sc.defaults.items()}

    def val(e, where):
        with np.errstate(all="ignore"):
            try:
                x = complex(np.asarray(evaluate_expr(e, p)).ravel()[0]) if isinstance(e, tuple) else complex(e)
            except (ZeroDivisionError, OverflowError):
                x = complex(np.nan)
        if not (np.isfinite(x.real) and x.imag == 0.0):
            raise ConfigError(f"{where}: evaluates to {x.real if x.imag == 0 else x} at the defaults; valid: a finite real number")
        return x.real

    for b in sc.bodies:
        w = f"{source}: body '{b.name}'"
        for i, e in enumerate(b.hinge):
            val(e, f"{w}: hinge[{i}]")
        for field in ("damping", "stiffness"):
            for i, e in enumerate(getattr(b, field)):
                if val(e, f"{w}: {field}[{i}]") < 0:
                    raise ConfigError(f"{w}: {field}[{i}] is negative at the defaults; valid: >= 0")
        for j, part in enumerate(b.parts):
            pw = f"{w}: parts[{j}] ({part.kind})"
            pts = [val(e, f"{pw}: {'from' if part.kind == 'rod' else 'at'}[{i}]") for i, e in enumerate(part.a)]
            if part.kind == "rod":
                pts2 = [val(e, f"{pw}: to[{i}]") for i, e in enumerate(part.b)]
                del pts, pts2
                if val(part.mass, f"{pw}: mass_per_length") < 0:
                    raise ConfigError(f"{pw}: mass_per_length is negative at the defaults; valid: >= 0")
            else:
                if val(part.mass, f"{pw}: mass") < 0:
                    raise ConfigError(f"{pw}: mass is negative at the defaults; valid: >= 0")
            if part.kind == "solid":
                mom = [val(e, f"{pw}: inertia[{i}]") for i, e in enumerate(part.inertia)]
                if min(mom) < 0:
                    raise ConfigError(f"{pw}: inertia {mom} has a negative moment; valid: >= 0")
                tol = 1e-12 * sum(mom)
                if any(mom[i] > mom[(i + 1) % 3] + mom[(i + 2) % 3] + tol for i in range(3)):
                    raise ConfigError(f"{pw}: inertia {mom} breaks the triangle inequality; "
                                      "valid: each principal moment at most the sum of the other two")


def _bodies_by_name(raw, source: str) -> dict[str, dict]:
    """The ``[[body]]`` tables by name, checked to be tables with unique names (in file order)."""
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f"{source}: no [[body]]; valid: at least one body, the first the root")
    seen_bodies: dict[str, dict] = {}
    for i, b in enumerate(raw):
        if not isinstance(b, dict):
            raise ConfigError(f"{source}: body {i} is not a table")
        bname = b.get("name")
        if not isinstance(bname, str) or not bname:
            raise ConfigError(f"{source}: body {i}: missing field 'name'")
        same = next((n for n in seen_bodies if n.lower() == bname.lower()), None)
        if same is not None:
            how = "repeated" if same == bname else f"differs from '{same}' only by case"
            raise ConfigError(f"{source}: body '{bname}': name: {how}; valid: a unique name per body, "
                              "regardless of case")
        seen_bodies[bname] = b
    return seen_bodies


def _check_tree(raw: list, seen_bodies: dict[str, dict], source: str) -> None:
    """The bodies form one tree: exactly one root, known parents, no cycle."""
    roots = [bname for bname, b in seen_bodies.items() if "parent" not in b]
    if len(roots) != 1:
        if not roots:
            raise ConfigError(f"{source}: body '{raw[0]['name']}': parent: no root; valid: exactly one body without a parent")
        raise ConfigError(f"{source}: body '{roots[1]}': parent: missing (two roots, '{roots[0]}' and '{roots[1]}'); "
                          "valid: exactly one body without a parent")
    for bname, b in seen_bodies.items():
        if "parent" in b and b["parent"] not in seen_bodies:
            raise ConfigError(f"{source}: body '{bname}': parent: unknown body '{b['parent']}'; "
                              f"valid: {', '.join(n for n in seen_bodies if n != bname)}")
    for bname in seen_bodies:
        chain, cur = [bname], bname
        while "parent" in seen_bodies[cur]:
            cur = seen_bodies[cur]["parent"]
            if cur in chain:
                raise ConfigError(f"{source}: body '{bname}': parent: cycle {' -> '.join(chain + [cur])}")
            chain.append(cur)


def _parents_first(raw: list) -> list[dict]:
    """The body tables ordered so that every parent comes before its children (a checked tree)."""
    order, placed = [], set()
    while len(order) < len(raw):
        for b in raw:
            if b["name"] not in placed and (("parent" not in b) or b["parent"] in placed):
                order.append(b)
                placed.add(b["name"])
    return order


def _joint_axes(b: dict, joint: str, w: str) -> tuple:
    """The unit axes of a body's joint, one per degree of freedom, checked independent."""
    dof = JOINT_DOF[joint]
    axes = tuple(_axis(a, f"{w}: axes[{i}]") for i, a in enumerate(_list(b.get("axes", []), f"{w}: axes", dof)))
    for i in range(dof):
        for j in range(i):
            if abs(float(np.dot(axes[i], axes[j]))) > 1.0 - 1e-9:
                raise ConfigError(f"{w}: axes: axes[{j}] and axes[{i}] are parallel; valid: independent axes")
    return axes


def _joint_coordinates(b: dict, dof: int, coords: set, w: str) -> list:
    """A body's coordinate names, one per degree of freedom, each new to ``coords`` (which gains them)."""
    cnames = _list(b.get("coordinates", []), f"{w}: coordinates", dof)
    for c in cnames:
        if not isinstance(c, str) or not c.isascii() or not c.isidentifier():
            raise ConfigError(f"{w}: coordinates: {c!r} is not a name; valid: ASCII letters, digits and _, "
                              "not starting with a digit")
        same = next((n for n in coords if n.lower() == c.lower()), None)
        if same is not None:
            how = "is repeated" if same == c else f"differs from '{same}' only by case"
            raise ConfigError(f"{w}: coordinates: '{c}' {how}; valid: a unique name per coordinate, regardless "
                              "of case (phi, theta, psi are the hub's)")
        coords.add(c)
    return cnames


def _body(b: dict, names: tuple, coords: set, source: str) -> Body:
    """One :class:`Body` from its table: the root (no parent) or a body on a joint.

    ``coords`` holds the coordinate names so far and gains this body's.
    """
    w = f"{source}: body '{b['name']}'"
    allowed = _ROOT if "parent" not in b else _BODY
    for key in b:
        if key not in allowed:
            extra = " (the root is free: its coordinates are phi, theta, psi)" if key in _BODY else ""
            raise ConfigError(f"{w}: unknown field '{key}'{extra}; valid: {', '.join(allowed)}")
    parts = tuple(_part(s, names, f"{w}: parts[{j}]") for j, s in enumerate(_list(b.get("parts", []), f"{w}: parts")))
    if "parent" not in b:
        return Body(b["name"], None, parts=parts)
    joint = b.get("joint", "fixed")
    if joint not in JOINT_DOF:
        raise ConfigError(f"{w}: joint: unknown joint '{joint}'; valid: {', '.join(JOINT_DOF)}")
    dof = JOINT_DOF[joint]
    axes = _joint_axes(b, joint, w)
    cnames = _joint_coordinates(b, dof, coords, w)
    damping = tuple(parse_expression(x, names, f"{w}: damping[{i}]", "damping")
                    for i, x in enumerate(_list(b.get("damping", [0] * dof), f"{w}: damping", dof)))
    stiffness = tuple(parse_expression(x, names, f"{w}: stiffness[{i}]", "stiffness")
                      for i, x in enumerate(_list(b.get("stiffness", [0] * dof), f"{w}: stiffness", dof)))
    hinge = _vector(b.get("hinge", [0, 0, 0]), names, f"{w}: hinge", quantity="length")
    return Body(b["name"], b["parent"], hinge, joint, axes, tuple(cnames), damping, stiffness, parts)


def spacecraft_from_dict(data: dict, source: str, name: str | None = None) -> Spacecraft:
    """Build and check a :class:`Spacecraft` from a parsed TOML document.

    Parameters
    ----------
    data : dict
        The document (``tomllib`` output).
    source : str
        The file's name, the start of every error message.
    name : str, optional
        The spacecraft's name (default: ``source``).
    """
    for key in data:
        if key not in _TOP:
            raise ConfigError(f"{source}: unknown field '{key}'; valid: {', '.join(_TOP)}")
    raw_physical = data.get("physical")
    scale = parse_scale(raw_physical, f"{source}: physical")  # m_b, a, orbit: for values with units
    params = _parameters(data.get("parameters", {}), source, scale)
    names = _Names(params, scale)
    raw = data.get("body")
    seen_bodies = _bodies_by_name(raw, source)
    _check_tree(raw, seen_bodies, source)
    coords = set(HUB_COORDINATES)
    bodies = []
    for b in _parents_first(raw):
        body = _body(b, names, coords, source)
        if "parent" not in b:
            bodies.insert(0, body)
        else:
            bodies.append(body)
    group = data.get("group", "three-axis")
    if group not in ("longitudinal", "lateral", "three-axis"):
        raise ConfigError(f"{source}: group: unknown group '{group}'; valid: longitudinal, lateral, three-axis")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise ConfigError(f"{source}: description: must be a string")
    start = data.get("start")
    if start is not None and (not isinstance(start, str) or not start.strip()):
        raise ConfigError(f"{source}: start = {start!r}; valid: the name of a shipped start point or a FILE.toml")
    sc = Spacecraft(name or source, desc, params, tuple(bodies), group, source, start=start)
    _check_values(sc, source)
    if scale is not None:  # the [physical] table, parsed once (docs/solar.md section 5)
        sc = replace(sc, physical=read_physical(raw_physical, sc, scale), scale=scale)
    _check_mass(sc, source)
    return sc


def _check_mass(sc: Spacecraft, source: str) -> None:
    """M must be positive definite: every coordinate must move some mass (docs/spacecraft.md)."""
    from ggopt.core.spacecraft.multibody import nonlinear_equations

    eq = nonlinear_equations(sc)
    p = {k: np.array([v]) for k, v in sc.defaults.items()}
    M = eq.mass_matrix(np.zeros((1, eq.n)), p)[0]
    w, v = np.linalg.eigh(M)
    if w[0] <= 1e-12 * max(np.trace(M), 1e-300):
        j = int(np.argmax(np.abs(v[:, 0])))
        name = eq.coordinates[j]
        body = next((b.name for b in sc.bodies if name in b.coordinates), sc.bodies[0].name)
        raise ConfigError(
            f"{source}: body '{body}': parts: the motion of coordinate '{name}' moves no mass (M is singular; "
            "no mass off the hub's centre gives no inertia and no gravity-gradient stiffness); "
            "valid: mass or inertia that every coordinate moves")


def description_names() -> list[str]:
    """Names of the shipped spacecraft descriptions (``configs/descriptions/*.toml``)."""
    from importlib import resources

    folder = resources.files("ggopt.configs").joinpath("descriptions")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def find_description(name_or_path: str) -> Path:
    """The file of a shipped description name, or the given FILE.toml."""
    from . import config_path

    from . import preset_names

    from . import _shipped

    path = Path(name_or_path)
    if path.suffix == ".toml" and path.is_file():
        return path
    if _shipped(name_or_path, description_names()):
        return config_path("descriptions", f"{_shipped(name_or_path, description_names())}.toml")
    if _shipped(name_or_path, preset_names()):
        return config_path("presets", f"{_shipped(name_or_path, preset_names())}.toml")
    if path.suffix == ".toml":
        raise ConfigError(f"spacecraft description {name_or_path}: file not found")
    from ggopt.core.spacecraft.params import suggest

    names = preset_names() + description_names()
    if path.is_dir():
        raise ConfigError(f"--preset {name_or_path} is a directory; valid: {', '.join(names)}, or a FILE.toml")
    raise ConfigError(f"unknown preset '{name_or_path}'{suggest(name_or_path, names)}; "
                      f"valid: {', '.join(names)}, or a FILE.toml")


_LOADED: dict[str, tuple[float, Spacecraft]] = {}
#: A shipped name (no ``.toml``, so not relative to the working directory) -> (its file, mtime, description):
#: a library call in a loop resolves it with one ``stat``, not a listing of the shipped folders.
_NAMED: dict[str, tuple[str, float, Spacecraft]] = {}


def loaded_stamp(name: str) -> tuple[str, float, Spacecraft] | None:
    """(file, mtime, description) of the shipped description ``name`` as :func:`load_spacecraft` last
    loaded it, or None: what is derived from that description is fresh while ``os.stat(file).st_mtime``
    is that mtime."""
    return _NAMED.get(name)


def load_spacecraft(name_or_path: str) -> Spacecraft:
    """Load (and cache) a spacecraft description: a shipped name or a FILE.toml.

    Parameters
    ----------
    name_or_path : str
    """
    named = _NAMED.get(name_or_path)
    if named is not None:
        try:
            if os.stat(named[0]).st_mtime == named[1]:
                return named[2]
        except OSError:
            pass
    from . import read_toml

    path = find_description(name_or_path)
    key = str(path.resolve())
    mtime = path.stat().st_mtime
    hit = _LOADED.get(key)
    if hit is None or hit[0] != mtime:
        shipped = path.parent.name in ("descriptions", "presets") and not Path(name_or_path).suffix
        source = path.stem if shipped else str(name_or_path)
        sc = spacecraft_from_dict(read_toml(path), source, path.stem if shipped else str(name_or_path))
        hit = _LOADED[key] = (mtime, sc)
    if isinstance(name_or_path, str) and not Path(name_or_path).suffix:
        _NAMED[name_or_path] = (key, mtime, hit[1])
    return hit[1]


def _key_value(sc: Spacecraft, key: str, q, where: str) -> float:
    """The model value of a value with a unit for a design key that the description gave with a unit."""
    p = sc.parameters[key]
    if p.si_dims is None:
        raise UnitError(f"{where} = \"{q.text}\": {sc.name} gives {key} in model units (no unit), so its "
                        "quantity is unknown; valid: a number in model units")
    if tuple(q.dims) != tuple(p.si_dims):
        accepted = next((acc for d, acc in QUANTITIES.values() if tuple(d) == tuple(p.si_dims)), p.si_unit)
        raise UnitError(f"{where} = \"{q.text}\": '{q.unit}' is {dims_text(q.dims)}, not {dims_text(p.si_dims)} "
                        f"({sc.name} gives {key} in {p.si_unit}); valid: {accepted}, or a number in model units")
    return q.si / sc.scale.unit_si(q.dims, where)


def _start_values(data: dict, sc: Spacecraft, source: str, base: dict, key_ok) -> tuple[dict, list[str]]:
    """The design values of a start file laid over a description, and the conversion lines of its [units].

    ``[design]`` holds numbers (model units) or values with units (for keys the description gives
    with units). A ``[units]`` table (the paper's SI keys, docs/interface.md "Units") applies where
    the description has the paper's keys it sets, at its own physical scale; otherwise it is refused.
    """
    from ggopt.core.errors import DesignError
    from ggopt.core.environment.units import SI_KEYS

    from . import Start, _check_top, _units_table, si_conversions

    _check_top(data, ("description", "reconstructed", "design", "units"), source)
    table = data.get("design", {})
    if not isinstance(table, dict):
        raise ConfigError(f"{source}: [design] must be a table of key = number")
    out = {}
    for k, v in table.items():
        key_ok(k, f"{source}: ")
        q = parse_quantity(v, f"{source}: {k}")
        if q is not None:
            out[k] = _key_value(sc, k, q, f"{source}: {k}")
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DesignError(f"{source}: {k} = {v!r} is not a finite number, or a value with a unit")
        out[k] = float(v)
    units, si = _units_table(data, source)
    if not si:
        return out, []
    for k in si:  # the paper's SI keys: they apply to a description that has the keys they set
        target = SI_KEYS[k][0]
        needs = [target] + (["A_b0"] if k in ("I_kg_m2", "c2_N_m_s") else ["B_b0"] if k == "c1_N_m_s" else [])
        lacking = [n for n in needs if n not in sc.parameters]
        if lacking:
            raise ConfigError(f"{source}: [units] {k} sets the paper's key {target}, but {sc.name} has no key "
                              f"{lacking[0]}; valid: values with units in [design] (e.g. "
                              f"{(sc.keys or ('L',))[0]} = \"30.5 m\", docs/spacecraft.md \"Units\")")
        if target in out:
            raise ConfigError(f"{source}: {target} is given twice, in [design] and as [units] {k}; valid: one of them")
    scale = sc.scale
    if scale is not None:
        for key, mine in (("body_mass_kg", scale.body_mass), ("a_m", scale.length)):
            if abs(units[key] - mine) > 1e-9 * mine:
                raise ConfigError(f"{source}: [units] {key} = {units[key]:g} differs from {sc.name}'s [physical] "
                                  f"{'body_mass' if key == 'body_mass_kg' else 'length'} = {mine:g}; valid: "
                                  "the description's scale, or values with units in [design]")
        if scale.orbit is not None and "altitude_km" not in units and "orbit_period_min" not in units:
            units = {**units, "orbit_period_min": scale.orbit.period_s / 60.0}
    values, lines = si_conversions(Start(source, "", False, {}, si, units), {**base, **out})
    return {**out, **values}, lines


def description_table(preset: str | None, group: str = "three-axis"):
    """The parameters (design keys) of the spacecraft ``preset`` names (default: the group's paper preset).

    Parameters
    ----------
    preset : str or None
        A paper preset, a shipped description name or a FILE.toml.
    group : str
    """
    from . import spacecraft_of

    return spacecraft_of(preset, group).parameters
