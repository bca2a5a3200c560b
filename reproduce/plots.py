"""Figures of one design: the spacecraft drawn to scale, a simulation against the linear theory.

Used by ``ggopt report`` (:mod:`ggopt.reproduce.design_report`) and ``ggopt
simulate``. Each function returns a matplotlib Figure on the Agg canvas
(:func:`ggopt.reproduce.style.new_figure`); the caller saves or embeds it.

Frame (docs/model.md section 1): x along the flight direction, z the local
vertical positive towards the Earth, y completing the right-handed set (the
orbit normal). Lengths are in units of a (the hinge radius); with a
``[physical]`` length the axes are also marked in metres.
"""

from __future__ import annotations

import math

import numpy as np

from .style import COLORS, new_figure


# -- the spacecraft, to scale -------------------------------------------------------------------

def spacecraft_geometry(spacecraft, design: dict) -> dict:
    """Every part of a description at rest, in the orbiting frame, lengths in a.

    Each body's origin is its parent's origin plus its hinge (in the parent's
    axes, which at rest are the frame's); its parts are placed from its
    origin (docs/spacecraft.md).

    Returns
    -------
    dict
        ``rods``: list of (body, start (3,), end (3,), mass per length);
        ``points``: list of (body, position (3,), mass); ``solids``: list of
        (body, position (3,), mass, inertia (3,)); ``hinges``: list of (body,
        position (3,), joint).
    """
    from ggopt.core.spacecraft.description import evaluate_expr

    params = {k: np.asarray([float(design.get(k, p.value))]) for k, p in spacecraft.parameters.items()}

    def val(expr) -> float:
        return float(np.asarray(evaluate_expr(expr, params)).reshape(-1)[0])

    def vec(v) -> np.ndarray:
        return np.array([val(c) for c in v])

    origin: dict[str, np.ndarray] = {}
    out: dict = {"rods": [], "points": [], "solids": [], "hinges": []}
    for b in spacecraft.bodies:
        o = np.zeros(3) if b.parent is None else origin[b.parent] + vec(b.hinge)
        origin[b.name] = o
        if b.parent is not None:
            out["hinges"].append((b.name, o, b.joint))
        for part in b.parts:
            if part.kind == "rod":
                out["rods"].append((b.name, o + vec(part.a), o + vec(part.b), val(part.mass)))
            elif part.kind == "point":
                out["points"].append((b.name, o + vec(part.a), val(part.mass)))
            else:
                out["solids"].append((b.name, o + vec(part.a), val(part.mass), vec(part.inertia)))
    return out


#: The two views: (title, horizontal axis index, vertical axis index, sign of the vertical, its label).
_VIEWS = (("side view (from the orbit normal, +y)", 0, 2, -1.0, "zenith  (-z, away from the Earth)"),
          ("top view (from the zenith)", 0, 1, 1.0, "orbit normal  y"))


def spacecraft_figure(spacecraft, design: dict, *, title: str | None = None, size=(7.2, 3.9)):
    """Side and top views of a description at rest, drawn to scale (equal axes, lengths in a).

    Rods are lines (their width grows with mass per length), tip and point
    masses dots (area with mass), the body a square of the hinge radius, a
    mass-less solid (the roll-yaw coupler) a ring, hinges open circles. With a
    ``[physical]`` length a second scale in metres.
    """
    g = spacecraft_geometry(spacecraft, design)
    length_m = _physical_length(spacecraft)
    fig = new_figure(size)
    axes = fig.subplots(1, 2)
    hinge_r = max([float(np.linalg.norm(p)) for _, p, _ in g["hinges"]] or [1.0])
    ext = [hinge_r]
    for _, a, b, _ in g["rods"]:
        ext += [float(np.max(np.abs(a))), float(np.max(np.abs(b)))]
    for _, p, _ in g["points"]:
        ext.append(float(np.max(np.abs(p))))
    lim = 1.12 * max(ext)
    mu_max = max([m for *_, m in g["rods"]] or [1.0]) or 1.0
    for ax, (vt, i, j, sj, ylabel) in zip(axes, _VIEWS):
        for body, p, mass, inertia in g["solids"]:
            x, y = p[i], sj * p[j]
            if mass > 0:
                from matplotlib.patches import Rectangle

                s = hinge_r if g["hinges"] else 0.5
                ax.add_patch(Rectangle((x - s, y - s), 2 * s, 2 * s, facecolor="0.85", edgecolor="0.25", lw=1.0,
                                       zorder=1, label="body (a square of the hinge radius a)"))
            elif np.any(inertia != 0):
                ax.plot([x], [y], "o", ms=9, mfc="none", mec=COLORS[3], mew=1.6, zorder=4,
                        label="roll-yaw coupler (inertia only)")
        for body, a, b, m in g["rods"]:
            if np.allclose(a, b):
                continue
            ax.plot([a[i], b[i]], [sj * a[j], sj * b[j]], "-", color=COLORS[0], solid_capstyle="butt",
                    lw=1.2 + 2.0 * (m / mu_max if mu_max > 0 else 0.0), zorder=2, label="rod")
        for body, p, mass in g["points"]:
            if mass <= 0:
                continue
            ax.plot([p[i]], [sj * p[j]], "o", color=COLORS[1], ms=4 + 10 * min(1.0, math.sqrt(mass / 0.1)),
                    zorder=5, label="tip or point mass")
        for body, p, joint in g["hinges"]:
            ax.plot([p[i]], [sj * p[j]], "o", ms=6, mfc="white", mec="k", mew=1.2, zorder=6, label=f"hinge ({joint})")
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xlabel("flight direction  x  [a]")
        ax.set_ylabel(ylabel + "  [a]")
        ax.set_title(vt, fontsize=9)
        ax.grid(True, alpha=0.25)
        if length_m:
            sec = ax.secondary_xaxis("top", functions=(lambda v, L=length_m: v * L, lambda v, L=length_m: v / L))
            sec.set_xlabel(f"m  (a = {length_m:g} m)", fontsize=8)
            sec.tick_params(labelsize=7)
    handles, labels = [], []
    for ax in axes:
        h, lab = ax.get_legend_handles_labels()
        for hh, ll in zip(h, lab):
            if ll not in labels:
                handles.append(hh)
                labels.append(ll)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=min(4, len(labels)), fontsize=7.5, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _physical_length(spacecraft) -> float | None:
    """The description's ``[physical]`` length a in metres (parsed and checked at load), or None without one."""
    return None if spacecraft.physical is None else float(spacecraft.physical.length)


# -- a simulation against the linear theory -----------------------------------------------------

def simulation_figure(res, *, steady: bool = False, size=(8.0, 4.5), title: str | None = None):
    """Angles against orbits: the simulation (wide, light) and the linear theory (thin, dashed, on top).

    Coinciding curves stay visible: each coordinate has its own colour and a
    marker placed at staggered samples, and the linear line is drawn over
    the wide nonlinear one. After a tumble the angle axis is the nonlinear
    motion's range (the linear theory is clipped to it, not the reverse) and
    the tumble line names the angle that tumbled. With ``steady`` the linear
    overlay is the linear periodic motion (the forced response), as the
    simulation starts on the nonlinear one. The legend sits below the axes.
    """
    from .style import style as curve_style

    sim = res.sim
    t = sim.orbits
    x = np.degrees(sim.x[0])
    n = len(sim.coordinates)
    lx = np.degrees(_linear_overlay(res, steady))
    tumbled = bool(sim.tumbled[0])
    fig = new_figure(size)
    ax = fig.subplots()
    every = max(1, len(t) // 12)
    for i, c in enumerate(sim.coordinates):
        st = curve_style(i)
        mk = {"marker": st["marker"], "ms": 4.5, "markevery": (int(i * every / max(n, 1)), every)}
        ax.plot(t, x[:, i], color=st["color"], lw=2.6, alpha=0.45, solid_capstyle="butt", **mk, label=f"{c}")
        lin = lx[:, i].copy()
        if tumbled:
            lin[t > sim.tumble_orbit[0]] = np.nan
        ax.plot(t, lin, color=st["color"], lw=1.0, ls=(0, (4, 2)), zorder=3)
    if res.decay is not None and np.isfinite(res.decay.envelope[0]).any() and not tumbled:
        env = np.degrees(res.decay.envelope[0])
        ax.plot(t, env, color="k", lw=0.9, ls=":", label="decay envelope (least-damped mode)")
        ax.plot(t, -env, color="k", lw=0.9, ls=":")
    fin = np.isfinite(x)
    if tumbled and fin.any():
        lo, hi = float(np.min(x[fin])), float(np.max(x[fin]))
        pad = 0.08 * max(hi - lo, 1.0)
        ax.set_ylim(lo - pad, hi + pad)
        k = int(np.flatnonzero(np.any(fin, axis=1))[-1])
        worst = sim.coordinates[int(np.nanargmax(np.abs(x[k, :n])))]
        ax.axvline(sim.tumble_orbit[0], color="k", lw=0.8)
        ax.text(sim.tumble_orbit[0], hi + pad * 0.5,
                f" tumbled: {worst} reached {sim.tumble_deg:g} deg at orbit {sim.tumble_orbit[0]:.3f}",
                va="top", ha="right", fontsize=8, bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8})
        ax.plot([], [], color="gray", ls=(0, (4, 2)), lw=1.0, label="linear theory (clipped to the simulated range)")
    else:
        ax.plot([], [], color="gray", ls=(0, (4, 2)), lw=1.0,
                label="linear theory" + (" (its periodic motion)" if steady else ""))
    ax.plot([], [], color="gray", lw=2.6, alpha=0.45, label="simulation (nonlinear)" if res.model != "linear"
            else "simulation (linear equations)")
    ax.set_xlabel("time [orbits]")
    ax.set_ylabel("angle [deg]")
    end = t[-1] if not tumbled else min(t[-1], 1.15 * float(sim.tumble_orbit[0]))
    ax.set_xlim(t[0], end)
    ax.grid(alpha=0.3)
    ax.set_title(title or f"ggopt simulate {res.group} ({res.model}), e = {res.e:g}", fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(5, len(labels)), fontsize=8, frameon=False)
    return fig


def _linear_overlay(res, steady: bool) -> np.ndarray:
    """The linear theory's motion, (T, 2n): from the simulation's start, or on its own periodic motion."""
    if not steady or not res.e:
        return res.linear_x
    from ggopt.core.analysis.simulate import linear_prediction

    Q = res.lin.forced()[0]
    z = res.e * Q * np.exp(1j * res.sim.gamma[0])
    x0 = np.concatenate([np.imag(z), np.real(z)])
    return linear_prediction(res.lin, x0, res.sim.gamma, res.e)[0]


# -- the solar ceiling ---------------------------------------------------------------------------------

def ceiling_row(spring, c) -> dict:
    """One spring's ceiling (a :class:`ggopt.core.solar.Ceiling`), its crossings, windows and grid, as the
    JSON of ``ggopt solar ceiling`` and the rows :func:`ceiling_figure` draws."""
    return {"spring_N_m_per_rad": spring, "ceiling_km": c.ceiling_km, "bracket_km": list(c.bracket),
            "crossings": [{"altitude_km": h, "direction": d} for h, d in c.crossings],
            "windows_km": [list(w) for w in c.windows],
            "grid": [{"altitude_km": float(a), "error_deg": math.degrees(float(e)), "periodicity": float(pp),
                      "over_limit": bool(not np.isfinite(e))}
                     for a, e, pp in zip(c.altitudes, c.errors, c.periodicity)]}


def ceiling_figure(rows: list, budget: float, size=(6.4, 4.2)):
    """The ceiling search (``ggopt solar ceiling --figure``), readable with one spring or several.

    One case: the peak pointing error of the periodic motion against altitude (log), the budget, the
    ceiling with its bracket shaded, windows below it, and the altitudes where the error passed twice
    the budget (the search stops those) marked at the top. Several springs: the ceiling against the
    spring stiffness with its bracket as error bars, and t_half at 500 km on a second axis (hollow
    markers, so neither hides the other). ``rows`` as cli/solar.py's ``_ceiling_row``.
    """
    from .style import COLORS, log_axis

    fig = new_figure(size)
    ax = fig.subplots()
    if len(rows) == 1:
        row = rows[0]
        g = row["grid"]
        h = np.array([p["altitude_km"] for p in g])
        e = np.array([np.nan if p["over_limit"] else p["error_deg"] for p in g], float)
        o = np.argsort(h)
        ax.plot(h[o], e[o], "o-", color=COLORS[0], ms=4, lw=1.2, label="peak pointing error (simulated altitudes)")
        over = np.array([p["over_limit"] for p in g], bool)
        top = max(2.0 * budget, float(np.nanmax(e)) if np.isfinite(e).any() else 2.0 * budget)
        if over.any():
            ax.plot(h[over], np.full(over.sum(), top * 1.02), "^", color=COLORS[1], ms=6, mfc="none",
                    label=f"over {2 * budget:g} deg (search stopped)")
        ax.axhline(budget, color="k", ls="--", lw=1.0, label=f"budget {budget:g} deg")
        c, (b0, b1) = row["ceiling_km"], row["bracket_km"]
        if np.isfinite(c):
            ax.axvspan(b0, b1, color=COLORS[2], alpha=0.25, lw=0, label=f"bracket {b0:,.0f}-{b1:,.0f} km")
            ax.axvline(c, color=COLORS[2], lw=1.4, label=f"ceiling {c:,.0f} km")
        for w0, w1 in row.get("windows_km", []):
            ax.axvspan(w0, w1, color=COLORS[1], alpha=0.15, lw=0, label="over budget below the ceiling")
        ax.set_ylim(0, top * 1.08)
        ax.set_xlim(h.min() / 1.15, h.max() * 1.15)
        log_axis(ax, "x")
        ax.set_xlabel("altitude [km]")
        ax.set_ylabel("peak body roll, pitch or yaw [deg]")
        k = row.get("spring_N_m_per_rad")
        ax.set_title(f"ceiling for {budget:g} deg" + ("" if k is None else f", hinge spring {k:g} N m/rad"),
                     fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
        return fig
    ks = np.array([r["spring_N_m_per_rad"] or 0.0 for r in rows], float)
    c = np.array([r["ceiling_km"] for r in rows], float)
    lo = np.array([r["bracket_km"][0] for r in rows], float)
    hi = np.array([r["bracket_km"][1] for r in rows], float)
    o = np.argsort(ks)
    ax.errorbar(ks[o], c[o], yerr=[np.maximum(c - lo, 0)[o], np.maximum(hi - c, 0)[o]], fmt="o-", color=COLORS[0],
                ms=5, capsize=3, label=f"ceiling for {budget:g} deg (bar: bracket)")
    ax.set_xlabel("hinge spring [N m/rad]")
    ax.set_ylabel("ceiling [km]", color=COLORS[0])
    span = float(ks.max() - ks.min()) or max(abs(float(ks.max())), 1e-6)
    ax.set_xlim(ks.min() - 0.06 * span, ks.max() + 0.06 * span)
    ax.ticklabel_format(axis="x", style="sci", scilimits=(-3, 3))
    ax.grid(True, alpha=0.3)
    th = np.array([np.nan if r.get("t_half_500km") is None else r["t_half_500km"] for r in rows], float)
    handles, labels = ax.get_legend_handles_labels()
    if np.isfinite(th).any():
        ax2 = ax.twinx()
        ln = ax2.plot(ks[o], th[o], "s--", color=COLORS[1], ms=7, mfc="none", mew=1.3, label="t_half at 500 km")
        ax2.set_ylabel("t_half at 500 km [orbits]", color=COLORS[1])
        handles += ln
        labels += [ln[0].get_label()]
    fig.legend(handles, labels, fontsize=8, loc="outside lower center", ncol=2, frameon=False)
    return fig
