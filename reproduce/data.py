"""The data of the paper's figures and headline numbers, computed from the model."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from ggopt.configs import load_start, resolve_design, spacecraft_of
from ggopt.core import evaluate as core_evaluate
from ggopt.core.errors import GGoptError
from ggopt.core.spacecraft.linear import design_batch


def evaluate(group: str, design, **kw):
    """:func:`ggopt.core.evaluate` on the paper's spacecraft (the group's preset, configs/presets)."""
    return core_evaluate(group, design, spacecraft=spacecraft_of(None, group), **kw)


def paper_batch(design) -> dict:
    """A validated design of the paper's spacecraft as (N,) arrays (for Eqs. (26)-(27)'s derived constants)."""
    return design_batch(spacecraft_of(), design)[0]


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
    # Section IV (Fig. 11): the rods' trim angle under sunlight (docs/solar.md section 9), in deg.
    "solar_low": (20.0, "Section IV: the trim angle is under 20 degrees below about 4000 miles (6,437 km)"),
    "solar_geo": (80.0, "Section IV: the trim angle is near 80 degrees at synchronous altitude (35,786 km)"),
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
    modes : list of :class:`ggopt.core.analysis.evaluate.Mode`, least damped first, with shapes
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
    from ggopt.core.spacecraft.model import rigid_forced_pitch

    i = int(np.argmin(d5["t_half_antisymmetric"]))
    out = {"fig5_best": (float(d5["t_half_antisymmetric"][i]), float(d5["b_a"][i]), float(d5["gamma1"][i]))}
    j = int(np.argmin(d7["forced_pitch"]))
    out["fig7_min"] = (float(d7["forced_pitch"][j]), float(d7["b_a"][j]), float(d7["gamma1"][j]))
    b = float(np.max(d7["b_a"]))
    out["rigid_limit"] = (b, float(rigid_forced_pitch(paper_batch(_with(_design("longitudinal"), b_a=b)))[0]))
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

    def finished(r):
        # minimize turns Ctrl-C/SIGTERM into "best point so far"; a figure from a cut-short search would be
        # wrong, so the interrupt goes on to the caller
        if r.status == 4:
            from ggopt.core.errors import Interrupted

            raise Interrupted(r.get("signal") or 2, "no report written (the optimization was cut short)")
        return r

    sd = finished(minimize(problem(), "steepest-descent", max_iter=12))
    iterations = [{"iteration": 0, "t_half": float(sd.start["t_half_orbits"]),
                   **{k: float(sd.start["design"][k]) for k in FREE}}]
    for rec in sd.path:
        iterations.append({"iteration": int(rec["iteration"]), "t_half": float(rec["t_half_orbits"]),
                           **{k: float(rec["design"][k]) for k in FREE}})
    gl = finished(minimize(problem(), "global", max_evals=grids.global_evals, seed=seed))
    return OptimizationPath(
        True, iterations, float(sd.t_half), dict(sd.design), float(gl.t_half), dict(gl.design),
        f"steepest descent: {sd.message}; global: {gl.message} (seed {gl.seed})",
    )
