"""The paper's Section IV: the typical rod's trim against altitude, and how it depends on the rod's data.

docs/solar.md sections 4, 7 and 9. The spacecraft is the shipped ``typical-rod`` description
(Etkin's three-axis spacecraft with 30.5 m STEM-type rods of 12.7 mm diameter). Every number is
computed by :func:`ggopt.core.environment.solar.trim` (the light across the undeflected rods) and
:func:`ggopt.core.environment.solar.worst_trim` (the worst of 24 in-plane sun directions); the only literals
are the paper's statements (:data:`ggopt.reproduce.data.PAPER`) and the grids.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from ggopt.configs import resolve_design
from ggopt.configs.solar import physical_of
from ggopt.core.spacecraft.multibody import nonlinear_equations
from ggopt.core.environment.radiation import Optics
from ggopt.core.environment.solar import EPS_KEY, GEO_ALTITUDE_KM, OBJECTIVE_ALTITUDE_KM, SolarEquations, solar_params, trim, worst_trim

from .data import PAPER, _csv

#: The description of Section IV (docs/solar.md section 9).
PRESET = "typical-rod"
#: The two altitudes of the paper's statement, km: 4000 statute miles, and synchronous altitude.
LOW_KM, GEO_KM = OBJECTIVE_ALTITUDE_KM, GEO_ALTITUDE_KM
#: Where the sensitivity table gives the trim, km.
SENSITIVITY_KM = (500.0, LOW_KM, GEO_KM)


@dataclass(frozen=True)
class SolarTrim:
    """The typical rod's trim against altitude (docs/solar.md sections 7 and 9).

    Attributes
    ----------
    altitude_km : ndarray, shape (K,)
        The light-across grid, km (ascending; it includes LOW_KM and GEO_KM).
    across_deg : ndarray, shape (K,)
        The largest rod trim with the light across the undeflected rods, deg (NaN: blown over).
    worst_altitude_km : ndarray, shape (W,)
    worst_deg : ndarray, shape (W,)
        The worst of 24 in-plane sun directions, deg (NaN where some direction blows the rods over).
    low_deg, geo_deg, worst_low_deg : float
        The trim at LOW_KM and GEO_KM (light across), and at LOW_KM for the worst sun, deg.
    reach_km : float
        The altitude where the light-across trim reaches the paper's 20 deg, km (Brent's method).
    """

    altitude_km: np.ndarray
    across_deg: np.ndarray
    worst_altitude_km: np.ndarray
    worst_deg: np.ndarray
    low_deg: float
    geo_deg: float
    worst_low_deg: float
    reach_km: float


def _spacecraft():
    """(design, Physical) of the typical rod."""
    r = resolve_design("three-axis", PRESET, None, ())
    return r, physical_of(r.spacecraft)


def _equations(r, ph) -> SolarEquations:
    return SolarEquations(nonlinear_equations(r.spacecraft), ph)


def _across(eqs, design, ph, altitudes, eps_scale=1.0) -> np.ndarray:
    """The light-across trim, deg, at each altitude (NaN where blown over)."""
    p = solar_params(design, ph, np.asarray(altitudes, float), shadow=False)
    p[EPS_KEY] = p[EPS_KEY] * eps_scale
    return np.degrees(trim(eqs, p).angle)


def solar_trim_data(quick: bool = False) -> SolarTrim:
    """The typical rod's trim against altitude, light across and worst in-plane sun.

    Parameters
    ----------
    quick : bool
        A coarse grid (16 altitudes, the worst sun at 500 km and LOW_KM only) for ``--quick``;
        else 40 altitudes and the worst sun at 7 altitudes from 500 to 20,000 km and LOW_KM (a
        direction that blows the rods over costs seconds: the continuation shrinks its step).
    """
    r, ph = _spacecraft()
    eqs = _equations(r, ph)
    grid = np.geomspace(500.0, 40_000.0, 16 if quick else 40)
    h = np.unique(np.concatenate([grid, [LOW_KM, GEO_KM]]))
    across = _across(eqs, r.design, ph, h)
    wh = np.array([500.0, LOW_KM]) if quick else np.unique(np.concatenate([np.geomspace(500.0, 20_000.0, 7), [LOW_KM]]))
    _, worst = worst_trim(eqs, solar_params(r.design, ph, wh, shadow=False))
    target = PAPER["solar_low"][0]
    f = lambda logh: float(_across(eqs, r.design, ph, [math.exp(logh)])[0]) - target
    k = int(np.argmax(np.nan_to_num(across, nan=90.0) >= target))  # the grid's bracket of the crossing
    reach = math.exp(brentq(f, math.log(h[k - 1]), math.log(h[k]), xtol=1e-4))
    at = lambda a: float(across[np.flatnonzero(h == a)[0]])
    return SolarTrim(h, across, wh, np.degrees(worst), at(LOW_KM), at(GEO_KM),
                     float(np.degrees(worst[np.flatnonzero(wh == LOW_KM)[0]])), reach)


@dataclass(frozen=True)
class SensitivityCase:
    """One change of the rod's data and the trims it gives (docs/solar.md section 9).

    Attributes
    ----------
    label : str
    diameter, wall, length : float
        Factors on the shipped rod's diameter, wall thickness (so mass per length) and length.
    optics : Optics
    ratio : float
        The factor on d / (mu L), on which the closed form Eq. (4.4) says the trim depends
        (mu = pi d t rho for a thin-walled tube: the diameter cancels).
    trim_deg : tuple of float
        The light-across trim at SENSITIVITY_KM, deg (NaN: blown over).
    closed_form_deg : tuple of float
        atan(ratio tan(shipped trim)): Eq. (4.4)'s scaling applied to the shipped trim (NaN for an
        optics change, which the formula does not scale).
    """

    label: str
    diameter: float
    wall: float
    length: float
    optics: Optics
    ratio: float
    trim_deg: tuple
    closed_form_deg: tuple


#: The changes of the sensitivity table: (label, diameter, wall, length factors, optics or None).
CHANGES = (
    ("as shipped", 1.0, 1.0, 1.0, None),
    ("diameter halved (6.35 mm), same wall", 0.5, 1.0, 1.0, None),
    ("diameter doubled (25.4 mm), same wall", 2.0, 1.0, 1.0, None),
    ("wall (so mass per length) halved", 1.0, 0.5, 1.0, None),
    ("wall (so mass per length) doubled", 1.0, 2.0, 1.0, None),
    ("rods halved (15.25 m), spacecraft scaled", 1.0, 1.0, 0.5, None),
    ("rods doubled (61 m), spacecraft scaled", 1.0, 1.0, 2.0, None),
    ("80 % specular, 20 % absorbed", 1.0, 1.0, 1.0, Optics(0.2, 0.8, 0.0)),
    ("80 % diffuse, 20 % absorbed", 1.0, 1.0, 1.0, Optics(0.2, 0.0, 0.8)),
)


def _changed(ph, diameter, wall, length, optics):
    """The Physical of a changed rod: mu scales with diameter x wall; the spacecraft keeps b/a = 3 and
    mu = 0.0025 m_b/a, so a scales with the rods and m_b with mu a."""
    rods = tuple(dataclasses.replace(r, diameter=r.diameter * diameter, optics=optics or r.optics) for r in ph.rods)
    return dataclasses.replace(ph, body_mass=ph.body_mass * diameter * wall * length, length=ph.length * length,
                               rods=rods)


def sensitivity_data() -> list[SensitivityCase]:
    """The light-across trim at 500, 6,437 and 35,786 km for each change of :data:`CHANGES`, computed."""
    r, ph = _spacecraft()
    out, base = [], None
    for label, dd, wall, length, optics in CHANGES:
        ph2 = _changed(ph, dd, wall, length, optics)
        t = _across(_equations(r, ph2), r.design, ph2, SENSITIVITY_KM)
        base = t if base is None else base
        ratio = dd / (dd * wall * length)
        closed = (tuple(float(np.degrees(np.arctan(ratio * np.tan(np.radians(b))))) for b in base)
                  if optics is None else (math.nan,) * len(base))
        out.append(SensitivityCase(label, dd, wall, length, optics or ph.rods[0].optics, ratio,
                                   tuple(float(x) for x in t), tuple(closed)))
    return out


def headroom(target_deg: float | None = None) -> float:
    """The factor on the rod's d / (mu L) at which the light-across trim at LOW_KM reaches ``target_deg``.

    Parameters
    ----------
    target_deg : float, optional
        Default the paper's 20 deg. The factor scales the radiation strength (Eq. (5.1)), which is
        what d / (mu L) does (docs/solar.md section 9).
    """
    target = PAPER["solar_low"][0] if target_deg is None else target_deg
    r, ph = _spacecraft()
    eqs = _equations(r, ph)
    f = lambda logf: float(_across(eqs, r.design, ph, [LOW_KM], math.exp(logf))[0]) - target
    # Bracket from the closed form's scaling (Eq. (4.4): tan(delta) proportional to d / (mu L)), widened if need be.
    guess = math.log(math.tan(math.radians(target)) / math.tan(math.radians(f(0.0) + target)))
    try:
        return math.exp(brentq(f, guess - 0.05, guess + 0.05, xtol=1e-4))
    except ValueError:  # no sign change in the narrow bracket
        return math.exp(brentq(f, min(0.0, guess) - 1.0, max(0.0, guess) + 1.0, xtol=1e-4))


def solar_csv(d: SolarTrim) -> str:
    """solar_trim.csv: altitude, the light-across trim and (where computed) the worst-sun trim, deg.

    Parameters
    ----------
    d : SolarTrim
    """
    worst = dict(zip(d.worst_altitude_km.tolist(), d.worst_deg.tolist()))
    rows = [[h, a, worst.get(h), "" if h not in worst else str(not np.isfinite(worst[h])).lower()]
            for h, a in zip(d.altitude_km.tolist(), d.across_deg.tolist())]
    rows += [[h, None, w, str(not np.isfinite(w)).lower()] for h, w in worst.items() if h not in set(d.altitude_km)]
    rows.sort(key=lambda r: r[0])
    return _csv(["altitude_km", "trim_across_deg", "trim_worst_deg", "worst_blown_over"], rows)


def sensitivity_csv(cases: list[SensitivityCase]) -> str:
    """solar_sensitivity.csv: one row per change, the trims and the closed form's scaling.

    Parameters
    ----------
    cases : list of SensitivityCase
    """
    km = [f"{h:g}" for h in SENSITIVITY_KM]
    head = (["change", "diameter_factor", "wall_factor", "length_factor", "absorbed", "specular", "diffuse",
             "d_over_mu_L_factor"] + [f"trim_{k}_km_deg" for k in km] + [f"closed_form_{k}_km_deg" for k in km])
    rows = [[c.label, c.diameter, c.wall, c.length, c.optics.absorbed, c.optics.specular, c.optics.diffuse, c.ratio,
             *c.trim_deg, *c.closed_form_deg] for c in cases]
    return _csv(head, rows)


# ---------------------------------------------------------------------------
# The report's rows and discussion, and the figure
# ---------------------------------------------------------------------------


def solar_rows(d: SolarTrim) -> list:
    """The report rows of Section IV: the paper's statement against the computed trims.

    Parameters
    ----------
    d : SolarTrim
        From :func:`solar_trim_data`.
    """
    from .report import ReportRow, _diff

    low, geo = PAPER["solar_low"], PAPER["solar_geo"]
    below = d.altitude_km <= LOW_KM
    i = int(np.nanargmax(np.where(below, d.across_deg, -np.inf)))
    top = float(d.across_deg[i])
    miss = d.reach_km - LOW_KM
    return [
        ReportRow("trim_4000mi", f"typical rod: largest trim from 500 to {LOW_KM:,.0f} km, light across the rods [deg]",
                  "under 20", top, f"{top:.2f} (at {d.altitude_km[i]:,.0f} km)",
                  "holds" if top < low[0] else "does not hold", low[1]),
        ReportRow("trim_reach_20", "typical rod: altitude where the trim reaches 20 deg, light across [km]",
                  "about 6,437 (4000 miles)", d.reach_km, f"{d.reach_km:,.0f}",
                  f"{miss:+,.0f} km ({100.0 * miss / LOW_KM:+.1f} %)", low[1]),
        ReportRow("trim_worst_4000mi", f"typical rod: trim at {LOW_KM:,.0f} km, worst of 24 in-plane sun directions [deg]",
                  "under 20", d.worst_low_deg, f"{d.worst_low_deg:.2f}",
                  "holds" if d.worst_low_deg < low[0] else "does not hold", low[1]),
        ReportRow("trim_geo", f"typical rod: trim at {GEO_KM:,.0f} km (synchronous), light across the rods [deg]",
                  "near 80", d.geo_deg, f"{d.geo_deg:.2f}", _diff(d.geo_deg, geo[0]), geo[1]),
    ]


def solar_markdown(d: SolarTrim, cases: list[SensitivityCase], factor: float) -> str:
    """report.md's Section IV part: the discussion and the sensitivity table.

    Parameters
    ----------
    d : SolarTrim
    cases : list of SensitivityCase
        From :func:`sensitivity_data`.
    factor : float
        From :func:`headroom`.
    """
    blown = d.worst_altitude_km[~np.isfinite(d.worst_deg)]
    base = cases[0].trim_deg
    lines = ["", "## Section IV: the typical rod's trim under sunlight", "",
             f"The shipped `{PRESET}` description (docs/solar.md section 9: 30.5 m STEM-type rods of 12.7 mm, "
             "representative data, not a flight boom's data sheet), its rods' static trim with the light across the "
             f"undeflected rods (`ggopt solar trim`): {base[0]:.2f} deg at 500 km, {d.low_deg:.2f} at "
             f"{LOW_KM:,.0f} km and {d.geo_deg:.2f} at {GEO_KM:,.0f} km (solar_trim.png, solar_trim.csv). It reaches "
             f"20 deg at {d.reach_km:,.0f} km, so the paper's \"under 20 degrees below about 4000 miles\" holds with "
             f"{d.reach_km - LOW_KM:,.0f} km to spare, and \"near 80\" at synchronous altitude is "
             f"{d.geo_deg - 80.0:+.2f} deg from 80. With the worst of 24 in-plane sun directions the trim at "
             f"{LOW_KM:,.0f} km is {d.worst_low_deg:.2f} deg"
             + (f"; at {blown.min():,.0f} km some direction blows the rods over (not yet at "
                f"{np.max(d.worst_altitude_km[d.worst_altitude_km < blown.min()], initial=0.0):,.0f} km, the grid's "
                "altitude below)."
                if blown.size else "."),
             "",
             "**Sensitivity to the rod's data** (solar_sensitivity.csv). For a fixed design the trim depends on the "
             "rod only through d / (mu L) and its optics: the radiation strength is P d / (m_b omega_0^2) "
             "(docs/solar.md Eq. (5.1)) and m_b = mu a / 0.0025 with a = L / 6. For a thin-walled tube "
             "mu = pi d t rho, so the diameter cancels. The closed form of one black rod hinged at the mass centre, "
             "tan(delta) = P d / (2 mu omega_0^2 L) (Eq. (4.4)), scales tan(delta) by the factor on d / (mu L); its "
             "column applies that factor to the shipped trim. The statement at 4000 miles holds as long as "
             f"d / (mu L) is at most {factor:.3f} times the shipped rod's (computed: the factor at which the trim at "
             f"{LOW_KM:,.0f} km reaches 20 deg), for example a wall or a rod no more than {factor:.2f} times thinner "
             "or shorter. At synchronous altitude tan(delta) is large, so the trim changes much less.",
             "",
             "| change | d / (mu L) | " + " | ".join(f"{h:,.0f} km, deg" for h in SENSITIVITY_KM)
             + f" | closed-form scaling at {LOW_KM:,.0f} / {GEO_KM:,.0f} km |",
             "|---|---|" + "---|" * len(SENSITIVITY_KM) + "---|"]
    fmt = lambda x: "blown over" if not math.isfinite(x) else f"{x:.2f}"
    for c in cases:
        cf = "-" if not math.isfinite(c.closed_form_deg[1]) else f"{c.closed_form_deg[1]:.2f} / {c.closed_form_deg[2]:.2f}"
        lines.append(f"| {c.label} | x{c.ratio:g} | " + " | ".join(fmt(x) for x in c.trim_deg) + f" | {cf} |")
    return "\n".join(lines) + "\n"


def plot_solar(d: SolarTrim, path: Path) -> Path:
    """The trim against altitude (log), light across and worst sun, with the paper's two statements marked.

    Parameters
    ----------
    d : SolarTrim
        From :func:`solar_trim_data`.
    path : Path
        The PNG to write (atomically).
    """
    from .figures import _figure, _save
    from .style import COLORS, log_axis

    fig = _figure(8.5, 5.5)
    ax = fig.subplots()
    ax.plot(d.altitude_km, d.across_deg, color=COLORS[0], lw=2, label="light across the undeflected rods")
    ok = np.isfinite(d.worst_deg)
    ax.plot(d.worst_altitude_km[ok], d.worst_deg[ok], color=COLORS[1], ls="--" if ok.sum() >= 4 else "none",
            marker="s", ms=5, label="worst of 24 in-plane sun directions")  # no line across a coarse (--quick) grid
    if (~ok).any():
        ax.plot(d.worst_altitude_km[~ok], np.full((~ok).sum(), 90.0), "x", color=COLORS[1], ms=9, mew=2,
                label="worst sun: blown over (no equilibrium)")
    ax.plot([d.altitude_km[0], LOW_KM], [20.0, 20.0], color="k", lw=1.2, ls=":")
    ax.plot([LOW_KM], [20.0], "kv", ms=8, label=f"paper: under 20 deg below {LOW_KM:,.0f} km (4000 miles)")
    ax.plot([GEO_KM], [80.0], "k*", ms=12, label=f"paper: near 80 deg at {GEO_KM:,.0f} km (synchronous)")
    ax.axvline(d.reach_km, color="0.5", lw=0.8, ls="-.")
    ax.annotate(f"20 deg reached at {d.reach_km:,.0f} km", (d.reach_km, 20.0), xytext=(8, -18),
                textcoords="offset points", fontsize=8, color="0.3")
    ax.set_ylim(0.0, 92.0)
    log_axis(ax, "x")
    ax.set_xlabel("circular orbit altitude [km]")
    ax.set_ylabel("rod trim angle [deg]")
    ax.set_title(f"Section IV: trim of the typical rod ({PRESET}) against altitude")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    return _save(fig, path)
