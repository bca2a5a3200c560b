"""The sweep spec: base design, sampling and objectives; study files; batched evaluation of design columns."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ggopt.configs import ResolvedDesign, check_unique_sets, config_path, read_toml, resolve_design
from ggopt.core.errors import GGoptError
from ggopt.configs.documents import sweep_row_schema
from ggopt.core.analysis.evaluate import evaluate
from ggopt.core.objectives import compute, default_objectives, get_objective
from ggopt.core.spacecraft.linear import inertia_keys
from ggopt.core.spacecraft.params import GROUPS, check_group, suggest



from .errors import STUDY_KEYS, SweepError
from .sampling import DesignList, Grid, LatinHypercube, Sampling, _check_key, _check_swept_key, _check_value


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep: group, base design, sampling and objectives.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
    sampling : Grid, DesignList or LatinHypercube
    preset, start : str, optional
        As for ``ggopt modes`` (default preset: the group's own).
    sets : mapping key -> float, or sequence of (key, value) or "KEY=VALUE"
        Overrides of the base design; swept keys override them in turn.
    objectives : sequence of str, optional
        Names from the objective registry (case-insensitive); default
        :func:`ggopt.core.objectives.default_objectives` of the group.

    Attributes
    ----------
    base : ResolvedDesign
        The validated base design.
    objective_names : tuple of str
    columns : tuple of str
        The output columns: every design key (the description's order), then the objectives.
    n_designs : int

    Raises
    ------
    SweepError, DesignError, ObjectiveError, ConfigError, GroupError
        All GGoptError: the CLI prints one line and exits 2.
    """

    group: str
    sampling: Sampling
    preset: str | None = None
    start: str | None = None
    sets: tuple = ()
    objectives: tuple[str, ...] | None = None
    source: str | None = None
    base: ResolvedDesign = field(init=False, repr=False)
    objective_names: tuple[str, ...] = field(init=False)

    def __post_init__(self):
        check_group(self.group)
        object.__setattr__(self, "sets", tuple(self.sets.items() if isinstance(self.sets, Mapping) else self.sets))
        if not isinstance(self.sampling, (Grid, DesignList, LatinHypercube)):
            raise SweepError(f"sampling must be a Grid, DesignList or LatinHypercube, got {type(self.sampling).__name__}")
        base = resolve_design(self.group, self.preset, self.start, self.sets)
        object.__setattr__(self, "base", base)
        names = list(self.objectives) if self.objectives else default_objectives(self.group)
        canon = []
        for name in names:
            o = get_objective(str(name), self.group).name
            if o in canon:
                raise SweepError(f"objective '{o}' is given twice")
            canon.append(o)
        object.__setattr__(self, "objective_names", tuple(canon))
        option = {"grid": "--grid", "random": "--bounds", "list": "--list"}[self.sampling.kind]
        sc = base.spacecraft
        for key in self.sampling.keys:
            if option == "--list":  # a list may carry every key (a sweep's output read back)
                _check_key(key, "--list key", sc.parameters)
            else:
                _check_swept_key(key, self.group, option, sc)
        for key, (lo, hi) in self.sampling.ranges().items():
            for v in (lo, hi):
                _check_value(key, v, f"{option} {key}", sc.parameters)
        self._check_inertias()

    def _check_inertias(self) -> None:
        """Every design's body inertias are physical: checked at the box's worst corners."""
        ranges = self.sampling.ranges()
        for body in inertia_keys(self.base.spacecraft):
            lo = {k: ranges.get(k, (self.base.design[k],) * 2)[0] for k in body}
            hi = {k: ranges.get(k, (self.base.design[k],) * 2)[1] for k in body}
            for k in body:
                o1, o2 = (o for o in body if o != k)
                tol = 1e-12 * (hi[k] + lo[o1] + lo[o2])
                if hi[k] > lo[o1] + lo[o2] + tol:
                    raise SweepError(
                        f"the sweep reaches {k} = {hi[k]!r} with {o1} = {lo[o1]!r} and {o2} = {lo[o2]!r}: "
                        "body inertias not physical; valid: each at most the sum of the other two"
                    )

    def __repr__(self) -> str:
        if self.sampling.kind == "grid":
            what = "grid " + " x ".join(a.text for a in self.sampling.axes)
        else:
            what = f"{self.sampling.kind} of {', '.join(self.sampling.keys)}"
        return (f"SweepSpec({self.group!r}, {what}, {self.n_designs} designs, preset {self.base.preset!r}, "
                f"objectives {list(self.objective_names)})")

    # -- derived ------------------------------------------------------------
    @property
    def n_designs(self) -> int:
        return self.sampling.n

    @property
    def keys(self) -> tuple[str, ...]:
        """The design keys: those of the preset's spacecraft description."""
        return self.base.spacecraft.keys

    @property
    def columns(self) -> tuple[str, ...]:
        return self.keys + self.objective_names

    def row_schema(self) -> list[dict]:
        """Each output column's name, kind, unit and description (:func:`ggopt.configs.documents.sweep_row_schema`)."""
        return sweep_row_schema(self.group, self.objective_names, self.base.spacecraft)

    def design_columns(self, lo: int, hi: int) -> dict[str, np.ndarray]:
        """Every design key for rows ``lo <= i < hi``: (hi - lo,) float arrays."""
        n = hi - lo
        swept = self.sampling.columns(lo, hi)
        return {k: np.asarray(swept[k], dtype=float) if k in swept else np.full(n, self.base.design[k])
                for k in self.keys}

    def to_dict(self) -> dict:
        """The canonical description hashed into the sweep state."""
        return {
            "group": self.group,
            "preset": self.base.preset,
            "start": self.base.start,
            "base_design": {k: float(self.base.design[k]) for k in self.keys},
            "sampling": self.sampling.describe(),
            "objectives": list(self.objective_names),
            "columns": list(self.columns),
        }

    def digest(self) -> str:
        """SHA-256 of :meth:`to_dict` (canonical JSON)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()

    # -- studies ------------------------------------------------------------
    @classmethod
    def from_study(cls, data: Mapping, source: str = "study", base_dir: str | os.PathLike | None = None) -> "SweepSpec":
        """A spec from a study table (the TOML schema; see ``configs/studies``).

        Keys: ``description``, ``group`` (required), ``preset``, ``start``,
        ``set`` (list of "KEY=VALUE", or a table key = number), exactly one sampling -- ``grid`` (list
        of "KEY=START:STOP:NUM", slowest first), ``list`` (a CSV path,
        relative to ``base_dir``), or ``random`` (N) with ``seed`` and
        ``bounds`` (list of "KEY=LO:HI") -- and ``objectives`` (list).
        Unknown keys are an error naming them.
        """
        if not isinstance(data, Mapping):
            raise SweepError(f"{source}: a study must be a table")
        for key in data:
            if key not in STUDY_KEYS:
                raise SweepError(f"{source}: unknown key '{key}'{suggest(key, STUDY_KEYS)}; "
                                 f"valid: {', '.join(STUDY_KEYS)}")

        def strings(key):
            v = data.get(key, [])
            if isinstance(v, str):
                v = [v]
            if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                raise SweepError(f"{source}: '{key}' must be a list of strings")
            return v

        def text(key):
            v = data.get(key)
            if v is not None and not isinstance(v, str):
                raise SweepError(f"{source}: '{key}' must be a string, got {v!r}")
            return v

        group = text("group")
        if group is None:
            raise SweepError(f"{source}: 'group' is required; valid: {', '.join(GROUPS)}")
        kinds = [k for k in ("grid", "list", "random") if k in data]
        if len(kinds) != 1:
            raise SweepError(f"{source}: give exactly one sampling of grid, list, random; got "
                             f"{', '.join(kinds) if kinds else 'none'}")
        if kinds[0] != "random":
            for k in ("seed", "bounds"):
                if k in data:
                    raise SweepError(f"{source}: '{k}' belongs with 'random', not with '{kinds[0]}'")
        try:
            from ggopt.configs.spacecraft import description_table

            table = description_table(text("preset"))
            if kinds[0] == "grid":
                sampling = Grid.parse(strings("grid"), table)
            elif kinds[0] == "list":
                path = Path(text("list") or "")
                if base_dir is not None and not path.is_absolute():
                    path = Path(base_dir) / path
                sampling = DesignList.read(path, table)
            else:
                n, seed = data["random"], data.get("seed")
                if seed is None:
                    raise SweepError("'random' needs a 'seed' (an integer, for reproducibility)")
                sampling = LatinHypercube(n, seed, tuple(LatinHypercube.parse_bounds(b, table)
                                                         for b in strings("bounds")), table)
            sets = data.get("set")
            sets = tuple(sets.items()) if isinstance(sets, Mapping) else tuple(strings("set"))
            return cls(group, sampling, text("preset"), text("start"), sets,
                       tuple(strings("objectives")) or None, source)
        except GGoptError as exc:
            raise type(exc)(f"{source}: {exc}") from None


def study_names() -> list[str]:
    """Names of the studies shipped in ``ggopt/configs/studies``."""
    folder = config_path("studies")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")) if folder.is_dir() else []


def load_study(name_or_path: str | os.PathLike, **overrides) -> SweepSpec:
    """Load a study: a shipped name (``fig10``) or a path to a TOML file.

    Parameters
    ----------
    name_or_path : str or path
        A name of :func:`study_names`, or a TOML file (a ``list`` in it is
        relative to the file's folder).
    **overrides
        Replace keys of the study table before it is validated (``preset``,
        ``start``, ``objectives``; ``set`` is appended to the study's).
        None or empty values are ignored.

    Returns
    -------
    SweepSpec
    """
    names = study_names()
    text = str(name_or_path)
    shipped = [n for n in names if n.lower() == text.lower()]  # shipped names are case-insensitive
    if shipped and not Path(text).is_file():
        path = config_path("studies", f"{shipped[0]}.toml")
    else:
        path = Path(text)
        if path.is_dir():
            raise SweepError(f"--study '{text}' is a directory; valid: {', '.join(names)}, or a FILE.toml")
        if path.suffix != ".toml" and not path.exists():
            raise SweepError(f"unknown study '{text}'{suggest(text, names)}; valid: {', '.join(names)}, or a FILE.toml")
    data = dict(read_toml(path))
    own = data.get("set", [])
    if isinstance(own, list) and all(isinstance(x, str) for x in own):
        check_unique_sets(own, f"study {path.name}: set")
    for key, value in overrides.items():
        if value is None or value == () or value == []:
            continue
        if key == "set" and isinstance(data.get("set"), Mapping):  # a table: the overrides are typed too
            from ggopt.configs import parse_set

            data["set"] = {**data["set"], **dict(parse_set(x) if isinstance(x, str) else x for x in value)}
        elif key == "set":
            base = data.get("set", [])
            data["set"] = ([base] if isinstance(base, str) else list(base)) + list(value)
        else:
            data[key] = list(value) if isinstance(value, tuple) else value
    return SweepSpec.from_study(data, source=f"study {path.name}", base_dir=path.parent)


# --------------------------------------------------------------------------
# evaluation
# --------------------------------------------------------------------------

def evaluate_designs(group: str, design_columns: Mapping[str, object], objectives: Sequence[str] | None = None,
                     *, row_offset: int = 0, spacecraft) -> dict[str, np.ndarray]:
    """Evaluate N designs to output columns.

    Parameters
    ----------
    group : str
    design_columns : mapping of str to float or (N,) array
        Every design key.
    objectives : sequence of str, optional
        Registry names; default the group's default objectives.
    row_offset : int
        The first design's row in the sweep (for error messages).
    spacecraft : ggopt.core.spacecraft.description.Spacecraft
        The spacecraft description whose keys the columns hold (docs/spacecraft.md).

    Returns
    -------
    dict of str to ndarray, shape (N,)
        Every design key (the description's order), then each objective (float; ``stable``
        is 0/1, t_half inf for unstable designs).
    """
    ev = evaluate(group, design_columns, index_offset=row_offset, spacecraft=spacecraft)
    names = list(objectives) if objectives else default_objectives(group)
    values = compute(ev, names)
    out = {k: np.ascontiguousarray(ev.params[k], dtype=float) for k in spacecraft.keys}
    out.update({k: np.ascontiguousarray(v, dtype=float) for k, v in values.items()})
    return out


# --------------------------------------------------------------------------
