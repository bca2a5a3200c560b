"""Design parameters: names, meanings, units and valid ranges (docs/model.md section 4).

A design is a mapping of every key in :data:`PARAMS` to a value. Batch-first:
the values may be scalars or 1-D arrays of a common length N; validation is
vectorized and reports the first offending value.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..errors import DesignError, GroupError

__all__ = [
    "Param",
    "PARAMS",
    "KEYS",
    "GROUPS",
    "GROUP_KEYS",
    "check_group",
    "check_keys",
    "as_batch",
    "validate",
    "suggest",
]


@dataclass(frozen=True)
class Param:
    """One design parameter.

    Attributes
    ----------
    name : str
        The key, as used on the command line (``--set name=value``).
    meaning : str
        What it is, in the paper's terms.
    unit : str
        The normalization (docs/model.md section 4).
    lo : float
        Lower limit of the valid range.
    lo_open : bool
        True when ``lo`` itself is excluded (``> lo``), False for ``>= lo``.
    """

    name: str
    meaning: str
    unit: str
    lo: float = 0.0
    lo_open: bool = False

    @property
    def range_text(self) -> str:
        """The valid range in words, e.g. ``"> 0"`` or ``">= 0"``."""
        op = ">" if self.lo_open else ">="
        return f"{op} {self.lo:g} and finite"

    def ok(self, value: np.ndarray) -> np.ndarray:
        """Boolean array: where ``value`` is inside the valid range."""
        finite = np.isfinite(value)
        with np.errstate(invalid="ignore"):
            inside = value > self.lo if self.lo_open else value >= self.lo
        return finite & inside


PARAMS: dict[str, Param] = {
    p.name: p
    for p in (
        Param("b_a", "half-length b of a pitch-roll stabilizer rod", "b/a", 0.0, True),
        Param("bp_a", "half-length b' of a yaw stabilizer rod", "b'/a", 0.0, False),
        Param("gamma1", "hinge pitch damping Gamma_1/B_b", "Gamma_1/B_b"),
        Param("gamma2", "hinge roll damping Gamma_2/A_b0", "Gamma_2/A_b0"),
        Param("i_hat", "roll-yaw coupler inertia I/A_b0", "I/A_b0"),
        Param("mu", "rod mass per unit length", "m_b/a", 0.0, True),
        Param("A_b0", "bare body roll inertia (x), without the coupler", "m_b a^2", 0.0, True),
        Param("B_b0", "bare body pitch inertia (y)", "m_b a^2", 0.0, True),
        Param("C_b0", "bare body yaw inertia (z), without the coupler", "m_b a^2", 0.0, True),
    )
}

#: Every design key, in canonical column order.
KEYS: tuple[str, ...] = tuple(PARAMS)

#: The groups of equations ggopt evaluates.
GROUPS: tuple[str, ...] = ("longitudinal", "lateral", "three-axis")

#: The keys that change each group's equations. ``i_hat`` cancels out of the
#: pitch equations (docs/model.md section 5) and ``gamma2`` does not enter them;
#: ``gamma1`` does not enter the lateral ones.
GROUP_KEYS: dict[str, tuple[str, ...]] = {
    "longitudinal": ("b_a", "bp_a", "gamma1", "mu", "A_b0", "B_b0", "C_b0"),
    "lateral": ("b_a", "bp_a", "gamma2", "i_hat", "mu", "A_b0", "B_b0", "C_b0"),
    "three-axis": KEYS,
}


def suggest(word: str, choices) -> str:
    """A ``" (did you mean 'x'?)"`` suffix naming the nearest choice, or ``""``."""
    near = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{near[0]}'?)" if near else ""


def check_group(group: str) -> str:
    """Return ``group`` if it is one of :data:`GROUPS`, else raise GroupError."""
    if group not in GROUPS:
        raise GroupError(
            f"unknown group '{group}'{suggest(group, GROUPS)}; valid: {', '.join(GROUPS)}"
        )
    return group


def check_keys(keys, what: str = "design key") -> None:
    """Raise DesignError naming the first key that is not a design parameter."""
    for key in keys:
        if key not in PARAMS:
            raise DesignError(
                f"unknown {what} '{key}'{suggest(key, KEYS)}; valid: {', '.join(KEYS)}"
            )


def _fmt(value: float) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return repr(float(value))


def as_batch(design: Mapping[str, object]) -> tuple[dict[str, np.ndarray], int]:
    """Broadcast a design to float arrays of one common length N.

    Parameters
    ----------
    design : mapping
        Every key of :data:`PARAMS` to a scalar or a 1-D array.

    Returns
    -------
    params : dict of str to ndarray, shape (N,)
    n : int
        The number of designs N.
    """
    check_keys(design)
    missing = [k for k in KEYS if k not in design]
    if missing:
        raise DesignError(f"design is missing key(s): {', '.join(missing)}")
    arrays = {}
    for key in KEYS:
        try:
            arr = np.asarray(design[key], dtype=float)
        except (TypeError, ValueError):
            raise DesignError(
                f"{key} = {design[key]!r} is not a number; valid range: {PARAMS[key].range_text}"
            ) from None
        if arr.ndim > 1:
            raise DesignError(f"{key} must be a scalar or a 1-D array, got shape {arr.shape}")
        arrays[key] = arr
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        lens = {k: a.shape[0] for k, a in arrays.items() if a.ndim == 1}
        raise DesignError(f"design arrays have different lengths: {lens}") from None
    n = shape[0] if shape else 1
    return {k: np.broadcast_to(a, (n,)).astype(float) for k, a in arrays.items()}, n


def validate(params: Mapping[str, np.ndarray]) -> None:
    """Check every value of a batch against its valid range.

    Parameters
    ----------
    params : mapping of str to ndarray, shape (N,)
        Every design key, as returned by :func:`as_batch`.

    Raises
    ------
    DesignError
        Naming the key, the first bad value (and its row, for N > 1) and the
        valid range. Body inertias must also satisfy the triangle inequality
        of principal moments of inertia.
    """
    n = len(next(iter(params.values())))
    for key, p in PARAMS.items():
        bad = ~p.ok(params[key])
        if bad.any():
            i = int(np.argmax(bad))
            row = f" (design {i})" if n > 1 else ""
            raise DesignError(
                f"{key} = {_fmt(params[key][i])}{row} is out of range; valid: {p.range_text}"
            )
    a, b, c = params["A_b0"], params["B_b0"], params["C_b0"]
    # Principal moments of a rigid body: each is at most the sum of the other two.
    tol = 1e-12 * (a + b + c)
    bad = (a > b + c + tol) | (b > a + c + tol) | (c > a + b + tol)
    if bad.any():
        i = int(np.argmax(bad))
        row = f" (design {i})" if n > 1 else ""
        raise DesignError(
            f"body inertias A_b0 = {a[i]:g}, B_b0 = {b[i]:g}, C_b0 = {c[i]:g}{row} are not "
            "physical; valid: each at most the sum of the other two"
        )
