"""ggopt: design optimization of gravity-gradient satellites with damped, hinged booms.

After B. Etkin, "Dynamics of Gravity-Oriented Orbiting Systems with Application
to Passive Stabilization". The physics lives in :mod:`ggopt.core`
(docs/model.md). The public API, importable from ``ggopt`` itself::

    import ggopt
    ev = ggopt.evaluate("lateral", b_a=3.0)      # the rest from the preset
    ev.t_half()                                  # orbits, a float
    ggopt.evaluate("lateral", b_a=[2.0, 3.0]).t_half()   # arrays: a batch
    r = ggopt.optimize("lateral", start="A", max_iter=12)
    ggopt.sweep("lateral", {"b_a": (2, 4, 21)})  # columns, or a file with out=

Names load lazily (PEP 562), so ``import ggopt`` (and ``ggopt --help``)
imports neither scipy.optimize nor the optimizers.
"""

from __future__ import annotations

import importlib
import os
from typing import TYPE_CHECKING, Any, Mapping

__version__ = "0.1.0"

#: Public name -> the module that defines it (imported on first use).
_LAZY = {
    "Evaluation": "ggopt.core.analysis.evaluate",
    "Mode": "ggopt.core.analysis.evaluate",
    "Objective": "ggopt.core.objectives",
    "OBJECTIVES": "ggopt.core.objectives",
    "get_objective": "ggopt.core.objectives",
    "objectives_for": "ggopt.core.objectives",
    "GROUPS": "ggopt.core.spacecraft.params",
    "GGoptError": "ggopt.core.errors",
    "DesignError": "ggopt.core.errors",
    "ConfigError": "ggopt.core.errors",
    "ObjectiveError": "ggopt.core.errors",
    "GroupError": "ggopt.core.errors",
    "load_preset": "ggopt.configs",
    "load_start": "ggopt.configs",
    "preset_names": "ggopt.configs",
    "resolve_design": "ggopt.configs",
    "Problem": "ggopt.optimizers",
    "RobustProblem": "ggopt.optimizers",
    "Constraint": "ggopt.optimizers",
    "OptimizeError": "ggopt.optimizers",
    "OptimizeResult": "ggopt.optimizers",
    "minimize": "ggopt.optimizers",
    "method_names": "ggopt.optimizers",
    "SweepSpec": "ggopt.studies",
    "SweepResult": "ggopt.studies",
    "SweepError": "ggopt.studies",
    "Grid": "ggopt.studies",
    "GridAxis": "ggopt.studies",
    "LatinHypercube": "ggopt.studies",
    "DesignList": "ggopt.studies",
    "run_sweep": "ggopt.studies",
}

__all__ = sorted(["__version__", "evaluate", "optimize", "sweep", "objectives", *_LAZY])

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from ggopt.configs import load_preset, load_start, preset_names, resolve_design
    from ggopt.core.errors import ConfigError, DesignError, GGoptError, GroupError, ObjectiveError
    from ggopt.core.analysis.evaluate import Evaluation, Mode
    from ggopt.core.objectives import OBJECTIVES, Objective, get_objective, objectives_for
    from ggopt.core.spacecraft.params import GROUPS
    from ggopt.optimizers import (Constraint, OptimizeError, OptimizeResult, Problem, RobustProblem, method_names,
                                  minimize)
    from ggopt.studies import (DesignList, Grid, GridAxis, LatinHypercube, SweepError, SweepResult, SweepSpec,
                               run_sweep)


def __getattr__(name: str) -> Any:
    """Import a public name's module on first use (PEP 562)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'ggopt' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return list(__all__)


def objectives(group: str | None = None) -> list:
    """The objective registry, in order: every Objective, or those of ``group``.

    Parameters
    ----------
    group : str, optional
        ``"longitudinal"``, ``"lateral"`` or ``"three-axis"``.

    Returns
    -------
    list of Objective
        Each with its name, unit, sense, groups and continuous forms
        (docs/model.md section 5).
    """
    from ggopt.core.objectives import OBJECTIVES, objectives_for

    return list(OBJECTIVES.values()) if group is None else objectives_for(group)


def evaluate(group: str, design: Mapping[str, Any] | None = None, *, spacecraft=None, preset=None,
             vectors: bool = False, **overrides):
    """Evaluate designs of ``group``, the keys not given taken from a spacecraft's defaults.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
        The equations (docs/model.md section 3).
    design : mapping of str to float or (N,) array, optional
        Design keys (normalized units, docs/model.md section 4).
    spacecraft : str, Spacecraft or mapping, optional
        The spacecraft, which fills the missing keys: a paper preset (default:
        the group's own, ``etkin-lateral`` for lateral...), a shipped
        description (``damped-boom``), a FILE.toml, a Spacecraft or a
        description typed as a mapping (docs/spacecraft.md), as for :class:`Problem`.
    preset : optional
        The older name of ``spacecraft`` (the same; not both).
    vectors : bool
        Also compute mode shapes (for :meth:`Evaluation.modes`).
    **overrides : float or (N,) array
        Design keys, applied over ``design``, e.g. ``b_a=3.0``.

    Returns
    -------
    Evaluation
        When every value is a number, a *scalar* evaluation: ``t_half()``
        (orbits), ``period()``, ``max_real()`` (1/rad), ``stable()``... return
        Python scalars. With arrays of shape (N,) (scalars broadcast), N
        designs and (N,) results.

    Raises
    ------
    DesignError, ConfigError, GroupError
        An unknown key, a value out of range, an unknown preset or group.
    """
    if spacecraft is not None:
        from ggopt.configs import older_names

        preset = older_names(spacecraft, None, preset)[0]
    given = {**design, **overrides} if design else overrides
    if not vectors and given and (preset is None or type(preset) is str):
        # one design as Python numbers, the keys of an earlier call: its design space, no per-call checks
        hit = _SPACES.get((group, preset, tuple(given)))
        if hit is not None:
            row: list | None = [*given.values()]
            for v in row:
                if type(v) is not float:  # ints as floats (as the batch's arrays); anything else: below
                    ok = all(type(v) is float or type(v) is int for v in row)
                    row = [float(v) for v in row] if ok else None
                    break
            if row is not None:
                space, path, mtime = hit
                try:
                    fresh = os.stat(path).st_mtime == mtime  # the description file is unchanged
                except OSError:
                    fresh = False
                if fresh:
                    return space.evaluate_one(row)
    import numpy as np

    from ggopt.configs import spacecraft_of
    from ggopt.core.analysis.evaluate import evaluate as core_evaluate
    from ggopt.core.spacecraft.params import check_group

    check_group(group)
    sc = spacecraft_of(preset, group)
    scalar = all(np.ndim(v) == 0 for v in given.values())
    if not vectors and scalar and given and all(k in sc.parameters for k in given):
        try:
            row = [float(v) for v in given.values()]
        except (TypeError, ValueError):
            row = None  # not numbers: the full validation names the key
        if row is not None:  # a library call with the same keys: the design space validated once
            space = _design_space(group, sc, tuple(given))
            if preset is None or type(preset) is str:
                from ggopt.configs import DEFAULT_PRESETS
                from ggopt.configs.spacecraft import loaded_stamp

                stamp = loaded_stamp(preset or DEFAULT_PRESETS[group])
                if stamp is not None and stamp[2] is sc:
                    if len(_SPACES) >= 64:
                        _SPACES.clear()
                    _SPACES[(group, preset, tuple(given))] = (space, stamp[0], stamp[1])
            return space.evaluate_one(row)
    full: dict[str, Any] = sc.defaults
    full.update(given)
    return core_evaluate(group, full, spacecraft=sc, vectors=vectors, scalar=scalar)


#: (group, preset name or None, keys) -> the DesignSpace of ggopt.evaluate's last call with them.
_SPACES: dict = {}


def _design_space(group: str, spacecraft, keys: tuple):
    """The :class:`~ggopt.core.analysis.fastmodal.DesignSpace` of ``keys`` over a spacecraft's defaults (cached per description)."""
    from ggopt.core.analysis.fastmodal import DesignSpace
    from ggopt.core.spacecraft.description import derived

    return derived(spacecraft, ("design space", group, keys),
                   lambda sc: DesignSpace(sc, group, sc.defaults, keys))


def optimize(group: str, *, method: str = "steepest-descent", max_evals: int | None = None,
             max_iter: int | None = None, max_time: float | None = None, seed: int | None = None,
             history=None, callback=None, options: dict | None = None, tolerance=None, **problem):
    """Optimize a design of ``group``: :class:`Problem` then :func:`minimize`.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
        The equations (docs/model.md section 3).
    method : str
        ``steepest-descent`` (the paper's), ``epigraph``, ``global``, or
        ``nlopt:ALGORITHM`` (see :func:`method_names`).
    max_evals, max_iter : int, optional
        Budgets (design evaluations, iterations); default the method's.
    max_time : float, optional
        Seconds of wall time.
    seed : int, optional
        Seeds every random number of a stochastic method.
    history : path, optional
        Write every evaluation to this CSV file, atomically.
    callback : callable, optional
        As for :func:`ggopt.optimizers.minimize`.
    options : dict, optional
        Method options, e.g. ``{"step": 0.05}``.
    **problem
        The typed problem (:class:`Problem`): ``spacecraft`` (a Spacecraft, a
        description mapping, a shipped name or FILE.toml), ``design`` ({key: value},
        over its defaults and the start), ``start``, ``objective``, ``constraints``
        ([("forced_pitch", "<=", 2.5)]), ``free``, ``bounds``
        ({key: (lo, hi)}), ``ties`` ({follower: leader}).
    tolerance : float, mapping key -> float, or (float or None, mapping), optional
        Design to a tolerance: the problem wrapped in a :class:`RobustProblem`
        (each design's values the worst case over its tolerance box).

    Returns
    -------
    OptimizeResult
        ``design``, ``t_half`` (orbits), ``objective_value``, ``success``...;
        ``document()`` gives the JSON of ``ggopt optimize --format json``.
    """
    from ggopt.configs import older_names
    from ggopt.optimizers import OptimizeError, Problem, RobustProblem, minimize

    problem["spacecraft"], problem["design"] = older_names(problem.pop("spacecraft", None), problem.pop("design", None),
                                                           problem.pop("preset", None), problem.pop("sets", None),
                                                           OptimizeError)
    p = Problem(group, **problem)
    return minimize(p if tolerance is None else RobustProblem(p, tolerance), method, max_evals=max_evals,
                    max_iter=max_iter,
                    max_time=max_time, seed=seed, history=history, callback=callback, options=options)


def sweep(group: str, sampling, out=None, *, spacecraft=None, start: str | None = None,
          design: Mapping[str, float] | None = None, objectives=None, resume: bool = False,
          chunk_size: int | None = None, progress=None, preset=None, sets: Mapping[str, float] | None = None):
    """Evaluate a parameter study: in memory, or streamed to a CSV/Parquet file.

    Parameters
    ----------
    group : {"longitudinal", "lateral", "three-axis"}
        The equations (docs/model.md section 3).
    sampling : mapping key -> (start, stop, num), or Grid, DesignList, LatinHypercube
        A mapping is a full-factorial grid of ``numpy.linspace(start, stop,
        num)`` axes, the first key slowest (last fastest).
    out : path, optional
        ``.csv`` or ``.parquet``: the rows are written there, atomically and
        resumably (:func:`run_sweep`). Without it, the columns are returned.
    spacecraft : str or Spacecraft, optional
        The spacecraft (default: the group's own paper preset), as for :func:`evaluate`.
    start : str, optional
        A start point or file laid over its defaults.
    design : mapping key -> float, optional
        Overrides of the base design.
    preset, sets : optional
        The older names of ``spacecraft`` and ``design`` (the same; not both).
    objectives : sequence of str, optional
        Registry names; default t_half, period, stable (and forced_pitch).
    resume, chunk_size, progress
        As for :func:`ggopt.studies.run_sweep` (with ``out`` only).

    Returns
    -------
    dict of str to ndarray, or SweepResult
        Without ``out``: every design key (the description's order), then each objective,
        (N,) arrays. With ``out``: what was written.
    """
    import numpy as np

    from ggopt.studies import DEFAULT_CHUNK_SIZE, Grid, GridAxis, SweepError, SweepSpec, evaluate_designs, run_sweep

    if isinstance(sampling, Mapping):
        axes = []
        for key, axis in sampling.items():
            if isinstance(axis, str) or np.ndim(axis) != 1 or len(axis) != 3:
                raise SweepError(f"sampling[{key!r}] = {axis!r} is not (start, stop, num)")
            axes.append(GridAxis(key, float(axis[0]), float(axis[1]), axis[2]))
        sampling = Grid(tuple(axes))
    from ggopt.configs import older_names

    preset, sets = older_names(spacecraft, design, preset, sets, SweepError)
    spec = SweepSpec(group, sampling, preset, start, tuple((sets or {}).items()),
                     tuple(objectives) if objectives else None)
    if out is not None:
        return run_sweep(spec, out, resume=resume, chunk_size=chunk_size, progress=progress)
    step = int(chunk_size or DEFAULT_CHUNK_SIZE)
    parts = [evaluate_designs(group, spec.design_columns(lo, min(spec.n_designs, lo + step)),
                              spec.objective_names, row_offset=lo, spacecraft=spec.base.spacecraft)
             for lo in range(0, spec.n_designs, step)]
    return {k: np.concatenate([p[k] for p in parts]) for k in spec.columns}
