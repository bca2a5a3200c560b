"""The optimization problem: validated once, evaluated batch-first.

A :class:`Problem` fixes the group, the base design (preset, start point,
``--set`` overrides), the free keys and their bounds, ties between keys, the
objective and the constraints. :meth:`Problem.evaluate` maps an (N, n) array
of free-variable values to an :class:`Evaluated` batch of named outputs.

The optimizers never see t_half itself: each objective and constraint of
the registry (:mod:`ggopt.core.objectives`) carries its own *continuous form*
(:meth:`Objective.surrogate`, :meth:`Objective.constraint`), and this module
only composes them. The registry value itself is what is reported
(``objective``, ``constraints``).

The problem is typed: numbers, mappings, pairs and :class:`Constraint`
objects. The text spellings (``KEY=LO:HI``, ``NAME<=VALUE``) are parsed at
the edge, by :mod:`ggopt.optimizers.text` (the CLI and the study loader).
Errors name the parameter and entry, e.g. ``bounds['b_a']``.

Designing to a tolerance (the worst case over a box around each design) is a
wrapper around a problem: :class:`ggopt.optimizers.robust.RobustProblem`. A
Problem itself is nominal (:attr:`Problem.tolerance` is None, one point per design).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Sequence

import numpy as np

try:  # the ufunc behind np.clip on float arrays (numpy's own _methods._clip calls it), without its wrappers
    from numpy._core.umath import clip as _clip
except ImportError:  # numpy < 2
    from numpy.core.umath import clip as _clip

from ggopt.configs import ResolvedDesign, resolve_design
from ggopt.core.errors import GGoptError, ObjectiveError
from ggopt.core.analysis.evaluate import Evaluation, evaluate
from ggopt.core.objectives import STABILITY_MARGIN, Objective, get_objective
from ggopt.core.spacecraft.linear import linear_model
from ggopt.core.spacecraft.params import check_group, suggest

__all__ = [
    "OptimizeError",
    "FEASIBILITY_TOL",
    "STABILITY_MARGIN",
    "Constraint",
    "StabilityConstraint",
    "Evaluated",
    "Problem",
    "description_bounds",
    "description_free",
]


class OptimizeError(GGoptError, ValueError):
    """A bad optimization request: method, option, bounds, tie, constraint."""



#: A point is feasible when every continuous constraint form is <= this (strict: 0).
FEASIBILITY_TOL = 0.0


@dataclass(frozen=True)
class Constraint:
    """One constraint ``name op limit`` on a registry objective.

    Attributes
    ----------
    name : str
        The registry objective (the problem stores the canonical spelling).
    op : {"<=", ">="}
    limit : float
        In the objective's unit.
    """

    name: str
    op: str
    limit: float

    def __repr__(self) -> str:
        return f"Constraint({self.expr!r})"

    @property
    def expr(self) -> str:
        """The canonical text, e.g. ``forced_pitch<=2.5``."""
        return f"{self.name}{self.op}{self.limit:g}"

    def satisfied_by(self, value: np.ndarray) -> np.ndarray:
        """Whether registry values satisfy it literally (no tolerance).

        Parameters
        ----------
        value : ndarray
            Registry values of the objective.
        """
        with np.errstate(invalid="ignore"):
            return value <= self.limit if self.op == "<=" else value >= self.limit


#: The implicit constraint's label per group whose stability it requires.
_STABLE_LABELS = {"longitudinal": "pitch stable (implicit)", "lateral": "roll-yaw stable (implicit)"}


@dataclass(frozen=True)
class StabilityConstraint:
    """The implicit ``max Re s (group) + STABILITY_MARGIN <= 0`` an objective's form presumes.

    Attributes
    ----------
    group : str
        The group whose modes must decay (``longitudinal`` for forced_pitch,
        :attr:`Objective.requires_stable`).
    """

    group: str

    @property
    def label(self) -> str:
        """The history column and result key, e.g. ``pitch stable (implicit)``."""
        return _STABLE_LABELS.get(self.group, f"{self.group} stable (implicit)")

    @property
    def name(self) -> str:
        """The quantity bounded, e.g. ``max_real_longitudinal`` (1/rad)."""
        return f"max_real_{self.group}"

    def form(self, ev: Evaluation) -> np.ndarray:
        """``max Re s (group) + STABILITY_MARGIN``, (N,): feasible where <= 0.

        Parameters
        ----------
        ev : Evaluation
            N designs.
        """
        return ev.max_real(group=self.group) + STABILITY_MARGIN


@dataclass
class Evaluated:
    """Named outputs for a batch of N points (all arrays have first axis N).

    Attributes
    ----------
    x : ndarray, shape (N, n)
        Free-variable values (physical units).
    design : dict of str to ndarray (N,)
        Every design key.
    objective : ndarray (N,)
        The registry value of the objective (e.g. t_half, orbits; inf when unstable).
    surrogate : ndarray (N,)
        Its continuous form, minimized by the optimizers; finite.
    t_half : ndarray (N,)
        Orbits to half amplitude of the least-damped mode (all groups).
    max_real : ndarray (N,)
        max Re s over every mode (1/rad).
    constraint_values : ndarray (N, m_user)
        Registry values of the user's constraints.
    g : ndarray (N, m)
        Continuous constraint forms (<= 0 is feasible): the user's, then implicit ones.
    violation : ndarray (N,)
        max(0, max g); 0 when there is no constraint.
    feasible : ndarray (N,) of bool
        violation <= FEASIBILITY_TOL.
    evaluation : Evaluation
        The core evaluation of the batch (with a tolerance: of all N * points
        perturbed designs, each design's points consecutive, its centre first).
    nominal_objective : ndarray (N,)
        The objective's registry value at the design itself (= ``objective``
        without a tolerance).
    worst_t_half : ndarray (N,)
        The largest t_half over the tolerance box's points (= ``t_half`` without one).

    With a tolerance, ``objective``, ``surrogate``, ``constraint_values``,
    ``g``, ``violation`` and ``feasible`` are the worst case over the box's
    points; ``design``, ``t_half`` and ``max_real`` are the nominal design's.
    """

    x: np.ndarray
    design: dict[str, np.ndarray]
    objective: np.ndarray
    surrogate: np.ndarray
    t_half: np.ndarray
    max_real: np.ndarray
    constraint_values: np.ndarray
    g: np.ndarray
    violation: np.ndarray
    feasible: np.ndarray
    evaluation: Evaluation | None = field(default=None, repr=False)
    nominal_objective: np.ndarray | None = None
    worst_t_half: np.ndarray | None = None

    def __post_init__(self):
        if self.nominal_objective is None:
            self.nominal_objective = self.objective
        if self.worst_t_half is None:
            self.worst_t_half = self.t_half

    def __len__(self) -> int:
        return len(self.objective)

    def __getattr__(self, name):
        # ``design`` of a batch built by :meth:`of` from one design's ``design_of`` (keys, values): its
        # arrays built the first time it is asked for (what a search's step rarely asks for)
        if name == "design":
            src = self.__dict__.get("_design_of")
            if src is not None:
                from ggopt.core.analysis.fastmodal import one_params

                design = self.__dict__["design"] = one_params(*src)
                return design
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @classmethod
    def of(cls, x, design, objective, surrogate, t_half, max_real, constraint_values, g, violation, feasible,
           evaluation, nominal_objective, worst_t_half, design_of=None) -> "Evaluated":
        """The batch of these fields, all given (``nominal_objective`` and ``worst_t_half`` too), without the
        dataclass's ``__init__`` and ``__post_init__``: what :meth:`Problem._evaluate` builds per step.
        ``design`` None and ``design_of`` ``(keys, values)`` of one design: :attr:`design` is built from
        them when first asked for (:func:`ggopt.core.analysis.fastmodal.one_params`)."""
        out = object.__new__(cls)
        out.__dict__.update(x=x, objective=objective, surrogate=surrogate, t_half=t_half,
                            max_real=max_real, constraint_values=constraint_values, g=g, violation=violation,
                            feasible=feasible, evaluation=evaluation, nominal_objective=nominal_objective,
                            worst_t_half=worst_t_half)
        if design is None and design_of is not None:
            out.__dict__["_design_of"] = design_of
        else:
            out.__dict__["design"] = design
        return out

    def without_evaluation(self) -> "Evaluated":
        """The batch without its core :attr:`evaluation` (memory, pickling to a worker), the arrays shared:
        ``dataclasses.replace(self, evaluation=None)`` without its per-field ``__init__`` (a search's every
        step)."""
        out = object.__new__(Evaluated)
        out.__dict__.update(self.__dict__)
        out.evaluation = None
        return out

    def take(self, idx) -> "Evaluated":
        """The rows ``idx`` (a slice or an index array) as a new batch."""
        return Evaluated(
            self.x[idx], {k: v[idx] for k, v in self.design.items()}, self.objective[idx], self.surrogate[idx],
            self.t_half[idx], self.max_real[idx], self.constraint_values[idx], self.g[idx],
            self.violation[idx], self.feasible[idx], None, self.nominal_objective[idx], self.worst_t_half[idx],
        )


def _finite(a: np.ndarray, big: float = 1e6) -> np.ndarray:
    """Replace inf/nan by large finite numbers of the right sign (a singular resonance)."""
    a = np.asarray(a, dtype=float)
    if a.size <= 1:  # one design's value (or none): its own finiteness, no reduction
        if a.size == 0 or math.isfinite(a.item()):
            return a
    elif math.isfinite(np.add.reduce(a, axis=None)):  # every entry finite (a sum that overflows: nan_to_num, a no-op)
        return a
    return np.nan_to_num(a, nan=big, posinf=big, neginf=-big)


def _pairs(value, what: str, width: int) -> list[tuple]:
    """A mapping or an iterable of tuples as (key, ...) tuples; text is refused (parse it at the edge)."""
    if value is None:
        return []
    if isinstance(value, str):
        raise OptimizeError(f"{what} = {value!r} is text; valid: a mapping or (key, ...) pairs "
                            "(parse text with ggopt.optimizers.text)")
    if isinstance(value, Mapping):
        items = list(value.items())
    else:
        items = list(value)
    out = []
    for i, item in enumerate(items):
        if isinstance(item, str) or not isinstance(item, (tuple, list)) or len(item) != 2:
            raise OptimizeError(f"{what}[{i}] = {item!r} is not a (key, value) pair; valid: a mapping "
                                "or (key, value) pairs (parse text with ggopt.optimizers.text)")
        out.append(tuple(item))
    return out


def _real(value, what: str) -> float:
    """A finite real number, or an OptimizeError naming ``what``."""
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
        raise OptimizeError(f"{what} = '{value}' is not a number")
    x = float(value)
    if not math.isfinite(x):
        raise OptimizeError(f"{what} = '{x!r}' is not a finite number")
    return x


def _number(value, what: str) -> float:
    """A real number (inf and nan pass, for the caller's range message), or an OptimizeError."""
    if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
        raise OptimizeError(f"{what} = {value!r} is not a number")
    return float(value)


def _design_key(k, what: str, table) -> str:
    """``k`` if it is a key of ``table`` (a description's parameters), else an OptimizeError naming the keys."""
    if k not in table:
        keys = list(table)
        raise OptimizeError(f"{what}: unknown design key '{k}'{suggest(str(k), keys)}; valid: {', '.join(keys) or 'none (no [parameters] table)'}")
    return k


#: A description's parameter with no max: its default upper bound is this many times its default value.
DESCRIPTION_MAX_FACTOR = 3.0
#: A description's parameter whose min is open (``min_open``): its default lower bound is this fraction
#: of the way from min to the default value.
DESCRIPTION_OPEN_FRACTION = 0.01


def description_bounds(param) -> tuple[float, float] | str:
    """The default (lo, hi) of a free design key, or why there is none.

    The parameter's ``bounds`` where the description gives them (the paper's
    presets do: b_a 1..10, gamma1 0.01..3, ...). Otherwise lo is its ``min``
    (for an open min, :data:`DESCRIPTION_OPEN_FRACTION` of the way from min to
    the default value) and hi its ``max``, or without one
    :data:`DESCRIPTION_MAX_FACTOR` times the default value (docs/guide/optimize.md).

    Parameters
    ----------
    param : ggopt.core.spacecraft.description.Parameter

    Returns
    -------
    (float, float), or str
        The bounds, or the reason (no min; no max and a default <= 0).
    """
    if param.bounds is not None:
        return tuple(param.bounds)
    v, lo, hi = float(param.value), float(param.lo), float(param.hi)
    if not math.isfinite(lo):
        return "has no min"
    if param.lo_open:
        lo = lo + DESCRIPTION_OPEN_FRACTION * (v - lo)
    if not math.isfinite(hi):
        if v <= 0:
            return f"has no max and its default {v:g} is not > 0"
        hi = DESCRIPTION_MAX_FACTOR * v
    if not lo < hi:
        return f"has an empty default range {lo:g}:{hi:g}"
    return lo, hi


def description_free(spacecraft, group: str = "three-axis") -> tuple[str, ...]:
    """The default free keys of a description in ``group``: those free by default that enter its equations.

    Where the description says (a parameter's ``free = true`` or a list of
    groups, as the paper's presets: b_a, gamma1 for longitudinal; b_a, bp_a,
    gamma2, i_hat for lateral), those of its keys that are free in ``group``.
    Otherwise those in a hinge, a rod's ends, a damping or a stiffness, and in
    no part's mass or inertia: the appendages' geometry and hinges; masses and
    inertias (and keys in them) stay fixed unless named in ``free`` (every key
    when that leaves none). Either way only keys that enter the group's
    equations (:meth:`ggopt.core.linear.LinearModel.keys_in`).

    Parameters
    ----------
    spacecraft : ggopt.core.spacecraft.description.Spacecraft
    group : str
    """
    from ggopt.core.spacecraft.description import expr_names

    enters = set(linear_model(spacecraft).keys_in(group))
    if spacecraft.declares_free:
        return tuple(k for k, p in spacecraft.parameters.items() if p.free and group in p.free and k in enters)

    def names(e):
        return expr_names(e) if isinstance(e, tuple) else set()

    used: set[str] = set()
    masses: set[str] = set()
    for b in spacecraft.bodies:
        for e in tuple(b.hinge) + tuple(b.damping) + tuple(b.stiffness):
            used |= names(e)
        for part in b.parts:
            if part.kind == "rod":
                for e in tuple(part.a) + tuple(part.b):
                    used |= names(e)
            for e in (part.mass,) + tuple(part.inertia):
                masses |= names(e)
    keys = tuple(k for k in spacecraft.keys if k in used and k not in masses)
    return tuple(k for k in (keys or spacecraft.keys) if k in enters)


class Problem:
    """A validated optimization problem of one group.

    Every argument is typed (numbers, mappings, pairs); text spellings such
    as ``"b_a=1:10"`` are parsed by :mod:`ggopt.optimizers.text`.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
        The equations (docs/model.md section 3).
    spacecraft : Spacecraft, mapping or str, optional
        The spacecraft (docs/spacecraft.md): a
        :class:`~ggopt.core.spacecraft.description.Spacecraft` built in Python, a
        description as a mapping (the tables of a description file: ``parameters``,
        ``body``, ...), a shipped name (``damped-boom``, a paper preset) or a
        FILE.toml. Default: the group's paper preset. Its ``[parameters]`` are the
        design keys: default free keys :func:`description_free`, default bounds
        :func:`description_bounds`, ties between any two keys; :attr:`spacecraft`
        holds it.
    design : mapping key -> float, or iterable of (key, value), optional
        The base design: values laid over the spacecraft's defaults and the start
        point, last (normalized units, docs/model.md section 4). The keys not given
        keep the start's or the defaults' values.
    start : str, optional
        A start point name (``A``) or FILE.toml, laid over the spacecraft's defaults.
    objective : str
        A registry objective (case-insensitive); default ``t_half``, minimized
        through its continuous form (max Re s). ``sense "max"`` objectives are maximized.
    constraints : iterable of Constraint or (name, op, limit)
        ``op`` ``"<="`` or ``">="`` on registry objectives, e.g.
        ``[("forced_pitch", "<=", 2.5)]``; the limit in the objective's unit.
    free : sequence of str, optional
        Free keys; default :func:`description_free` of the group (the
        parameters' ``free``). Each must enter the group's equations
        (:meth:`ggopt.core.spacecraft.linear.LinearModel.keys_in`).
    bounds : mapping key -> (lo, hi), optional
        Overrides of the default bounds (:func:`description_bounds`: the
        parameters' ``bounds``); required for free keys without a default.
    ties : mapping follower -> leader, or iterable of (follower, leader)
        The follower equals the leader (same ``kind`` where the parameters say); it leaves
        the free set and its bounds are intersected with the leader's.
    check : bool
        Evaluate the base design once to check that the objective and every constraint apply to
        the description's equations (default). False skips that evaluation (seconds for an
        expensive objective such as ``ceiling_km@BUDGET``) where the caller has checked them: the
        Pareto front's many level problems, checked by its anchors'.

    Raises
    ------
    OptimizeError, DesignError, ConfigError, ObjectiveError, GroupError
        With a one-line message naming the parameter, value and valid range.
    """

    def __init__(
        self,
        group: str,
        spacecraft=None,
        design: Mapping[str, float] | Iterable[tuple[str, float]] | None = None,
        *,
        start: str | None = None,
        objective: str = "t_half",
        constraints: Iterable[Constraint | tuple[str, str, float]] = (),
        free: Sequence[str] | None = None,
        bounds: Mapping[str, tuple[float, float]] | None = None,
        ties: Mapping[str, str] | Iterable[tuple[str, str]] = (),
        check: bool = True,
    ):
        self.group = check_group(group)
        self.resolved: ResolvedDesign = resolve_design(group, spacecraft, start, _pairs(design, "design", 2))
        #: The spacecraft description (docs/spacecraft.md): the paper's presets are descriptions too.
        self.spacecraft = self.resolved.spacecraft
        #: The design keys' table: the description's parameters.
        self.table = self.spacecraft.parameters
        #: Every design key, in order.
        self.keys: tuple[str, ...] = tuple(self.spacecraft.keys)
        if not self.keys:
            raise OptimizeError(f"{self.spacecraft.name}: no [parameters] table, so no design key to free; valid: a "
                                "description with [parameters] (docs/spacecraft.md)")
        obj: Objective = get_objective(objective, group)
        if not obj.continuous:
            raise OptimizeError(f"objective '{obj.name}' has no continuous form for optimization")
        if obj.unit == "0/1":  # a yes/no value: every design is 0 or 1, nothing to descend
            raise OptimizeError(f"objective '{obj.name}' is a 0/1 value and cannot be optimized; valid: "
                                f"decay_rate (its continuous form, -max Re s) as the objective, or the constraint "
                                f"{obj.name}>=1")
        self.objective: Objective = obj
        self.constraints: tuple[Constraint, ...] = tuple(
            self._constraint(c, i) for i, c in enumerate(constraints))
        free_keys = self._free_keys(free)
        self.ties: dict[str, str] = self._ties(ties, free_keys)
        self.free: tuple[str, ...] = tuple(k for k in free_keys if k not in self.ties)
        if not self.free:
            raise OptimizeError("no free variable left after the ties; valid: at least one free key")
        self.lower, self.upper = self._box(self._bounds(bounds, free_keys), free_keys)
        base = dict(self.resolved.design)
        for a, b in self.ties.items():
            base[a] = base[b]
        self.base_design: dict[str, float] = base
        self.x0 = self._start_point()
        needs = [obj.requires_stable] + [get_objective(c.name).requires_stable
                                        for c in self.constraints if c.op == "<="]
        groups = list(dict.fromkeys(g for g in needs if g))
        #: The implicit constraints (after the user's in ``g``): the stability the forms presume.
        self.implicit: tuple[StabilityConstraint, ...] = tuple(StabilityConstraint(g) for g in groups)
        if check:
            self._check_applies()

    def _check_damped(self) -> None:
        """A damping objective (t_half, decay_rate) on a spacecraft without dampers: refused, in physical terms.

        Without dissipation every root stays on or right of the imaginary axis (a conservative
        gyroscopic system), so t_half is inf for every design and nothing can be descended. The
        dampers are the joints' ``damping``: a spacecraft has none when each is the constant 0, or
        is 0 at the base design and depends on no free key.
        """
        from ggopt.core.spacecraft.description import evaluate_expr, expr_names

        if not self.objective.eigen:
            return
        free = set(self.free) | set(self.ties)
        p = {k: np.array([v]) for k, v in self.base_design.items()}
        for body in self.spacecraft.bodies:
            for e in body.damping:
                names = expr_names(e) if isinstance(e, tuple) else set()
                if names & free or float(np.ravel(evaluate_expr(e, p))[0]) != 0.0:
                    return
        joints = any(b.damping for b in self.spacecraft.bodies)
        why = "its hinge dampers are zero and no free key changes them" if joints else "it has no damper (no joint)"
        raise OptimizeError(f"{self.spacecraft.name} cannot be damped: {why}, so no free key can change "
                            f"{self.objective.name} (inf for every design); valid: a description with hinge damping, "
                            "or free the key that sets it")

    def _check_applies(self) -> None:
        """On a description: the objective and every constraint must apply to its equations (one line if not)."""
        from ggopt.core.errors import GGoptError as _Err

        self._check_damped()

        ev = evaluate(self.group, self.base_design, spacecraft=self.spacecraft)
        names = [("objective", self.objective)] + [(f"constraints[{i}] {c.expr}", get_objective(c.name, self.group))
                                                   for i, c in enumerate(self.constraints)]
        for what, obj in names:
            try:
                with np.errstate(all="ignore"):
                    obj.surrogate(ev)
                    obj(ev)
            except (ValueError, KeyError, IndexError, _Err) as exc:
                why = str(exc).split("\n")[0]
                raise OptimizeError(f"{what} '{obj.name}' does not apply to {self.spacecraft.name} ({why}); "
                                    "valid: t_half, decay_rate, period, or another objective its equations have") from None

    # -- validation (each names its parameter) -----------------------------
    def _constraint(self, c, i: int) -> Constraint:
        """Constraint ``i`` in canonical form, its objective optimizable and its limit valid."""
        what = f"constraints[{i}]"
        if not isinstance(c, Constraint):
            if isinstance(c, str) or not isinstance(c, (tuple, list)) or len(c) != 3:
                raise OptimizeError(f"{what} = {c!r} is not a Constraint or (name, op, limit); "
                                    "valid: e.g. ('forced_pitch', '<=', 2.5) (parse text with ggopt.optimizers.text)")
            c = Constraint(*c)
        obj = get_objective(str(c.name), self.group)
        if c.op not in ("<=", ">="):
            raise OptimizeError(f"{what}: op {c.op!r} is not a comparison; valid: '<=' or '>='")
        c = Constraint(obj.name, c.op, _real(c.limit, f"{what} limit"))
        why = obj.limit_error(c.op, c.limit)
        if why:
            raise OptimizeError(f"{what} {c.expr}: {why}")
        return c

    def _free_keys(self, free) -> list[str]:
        """The free keys as given (ties not yet removed), each once, each in the group's equations."""
        if free is None:
            keys = list(description_free(self.spacecraft, self.group))
            if not keys:
                raise OptimizeError(f"{self.spacecraft.name}: no design key is free by default in the {self.group} "
                                    f"equations; valid: name free keys among {', '.join(self._entering())}")
            return keys
        if isinstance(free, str):
            raise OptimizeError(f"free = {free!r} is text; valid: a sequence of keys, e.g. ['b_a', 'gamma1']")
        keys: list[str] = []
        for i, k in enumerate(free):
            _design_key(k, f"free[{i}]", self.table)
            if k not in self._entering():
                raise OptimizeError(f"free[{i}]: {k} does not enter the {self.group} equations; valid for "
                                    f"{self.group}: {', '.join(self._entering())}")
            if k not in keys:
                keys.append(k)
        if not keys:
            raise OptimizeError("free is empty; valid: at least one design key, e.g. ['b_a', 'gamma1']")
        return keys

    def _entering(self) -> tuple[str, ...]:
        """The design keys that enter the group's equations (computed from the generated equations)."""
        return linear_model(self.spacecraft).keys_in(self.group)

    def _bounds(self, bounds, free_keys: list[str]) -> dict[str, tuple[float, float]]:
        """The user's bounds, checked: known free keys, finite, lo < hi, within each key's range."""
        out: dict[str, tuple[float, float]] = {}
        for key, rng in _pairs(bounds, "bounds", 2):
            what = f"bounds[{key!r}]"
            _design_key(key, what, self.table)
            if isinstance(rng, str) or not isinstance(rng, (tuple, list)) or len(rng) != 2:
                raise OptimizeError(f"{what} = {rng!r} is not a (lo, hi) pair")
            lo, hi = _real(rng[0], f"{what} lo"), _real(rng[1], f"{what} hi")
            if lo > hi:
                raise OptimizeError(f"{what} = ({lo:g}, {hi:g}): lo {lo:g} > hi {hi:g}; valid: lo < hi")
            if lo == hi:
                raise OptimizeError(f"{what} = ({lo:g}, {hi:g}): lo equals hi; valid: lo < hi (to fix {key}, "
                                    f"set it with design[{key!r}] = {lo:g} and leave it out of free)")
            p = self.table[key]
            for v in (lo, hi):
                if not p.ok(np.array([v]))[0]:
                    raise OptimizeError(f"{what} = ({lo:g}, {hi:g}): {v:g} is out of range; "
                                        f"valid: {key} {p.range_text}")
            if key not in free_keys:
                raise OptimizeError(f"{what}: {key} is not free; valid: bounds on free keys ({', '.join(free_keys)})")
            out[key] = (lo, hi)
        return out

    def _ties(self, ties, free_keys: list[str]) -> dict[str, str]:
        """follower -> leader, checked: known keys of one kind, one level, leaders free with followers."""
        tie_map: dict[str, str] = {}
        for a, b in _pairs(ties, "ties", 2):
            what = f"ties[{a!r}]"
            _design_key(a, what, self.table)
            _design_key(b, what, self.table)
            if a == b:
                raise OptimizeError(f"{what} = {b!r}: a key cannot be tied to itself")
            ka, kb = self.table[a].kind, self.table[b].kind
            if ka and kb and ka != kb:
                raise OptimizeError(f"{what} = {b!r}: {a} is a {ka} but {b} is a {kb}; "
                                    "valid: keys of one kind, e.g. gamma1 tied to gamma2")
            if a in tie_map:
                raise OptimizeError(f"{what} = {b!r}: {a} is already tied to {tie_map[a]}")
            tie_map[a] = b
        for a, b in tie_map.items():
            if b in tie_map:
                raise OptimizeError(f"ties[{a!r}] = {b!r}: {b} itself follows {tie_map[b]}; "
                                    "valid: tie every key to one leader")
            if a in free_keys and b not in free_keys:
                raise OptimizeError(f"ties[{a!r}] = {b!r}: {a} is free but its leader {b} is not; add {b} to free")
        return tie_map

    def _box(self, user_bounds: dict, free_keys: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the variables: user or default bounds, a leader's met with its followers'."""
        def bounds_of(k):
            if k in user_bounds:
                return user_bounds[k]
            b = description_bounds(self.table[k])
            if isinstance(b, str):
                raise OptimizeError(f"free key {k} of {self.spacecraft.name} {b} ([parameters]), so no default "
                                    f"bounds; give bounds[{k!r}] = (lo, hi)")
            return b

        lo, hi = [], []
        for k in self.free:
            l, h = bounds_of(k)
            for a, b in self.ties.items():
                if b == k and a in free_keys:
                    la, ha = bounds_of(a)
                    l, h = max(l, la), min(h, ha)
                    if l >= h:
                        raise OptimizeError(f"ties[{a!r}] = {k!r}: the bounds of {a} and {k} do not overlap; "
                                            "valid: overlapping ranges")
            lo.append(l)
            hi.append(h)
        return np.array(lo, dtype=float), np.array(hi, dtype=float)

    def _start_point(self) -> np.ndarray:
        """The free values of the base design, which must lie within the bounds."""
        x0 = np.array([self.base_design[k] for k in self.free], dtype=float)
        for k, v, l, h in zip(self.free, x0, self.lower, self.upper):
            if not (l <= v <= h):
                raise OptimizeError(f"the start has {k} = {float(v)!r}, outside its bounds {l:g}:{h:g}; valid: "
                                    f"widen bounds[{k!r}] or choose another start")
        return x0

    def __repr__(self) -> str:
        parts = [repr(self.group), f"objective={self.objective.name!r}", f"free={list(self.free)}"]
        if self.resolved.start:
            parts.insert(1, f"start={self.resolved.start!r}")
        if self.ties:
            parts.append(f"ties={self.ties}")
        if self.constraints:
            parts.append(f"constraints={[c.expr for c in self.constraints]}")
        return f"Problem({', '.join(parts)})"

    # -- coordinates -----------------------------------------------------
    @property
    def n(self) -> int:
        """The number of free variables."""
        return len(self.free)

    @property
    def start_label(self) -> str | None:
        """The start point's name, marked when it is reconstructed."""
        return self.resolved.start_label

    @property
    def constraint_names(self) -> list[str]:
        """Names of the continuous constraint forms (user's, then implicit)."""
        return [c.expr for c in self.constraints] + [c.label for c in self.implicit]

    @property
    def n_constraints(self) -> int:
        """The number of continuous constraint forms, implicit ones included."""
        return len(self.constraints) + len(self.implicit)

    @property
    def eigen_objective(self) -> bool:
        """True when the objective's continuous form is a max Re s (:attr:`Objective.modes`)."""
        return self.objective.eigen

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Physical values ``x`` (..., n) -> scaled coordinates in [0, 1]^n (0 at lo, 1 at hi)."""
        return (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Scaled coordinates -> physical values, clipped to the bounds.

        A coordinate exactly at the start's scaled value is the start's value as given (4.0, not
        the round trip's 3.9999999999999996): the start and every key a method leaves unmoved are
        evaluated and reported exactly.
        """
        u = np.asarray(u, dtype=float)
        lower, upper, x0 = self.lower, self.upper, self.x0
        cached = self.__dict__.get("_unit_start")
        if cached is None or cached[0] is not lower or cached[1] is not upper or cached[2] is not x0:
            u0 = self.to_unit(x0)
            w = upper - lower
            cached = self._unit_start = (lower, upper, x0, w, u0,
                                         list(zip(lower.tolist(), upper.tolist(), w.tolist(), u0.tolist(), x0.tolist())))
        if u.shape == (1, len(x0)):  # one point (an optimizer's step): the same operations on Python floats
            row = []
            for v, (lo, hi, w, v0, start) in zip(u[0].tolist(), cached[5]):
                v = 0.0 if v < 0.0 else 1.0 if v > 1.0 else v  # np.clip (nan stays nan)
                x = lo + v * w
                row.append(start if v == v0 else lo if x < lo else hi if x > hi else x)
            return np.array([row])
        u = _clip(u, 0.0, 1.0)
        x = _clip(lower + u * cached[3], lower, upper)
        return np.where(u == cached[4], x0, x)

    def designs(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Every design key for an (N, n) batch ``x`` of free values (ties applied)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        n = x.shape[0]
        out = {k: np.full(n, float(v)) for k, v in self.base_design.items()}
        for j, k in enumerate(self.free):
            out[k] = x[:, j].copy()
        for a, b in self.ties.items():
            out[a] = out[b].copy()
        return out

    def design(self, x: np.ndarray) -> dict[str, float]:
        """One design, every key at full precision, for free values ``x`` (n,)."""
        return {k: float(v[0]) for k, v in self.designs(np.asarray(x)[None, :]).items()}

    # -- evaluation ------------------------------------------------------
    #: None: a Problem is nominal (:class:`ggopt.optimizers.robust.RobustProblem` wraps one with a tolerance box).
    tolerance = None
    #: Designs evaluated per design (a :class:`~ggopt.optimizers.robust.RobustProblem`: its box's points).
    points = 1

    def evaluate(self, x: np.ndarray) -> Evaluated:
        """Evaluate an (N, n) batch of free values (physical units; clipped to bounds).

        Parameters
        ----------
        x : ndarray (N, n) or (n,)
            Free values, in the order of :attr:`free`.

        Returns
        -------
        Evaluated
        """
        x = np.asarray(x, dtype=float)
        if x.shape == (1, len(self.lower)):  # one design (an optimizer's step): the clip on Python floats
            return self._evaluate(np.array([self._clip_row(x[0].tolist())]))
        return self._evaluate(_clip(np.atleast_2d(x), self.lower, self.upper))

    def _clip_row(self, row: list) -> list:
        """One design's free values clipped to the bounds as numpy's clip does it (the bound where a value
        equals it, so 0.0 for -0.0 at a bound of 0.0; nan stays nan), on Python floats."""
        lower, upper = self.lower, self.upper
        cached = self.__dict__.get("_bounds_lists")
        if cached is None or cached[0] is not lower or cached[1] is not upper:
            cached = self._bounds_lists = (lower, upper, list(zip(lower.tolist(), upper.tolist())))
        out = []
        for v, (lo, hi) in zip(row, cached[2]):
            v = v if v > lo or v != v else lo
            out.append(v if v < hi or v != v else hi)
        return out

    def perturb(self, x: np.ndarray) -> np.ndarray:
        """The designs evaluated for an (N, n) batch ``x`` of free values, shape (N, 1, n): each design itself (no box)."""
        return np.atleast_2d(np.asarray(x, dtype=float))[:, None, :].copy()

    def _design_space(self):
        """The :class:`~ggopt.core.analysis.fastmodal.DesignSpace` of the free keys: the base validated once."""
        space = self.__dict__.get("_space")
        if space is None:
            from ggopt.core.analysis.fastmodal import DesignSpace

            space = self._space = DesignSpace(self.spacecraft, self.group, self.base_design, self.free, self.ties)
        return space

    def _evaluate(self, x: np.ndarray) -> Evaluated:
        """Evaluate an (N, n) batch of free values as given (no clipping, no tolerance)."""
        ev = self._design_space().evaluate(x)
        # one design on Python floats (fastmodal's _OneEvaluation): its design's arrays built when asked for
        source = None if "params" in ev.__dict__ else getattr(ev, "params_source", None)
        d = ev.params if source is None else None
        n = len(x)
        with np.errstate(all="ignore"):
            value = self.objective(ev)
            surrogate = self.objective.surrogate(ev)
            forms = self._constraint_forms()
            cvals = np.empty((n, len(forms)))
            g = np.empty((n, len(forms) + len(self.implicit)))
            for j, (obj, op, limit, why) in enumerate(forms):
                # Objective.__call__ and .constraint, their group and limit checked once (_constraint_forms)
                cvals[:, j] = np.asarray(obj.func(ev), dtype=float)
                if why:
                    raise ObjectiveError(why)
                g[:, j] = np.asarray(obj.constraint_form(ev, op, limit), dtype=float)
            for j, imp in enumerate(self.implicit, start=len(forms)):
                g[:, j] = imp.form(ev)
            if g.shape[1]:
                g = _finite(g)
                violation = np.maximum(0.0, g.max(axis=1))
            else:  # no constraint (_finite of an empty g is g itself)
                violation = np.zeros(n)
        t_half = ev.t_half()
        return Evaluated.of(x, d, value, _finite(surrogate), t_half, ev.max_real(), cvals, g, violation,
                            violation <= FEASIBILITY_TOL, ev, value, t_half, source)

    def _constraint_forms(self) -> list:
        """Per user constraint ``(objective, op, limit, why)``: its registry objective (of this group, looked
        up once), and why its limit is refused (None: it is not; checked once, as ``Objective.constraint``
        checks it per call). Rebuilt when :attr:`constraints` is replaced."""
        cons = self.constraints
        cached = self.__dict__.get("_forms")
        if cached is None or cached[0] is not cons:
            forms = []
            for c in cons:
                obj = get_objective(c.name, self.group)
                forms.append((obj, c.op, float(c.limit), obj.limit_error(c.op, c.limit)))
            cached = self._forms = (cons, forms)
        return cached[1]
