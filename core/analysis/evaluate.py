"""Evaluate N designs of a group: modes, stability, forced response.

This is the library's main entry point::

    from ggopt.core import evaluate
    ev = evaluate("lateral", design)          # design: key -> scalar or (N,) array
    ev.t_half()                               # (N,) orbits to half amplitude
    ev.modes(0)                               # list of Mode, least damped first
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Mapping

import numpy as np

from ..errors import DesignError, GGoptError
from .forced import ForcedResponse, forced_response
from .modal import LN2, MARGINAL_ATOL, MARGINAL_RTOL, GroupModes, marginal_tolerance, period_orbits, inaccurate_designs, solve_modes, t_half_orbits
from ..spacecraft.linear import design_batch, systems
from ..spacecraft.params import check_group
from ..spacecraft.system import SecondOrderSystem

__all__ = ["Mode", "Evaluation", "evaluate"]


@dataclass(frozen=True)
class Mode:
    """One characteristic mode of one design (one per conjugate pair).

    Attributes
    ----------
    group : str
        ``"longitudinal"`` or ``"lateral"``.
    symmetry : str
        ``"antisymmetric"`` (rods move together, the body rotates),
        ``"symmetric"`` (rods opposite, the body still), or ``"full"``.
    eigenvalue : complex
        s per radian of orbit angle, Im s >= 0.
    t_half_orbits : float
        Orbits to half amplitude; inf if undamped or growing.
    period_orbits : float or None
        1/Im s in orbits; None for an aperiodic (real) mode.
    shape : dict of str to complex, or None
        Amplitude of each coordinate, the largest scaled to 1.
    """

    group: str
    symmetry: str
    eigenvalue: complex
    t_half_orbits: float
    period_orbits: float | None
    shape: dict[str, complex] | None

    @property
    def oscillatory(self) -> bool:
        """True for a complex pair, False for an aperiodic (real) mode."""
        return self.eigenvalue.imag > 0

    def __repr__(self) -> str:
        s = self.eigenvalue
        period = "aperiodic" if self.period_orbits is None else f"period {self.period_orbits:.6g} orbits"
        return (f"Mode({self.group} {self.symmetry}, s = {s.real:.6g}{s.imag:+.6g}j per rad, "
                f"t_half {self.t_half_orbits:.6g} orbits, {period})")


def t_half_of_roots(roots: list, _rtol=MARGINAL_RTOL, _atol=MARGINAL_ATOL, _two_pi=2.0 * math.pi) -> float:
    """t_half (orbits) of one design from its roots as Python complex numbers: the largest real part
    (:meth:`Evaluation._least_damped`, the same number as ``max(roots, key=real).real``) and every root
    strictly left of the marginal band (:meth:`Evaluation._stable`), in the same operations (the module's
    constants bound once: an optimizer's every step)."""
    top = max([z.real for z in roots])
    if not top < 0.0:  # sigma = -top > 0 fails (nan too): not stable
        return math.inf
    for z in roots:
        if not z.real < -(_rtol * abs(z) + _atol):
            return math.inf
    return LN2 / (_two_pi * -top)


class Evaluation:
    """The modal analysis of N designs of one group (batch-first).

    Build it with :func:`evaluate`. Every method returns (N,) arrays;
    its ``group`` (``"longitudinal"``, ``"lateral"``) and ``symmetry``
    (``"symmetric"``, ``"antisymmetric"``) arguments restrict the modes
    considered (``None`` for all; docs/model.md section 6). A three-axis evaluation holds both groups.
    A *scalar* evaluation (``scalar=True``, one design given as numbers, as
    :func:`ggopt.evaluate` makes it) returns Python scalars instead.
    """

    def __init__(
        self,
        group: str,
        params: dict[str, np.ndarray],
        systems: tuple[SecondOrderSystem, ...],
        modes: tuple[GroupModes, ...],
        scalar: bool = False,
        *,
        spacecraft,
    ):
        self.group = group
        #: The spacecraft description the designs are of (docs/spacecraft.md).
        self.spacecraft = spacecraft
        self.params = params
        self.systems = systems
        self.groups = modes
        self.n = len(next(iter(params.values()), systems[0].M if systems else ()))  # no keys: the systems' N
        if scalar and self.n != 1:
            raise ValueError(f"a scalar evaluation holds one design, not {self.n}")
        self.scalar = scalar

    def _out(self, a: np.ndarray):
        """``a`` (N, ...) as is, or for a scalar evaluation its row 0 (a Python scalar for (N,))."""
        if not self.scalar:
            return a
        row = a[0]
        return row.item() if isinstance(row, np.generic) else row

    def __repr__(self) -> str:
        th, st = self.t_half(), self.stability()
        if self.n == 1:
            th, st = np.ravel(th)[0], np.ravel(st)[0]
            return f"Evaluation({self.group!r}, 1 design, {st}, t_half {th:.6g} orbits)"
        finite = np.isfinite(th)
        best = f", best t_half {np.min(th[finite]):.6g} orbits" if finite.any() else ""
        return f"Evaluation({self.group!r}, {self.n} designs, {int(np.sum(st == 'stable'))} stable{best})"

    # -- selection ---------------------------------------------------------
    def _blocks(self, group, symmetry):
        found = [
            b
            for g in self.groups
            for b in g.blocks
            if (group is None or b.group == group) and (symmetry is None or b.symmetry == symmetry)
        ]
        if not found:
            raise ValueError(f"no modes of group={group!r}, symmetry={symmetry!r} in this evaluation")
        return found

    def eigenvalues(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """Every root of the selected blocks, shape (N, n_roots), complex.

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        return self._out(self._eigenvalues(group, symmetry).copy())

    def _eigenvalues(self, group, symmetry) -> np.ndarray:
        cache = self.__dict__.setdefault("_roots", {})
        key = (group, symmetry)
        if key not in cache:
            blocks = self._blocks(group, symmetry)
            cache[key] = (blocks[0].eigenvalues if len(blocks) == 1
                          else np.concatenate([b.eigenvalues for b in blocks], axis=1))
        return cache[key]

    def least_damped(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """The root with the largest real part, shape (N,), complex, Im >= 0.

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        return self._out(self._least_damped(group, symmetry).copy())

    def _cached(self, what, group, symmetry, compute):
        """``compute()`` once per evaluation and selection (the optimizers ask for several forms)."""
        cache = self.__dict__.setdefault("_derived", {})
        key = (what, group, symmetry)
        if key not in cache:
            cache[key] = compute()
        return cache[key]

    def once(self, key, compute):
        """``compute()`` once per evaluation under ``key`` (hashable), then the same object.

        For what an objective derives from these designs and asks for in several forms (its value, its
        continuous form, its constraint form): the Floquet analysis at an eccentricity, the solar trim and
        the pointing error at an altitude. The caller copies what it hands out.
        """
        return self._cached(key, None, None, compute)

    def _least_damped(self, group, symmetry) -> np.ndarray:
        def compute():
            if self.n == 1:  # one design (an optimizer's step): the same operations on Python numbers
                top = max(self._one(group, symmetry), key=lambda z: z.real)  # the first of equal maxima
                return np.array([top.real + 1j * abs(top.imag)])
            s = self._eigenvalues(group, symmetry)
            i = np.argmax(np.real(s), axis=1)
            top = s[np.arange(self.n), i]  # of a conjugate pair, either; then Im >= 0
            return np.real(top) + 1j * np.abs(np.imag(top))

        return self._cached("least_damped", group, symmetry, compute)

    def max_real(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """max Re s over the selected modes (per radian of orbit angle), shape (N,).

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        return self._out(self._max_real(group, symmetry).copy())

    def _max_real(self, group, symmetry) -> np.ndarray:
        def compute():
            if self.n == 1:
                return np.array([max(z.real for z in self._one(group, symmetry))])
            return np.max(np.real(self._eigenvalues(group, symmetry)), axis=1)

        return self._cached("max_real", group, symmetry, compute)

    def _one(self, group, symmetry) -> list:
        """The roots of the only design, as Python complex numbers."""
        return self._cached("one", group, symmetry, lambda: self._eigenvalues(group, symmetry)[0].tolist())

    def stability(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """``"stable"``, ``"marginal"`` or ``"unstable"`` per design (object array).

        A root within 1e-10 |s| + 1e-14 of the imaginary axis counts as on it
        (rounding): a design whose least-damped root is there is marginal, e.g.
        every undamped design with positive definite K.

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        s = self._eigenvalues(group, symmetry)
        re, tol = np.real(s), marginal_tolerance(s)
        out = np.full(self.n, "stable", dtype=object)
        out[np.any(re >= -tol, axis=1)] = "marginal"
        out[np.any(re > tol, axis=1)] = "unstable"
        return self._out(out)

    def stable(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """True where every selected mode decays (asymptotic stability), shape (N,).

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        return self._out(self._stable(group, symmetry).copy())

    def _stable(self, group, symmetry) -> np.ndarray:
        def compute():
            if self.n == 1:  # marginal_tolerance in Python numbers
                return np.array([all(z.real < -(MARGINAL_RTOL * abs(z) + MARGINAL_ATOL)
                                     for z in self._one(group, symmetry))])
            s = self._eigenvalues(group, symmetry)
            return np.all(np.real(s) < -marginal_tolerance(s), axis=1)

        return self._cached("stable", group, symmetry, compute)

    def t_half(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """Orbits to half amplitude of the least-damped mode; inf unless stable.

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        if self.n == 1:  # one design (an optimizer's step, a library call): Python numbers end to end
            cache = self.__dict__.setdefault("_derived", {})
            value = cache.get(("t_half one", group, symmetry))
            if value is None:
                value = cache[("t_half one", group, symmetry)] = self._t_half_one(group, symmetry)
            return value if self.scalar else np.array([value])

        def compute():
            th = t_half_orbits(self._least_damped(group, symmetry))
            return np.where(self._stable(group, symmetry), th, np.inf)

        return self._out(self._cached("t_half", group, symmetry, compute).copy())

    def _t_half_one(self, group, symmetry) -> float:
        """t_half of the only design: :meth:`_least_damped`'s and :meth:`_stable`'s operations on Python numbers."""
        return t_half_of_roots(self._one(group, symmetry))

    def period(self, group: str | None = None, symmetry: str | None = None) -> np.ndarray:
        """Period (orbits) of the least-damped mode; inf where it is aperiodic.

        ``group`` and ``symmetry`` select the modes (class docstring).
        """
        return self._out(period_orbits(self._least_damped(group, symmetry)))

    # -- forced response ---------------------------------------------------
    @cached_property
    def forced(self) -> ForcedResponse:
        """Steady pitch response per unit eccentricity (longitudinal and three-axis)."""
        for system in self.systems:
            if system.forcing is not None:
                return forced_response(system)
        raise ValueError(f"the {self.group} group has no eccentricity forcing")

    def forced_pitch(self) -> np.ndarray:
        """|theta0|/e of the steady pitch oscillation; inf where pitch is not stable.

        An unstable or undamped design has no steady state (docs/model.md section 3).
        """
        amp = self.forced.amplitude[:, 0]  # theta comes first in every forced system
        return self._out(np.where(self._stable(self.pitch_group, None), amp, np.inf))

    @property
    def pitch_group(self) -> str | None:
        """The group holding pitch: ``"longitudinal"`` where it decouples, else None (the coupled system)."""
        return "longitudinal" if any(g.group == "longitudinal" for g in self.groups) else None

    # -- one design --------------------------------------------------------
    def design(self, i: int = 0) -> dict[str, float]:
        """Design ``i`` as a dict of every key to its value."""
        return {k: float(v[i]) for k, v in self.params.items()}

    def modes(self, i: int = 0) -> list[Mode]:
        """The modes of design ``i``, one per conjugate pair, least damped first."""
        out = []
        for g in self.groups:
            for b in g.blocks:
                s = b.eigenvalues[i]
                for j in np.flatnonzero(np.imag(s) >= 0):
                    shape = None
                    if b.shapes is not None:
                        shape = dict(zip(g.coords, (complex(x) for x in b.shapes[i, j])))
                    per = float(period_orbits(s[j]))
                    on_axis = abs(s[j].real) <= marginal_tolerance(s[j])  # rounding of an undamped root
                    out.append(
                        Mode(
                            b.group,
                            b.symmetry,
                            complex(s[j]),
                            np.inf if on_axis else float(t_half_orbits(s[j])),
                            None if not np.isfinite(per) else per,
                            shape,
                        )
                    )
        out.sort(key=lambda m: (-m.eigenvalue.real, -m.eigenvalue.imag))
        return out


def evaluate(
    group: str,
    design: Mapping[str, object],
    *,
    spacecraft,
    vectors: bool = False,
    split: bool = True,
    threads: int | None = None,
    index_offset: int = 0,
    scalar: bool = False,
) -> Evaluation:
    """Validate and evaluate N designs of one group of one spacecraft.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
        Which equations; three-axis evaluates both groups of one spacecraft.
    design : mapping of str to float or (N,) array
        Every design key of the spacecraft (its ``[parameters]``).
    spacecraft : ggopt.core.spacecraft.Spacecraft
        The spacecraft description (docs/spacecraft.md): the paper's is
        ``configs/presets/*.toml`` (``ggopt.configs.spacecraft.load_spacecraft``).
    vectors : bool
        Also compute mode shapes (for :meth:`Evaluation.modes`).
    split : bool
        Use the exact symmetric/antisymmetric split (docs/model.md section 6).
    threads : int, optional
        Threads for the eigen solver on a large batch (default: every CPU
        this process may use; 1 for none). Results do not depend on it.
    index_offset : int
        Index of the first design in error messages' ``(design i)``, e.g. a
        sweep chunk's first row.
    scalar : bool
        One design (N = 1) whose (N,) results come back as Python scalars.

    Returns
    -------
    Evaluation

    Raises
    ------
    DesignError
        For an unknown key or a value out of range, or a design whose values
        are each in range but so extreme that the model's terms overflow
        float64 (b_a = 1e200). An unstable design is not an error: it
        evaluates with ``stable`` False and t_half inf.
    """
    check_group(group)
    params, n = design_batch(spacecraft, design)
    fast = _fast_modes(group, params, n, spacecraft, vectors, split)
    if fast is not None:
        raise_if_inaccurate(group, params, *fast, n, index_offset, spacecraft)
        return Evaluation(group, params, *fast, scalar=scalar, spacecraft=spacecraft)
    with np.errstate(all="ignore"):
        syss = systems(spacecraft, group, params)
        bad = np.zeros(n, dtype=bool)
        for s in syss:
            for a in (s.M, s.D, s.K):
                bad |= ~np.isfinite(a).reshape(n, -1).all(axis=1)
        if not bad.any():
            try:
                modes = tuple(solve_modes(s, vectors=vectors, split=split, threads=threads) for s in syss)
            except np.linalg.LinAlgError:
                modes = None
                bad[:] = True  # a singular or non-convergent batch: name its most extreme design
            else:
                for g in modes:
                    for b in g.blocks:
                        bad |= ~np.isfinite(b.eigenvalues).all(axis=1)
    if bad.any():
        raise _unevaluable(group, params, bad, n, index_offset, spacecraft)
    raise_if_inaccurate(group, params, syss, modes, n, index_offset, spacecraft)
    return Evaluation(group, params, syss, modes, scalar=scalar, spacecraft=spacecraft)


def _fast_modes(group, params, n, spacecraft, vectors, split):
    """(systems, modes) through the generated modal code (:mod:`ggopt.core.analysis.fastmodal`), or None where
    the general path is needed (mode shapes, no split, a description it does not cover, or a design
    whose matrices or roots are not finite: the general path names it)."""
    from . import fastmodal

    if vectors or not split or not fastmodal.ENABLED:
        return None
    prog = fastmodal.modal_program(spacecraft, group)
    if prog is None:
        return None
    try:
        with np.errstate(all="ignore"):
            return prog.solve(prog.outputs(params, n))
    except FloatingPointError:
        return None


def raise_if_inaccurate(group, params, syss, modes, n, index_offset, spacecraft) -> None:
    """Raise DesignError ("cannot be evaluated accurately") for the designs whose verdict float64 cannot
    resolve (:func:`ggopt.core.analysis.modal.inaccurate_designs`); nothing for every ordinary design."""
    bad, errors = inaccurate_designs(syss, modes)
    if bad is not None:
        raise _unevaluable(group, params, bad, n, index_offset, spacecraft, modes=modes, errors=errors)


def _unevaluable(group, params, bad, n, index_offset, spacecraft, modes=None, errors=None) -> DesignError:
    """The error for designs the model cannot evaluate in float64: the most extreme key of the first.

    With ``modes``, the designs evaluated but whose verdict cannot be trusted
    (:func:`ggopt.core.modal.accuracy_check`): the message says why.
    """
    from ..spacecraft.linear import linear_model

    rows = np.flatnonzero(bad)

    def magnitude(i, k):  # distance from the model's natural scale of 1 (0 counts as 1)
        v = abs(float(params[k][i]))
        return abs(np.log10(v)) if v else 0.0

    try:
        keys = linear_model(spacecraft).keys_in(group) or spacecraft.keys
    except GGoptError:
        keys = spacecraft.keys
    i = int(max(rows, key=lambda r: max(magnitude(r, k) for k in keys)))
    key = max(keys, key=lambda k: magnitude(i, k))
    where = f" (design {i + index_offset})" if n > 1 or index_offset else ""
    rng = spacecraft.parameters[key].range_text
    if modes is not None:
        s, err = errors[i]
        why = ("its inertia matrix is singular to working precision" if not np.isfinite(err) else
               f"its least-damped root (Re s = {s.real:.3g}) is uncertain by {err:.2g} in float64")
        return DesignError(
            f"{key} = {float(params[key][i])!r}{where} cannot be evaluated accurately: {why} (terms of very "
            f"different sizes); valid: {rng}, of a size the model resolves in float64")
    return DesignError(
        f"{key} = {float(params[key][i])!r}{where} cannot be evaluated: the model's terms overflow or vanish in float64; "
        f"valid: {rng}, of a size for which the model stays finite"
    )
