"""The objective registry: the one place where an objective's name, unit,
groups, definition and continuous forms live. Sweeps, optimizers, batch and
the CLI all read it.

Each objective maps an :class:`~ggopt.core.analysis.evaluate.Evaluation` of N designs
to an (N,) float array. Lookup is case-insensitive.

Optimizers never see t_half itself: it is infinite past the stability
boundary and kinked where modes cross. Each optimizable objective therefore
carries a *continuous form* (s per radian of orbit angle, "selected modes" as
the objective's group and symmetry; docs/model.md section 5):

- t_half, t_half_symmetric, t_half_antisymmetric, t_half_longitudinal,
  t_half_lateral: minimize max Re s of the selected modes; constraint
  ``NAME<=V`` is ``max Re s + ln2/(2 pi V) <= 0``.
- decay_rate: minimize max Re s (= -decay_rate); ``decay_rate>=V`` is
  ``V + max Re s <= 0``.
- stable: minimize max Re s; ``stable>=V`` (0 < V <= 1) is
  ``max Re s + STABILITY_MARGIN <= 0``, ``stable<=V`` (0 <= V < 1) is ``-max Re s <= 0``.
- period: minimize -abs(Im s) of the least-damped mode; ``period<=V`` is
  ``1/V - abs(Im s) <= 0``.
- forced_pitch: minimize the raw abs(theta0)/e of ``(K - M + iD) Q = F``
  (finite past the pitch stability boundary, where the registry's value is
  inf), under the implicit constraint max Re s (pitch) + STABILITY_MARGIN <= 0
  (:attr:`Objective.requires_stable`); ``forced_pitch<=V`` is ``raw - V <= 0``
  with the same implicit constraint.

``>=`` constraints are the ``<=`` forms with the sign reversed (stable aside).

Parametrized objectives: a registry entry may declare one :class:`Parameter`
(its name, unit, valid range, default) and a factory ``value -> Objective``.
``NAME@VALUE`` (e.g. ``t_half_elliptic@0.1``) looks up the objective at that
value; the plain ``NAME`` is the entry itself, at the default. The canonical
name (a sweep's column, a result's key) is ``NAME@VALUE`` with VALUE written
as the shortest text that reads back as the same float (``@.10`` -> ``@0.1``).

An objective is registered by the decorator :func:`register` on the function that gives its
value; the topic modules of this package register theirs when it is imported, in registry
order: the circular orbit's eigenvalue objectives (:mod:`.eigen`), the exact elliptic orbit's
(:mod:`.elliptic`) and the solar radiation objectives (:mod:`.solar`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache, partial
from typing import Callable, Iterable

import numpy as np

from ..errors import ObjectiveError
from ..analysis.evaluate import Evaluation
from ..spacecraft.params import check_group, suggest

__all__ = ["Objective", "Parameter", "OBJECTIVES", "STABILITY_MARGIN", "register", "get_objective", "objectives_for",
           "default_objectives", "compute", "format_value"]

#: max Re s (1/rad) that counts as "stable" for the implicit and ``stable`` constraints.
STABILITY_MARGIN = 1e-6

_OPS = ("<=", ">=")


@dataclass(frozen=True)
class Parameter:
    """The one parameter an objective may take, spelled ``NAME@VALUE``.

    Attributes
    ----------
    name : str
        Its symbol, e.g. ``"e"``.
    unit : str
        Its unit (``"-"`` when dimensionless).
    lo, hi : float
        The valid range ``lo <= value < hi`` (``hi`` excluded).
    default : float
        The value of the plain name.
    meaning : str
        What it is, e.g. ``"orbit eccentricity"``.
    """

    name: str
    unit: str
    lo: float
    hi: float
    default: float
    meaning: str = ""

    @property
    def range_text(self) -> str:
        """The valid range as text, e.g. ``0 <= e < 1``."""
        return f"{self.lo:g} <= {self.name} < {self.hi:g}"

    def valid(self, value: float) -> bool:
        """Whether ``value`` (a float) is in the valid range."""
        return bool(np.isfinite(value) and self.lo <= value < self.hi)


@dataclass(frozen=True)
class Objective:
    """A named scalar figure of merit of a design, with its continuous forms.

    Attributes
    ----------
    name : str
    unit : str
    groups : tuple of str
        The groups it applies to.
    description : str
    func : callable
        Evaluation -> (N,) float array: the registry value.
    sense : str
        ``"min"`` when smaller is better, ``"max"`` when larger is.
    form : callable, optional
        Evaluation -> (N,) continuous quantity the optimizers *minimize*
        (whatever the sense); None when the objective cannot be optimized.
    constraint_form : callable, optional
        ``(ev, op, limit) -> (N,)`` continuous ``g`` with ``g <= 0`` exactly
        where ``value op limit`` holds (module docstring).
    limit_range : callable, optional
        ``(op, limit) -> None`` when ``limit`` is valid for ``op``, else the
        valid range as text (e.g. ``"VALUE > 0"``).
    modes : tuple of (str or None, str or None), optional
        ``(group, symmetry)`` of the modes when ``form`` is their max Re s
        (what steepest descent and epigraph work on); None otherwise.
    requires_stable : str, optional
        The group whose modes must decay for ``form`` (and ``<=`` constraints)
        to mean the registry value: an implicit ``max Re s + STABILITY_MARGIN <= 0``.
    expensive : bool
        True for an objective that integrates the nonlinear equations (seconds
        per batch, docs/simulate.md): asked for by name only, never in "every
        objective" (:func:`objectives_for`).
    parameter : Parameter, optional
        The parameter ``NAME@VALUE`` sets; None when it takes none.
    factory : callable, optional
        ``value -> Objective``: the entry at that parameter value (required
        with ``parameter``; :func:`get_objective` renames the result ``NAME@VALUE``).
    """

    name: str
    unit: str
    groups: tuple[str, ...]
    description: str
    func: Callable[[Evaluation], np.ndarray] = field(repr=False)
    sense: str = "min"
    form: Callable[[Evaluation], np.ndarray] | None = field(default=None, repr=False)
    constraint_form: Callable[[Evaluation, str, float], np.ndarray] | None = field(default=None, repr=False)
    limit_range: Callable[[str, float], str | None] | None = field(default=None, repr=False)
    modes: tuple[str | None, str | None] | None = None
    requires_stable: str | None = None
    expensive: bool = False
    parameter: Parameter | None = None
    factory: Callable[[float], "Objective"] | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return f"Objective({self.name!r}, unit={self.unit!r}, sense={self.sense!r}, groups={self.groups})"

    def _check(self, ev: Evaluation) -> None:
        if ev.group not in self.groups:
            raise ObjectiveError(
                f"objective '{self.name}' does not apply to the {ev.group} group; "
                f"it applies to: {', '.join(self.groups)}"
            )

    def __call__(self, ev: Evaluation) -> np.ndarray:
        self._check(ev)
        return np.asarray(self.func(ev), dtype=float)

    @property
    def continuous(self) -> bool:
        """Whether the optimizers can use it (it has a continuous form)."""
        return self.form is not None

    @property
    def eigen(self) -> bool:
        """Whether its continuous form is the max Re s of some modes (:attr:`modes`)."""
        return self.modes is not None

    def _need_form(self) -> None:
        if not self.continuous:
            raise ObjectiveError(f"objective '{self.name}' has no continuous form for optimization")

    def surrogate(self, ev: Evaluation) -> np.ndarray:
        """The continuous form to minimize, (N,), 1/rad or the objective's unit.

        Parameters
        ----------
        ev : Evaluation
            N designs of a group the objective applies to.
        """
        self._check(ev)
        self._need_form()
        return np.asarray(self.form(ev), dtype=float)

    def limit_error(self, op: str, limit: float) -> str | None:
        """Why ``NAME op limit`` cannot be a constraint, or None when it can.

        Parameters
        ----------
        op : {"<=", ">="}
            The comparison.
        limit : float
            The limit, in the objective's unit.
        """
        if not self.continuous or self.constraint_form is None:
            return f"objective '{self.name}' has no continuous form for optimization"
        if op not in _OPS:
            return f"op {op!r} is not a comparison; valid: <= or >="
        valid = self.limit_range(op, limit) if self.limit_range else None
        if valid is None:
            return None
        return f"{self.name}{op}VALUE needs {valid}, got {limit:g}"

    def constraint(self, ev: Evaluation, op: str, limit: float) -> np.ndarray:
        """The continuous form ``g`` (N,) of ``value op limit``: feasible where ``g <= 0``.

        Parameters
        ----------
        ev : Evaluation
            N designs of a group the objective applies to.
        op : {"<=", ">="}
            The comparison.
        limit : float
            The limit, in the objective's unit (checked with :meth:`limit_error`).
        """
        self._check(ev)
        why = self.limit_error(op, limit)
        if why:
            raise ObjectiveError(why)
        return np.asarray(self.constraint_form(ev, op, float(limit)), dtype=float)


#: The three groups, for an objective that applies to every one.
ALL_GROUPS = ("longitudinal", "lateral", "three-axis")

OBJECTIVES: dict[str, Objective] = {}

#: The forms that take a parametrized objective's value as their last argument (:func:`register`).
_BOUND = ("form", "constraint_form")


def register(name: str, unit: str, groups: Iterable[str], description: str, *,
             parameter: Parameter | None = None, **forms) -> Callable:
    """Register the decorated function, ``Evaluation -> (N,) array``, as the objective ``name``.

    Parameters
    ----------
    name, unit, groups, description
        As :class:`Objective`'s (``groups`` any iterable of group names).
    parameter : Parameter, optional
        The parameter ``NAME@VALUE`` sets. Then the function, ``form`` and ``constraint_form``
        take its value as their last argument (``f(ev, value)``, ``g(ev, op, limit, value)``),
        ``description`` may hold ``{value:g}``, and the entry is the objective at the default.
    **forms
        The other fields of :class:`Objective` (``sense``, ``form``, ``constraint_form``,
        ``limit_range``, ``modes``, ``requires_stable``, ``expensive``).

    Returns
    -------
    callable
        The decorator; it returns the function unchanged.
    """
    def decorate(func: Callable) -> Callable:
        if name in OBJECTIVES:
            raise ValueError(f"objective {name!r} is registered twice")
        if parameter is None:
            OBJECTIVES[name] = Objective(name, unit, tuple(groups), description, func, **forms)
        else:
            factory = partial(_bound, name, unit, tuple(groups), description, func, forms)
            OBJECTIVES[name] = replace(factory(parameter.default), parameter=parameter, factory=factory)
        return func

    return decorate


def _bound(name: str, unit: str, groups: tuple, description: str, func: Callable, forms: dict,
           value: float) -> Objective:
    """A parametrized objective at ``value``: its callables with the value bound last."""
    at = {k: partial(_last, f, value) if k in _BOUND and f is not None else f for k, f in forms.items()}
    return Objective(name, unit, groups, description.format(value=value), partial(_last, func, value), **at)


def _last(f: Callable, value: float, *args):
    return f(*args, value)


def sign(op: str) -> float:
    """+1 for ``<=``, -1 for ``>=``: a ``>=`` constraint is the ``<=`` form reversed.

    Parameters
    ----------
    op : {"<=", ">="}
    """
    return 1.0 if op == "<=" else -1.0


def positive(op: str, limit: float) -> str | None:
    """A ``limit_range``: None when ``limit > 0``, else the valid range as text.

    Parameters
    ----------
    op : {"<=", ">="}
    limit : float
    """
    return None if limit > 0 else "VALUE > 0"


def format_value(value: float) -> str:
    """A parameter value as it appears in a canonical name: the shortest round-trip text (``0.1``, ``0``).

    Parameters
    ----------
    value : float
    """
    text = repr(float(value) + 0.0)
    return text[:-2] if text.endswith(".0") else text


def _parse_value(obj: Objective, text: str, typed: str) -> float:
    par = obj.parameter
    head = f"objective '{obj.name}': {par.meaning} {par.name} = '{text}' in '{typed.strip()}'"
    try:
        value = float(text)
    except ValueError:
        raise ObjectiveError(f"{head} is not a number; valid: {par.range_text}") from None
    if not par.valid(value):
        raise ObjectiveError(f"{head} is out of range; valid: {par.range_text}")
    return value


@lru_cache(maxsize=256)
def _at(base: str, value: float) -> Objective:
    obj = OBJECTIVES[base]
    return replace(obj.factory(value), name=f"{base}@{format_value(value)}",
                   parameter=obj.parameter, factory=None)


def _lookup(name: str) -> Objective:
    key = name.strip().lower()
    base, at, text = key.partition("@")
    base = base.strip()
    if base not in OBJECTIVES:
        raise ObjectiveError(
            f"unknown objective '{name}'{suggest(base, OBJECTIVES)}; valid: {', '.join(OBJECTIVES)}"
        )
    obj = OBJECTIVES[base]
    if not at:
        return obj
    if obj.parameter is None:
        with_par = [o.name for o in OBJECTIVES.values() if o.parameter is not None]
        raise ObjectiveError(f"objective '{obj.name}' takes no parameter, got '{name.strip()}'; "
                             f"valid: {obj.name} (NAME@VALUE works for: {', '.join(with_par)})")
    return _at(base, _parse_value(obj, text.strip(), name))


def get_objective(name: str, group: str | None = None) -> Objective:
    """Look an objective up by name (case-insensitive).

    Parameters
    ----------
    name : str
        A registry name, e.g. ``"t_half"``, or ``NAME@VALUE`` for an
        objective that declares a :class:`Parameter`, e.g.
        ``"t_half_elliptic@0.1"`` (eccentricity 0.1; module docstring).
    group : str, optional
        When given, the objective must apply to this group.

    Raises
    ------
    ObjectiveError
        For an unknown name (suggesting the nearest); a parameter value that is
        not a number or is out of the parameter's range, or a parameter on an
        objective that takes none; or, with ``group``, an objective that does
        not apply to that group.
    """
    obj = _lookup(name)
    if group is not None:
        check_group(group)
        if group not in obj.groups:
            raise ObjectiveError(
                f"objective '{obj.name}' does not apply to the {group} group; "
                f"valid for {group}: {', '.join(o.name for o in objectives_for(group, expensive=True))}"
            )
    return obj


def objectives_for(group: str, expensive: bool = False) -> list[Objective]:
    """Every objective that applies to ``group``, in registry order.

    Parameters
    ----------
    group : str
    expensive : bool
        Also the objectives that integrate the nonlinear equations.
    """
    return [o for o in OBJECTIVES.values() if group in o.groups and (expensive or not o.expensive)]


def default_objectives(group: str) -> list[str]:
    """A sweep's default columns: t_half, period, stable, decay_rate, and forced_pitch where it applies.

    Parameters
    ----------
    group : str
        One of :data:`ggopt.core.spacecraft.params.GROUPS`.
    """
    names = ["t_half", "period", "stable", "decay_rate"]  # decay_rate: finite where t_half is inf
    if "forced_pitch" in [o.name for o in objectives_for(group)]:
        names.append("forced_pitch")
    return names


def compute(ev: Evaluation, names: Iterable[str]) -> dict[str, np.ndarray]:
    """Evaluate several objectives on one evaluation.

    Parameters
    ----------
    ev : Evaluation
        N designs of one group.
    names : iterable of str
        Objective names (case-insensitive), each applicable to ``ev.group``.

    Returns
    -------
    dict of str to ndarray, shape (N,)
        Keyed by the canonical names.
    """
    return {get_objective(n, ev.group).name: get_objective(n, ev.group)(ev) for n in names}
