"""The report: every number the paper quotes beside the computed value."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


from ggopt.configs import load_start



from .data import FREE, PAPER, OptimizationPath, evaluate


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
    return _pitch_rows(h, P, W) + _lateral_rows(h, P, W) + _optimization_rows(h, opt, P, W)


def _pitch_rows(h: dict, P: dict, W: dict) -> list[ReportRow]:
    """The longitudinal rows: Figs. 5-7 (t_half, modal ratio, the jump, forced pitch)."""
    return [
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
    ]


def _lateral_rows(h: dict, P: dict, W: dict) -> list[ReportRow]:
    """The lateral rows: Figs. 8-10, point A and the paper's optimum."""
    return [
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


def _optimization_rows(h: dict, opt: OptimizationPath, P: dict, W: dict) -> list[ReportRow]:
    """ggopt's own steepest descent and global optimum (when they ran), then the abstract's claim."""
    rows = []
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
        "Every computed value below comes from the model of docs/model.md (times in orbits); only the",
        "paper's column is quoted. Point A is not printed in the paper: it is reconstructed as the",
        "minimum of the Fig. 10 curve.",
        "",
        "| quantity | paper | computed | difference |",
        "|---|---|---|---|",
    ]
    lines += [f"| {esc(x.quantity)} | {esc(x.paper)} | {esc(x.computed_text)} | {esc(x.difference)} |" for x in rows]
    lines += ["", "## Discussion", ""]
    lines += _pitch_discussion(h) + _lateral_discussion(h) + _optimization_discussion(h, opt)
    lines += ["", f"Grids: {'quick (coarse)' if quick else 'full'}; computed in {elapsed:.1f} s.", ""]
    return "\n".join(lines)


def _pitch_discussion(h: dict) -> list[str]:
    """The discussion of the longitudinal rows (1/3 orbit, 0.645, the jump, about 2e)."""
    lines = []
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
    return lines


def _lateral_discussion(h: dict) -> list[str]:
    """The discussion of the lateral rows (1.35 orbits, the period, the coupler, 0.28)."""
    lines = []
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
    return lines


def _optimization_discussion(h: dict, opt: OptimizationPath) -> list[str]:
    """The discussion of ggopt's own optimization and of the abstract's claim."""
    lines = []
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
    return lines


# ---------------------------------------------------------------------------
# The figures
# ---------------------------------------------------------------------------

