"""Reproduce the paper's results: Figs. 4-10, the optimization and a report.

Every number here is computed from the model (:mod:`ggopt.core`), never typed
in; the only literals are the paper's own quoted values (:data:`PAPER`), the
grids and the designs the paper names. The figures are drawn with matplotlib's
Agg canvas directly (no pyplot, no global backend switch), and every file is
written atomically: a temporary sibling, then :func:`os.replace`.

Library use::

    from ggopt.reproduce import reproduce
    result = reproduce("out/", quick=True)
    result.files          # every path written
    result.rows           # the report's rows (ReportRow)

Times are in orbits, eigenvalues per radian of orbit angle (MODEL.md 1).
"""

from __future__ import annotations

import csv
import io
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ggopt.configs import load_start, resolve_design
from ggopt.core import evaluate
from ggopt.core.errors import GGoptError
from ggopt.files import ensure_dir, write_bytes_atomic, write_text_atomic

__all__ = [
    "ReproduceError",
    "Grids",
    "QUICK",
    "FULL",
    "PAPER",
    "ReportRow",
    "ReproduceResult",
    "OptimizationPath",
    "fig4_modes",
    "fig5_data",
    "fig6_data",
    "fig7_data",
    "fig7b_data",
    "resonances",
    "rigid_resonance",
    "fig89_data",
    "fig10_data",
    "headline",
    "figure_facts",
    "optimization_data",
    "report_rows",
    "report_markdown",
    "spread",
    "plot_fig4",
    "plot_fig5",
    "plot_fig6",
    "plot_fig7",
    "plot_fig8",
    "plot_fig9",
    "plot_fig10",
    "plot_optimization",
    "reproduce",
]


class ReproduceError(GGoptError, ValueError):
    """The output folder cannot be used, or an option is invalid."""


# ---------------------------------------------------------------------------
# Grids and the paper's quoted values
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Grids:
    """The sampling of each figure.

    Attributes
    ----------
    gamma1 : ndarray
        Hinge pitch damping gamma1 (Gamma_1/B_b) of Figs. 5-7.
    b_a : tuple of float
        The b/a curves of Figs. 5-7.
    gamma2 : ndarray
        Hinge roll damping gamma2 (Gamma_2/A_b0) of Figs. 8-9.
    lateral_cases : tuple of (b_a, bp_a)
        The curves of Figs. 8-9 (i_hat 0).
    i_hat : ndarray
        Coupler inertia I/A_b0 of Fig. 10.
    global_evals : int
        Evaluation budget of the global optimization in ``optimization.png``.
    """

    gamma1: np.ndarray
    b_a: tuple[float, ...]
    gamma2: np.ndarray
    lateral_cases: tuple[tuple[float, float], ...]
    i_hat: np.ndarray
    global_evals: int


_B_A = (3.0, 4.0, 5.0, 7.0)
_LATERAL_CASES = ((3.0, 2.5), (2.5, 2.5), (3.5, 2.5), (3.0, 2.0), (3.0, 3.0))

#: Fine grids for ``ggopt reproduce``.
FULL = Grids(
    gamma1=np.linspace(0.01, 2.0, 400),
    b_a=_B_A,
    gamma2=np.linspace(0.05, 3.0, 400),
    lateral_cases=_LATERAL_CASES,
    i_hat=np.linspace(0.0, 0.3, 301),
    global_evals=40000,  # the global method's own default budget, as ``ggopt optimize --method global``
)

#: Coarse grids for ``ggopt reproduce --quick`` (the test suite).
QUICK = Grids(
    gamma1=np.linspace(0.01, 2.0, 100),
    b_a=_B_A,
    gamma2=np.linspace(0.05, 3.0, 100),
    lateral_cases=_LATERAL_CASES,
    i_hat=np.linspace(0.0, 0.3, 61),
    global_evals=2000,
)

#: What the paper states (the only typed-in results), with where it says so.
PAPER = {
    "one_third": (1.0 / 3.0, '"as little as 1/3 orbit when Gamma1 = 0.4 and b/a = 5.0" (Fig. 5)'),
    "one_eighth": (1.0 / 8.0, '"would damp to 1/8 of its initial amplitude in one orbit"'),
    "ratio": (0.645, '"|theta0/alpha0| = 0.645" (Fig. 6)'),
    "jump": (0.4, '"the jump at Gamma1 = 0.4" (Fig. 6)'),
    "two_e": (2.0, '"the best performance is about theta0 = 2e" (Fig. 7)'),
    "lateral_best": (1.35, '"about 1.35 orbits to half-amplitude when b/a = 3.0 and b\'/a = 2.5" (Figs. 8-9)'),
    "lateral_period": ((1.5, 2.0), '"the period is about 1 1/2 to 2 orbits" (Figs. 8-9)'),
    "coupler": ((1.35, 0.5), '"t_1/2 is reduced by it from 1.35 to less than 0.5" (Fig. 10)'),
    "optimum": (0.28, '"after 12 iterations: 0.28, Gamma2 0.637, b/a 3.32, b\'/a 3.09, I 0.218"'),
    "abstract": (0.3, '"damping to half-amplitude in times of the order of 0.3 orbit is possible in either system"'),
}

# The designs the paper names (Figs. 5-6; 8-10; the optimum: configs/starts).
_FIG5 = {"b_a": 5.0, "gamma1": 0.4}
_LATERAL = {"b_a": 3.0, "bp_a": 2.5, "gamma2": 0.73}


def _design(group: str, start: str | None = None, **sets) -> dict[str, float]:
    return resolve_design(group, None, start, sets.items()).design


def _with(base: dict, **arrays) -> dict:
    d = dict(base)
    d.update(arrays)
    return d


def _csv(headers: Sequence[str], rows) -> str:
    """CSV with round-trip floats; inf as ``inf``, missing as empty."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(headers)
    for r in rows:
        out = []
        for v in r:
            if v is None:
                out.append("")
            elif isinstance(v, (bool, np.bool_)):
                out.append(str(bool(v)).lower())
            elif isinstance(v, (float, np.floating)):
                x = float(v)
                out.append("" if math.isnan(x) else repr(x))
            else:
                out.append(v)
        w.writerow(out)
    return buf.getvalue()


def _columns_csv(cols: dict[str, np.ndarray]) -> str:
    names = list(cols)
    n = len(next(iter(cols.values())))
    return _csv(names, ([cols[k][i] for k in names] for i in range(n)))


# ---------------------------------------------------------------------------
# The data of each figure (pure: arrays in, arrays out)
# ---------------------------------------------------------------------------


def _least_damped_block(ev, symmetry: str, vectors: bool = False):
    """Eigenvalue (and shape) of the least-damped root of one block per design."""
    (block,) = [b for g in ev.groups for b in g.blocks if b.symmetry == symmetry]
    s = block.eigenvalues
    i = np.argmax(np.real(s) + 1e-12 * np.abs(np.imag(s)) * (np.imag(s) > 0), axis=1)
    rows = np.arange(s.shape[0])
    top = s[rows, i]
    top = np.real(top) + 1j * np.abs(np.imag(top))
    if not vectors:
        return top, None
    return top, block.shapes[rows, i, :]


def fig4_modes():
    """The characteristic longitudinal modes of the Fig. 5 design (b_a 5, gamma1 0.4).

    Returns
    -------
    design : dict of str to float
    modes : list of :class:`ggopt.core.evaluate.Mode`, least damped first, with shapes
    """
    design = _design("longitudinal", "fig5")
    ev = evaluate("longitudinal", design, vectors=True)
    return design, ev.modes(0)


def fig5_data(grids: Grids) -> dict[str, np.ndarray]:
    """t_half (orbits) of the least-damped antisymmetric and symmetric longitudinal modes.

    Returns columns ``b_a, gamma1, t_half_antisymmetric, t_half_symmetric``,
    one row per (b_a, gamma1), gamma1 fastest.

    Parameters
    ----------
    grids : Grids
        The sampling: ``FULL``, or ``QUICK`` for --quick.
    """
    base = _design("longitudinal")
    b, g = np.meshgrid(np.asarray(grids.b_a), grids.gamma1, indexing="ij")
    ev = evaluate("longitudinal", _with(base, b_a=b.ravel(), gamma1=g.ravel()))
    return {
        "b_a": b.ravel(),
        "gamma1": g.ravel(),
        "t_half_antisymmetric": ev.t_half(symmetry="antisymmetric"),
        "t_half_symmetric": ev.t_half(symmetry="symmetric"),
    }


def fig6_data(grids: Grids) -> dict[str, np.ndarray]:
    """Period (orbits) and shape ratio |theta0/alpha0| of the least-damped antisymmetric mode.

    Returns columns ``b_a, gamma1, period_antisymmetric, t_half_antisymmetric,
    theta_over_alpha``; the period is inf where that mode is aperiodic.

    Parameters
    ----------
    grids : Grids
        The sampling: ``FULL``, or ``QUICK`` for --quick.
    """
    base = _design("longitudinal")
    b, g = np.meshgrid(np.asarray(grids.b_a), grids.gamma1, indexing="ij")
    ev = evaluate("longitudinal", _with(base, b_a=b.ravel(), gamma1=g.ravel()), vectors=True)
    s, shape = _least_damped_block(ev, "antisymmetric", vectors=True)
    coords = ev.groups[0].coords
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(shape[:, coords.index("theta")]) / np.abs(shape[:, coords.index("alpha")])
    return {
        "b_a": b.ravel(),
        "gamma1": g.ravel(),
        "period_antisymmetric": ev.period(symmetry="antisymmetric"),
        "t_half_antisymmetric": ev.t_half(symmetry="antisymmetric"),
        "theta_over_alpha": ratio,
    }


def fig7_data(grids: Grids) -> dict[str, np.ndarray]:
    """Forced pitch |theta0|/e (rad per unit eccentricity) against gamma1.

    Returns columns ``b_a, gamma1, forced_pitch, period_antisymmetric``
    (inf forced pitch where pitch is not asymptotically stable).

    Parameters
    ----------
    grids : Grids
        The sampling: ``FULL``, or ``QUICK`` for --quick.
    """
    base = _design("longitudinal")
    b, g = np.meshgrid(np.asarray(grids.b_a), grids.gamma1, indexing="ij")
    ev = evaluate("longitudinal", _with(base, b_a=b.ravel(), gamma1=g.ravel()))
    return {
        "b_a": b.ravel(),
        "gamma1": g.ravel(),
        "forced_pitch": ev.forced_pitch(),
        "period_antisymmetric": ev.period(symmetry="antisymmetric"),
    }


def fig89_data(grids: Grids) -> dict[str, np.ndarray]:
    """Period and t_half (orbits) of the least-damped lateral modes against gamma2, i_hat 0.

    Returns columns ``b_a, bp_a, gamma2`` and, for each of ``antisymmetric``
    and ``symmetric``, ``period_*`` and ``t_half_*``.

    Parameters
    ----------
    grids : Grids
        The sampling: ``FULL``, or ``QUICK`` for --quick.
    """
    base = _design("lateral")
    cases = np.asarray(grids.lateral_cases, dtype=float)
    nc, ng = len(cases), len(grids.gamma2)
    b = np.repeat(cases[:, 0], ng)
    bp = np.repeat(cases[:, 1], ng)
    g = np.tile(grids.gamma2, nc)
    ev = evaluate("lateral", _with(base, b_a=b, bp_a=bp, gamma2=g, i_hat=0.0))
    out = {"b_a": b, "bp_a": bp, "gamma2": g}
    for sym in ("antisymmetric", "symmetric"):
        out[f"period_{sym}"] = ev.period(symmetry=sym)
        out[f"t_half_{sym}"] = ev.t_half(symmetry=sym)
    return out


def fig10_data(grids: Grids) -> dict[str, np.ndarray]:
    """t_half and period (orbits) of the least-damped lateral mode against i_hat.

    b_a 3, bp_a 2.5, gamma2 0.73. Returns columns ``i_hat, t_half, period,
    stable`` (t_half inf where unstable).

    Parameters
    ----------
    grids : Grids
        The sampling: ``FULL``, or ``QUICK`` for --quick.
    """
    base = _design("lateral", **_LATERAL)
    ev = evaluate("lateral", _with(base, i_hat=grids.i_hat))
    return {"i_hat": np.asarray(grids.i_hat, float), "t_half": ev.t_half(),
            "period": ev.period(), "stable": ev.stable()}


# ---------------------------------------------------------------------------
# Headline numbers, refined past the grids
# ---------------------------------------------------------------------------


def _scalar(group: str, design: dict, func) -> float:
    return float(func(evaluate(group, design))[0])


def _antisym_roots(design: dict, gamma1: float) -> np.ndarray:
    """The oscillatory antisymmetric pitch roots (Im > 0), sorted by frequency."""
    ev = evaluate("longitudinal", _with(design, gamma1=gamma1))
    s = ev.eigenvalues(group="longitudinal", symmetry="antisymmetric")[0]
    s = s[np.imag(s) > 0]
    return s[np.argsort(np.imag(s))]


def headline() -> dict[str, float]:
    """Every number the report compares with the paper, computed.

    Returns
    -------
    dict of str to float
        Orbits for times and periods; rad per unit e for the forced pitch.
    """
    h: dict[str, float] = {}
    lon = _design("longitudinal", "fig5")
    ev = evaluate("longitudinal", lon, vectors=True)
    h["fig5_t_half"] = float(ev.t_half(symmetry="antisymmetric")[0])
    h["fig5_t_half_symmetric"] = float(ev.t_half(symmetry="symmetric")[0])
    h["fig5_amplitude_after_one_orbit"] = 2.0 ** (-1.0 / h["fig5_t_half"])
    antis = [m for m in ev.modes(0) if m.symmetry == "antisymmetric"]
    anti = antis[0]
    h["fig5_t_half_other"] = antis[1].t_half_orbits
    h["fig5_ratio"] = abs(anti.shape["theta"]) / abs(anti.shape["alpha"])
    h["fig5_period"] = anti.period_orbits

    ta = lambda g: _scalar("longitudinal", _with(lon, gamma1=g), lambda e: e.t_half(symmetry="antisymmetric"))
    best = minimize_scalar(ta, bounds=(0.2, 0.7), method="bounded", options={"xatol": 1e-6})
    h["fig5_min_t_half"], h["fig5_min_gamma1"] = float(best.fun), float(best.x)

    # The jump of Fig. 6: where the two oscillatory antisymmetric dampings cross.
    cross = lambda g: float(np.diff(np.real(_antisym_roots(lon, g)))[0])
    h["jump_gamma1"] = float(brentq(cross, 0.2, 0.7, xtol=1e-10))
    lo, hi = _antisym_roots(lon, h["jump_gamma1"] - 1e-3), _antisym_roots(lon, h["jump_gamma1"] + 1e-3)
    # The least-damped root on each side of the crossing: a different mode, hence the jump.
    pick = lambda s: s[np.argmax(np.real(s))]
    h["jump_period_below"] = float(1.0 / abs(pick(lo).imag))
    h["jump_period_above"] = float(1.0 / abs(pick(hi).imag))

    fp = lambda d: _scalar("longitudinal", d, lambda e: e.forced_pitch())
    h["forced_5_04"] = fp(lon)
    h["forced_4_01"] = fp(_design("longitudinal", b_a=4.0, gamma1=0.1))
    h["forced_7_10"] = fp(_design("longitudinal", b_a=7.0, gamma1=1.0))

    lat0 = _design("lateral", **_LATERAL)
    th = lambda g: _scalar("lateral", _with(lat0, gamma2=g), lambda e: e.t_half())
    best = minimize_scalar(th, bounds=(0.4, 1.2), method="bounded", options={"xatol": 1e-7})
    h["lateral_best_t_half"], h["lateral_best_gamma2"] = float(best.fun), float(best.x)
    h["lateral_best_period"] = _scalar("lateral", _with(lat0, gamma2=best.x), lambda e: e.period())

    h["coupler_t_half_0"] = _scalar("lateral", lat0, lambda e: e.t_half())
    ti = lambda i: _scalar("lateral", _with(lat0, i_hat=i), lambda e: e.t_half())
    best = minimize_scalar(ti, bounds=(0.1, 0.22), method="bounded", options={"xatol": 1e-7})
    h["coupler_min_t_half"], h["coupler_min_i_hat"] = float(best.fun), float(best.x)
    a = _design("lateral", "A")
    h["A_t_half"] = _scalar("lateral", a, lambda e: e.t_half())
    h["A_i_hat"] = a["i_hat"]
    opt = _design("lateral", "paper-optimum")
    h["optimum_t_half"] = _scalar("lateral", opt, lambda e: e.t_half())
    # Could rounding to the printed digits explain 0.28? t_half at the corners of the rounding box.
    printed = load_start("paper-optimum").design
    half = {k: 0.5 * 10.0 ** -len(repr(v).partition(".")[2]) for k, v in printed.items()}
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * len(half), indexing="ij")).reshape(len(half), -1)
    box = _with(opt, **{k: opt[k] + corners[j] * half[k] for j, k in enumerate(half)})
    th_box = evaluate("lateral", box).t_half()
    h["optimum_round_min"], h["optimum_round_max"] = float(th_box.min()), float(th_box.max())
    return h


def figure_facts(d5: dict, d7: dict, d89: dict) -> dict:
    """Facts the discussion quotes from the figures' data (grid values, not refined).

    Parameters
    ----------
    d5, d7, d89 : dict
        The columns of :func:`fig5_data`, :func:`fig7_data` and :func:`fig89_data`.

    Returns
    -------
    dict
        ``fig5_best`` (t_half, b_a, gamma1) of the fastest antisymmetric pitch
        mode on the grid; ``fig7_min`` (|theta0|/e, b_a, gamma1), the smallest
        forced pitch on the grid; ``rigid_limit`` (b_a, 2/(3 sigma_p - 1)) at
        the largest b_a of Fig. 7; ``fig9_best`` (t_half, b_a, bp_a, gamma2).
    """
    from ggopt.core import as_batch, inertias

    i = int(np.argmin(d5["t_half_antisymmetric"]))
    out = {"fig5_best": (float(d5["t_half_antisymmetric"][i]), float(d5["b_a"][i]), float(d5["gamma1"][i]))}
    j = int(np.argmin(d7["forced_pitch"]))
    out["fig7_min"] = (float(d7["forced_pitch"][j]), float(d7["b_a"][j]), float(d7["gamma1"][j]))
    b = float(np.max(d7["b_a"]))
    c = inertias(as_batch(_with(_design("longitudinal"), b_a=b))[0])
    out["rigid_limit"] = (b, float(2.0 / (3.0 * c.B4[0] / c.B[0] - 1.0)))
    k = int(np.argmin(d89["t_half_antisymmetric"]))
    out["fig9_best"] = (float(d89["t_half_antisymmetric"][k]), float(d89["b_a"][k]), float(d89["bp_a"][k]),
                        float(d89["gamma2"][k]))
    return out


# ---------------------------------------------------------------------------
# The optimization (through ggopt.optimizers when it is installed)
# ---------------------------------------------------------------------------


@dataclass
class OptimizationPath:
    """The steepest-descent path from A and the global optimum.

    Attributes
    ----------
    available : bool
        False when :mod:`ggopt.optimizers` cannot run it; ``message`` says why.
    iterations : list of dict
        Per iteration (0 = A): ``iteration``, ``t_half`` and the free keys.
    descent_t_half : float
        t_half (orbits) after the last iteration.
    descent_design, global_design : dict of str to float
    global_t_half : float
    message : str
    """

    available: bool
    iterations: list[dict] = field(default_factory=list)
    descent_t_half: float = math.nan
    descent_design: dict = field(default_factory=dict)
    global_t_half: float = math.nan
    global_design: dict = field(default_factory=dict)
    message: str = ""


FREE = ("b_a", "bp_a", "gamma2", "i_hat")


def optimization_data(grids: Grids, seed: int = 0) -> OptimizationPath:
    """Run the paper's steepest descent from A (12 iterations) and the global strategy.

    Both through the library API of :mod:`ggopt.optimizers`: lateral group,
    etkin-lateral preset, start A (reconstructed), free keys b_a, bp_a,
    gamma2, i_hat within the default bounds, objective t_half. The global
    run has ``grids.global_evals`` evaluations and the given seed. When that
    package cannot be imported the path is returned with ``available`` False.
    """
    try:
        from ggopt.optimizers import Problem, minimize
    except ImportError as exc:
        return OptimizationPath(False, message=f"ggopt.optimizers cannot be imported ({exc})")

    def problem():
        return Problem("lateral", start="A", free=FREE)

    sd = minimize(problem(), "steepest-descent", max_iter=12)
    iterations = [{"iteration": 0, "t_half": float(sd.start["t_half_orbits"]),
                   **{k: float(sd.start["design"][k]) for k in FREE}}]
    for rec in sd.path:
        iterations.append({"iteration": int(rec["iteration"]), "t_half": float(rec["t_half_orbits"]),
                           **{k: float(rec["design"][k]) for k in FREE}})
    gl = minimize(problem(), "global", max_evals=grids.global_evals, seed=seed)
    return OptimizationPath(
        True, iterations, float(sd.t_half), dict(sd.design), float(gl.t_half), dict(gl.design),
        f"steepest descent: {sd.message}; global: {gl.message} (seed {gl.seed})",
    )


# ---------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ReportRow:
    """One row of ``report.md``.

    Attributes
    ----------
    key : str
        A stable identifier (tests and scripts use it).
    quantity : str
    paper : str
        The paper's value, as it says it.
    computed : float
        The model's value (orbits, or rad per unit e for forced pitch).
    computed_text : str
    difference : str
        computed - paper where the paper gives one number; else whether the
        paper's statement holds.
    where : str
        The paper's words.
    """

    key: str
    quantity: str
    paper: str
    computed: float
    computed_text: str
    difference: str
    where: str


def _label(start: str) -> str:
    """A start point's lateral free keys as text, from its file: ``b_a 3, bp_a 2.5, ...``."""
    d = load_start(start).design
    return ", ".join(f"{k} {d[k]:g}" for k in FREE if k in d)


def _diff(computed: float, paper: float) -> str:
    d = computed - paper
    return f"{d:+.4f} ({100.0 * d / paper:+.1f} %)"


def report_rows(h: dict[str, float], opt: OptimizationPath) -> list[ReportRow]:
    """The report's table: every number the paper quotes against the model's.

    Parameters
    ----------
    h : dict
        The headline numbers computed from the model.
    opt : OptimizationPath
        The steepest descent from A and the global optimum.
    """
    P = {k: v[0] for k, v in PAPER.items()}
    W = {k: v[1] for k, v in PAPER.items()}
    rows = [
        ReportRow("one_third", "t_half of the least-damped antisymmetric pitch mode, b_a 5, gamma1 0.4 [orbits]",
                  "1/3", h["fig5_t_half"], f"{h['fig5_t_half']:.4f}", _diff(h["fig5_t_half"], P["one_third"]),
                  W["one_third"]),
        ReportRow("one_third_min", "the same, minimized over gamma1 at b_a 5 [orbits]",
                  "1/3", h["fig5_min_t_half"],
                  f"{h['fig5_min_t_half']:.4f} at gamma1 {h['fig5_min_gamma1']:.4f}",
                  _diff(h["fig5_min_t_half"], P["one_third"]), W["one_third"]),
        ReportRow("one_eighth", "amplitude left after one orbit by that mode, 2^(-1/t_half)",
                  "1/8", h["fig5_amplitude_after_one_orbit"], f"{h['fig5_amplitude_after_one_orbit']:.4f}",
                  _diff(h["fig5_amplitude_after_one_orbit"], P["one_eighth"]), W["one_eighth"]),
        ReportRow("ratio", "its modal ratio |theta0/alpha0|, b_a 5, gamma1 0.4",
                  "0.645", h["fig5_ratio"], f"{h['fig5_ratio']:.4f}", _diff(h["fig5_ratio"], P["ratio"]),
                  W["ratio"]),
        ReportRow("jump", "gamma1 of the period jump, b_a 5 (the two antisymmetric dampings cross)",
                  "0.4", h["jump_gamma1"],
                  f"{h['jump_gamma1']:.4f} (period {h['jump_period_below']:.4f} -> {h['jump_period_above']:.4f})",
                  _diff(h["jump_gamma1"], P["jump"]), W["jump"]),
        ReportRow("two_e", "forced pitch |theta0|/e, b_a 7, gamma1 1.0 [rad per unit e]",
                  "about 2", h["forced_7_10"], f"{h['forced_7_10']:.4f}", _diff(h["forced_7_10"], P["two_e"]),
                  W["two_e"]),
        ReportRow("two_e_b5", "forced pitch |theta0|/e, b_a 5, gamma1 0.4 (the Fig. 5 design) [rad per unit e]",
                  "about 2 at best", h["forced_5_04"], f"{h['forced_5_04']:.4f}",
                  "- (the paper's 2 is its best design, not this one)", W["two_e"]),
        ReportRow("resonance", "forced pitch |theta0|/e near a resonance, b_a 4, gamma1 0.1 [rad per unit e]",
                  "resonance (Fig. 7)", h["forced_4_01"], f"{h['forced_4_01']:.3f}", "-", "Fig. 7"),
        ReportRow("lateral_best", "best lateral t_half over gamma2, i_hat 0, b_a 3, bp_a 2.5 [orbits]",
                  "about 1.35", h["lateral_best_t_half"],
                  f"{h['lateral_best_t_half']:.4f} at gamma2 {h['lateral_best_gamma2']:.4f}",
                  _diff(h["lateral_best_t_half"], P["lateral_best"]), W["lateral_best"]),
        ReportRow("lateral_period", "period of that least-damped lateral mode [orbits]",
                  "1.5 to 2", h["lateral_best_period"], f"{h['lateral_best_period']:.4f}",
                  "inside" if P["lateral_period"][0] <= h["lateral_best_period"] <= P["lateral_period"][1]
                  else "outside", W["lateral_period"]),
        ReportRow("coupler_0", "Fig. 10 at i_hat 0 (b_a 3, bp_a 2.5, gamma2 0.73) [orbits]",
                  "1.35", h["coupler_t_half_0"], f"{h['coupler_t_half_0']:.4f}",
                  _diff(h["coupler_t_half_0"], P["coupler"][0]), W["coupler"]),
        ReportRow("coupler_min", "Fig. 10, minimum over i_hat [orbits]",
                  "less than 0.5", h["coupler_min_t_half"],
                  f"{h['coupler_min_t_half']:.4f} at i_hat {h['coupler_min_i_hat']:.4f}",
                  "holds" if h["coupler_min_t_half"] < P["coupler"][1] else "does not hold", W["coupler"]),
        ReportRow("A", f"point A (reconstructed: {_label('A')}) [orbits]",
                  "not printed", h["A_t_half"], f"{h['A_t_half']:.4f}", "-", "the start of the optimization"),
        ReportRow("optimum", f"the paper's optimum evaluated: {_label('paper-optimum')} [orbits]",
                  "0.28", h["optimum_t_half"], f"{h['optimum_t_half']:.4f}", _diff(h["optimum_t_half"], P["optimum"]),
                  W["optimum"]),
    ]
    if opt.available:
        d, g = opt.descent_design, opt.global_design
        rows.append(ReportRow(
            "descent", "steepest descent from A, 12 iterations (ggopt) [orbits]", "0.28", opt.descent_t_half,
            f"{opt.descent_t_half:.4f} at " + ", ".join(f"{k} {d[k]:.4g}" for k in FREE),
            _diff(opt.descent_t_half, P["optimum"]), W["optimum"]))
        rows.append(ReportRow(
            "global", "global optimum within the default bounds (ggopt) [orbits]", "0.28", opt.global_t_half,
            f"{opt.global_t_half:.4f} at " + ", ".join(f"{k} {g[k]:.4g}" for k in FREE),
            _diff(opt.global_t_half, P["optimum"]), "the paper gives no global optimum"))
    best_sep = min(h["fig5_t_half"], h["optimum_t_half"])
    rows.append(ReportRow(
        "abstract", "the better of pitch (b_a 5, gamma1 0.4) and roll-yaw (the paper's optimum) [orbits]",
        "of the order of 0.3", best_sep,
        f"{h['fig5_t_half']:.4f} (pitch), {h['optimum_t_half']:.4f} (roll-yaw)",
        _diff(best_sep, P["abstract"]), W["abstract"]))
    return rows


def spread(design: Mapping, k: int = 3) -> float:
    """Relative spread of Re s over the ``k`` least-damped lateral modes (pairs): 0 where they coalesce.

    Parameters
    ----------
    design : mapping
        A full lateral design (every key).
    k : int
        How many least-damped modes (one per pair) to compare.
    """
    re = [m.eigenvalue.real for m in evaluate("lateral", dict(design)).modes(0)[:k]]
    return float((max(re) - min(re)) / abs(max(re)))


def report_markdown(rows: list[ReportRow], h: dict[str, float], opt: OptimizationPath,
                    quick: bool, elapsed: float) -> str:
    """The text of ``report.md``: the table and a short discussion of each difference.

    Parameters
    ----------
    rows : list of ReportRow
        From :func:`report_rows`.
    h : dict
        The headline numbers.
    opt : OptimizationPath
        The optimization, for its discussion.
    quick : bool
        Whether the coarse grids were used (said in the report).
    elapsed : float
        Seconds the run took.
    """
    esc = lambda s: s.replace("|", "\\|")
    lines = [
        "# ggopt reproduce: Etkin's results against the model",
        "",
        "Every computed value below comes from the model of MODEL.md (times in orbits); only the",
        "paper's column is quoted. Point A is not printed in the paper: it is reconstructed as the",
        "minimum of the Fig. 10 curve.",
        "",
        "| quantity | paper | computed | difference |",
        "|---|---|---|---|",
    ]
    lines += [f"| {esc(x.quantity)} | {esc(x.paper)} | {esc(x.computed_text)} | {esc(x.difference)} |" for x in rows]
    lines += ["", "## Discussion", ""]
    lines.append(
        f"- **1/3 orbit.** The least-damped antisymmetric pitch mode at b_a 5, gamma1 0.4 halves in "
        f"{h['fig5_t_half']:.4f} orbits, {100 * (h['fig5_t_half'] * 3 - 1):+.1f} % from 1/3; the minimum over gamma1 "
        f"at b_a 5 is {h['fig5_min_t_half']:.4f} at gamma1 {h['fig5_min_gamma1']:.3f}. The paper reads its value off "
        "a graph, and \"as little as 1/3\" is a rounded reading. In one orbit the mode keeps "
        f"{h['fig5_amplitude_after_one_orbit']:.3f} of its amplitude, close to the paper's 1/8 = 0.125 "
        "(which is exactly 2^-3, i.e. t_half = 1/3). Over the curves of Fig. 5 here the fastest antisymmetric "
        f"mode is {h['fig5_best'][0]:.4f} orbits at b_a {h['fig5_best'][1]:g}, gamma1 {h['fig5_best'][2]:.3f} "
        "(grid value): shorter rods than the paper's quoted b_a 5 damp faster in this model.")
    lines.append(
        f"- **0.645.** The modal ratio |theta0/alpha0| computes to {h['fig5_ratio']:.4f}; the difference, "
        f"{h['fig5_ratio'] - 0.645:+.4f}, is at the paper's third digit.")
    lines.append(
        f"- **The jump at 0.4.** The two periodic antisymmetric modes have equal damping at gamma1 = "
        f"{h['jump_gamma1']:.4f} (b_a 5); there the least-damped mode's period jumps from "
        f"{h['jump_period_below']:.4f} to {h['jump_period_above']:.4f} orbits, as Fig. 6 shows. Rounded to the "
        f"paper's one digit the crossing is at {h['jump_gamma1']:.1f}; at gamma1 = 0.4 itself the two modes' t_half "
        f"are {h['fig5_t_half']:.4f} and {h['fig5_t_half_other']:.4f}, close but not equal, so the paper's 0.4 is a "
        "reading of its graph.")
    lines.append(
        f"- **About 2e.** At b_a 7, gamma1 1.0 the forced pitch is {h['forced_7_10']:.4f} e; at the Fig. 5 "
        f"design (b_a 5, gamma1 0.4) it is {h['forced_5_04']:.4f} e, and near the resonance at b_a 4, gamma1 0.1 it "
        f"reaches {h['forced_4_01']:.2f} e. The smallest value on Fig. 7's grid is {h['fig7_min'][0]:.4f} e "
        f"(b_a {h['fig7_min'][1]:g}, gamma1 {h['fig7_min'][2]:.2f}), on the way to the rods-locked limit "
        f"2/(3 sigma_p - 1) = {h['rigid_limit'][1]:.4f} at b_a {h['rigid_limit'][0]:g}; such stiff damping "
        "damps the transients slowly (Fig. 5). The paper's \"about 2\" is what a long rod with moderate damping "
        "gives.")
    lines.append(
        f"- **1.35 orbits.** With no coupler (i_hat 0), b_a 3, bp_a 2.5, the best gamma2 is "
        f"{h['lateral_best_gamma2']:.4f} with t_half {h['lateral_best_t_half']:.4f}: the paper's 1.35 to its "
        "precision. Among the (b_a, bp_a) pairs drawn in Fig. 9 here, the fastest is "
        f"{h['fig9_best'][0]:.4f} orbits at b_a {h['fig9_best'][1]:g}, bp_a {h['fig9_best'][2]:g}, gamma2 "
        f"{h['fig9_best'][3]:.3f} (grid value): the paper's 1.35 is the best of the cases it quotes, not of the "
        "design space.")
    lines.append(
        f"- **1.5 to 2 orbits.** The period of that mode is {h['lateral_best_period']:.4f} orbits, inside the "
        "paper's range; fig8.csv has the periods of all curves.")
    lines.append(
        f"- **From 1.35 to below 0.5.** Fig. 10's curve starts at {h['coupler_t_half_0']:.4f} (i_hat 0) and falls to "
        f"{h['coupler_min_t_half']:.4f} at i_hat {h['coupler_min_i_hat']:.4f}, below 0.5 as the paper says. Past "
        "the minimum the least-damped mode changes and t_half climbs steeply until the design goes unstable. "
        f"Point A is reconstructed as this minimum (A's file has i_hat {h['A_i_hat']:g}, t_half {h['A_t_half']:.4f}); "
        "the paper does not print it.")
    lines.append(
        f"- **0.28 with its parameters.** The paper's optimum ({_label('paper-optimum')}) "
        f"evaluates to {h['optimum_t_half']:.4f} orbits here, not 0.28 "
        f"({h['optimum_t_half'] - 0.28:+.4f}). Rounding explains part of such a gap only: over the corners of the "
        "box of half a unit of each printed last digit, t_half spans "
        f"{h['optimum_round_min']:.4f} to {h['optimum_round_max']:.4f}, which does not reach 0.28. The 1963 steepest "
        "descent probably ended at a nearby point (or on a slightly different computation) and its parameters were "
        "rounded for print; we report the difference rather than hide it.")
    if opt.available:
        verdict = ("better than" if opt.descent_t_half < 0.28 else "not as good as")
        lines.append(
            f"- **ggopt's own optimization.** Steepest descent from A (reconstructed), 12 iterations of ggopt's "
            f"kink-aware steepest descent, reaches {opt.descent_t_half:.4f} orbits, {verdict} the paper's 0.28 after "
            f"its 12 iterations; the two methods' step rules differ, so their 12 iterations are not the same "
            f"12 steps. The global strategy finds {opt.global_t_half:.4f} orbits within the default bounds "
            "(b_a 1:10, bp_a 0:10, gamma2 0.01:3, i_hat 0:1); its budget is smaller with --quick. The decay rates "
            "of the three least-damped modes differ by "
            f"{100 * spread(opt.descent_design):.2f} % at the descent's end and {100 * spread(opt.global_design):.2f} % "
            "at the global optimum: the optima sit where modes' dampings meet, where t_half is not smooth and "
            "sensitive to rounding (optimization.png, optimization.csv).")
    else:
        lines.append(f"- **ggopt's own optimization** is not in this report: {opt.message}.")
    lines.append(
        f"- **Of the order of 0.3 orbit** (the abstract): pitch {h['fig5_t_half']:.4f}, roll-yaw (the paper's "
        f"optimum) {h['optimum_t_half']:.4f}; both are \"of the order of 0.3\".")
    lines += ["", f"Grids: {'quick (coarse)' if quick else 'full'}; computed in {elapsed:.1f} s.", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# The figures
# ---------------------------------------------------------------------------

_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    return write_bytes_atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100))


def _masked(y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=float).copy()
    y[~np.isfinite(y)] = np.nan
    return y


def _broken(x: np.ndarray, y: np.ndarray, jump: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) with a NaN inserted wherever y jumps by more than ``jump``.

    A jump means the least-damped mode changed: the line is not drawn across it.
    """
    x, y = np.asarray(x, float), _masked(y)
    cut = np.flatnonzero(np.abs(np.diff(y)) > jump)
    return np.insert(x, cut + 1, np.nan), np.insert(y, cut + 1, np.nan)


def plot_fig4(design: dict, modes, path: Path) -> Path:
    """The longitudinal mode shapes drawn as the body and rods displaced.

    Parameters
    ----------
    design : dict
        The design drawn (its b_a sets the rods' length).
    modes : list of Mode
        Its longitudinal modes, with shapes; one panel each.
    path : Path
        The PNG to write (atomically).
    """
    from matplotlib.lines import Line2D

    fig = _figure(3.4 * len(modes) + 0.6, 8.0)
    axes = fig.subplots(1, len(modes), squeeze=False)[0]
    b = design["b_a"]
    max_angle = np.radians(20.0)
    for ax, m in zip(axes, modes):
        sh = m.shape
        scale = max_angle / max(abs(sh["theta"]), abs(sh["alpha"]), abs(sh["beta"]))
        for phase, style in ((0.0, dict(color="k", lw=2.2)), (math.pi / 2, dict(color="tab:red", lw=1.5, ls="--"))):
            th, al, be = (float((sh[c] * np.exp(1j * phase)).real) * scale for c in ("theta", "alpha", "beta"))
            rot = lambda x, y, t: (x * math.cos(t) - y * math.sin(t), x * math.sin(t) + y * math.cos(t))
            # The body: a square of half-side 0.8 a; hinges at +-a on the body's vertical.
            sq = np.array([[-0.8, -0.8], [0.8, -0.8], [0.8, 0.8], [-0.8, 0.8], [-0.8, -0.8]])
            bx, by = zip(*(rot(x, y, th) for x, y in sq))
            ax.fill(bx, by, alpha=0.25 if phase == 0 else 0.1, color=style["color"])
            ax.plot(bx, by, color=style["color"], lw=1.2, ls=style.get("ls", "-"))
            for hinge_y, rod_angle in ((1.0, th + al), (-1.0, th + be)):
                hx, hy = rot(0.0, hinge_y, th)
                tx, ty = rot(0.0, 2 * b * np.sign(hinge_y), rod_angle)
                ax.plot([hx, hx + tx], [hy, hy + ty], **style)
                ax.plot([hx], [hy], "o", color=style["color"], ms=4)
        ax.plot([0, 0], [-2 * b - 1.5, 2 * b + 1.5], color="0.6", lw=0.8, ls=":")
        ratio = abs(sh["theta"]) / abs(sh["alpha"]) if abs(sh["alpha"]) > 0 else math.inf
        per = f"{m.period_orbits:.4f}" if m.period_orbits else "aperiodic"
        ax.set_title(f"{m.symmetry}\nperiod {per} orbits\nt_half {m.t_half_orbits:.4f} orbits\n"
                     f"|theta0/alpha0| = {ratio:.3f}", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-b * 0.75, b * 0.75)
        ax.set_ylim(-2 * b - 1.5, 2 * b + 1.5)
        ax.set_xlabel("x / a (flight direction)")
        ax.set_ylabel("-z / a (away from the Earth)")
    handles = [Line2D([], [], color="k", lw=2.2), Line2D([], [], color="tab:red", lw=1.5, ls="--")]
    fig.legend(handles, ["at phase 0", "a quarter period later"], loc="outside lower center", ncol=2,
               fontsize=9)
    fig.suptitle(f"Fig. 4: characteristic longitudinal modes, b/a {b:g}, gamma1 {design['gamma1']:g}\n"
                 f"(body and rods displaced; largest angle drawn 20 deg)", fontsize=11)
    return _save(fig, path)


def _by_b(data: dict, key: str = "b_a"):
    for i, b in enumerate(np.unique(data[key])):
        sel = data[key] == b
        yield i, b, sel


def plot_fig5(data: dict, path: Path) -> Path:
    """t_half of the least-damped longitudinal modes against gamma1.

    Parameters
    ----------
    data : dict
        From :func:`fig5_data`.
    path : Path
        The PNG to write (atomically).
    """
    fig = _figure(8.5, 5.5)
    ax = fig.subplots()
    for i, b, sel in _by_b(data):
        c = _COLORS[i % len(_COLORS)]
        ax.plot(data["gamma1"][sel], _masked(data["t_half_antisymmetric"][sel]), color=c, lw=2,
                label=f"b/a = {b:g}, antisymmetric")
        ax.plot(data["gamma1"][sel], _masked(data["t_half_symmetric"][sel]), color=c, lw=1.5, ls="--",
                label=f"b/a = {b:g}, symmetric")
    ax.axhline(1 / 3, color="0.4", lw=0.8, ls=":")
    ax.annotate("1/3 orbit (paper, b/a 5, gamma1 0.4)", (1.0, 1 / 3), xytext=(0, 4),
                textcoords="offset points", fontsize=9, color="0.3")
    _log_y(ax)
    ax.set_xlabel("hinge pitch damping gamma1 = Gamma_1 / B_b")
    ax.set_ylabel("t_half of the least-damped mode [orbits]")
    ax.set_title("Fig. 5: orbits to half amplitude, least-damped longitudinal modes")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    return _save(fig, path)


def plot_fig6(data: dict, h: dict, path: Path) -> Path:
    """Period of the least-damped antisymmetric mode, with |theta0/alpha0| annotated.

    Parameters
    ----------
    data : dict
        From :func:`fig6_data`.
    h : dict
        The headline numbers (the jump is marked).
    path : Path
        The PNG to write (atomically).
    """
    fig = _figure(8.5, 5.5)
    ax = fig.subplots()
    for i, b, sel in _by_b(data):
        c = _COLORS[i % len(_COLORS)]
        g, p, r = data["gamma1"][sel], _masked(data["period_antisymmetric"][sel]), data["theta_over_alpha"][sel]
        ax.plot(*_broken(g, p, 0.05), color=c, lw=2, label=f"b/a = {b:g}")
        for gq in (0.15, 0.7, 1.6):
            k = int(np.argmin(np.abs(g - gq)))
            if np.isfinite(p[k]):
                ax.annotate(f"{r[k]:.2f}", (g[k], p[k]), xytext=(0, 5), textcoords="offset points",
                            fontsize=8, color=c, ha="center")
    j = h["jump_gamma1"]
    ax.axvline(j, color="0.5", lw=0.8, ls=":")
    ax.annotate(f"jump at gamma1 = {j:.3f} (b/a 5):\nthe two antisymmetric dampings cross",
                (j, h["jump_period_below"]), xytext=(25, 30), textcoords="offset points", fontsize=9,
                arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.plot([0.4], [h["fig5_period"]], "kD", ms=6)
    ax.annotate(f"b/a 5, gamma1 0.4: |theta0/alpha0| = {h['fig5_ratio']:.3f} (paper 0.645)",
                (0.4, h["fig5_period"]), xytext=(40, -30), textcoords="offset points", fontsize=9,
                arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.set_ylim(bottom=min(0.5, ax.get_ylim()[0]))
    ax.set_xlabel("hinge pitch damping gamma1 = Gamma_1 / B_b")
    ax.set_ylabel("period of the least-damped antisymmetric mode [orbits]")
    ax.set_title("Fig. 6: period of the least-damped antisymmetric longitudinal mode\n"
                 "(numbers on the curves: modal ratio |theta0/alpha0|)", fontsize=11)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=9)
    return _save(fig, path)


def _log_y(ax) -> None:
    """A log y axis labelled with plain numbers (0.5, 1, 2, 5) rather than 5x10^-1."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    ax.set_yscale("log")
    ax.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _: f"{y:g}"))
    ax.yaxis.set_minor_formatter(FuncFormatter(lambda y, _: ""))


def resonances(b_a: np.ndarray, gamma1: float = 0.0) -> list[float]:
    """The b/a where an antisymmetric pitch mode's period is one orbit (|Im s| = 1).

    With gamma1 = 0 (undamped) these are the exact resonances of the forced
    pitch oscillation: the forcing has the orbital period. Found on the grid
    ``b_a`` and refined by bisection.
    """
    base = _with(_design("longitudinal"), gamma1=gamma1)

    def freqs(b):
        ev = evaluate("longitudinal", _with(base, b_a=np.atleast_1d(b)))
        w = np.sort(np.abs(np.imag(ev.eigenvalues(symmetry="antisymmetric"))), axis=1)
        return w[:, ::2]  # one of each conjugate pair, by frequency

    w = freqs(np.asarray(b_a, float)) - 1.0
    out = []
    for k in range(w.shape[1]):
        for i in np.flatnonzero(np.sign(w[:-1, k]) != np.sign(w[1:, k])):
            out.append(float(brentq(lambda b: freqs(b)[0, k] - 1.0, b_a[i], b_a[i + 1], xtol=1e-10)))
    return sorted(out)


def rigid_resonance(lo: float = 1.0, hi: float = 10.0) -> float | None:
    """b/a where the rods locked to the body (gamma1 -> inf) resonate: 3 B4/B = 1.

    The rigid pitch frequency is sqrt(3 sigma_p), sigma_p = B4/B; the forced
    amplitude 2/(3 sigma_p - 1) (MODEL.md section 3) is infinite there.
    None when there is no such b/a in [lo, hi].
    """
    from ggopt.core import as_batch, inertias

    base = _design("longitudinal")

    def f(b):
        c = inertias(as_batch(_with(base, b_a=b))[0])
        return float(3.0 * c.B4[0] / c.B[0] - 1.0)

    if np.sign(f(lo)) == np.sign(f(hi)):
        return None
    return float(brentq(f, lo, hi, xtol=1e-10))


def fig7b_data(grids: Grids) -> dict[str, np.ndarray]:
    """Forced pitch |theta0|/e against b_a for a few gamma1 (the resonances of Fig. 7).

    Parameters
    ----------
    grids : Grids
        The sampling: ``FULL``, or ``QUICK`` for --quick.
    """
    base = _design("longitudinal")
    b = np.linspace(1.5, 10.0, len(grids.gamma1))
    g1 = np.array([0.05, 0.1, 0.4, 1.0])
    gg, bb = np.meshgrid(g1, b, indexing="ij")
    ev = evaluate("longitudinal", _with(base, b_a=bb.ravel(), gamma1=gg.ravel()))
    return {"gamma1": gg.ravel(), "b_a": bb.ravel(), "forced_pitch": ev.forced_pitch()}


def plot_fig7(data: dict, data_b: dict, res: list[float], rigid: float | None, path: Path) -> Path:
    """Forced pitch amplitude against gamma1, and against b/a with the resonances marked.

    Parameters
    ----------
    data : dict
        From :func:`fig7_data` (against gamma1).
    data_b : dict
        From :func:`fig7b_data` (against b_a).
    res : list of float
        The b_a where an antisymmetric mode has a period of one orbit (:func:`resonances`).
    rigid : float or None
        The rods-locked resonance b_a (3 B4/B = 1), if in range.
    path : Path
        The PNG to write (atomically).
    """
    fig = _figure(13, 5.8)
    ax, bx = fig.subplots(1, 2, width_ratios=(1.15, 1))
    for i, b, sel in _by_b(data):
        c = _COLORS[i % len(_COLORS)]
        ax.plot(data["gamma1"][sel], _masked(data["forced_pitch"][sel]), color=c, lw=2, label=f"b/a = {b:g}")
    for a in (ax, bx):
        a.axhline(2.0, color="0.4", lw=0.8, ls=":")
    ax.annotate("theta0 = 2e (paper's best)", (1.3, 2.0), xytext=(0, 4), textcoords="offset points",
                fontsize=9, color="0.3")
    _log_y(ax)
    ax.set_xlabel("hinge pitch damping gamma1 = Gamma_1 / B_b")
    ax.set_ylabel("forced pitch amplitude |theta0| / e [rad per unit eccentricity]")
    ax.set_title("against damping, for several b/a")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=9)
    for i, g, sel in _by_b(data_b, "gamma1"):
        bx.plot(data_b["b_a"][sel], _masked(data_b["forced_pitch"][sel]), color=_COLORS[i % len(_COLORS)],
                lw=1.8, label=f"gamma1 = {g:g}")
    for k, r in enumerate(res):
        bx.axvline(r, color="k", lw=1, ls="--", label="resonance: a mode period = 1 orbit (undamped)"
                   if k == 0 else None)
        bx.annotate(f"b/a {r:.2f}", (r, 1.0), xytext=(3, 0), textcoords="offset points", fontsize=8,
                    xycoords=("data", "axes fraction"), va="top")
    if rigid is not None:
        bx.axvline(rigid, color="0.3", lw=1, ls="-.", label="resonance of the rods locked (3 B4/B = 1)")
        bx.annotate(f"b/a {rigid:.2f}", (rigid, 1.0), xytext=(3, 0), textcoords="offset points", fontsize=8,
                    xycoords=("data", "axes fraction"), va="top")
    _log_y(bx)
    bx.set_xlabel("rod half-length b/a")
    bx.set_title("against b/a: the resonances")
    bx.grid(True, which="both", alpha=0.3)
    bx.legend(fontsize=8, loc="upper right")
    fig.suptitle("Fig. 7: steady pitch oscillation forced by orbit eccentricity (etkin-longitudinal)")
    return _save(fig, path)


def _plot_lateral(data: dict, what: str, ylabel: str, title: str, path: Path, log: bool) -> Path:
    fig = _figure(8.5, 5.5)
    ax = fig.subplots()
    pairs = sorted({(b, bp) for b, bp in zip(data["b_a"], data["bp_a"])},
                   key=lambda x: list(zip(data["b_a"], data["bp_a"])).index(x))
    for i, (b, bp) in enumerate(pairs):
        c = _COLORS[i % len(_COLORS)]
        sel = (data["b_a"] == b) & (data["bp_a"] == bp)
        x, y = data["gamma2"][sel], data[f"{what}_antisymmetric"][sel]
        # A period that jumps means the least-damped mode changed: do not draw across it.
        ax.plot(*(_broken(x, y, 0.3) if what == "period" else (x, _masked(y))), color=c, lw=2,
                label=f"b/a {b:g}, b'/a {bp:g}, antisymmetric")
        ax.plot(data["gamma2"][sel], _masked(data[f"{what}_symmetric"][sel]), color=c, lw=1.3, ls="--",
                label=f"b/a {b:g}, b'/a {bp:g}, symmetric")
    if log:
        _log_y(ax)
    ax.set_xlabel("hinge roll damping gamma2 = Gamma_2 / A_b0 (coupler i_hat = 0)")
    ax.set_ylabel(ylabel)
    ax.set_title(title + "\n(solid: antisymmetric, dashed: symmetric; the symmetric mode does not\n"
                 "depend on b'/a, so the dashed curves of equal b/a coincide)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7.5, ncol=2)
    return ax, fig


def plot_fig8(data: dict, h: dict, path: Path) -> Path:
    """Period of the least-damped lateral modes against gamma2.

    Parameters
    ----------
    data : dict
        From :func:`fig89_data`.
    h : dict
        The headline numbers.
    path : Path
        The PNG to write (atomically).
    """
    ax, fig = _plot_lateral(data, "period", "period of the least-damped mode [orbits]",
                            "Fig. 8: period of the least-damped lateral modes", path, False)
    ax.axhspan(1.5, 2.0, color="0.85", alpha=0.5, zorder=0)
    ax.annotate("1.5 to 2 orbits (paper)", (2.2, 1.85), fontsize=9, color="0.3")
    ax.set_ylim(0, 3.5)
    return _save(fig, path)


def plot_fig9(data: dict, h: dict, path: Path) -> Path:
    """t_half of the least-damped lateral modes against gamma2.

    Parameters
    ----------
    data : dict
        From :func:`fig89_data`.
    h : dict
        The headline numbers (the best design is marked).
    path : Path
        The PNG to write (atomically).
    """
    ax, fig = _plot_lateral(data, "t_half", "t_half of the least-damped mode [orbits]",
                            "Fig. 9: orbits to half amplitude, least-damped lateral modes", path, True)
    ax.plot([h["lateral_best_gamma2"]], [h["lateral_best_t_half"]], "k*", ms=12,
            label=f"best, b/a 3, b'/a 2.5: {h['lateral_best_t_half']:.3f} orbits")
    ax.legend(fontsize=7.5, ncol=2)
    return _save(fig, path)


def plot_fig10(data: dict, h: dict, path: Path) -> Path:
    """The coupler's effect on t_half and the period, with A marked as reconstructed.

    Parameters
    ----------
    data : dict
        From :func:`fig10_data`.
    h : dict
        The headline numbers (point A is marked).
    path : Path
        The PNG to write (atomically).
    """
    fig = _figure(8.5, 6.5)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    i = data["i_hat"]
    ax1.plot(i, _masked(data["t_half"]), color="tab:blue", lw=2, label="t_half of the least-damped mode")
    ax2.plot(*_broken(i, data["period"], 0.3), color="tab:orange", lw=2, label="period of the least-damped mode")
    unstable = ~data["stable"].astype(bool)
    aperiodic = ~np.isfinite(data["period"]) & ~unstable
    if aperiodic.any():
        ax2.fill_between(i, 0, 3.0, where=aperiodic, color="0.5", alpha=0.15,
                         label="least-damped mode aperiodic (no period)")
    if unstable.any():
        lo = i[np.argmax(unstable)]
        for ax in (ax1, ax2):
            ax.axvspan(lo, i[-1], color="tab:red", alpha=0.1, label="unstable")
    ax1.plot([h["A_i_hat"]], [h["A_t_half"]], "ko", ms=7)
    ax1.annotate(f"A (reconstructed)\ni_hat {h['A_i_hat']:g}, t_half {h['A_t_half']:.3f}",
                 (h["A_i_hat"], h["A_t_half"]), xytext=(-60, 70), textcoords="offset points", fontsize=9,
                 arrowprops=dict(arrowstyle="->", color="0.3"))
    ax1.axhline(0.5, color="0.4", lw=0.8, ls=":")
    ax1.set_ylim(0, 3.0)
    ax1.set_ylabel("t_half [orbits]")
    ax2.set_ylabel("period [orbits]")
    ax2.set_ylim(0, 3.0)
    ax2.set_xlabel("roll-yaw coupler inertia i_hat = I / A_b0")
    ax1.set_title("Fig. 10: effect of the roll-yaw coupler, b/a 3, b'/a 2.5, gamma2 0.73")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=9, loc="upper left")
    return _save(fig, path)


def plot_optimization(opt: OptimizationPath, h: dict, path: Path) -> Path:
    """The steepest-descent path from A and the global optimum beside it."""
    fig = _figure(11, 5.5)
    ax1, ax2 = fig.subplots(1, 2)
    if not opt.available:
        for ax in (ax1, ax2):
            ax.text(0.5, 0.5, "optimization not available:\n" + opt.message, ha="center", va="center",
                    transform=ax.transAxes, fontsize=10, wrap=True)
            ax.set_axis_off()
        return _save(fig, path)
    paper = load_start("paper-optimum").design
    it = [r["iteration"] for r in opt.iterations]
    th = [r["t_half"] for r in opt.iterations]
    ax1.plot(it, th, "o-", color="tab:blue", lw=2, label="steepest descent from A (reconstructed)")
    ax1.axhline(opt.global_t_half, color="tab:green", lw=2, ls="--",
                label=f"global optimum {opt.global_t_half:.4f}")
    ax1.axhline(0.28, color="0.4", lw=1, ls=":", label="paper after 12 iterations: 0.28")
    ax1.axhline(h["optimum_t_half"], color="tab:red", lw=1, ls="-.",
                label=f"paper's optimum evaluated: {h['optimum_t_half']:.4f}")
    ax1.set_xlabel("iteration")
    ax1.set_ylabel("t_half of the least-damped lateral mode [orbits]")
    ax1.set_title("t_half per iteration")
    ax1.grid(True, alpha=0.3)
    ax1.legend(fontsize=8)
    for k, key in enumerate(FREE):
        c = _COLORS[k]
        ax2.plot(it, [r[key] for r in opt.iterations], "o-", color=c, lw=1.8, ms=4, label=f"{key} (descent)")
        ax2.plot([it[-1] + 1.5], [opt.global_design[key]], "*", color=c, ms=13)
        ax2.plot([it[-1] + 0.6], [paper[key]], "D", color=c, ms=7, mfc="none", mew=1.5)
    ax2.plot([], [], "k*", ms=11, label="global optimum")
    ax2.plot([], [], "kD", ms=7, mfc="none", mew=1.5, label="the paper's result after 12 iterations")
    _log_y(ax2)
    ax2.set_xlabel("iteration (beside the path: the paper's result and the global optimum)")
    ax2.set_ylabel("design parameter (b/a, b'/a, gamma2, i_hat) [-]")
    ax2.set_title("the parameters along the path")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3)
    fig.suptitle("Optimization of the lateral damping from point A (reconstructed), etkin-lateral: "
                 "b/a, b'/a, gamma2, i_hat free")
    return _save(fig, path)


# ---------------------------------------------------------------------------
# The driver
# ---------------------------------------------------------------------------


@dataclass
class ReproduceResult:
    """What :func:`reproduce` wrote and computed.

    Attributes
    ----------
    out : Path
    files : list of Path
        Every file written, in order.
    rows : list of ReportRow
    headline : dict of str to float
    optimization : OptimizationPath
    elapsed : float
        Seconds.
    """

    out: Path
    files: list[Path]
    rows: list[ReportRow]
    headline: dict[str, float]
    optimization: OptimizationPath
    elapsed: float


def reproduce(out: str | Path = "reproduce", quick: bool = False, *, seed: int = 0,
              progress: Callable[[str], None] | None = None) -> ReproduceResult:
    """Compute and write Figs. 4-10, ``optimization.png`` and ``report.md``.

    Parameters
    ----------
    out : str or Path
        The folder; created if missing.
    quick : bool
        Coarse grids (:data:`QUICK`) for tests.
    seed : int
        Seed of the global optimization.
    progress : callable, optional
        Called with the name of each file as it is written.

    Returns
    -------
    ReproduceResult
    """
    t0 = time.perf_counter()
    out = ensure_dir(out, ReproduceError)
    grids = QUICK if quick else FULL
    files: list[Path] = []

    def emit(p: Path) -> None:
        files.append(p)
        if progress:
            progress(str(p))

    h = headline()
    design, modes = fig4_modes()
    emit(plot_fig4(design, modes, out / "fig4.png"))
    coords = ("theta", "alpha", "beta")
    rows4 = [[m.symmetry, m.eigenvalue.real, m.eigenvalue.imag, m.t_half_orbits, m.period_orbits]
             + [x for c in coords for x in (m.shape[c].real, m.shape[c].imag)] for m in modes]
    emit(write_text_atomic(out / "fig4.csv", _csv(
        ["symmetry", "re", "im", "t_half_orbits", "period_orbits"]
        + [f"shape_{c}_{p}" for c in coords for p in ("re", "im")], rows4)))

    d5 = fig5_data(grids)
    emit(plot_fig5(d5, out / "fig5.png"))
    emit(write_text_atomic(out / "fig5.csv", _columns_csv(d5)))
    d6 = fig6_data(grids)
    emit(plot_fig6(d6, h, out / "fig6.png"))
    emit(write_text_atomic(out / "fig6.csv", _columns_csv(d6)))
    d7, d7b = fig7_data(grids), fig7b_data(grids)
    res = resonances(np.linspace(1.5, 10.0, 200))
    h["resonance_b_a"] = res
    h["rigid_resonance_b_a"] = rigid_resonance()
    emit(plot_fig7(d7, d7b, res, h["rigid_resonance_b_a"], out / "fig7.png"))
    emit(write_text_atomic(out / "fig7.csv", _columns_csv(d7)))
    emit(write_text_atomic(out / "fig7_b_a.csv", _columns_csv(d7b)))
    d89 = fig89_data(grids)
    emit(plot_fig8(d89, h, out / "fig8.png"))
    emit(write_text_atomic(out / "fig8.csv", _columns_csv(
        {k: v for k, v in d89.items() if not k.startswith("t_half")})))
    emit(plot_fig9(d89, h, out / "fig9.png"))
    emit(write_text_atomic(out / "fig9.csv", _columns_csv(
        {k: v for k, v in d89.items() if not k.startswith("period")})))
    d10 = fig10_data(grids)
    emit(plot_fig10(d10, h, out / "fig10.png"))
    emit(write_text_atomic(out / "fig10.csv", _columns_csv(d10)))

    opt = optimization_data(grids, seed)
    emit(plot_optimization(opt, h, out / "optimization.png"))
    if opt.available:
        cols = ["iteration", "t_half"] + list(FREE)
        rows = [[r["iteration"], r["t_half"]] + [r[k] for k in FREE] for r in opt.iterations]
        rows.append(["global", opt.global_t_half] + [opt.global_design[k] for k in FREE])
        emit(write_text_atomic(out / "optimization.csv", _csv(cols, rows)))
    else:
        emit(write_text_atomic(out / "optimization.csv", _csv(["iteration", "t_half"] + list(FREE), [])))

    h.update(figure_facts(d5, d7, d89))
    rows = report_rows(h, opt)
    elapsed = time.perf_counter() - t0
    emit(write_text_atomic(out / "report.md", report_markdown(rows, h, opt, quick, elapsed)))
    return ReproduceResult(out, files, rows, h, opt, time.perf_counter() - t0)
