"""The figures: Figs. 4-10 and the optimization path, drawn on matplotlib's Agg canvas."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ggopt.configs import load_start
from ggopt.configs.files import write_bytes_atomic
from .data import FREE, Grids, OptimizationPath, _design, _with, evaluate, paper_batch





from .style import COLORS as _COLORS, LABELS, MARKERS, SYMBOLS, dedupe_legend, log_axis

_G1 = LABELS["gamma1"]
_G2 = LABELS["gamma2"]


def _mark(i: int) -> dict:
    """A sparse marker for the i-th curve, so that curves differ in greyscale too."""
    return {"marker": MARKERS[i % len(MARKERS)], "markevery": 0.12, "ms": 4.5}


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
        ax.set_title(f"{m.symmetry}\nperiod {per} orbits\n" rf"$t_{{1/2}}$ {m.t_half_orbits:.4f} orbits" "\n"
                     rf"$|\theta_0/\alpha_0|$ = {ratio:.3f}", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlim(-b * 0.75, b * 0.75)
        ax.set_ylim(-2 * b - 1.5, 2 * b + 1.5)
        ax.set_xlabel(r"$x/a$ (flight direction)")
        ax.set_ylabel(r"$-z/a$ (away from the Earth)")
    handles = [Line2D([], [], color="k", lw=2.2), Line2D([], [], color="tab:red", lw=1.5, ls="--")]
    fig.legend(handles, ["at phase 0", "a quarter period later"], loc="outside lower center", ncol=2,
               fontsize=9)
    fig.suptitle(rf"Fig. 4: characteristic longitudinal modes, $b/a$ {b:g}, $\hat\Gamma_1$ {design['gamma1']:g}" "\n"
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
                label=rf"$b/a$ = {b:g}, antisymmetric", **_mark(i))
        ax.plot(data["gamma1"][sel], _masked(data["t_half_symmetric"][sel]), color=c, lw=1.5, ls="--",
                label=rf"$b/a$ = {b:g}, symmetric", **_mark(i))
    ax.axhline(1 / 3, color="0.4", lw=0.8, ls=":")
    ax.annotate(r"1/3 orbit (paper, $b/a$ 5, $\hat\Gamma_1$ 0.4)", (1.0, 1 / 3), xytext=(0, 4),
                textcoords="offset points", fontsize=9, color="0.3")
    _log_y(ax)
    ax.set_xlabel(_G1)
    ax.set_ylabel(LABELS["t_half"])
    ax.set_title("Fig. 5: orbits to half amplitude, least-damped longitudinal modes")
    ax.grid(True, which="both", alpha=0.3)
    dedupe_legend(ax, ncol=2)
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
        ax.plot(*_broken(g, p, 0.05), color=c, lw=2, label=rf"$b/a$ = {b:g}", **_mark(i))
        for gq in (0.15, 0.7, 1.6):
            k = int(np.argmin(np.abs(g - gq)))
            if np.isfinite(p[k]):
                ax.annotate(f"{r[k]:.2f}", (g[k], p[k]), xytext=(0, 5), textcoords="offset points",
                            fontsize=8, color=c, ha="center")
    j = h["jump_gamma1"]
    ax.axvline(j, color="0.5", lw=0.8, ls=":")
    ax.annotate(rf"jump at $\hat\Gamma_1$ = {j:.3f} ($b/a$ 5):" "\nthe two antisymmetric dampings cross",
                (j, h["jump_period_below"]), xytext=(25, 30), textcoords="offset points", fontsize=9,
                arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.plot([0.4], [h["fig5_period"]], "kD", ms=6)
    ax.annotate(rf"$b/a$ 5, $\hat\Gamma_1$ 0.4: $|\theta_0/\alpha_0|$ = {h['fig5_ratio']:.3f} (paper 0.645)",
                (0.4, h["fig5_period"]), xytext=(40, -30), textcoords="offset points", fontsize=9,
                arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.set_ylim(bottom=min(0.5, ax.get_ylim()[0]))
    ax.set_xlabel(_G1)
    ax.set_ylabel("period of the least-damped antisymmetric mode [orbits]")
    ax.set_title("Fig. 6: period of the least-damped antisymmetric longitudinal mode\n"
                 r"(numbers on the curves: modal ratio $|\theta_0/\alpha_0|$)", fontsize=11)
    ax.grid(True, alpha=0.3)
    dedupe_legend(ax, fontsize=9)
    return _save(fig, path)


def _log_y(ax) -> None:
    """A log y axis labelled with plain numbers (0.5, 1, 2, 5) rather than 5x10^-1."""
    log_axis(ax, "y")  # plain numbers; minor ticks labelled when the axis spans less than a decade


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
    amplitude 2/(3 sigma_p - 1) (docs/model.md section 3) is infinite there.
    None when there is no such b/a in [lo, hi].
    """
    from ggopt.core.spacecraft.model import rigid_pitch_detuning

    base = _design("longitudinal")

    def f(b):
        return float(rigid_pitch_detuning(paper_batch(_with(base, b_a=b)))[0])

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
        ax.plot(data["gamma1"][sel], _masked(data["forced_pitch"][sel]), color=c, lw=2, label=rf"$b/a$ = {b:g}",
                ls=("-", "--", "-.", ":")[i % 4], **_mark(i))
    for a in (ax, bx):
        a.axhline(2.0, color="0.4", lw=0.8, ls=":")
    ax.annotate(r"$\theta_0 = 2e$ (paper's best)", (1.3, 2.0), xytext=(0, 4), textcoords="offset points",
                fontsize=9, color="0.3")
    _log_y(ax)
    ax.set_xlabel(_G1)
    ax.set_ylabel(r"forced pitch amplitude $|\theta_0|/e$ [rad per unit eccentricity]")
    ax.set_title(r"against damping, for several $b/a$")
    ax.grid(True, which="both", alpha=0.3)
    dedupe_legend(ax, fontsize=9)
    for i, g, sel in _by_b(data_b, "gamma1"):
        bx.plot(data_b["b_a"][sel], _masked(data_b["forced_pitch"][sel]), color=_COLORS[i % len(_COLORS)],
                lw=1.8, label=rf"$\hat\Gamma_1$ = {g:g}", ls=("-", "--", "-.", ":")[i % 4], **_mark(i))
    for k, r in enumerate(res):
        bx.axvline(r, color="k", lw=1, ls="--", label="resonance: a mode period = 1 orbit (undamped)"
                   if k == 0 else None)
        bx.annotate(rf"$b/a$ {r:.2f}", (r, 1.0), xytext=(3, 0), textcoords="offset points", fontsize=8,
                    xycoords=("data", "axes fraction"), va="top")
    if rigid is not None:
        bx.axvline(rigid, color="0.3", lw=1, ls="-.", label="resonance of the rods locked (3 B4/B = 1)")
        bx.annotate(rf"$b/a$ {rigid:.2f}", (rigid, 1.0), xytext=(3, 0), textcoords="offset points", fontsize=8,
                    xycoords=("data", "axes fraction"), va="top")
    _log_y(bx)
    bx.set_xlabel(LABELS["b_a"])
    bx.set_title(r"against $b/a$: the resonances")
    bx.grid(True, which="both", alpha=0.3)
    dedupe_legend(bx, fontsize=8, loc="upper right")
    fig.suptitle("Fig. 7: steady pitch oscillation forced by orbit eccentricity (etkin-longitudinal)")
    return _save(fig, path)


def _plot_lateral(data: dict, what: str, ylabel: str, title: str, path: Path, log: bool) -> Path:
    fig = _figure(8.5, 5.5)
    ax = fig.subplots()
    pairs = sorted({(b, bp) for b, bp in zip(data["b_a"], data["bp_a"])},
                   key=lambda x: list(zip(data["b_a"], data["bp_a"])).index(x))
    seen_b: set = set()
    for i, (b, bp) in enumerate(pairs):
        c = _COLORS[i % len(_COLORS)]
        sel = (data["b_a"] == b) & (data["bp_a"] == bp)
        x, y = data["gamma2"][sel], data[f"{what}_antisymmetric"][sel]
        # A period that jumps means the least-damped mode changed: do not draw across it.
        ax.plot(*(_broken(x, y, 0.3) if what == "period" else (x, _masked(y))), color=c, lw=2,
                label=rf"$b/a$ {b:g}, $b'/a$ {bp:g}, antisymmetric", **_mark(i))
        ax.plot(data["gamma2"][sel], _masked(data[f"{what}_symmetric"][sel]), color=c, lw=1.3, ls="--",
                label=rf"$b/a$ {b:g}, symmetric (any $b'/a$)" if b not in seen_b else "_")
        seen_b.add(b)
    if log:
        _log_y(ax)
    ax.set_xlabel(_G2 + r" (coupler $\hat I$ = 0)")
    ax.set_ylabel(ylabel)
    ax.set_title(title + "\n(solid: antisymmetric, dashed: symmetric; the symmetric mode does not\n"
                 r"depend on $b'/a$, so the dashed curves of equal $b/a$ coincide)", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    dedupe_legend(ax, fontsize=7.5, ncol=2)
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
    ax, fig = _plot_lateral(data, "t_half", LABELS["t_half"],
                            "Fig. 9: orbits to half amplitude, least-damped lateral modes", path, True)
    ax.plot([h["lateral_best_gamma2"]], [h["lateral_best_t_half"]], "k*", ms=12,
            label=rf"best, $b/a$ 3, $b'/a$ 2.5: {h['lateral_best_t_half']:.3f} orbits")
    dedupe_legend(ax, fontsize=7.5, ncol=2)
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
    ax1.plot(i, _masked(data["t_half"]), color=_COLORS[0], lw=2, label=r"$t_{1/2}$ of the least-damped mode")
    ax2.plot(*_broken(i, data["period"], 0.3), color=_COLORS[1], lw=2, ls="--",
             label="period of the least-damped mode")
    unstable = ~data["stable"].astype(bool)
    aperiodic = ~np.isfinite(data["period"]) & ~unstable
    if aperiodic.any():
        ax2.fill_between(i, 0, 3.0, where=aperiodic, color="0.5", alpha=0.15,
                         label="least-damped mode aperiodic (no period)")
    if unstable.any():
        lo = i[np.argmax(unstable)]
        for ax in (ax1, ax2):
            ax.axvspan(lo, i[-1], facecolor="none", edgecolor="0.5", hatch="//", lw=0, label="unstable")
    ax1.plot([h["A_i_hat"]], [h["A_t_half"]], "ko", ms=7)
    ax1.annotate("A (reconstructed)\n" rf"$\hat I$ {h['A_i_hat']:g}, $t_{{1/2}}$ {h['A_t_half']:.3f}",
                 (h["A_i_hat"], h["A_t_half"]), xytext=(-60, 70), textcoords="offset points", fontsize=9,
                 arrowprops=dict(arrowstyle="->", color="0.3"))
    ax1.axhline(0.5, color="0.4", lw=0.8, ls=":")
    ax1.set_ylim(0, 3.0)
    ax1.set_ylabel(r"$t_{1/2}$ [orbits]")
    ax2.set_ylabel("period [orbits]")
    ax2.set_ylim(0, 3.0)
    ax2.set_xlabel(LABELS["i_hat"])
    ax1.set_title(r"Fig. 10: effect of the roll-yaw coupler, $b/a$ 3, $b'/a$ 2.5, $\hat\Gamma_2$ 0.73")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        dedupe_legend(ax, fontsize=9, loc="upper left")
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
    ax1.plot(it, th, "o-", color=_COLORS[0], lw=2, label="steepest descent from A (reconstructed)")
    ax1.axhline(opt.global_t_half, color=_COLORS[2], lw=2, ls="--",
                label=f"global optimum {opt.global_t_half:.4f}")
    ax1.axhline(0.28, color="0.4", lw=1, ls=":", label="paper after 12 iterations: 0.28")
    ax1.axhline(h["optimum_t_half"], color=_COLORS[1], lw=1, ls="-.",
                label=f"paper's optimum evaluated: {h['optimum_t_half']:.4f}")
    ax1.set_xlabel("iteration")
    ax1.set_ylabel(r"$t_{1/2}$ of the least-damped lateral mode [orbits]")
    ax1.set_title(r"$t_{1/2}$ per iteration")
    ax1.grid(True, alpha=0.3)
    dedupe_legend(ax1)
    edge = ax2.get_yaxis_transform()  # x in axes fraction: beside the path, at no (fake) iteration
    for k, key in enumerate(FREE):
        c = _COLORS[k]
        ax2.plot(it, [r[key] for r in opt.iterations], color=c, lw=1.8, ms=4, label=f"{SYMBOLS[key]} (descent)",
                 ls=("-", "--", "-.", ":")[k % 4], marker=MARKERS[k % len(MARKERS)])
        ax2.plot([1.06], [opt.global_design[key]], "*", color=c, ms=13, transform=edge, clip_on=False)
        ax2.plot([1.02], [paper[key]], "D", color=c, ms=7, mfc="none", mew=1.5, transform=edge, clip_on=False)
    ax2.plot([], [], "k*", ms=11, ls="none", label="global optimum (right edge)")
    ax2.plot([], [], "kD", ms=7, mfc="none", mew=1.5, ls="none",
             label="the paper's result after 12 iterations (right edge)")
    _log_y(ax2)
    ax2.set_xlabel("iteration")
    ax2.set_ylabel(r"design parameter ($b/a$, $b'/a$, $\hat\Gamma_2$, $\hat I$) [-]")
    ax2.set_title("the parameters along the path")
    ax2.grid(True, which="both", alpha=0.3)
    dedupe_legend(ax2, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3)
    fig.suptitle("Optimization of the lateral damping from point A (reconstructed), etkin-lateral: "
                 r"$b/a$, $b'/a$, $\hat\Gamma_2$, $\hat I$ free")
    return _save(fig, path)


# -- the rigid-body stability chart (docs/simulate.md; docs/model.md section 8) ---------------

def chart_data(quick: bool = False):
    """Beletsky's rigid-body pitch chart over (sigma_p, e): a batched Floquet (ggopt.core.analysis.floquet).

    Parameters
    ----------
    quick : bool
        A coarse grid (for tests): 10 sigma_p by 4 eccentricities (0, 0.1, 0.2, 0.3), which still has
        stable, unstable and unsolved cells. Each eccentricity is one batched Newton continuation step over
        every sigma_p, and the Newton steps that fail at large e are the chart's cost (the 10 by 11 grid to
        e = 0.5 took 7.1 s of CPU, this one 2.1 s).
    """
    from ggopt.core.analysis.floquet import stability_chart

    if quick:
        return stability_chart(np.linspace(0.1, 1.0, 10), np.linspace(0.0, 0.3, 4))
    return stability_chart(np.linspace(0.025, 1.0, 40), np.round(np.arange(0.0, 0.601, 0.01), 10))


def plot_stability_chart(chart, path: Path) -> Path:
    """Stable (|tr Phi| <= 2) and unstable regions of the odd periodic pitch motion of a rigid body.

    Parameters
    ----------
    chart : ggopt.core.analysis.floquet.Chart
    path : Path
        The PNG to write (atomically).
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    fig = _figure(7.5, 5.0)
    ax = fig.subplots()
    code = np.where(np.isnan(chart.trace), 0, np.where(chart.stable, 2, 1)).T  # (E, S)
    cmap = ListedColormap(["0.85", "tab:red", "tab:green"])
    ax.pcolormesh(chart.sigma, chart.e, code, cmap=cmap, vmin=-0.5, vmax=2.5, shading="nearest")
    ax.axvline(1.0 / 3.0, color="k", ls="--", lw=1.2)
    ax.text(1.0 / 3.0 + 0.01, chart.e[-1] * 0.6, "3 sigma_p = 1\n(first-order resonance)", va="top", fontsize=9)
    ax.set_xlabel("sigma_p = (A - C) / B")
    ax.set_ylabel("orbit eccentricity e")
    ax.set_title("Rigid body in pitch (Beletsky's equation): Floquet stability of the periodic motion")
    ax.legend(handles=[Patch(color="tab:green", label="stable (|tr| <= 2)"),
                       Patch(color="tab:red", label="unstable"),
                       Patch(color="0.85", label="no periodic solution by continuation from e = 0")],
              loc="upper right", fontsize=8)
    return _save(fig, path)
