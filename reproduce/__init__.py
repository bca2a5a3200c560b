"""Reproduce the paper's results: Figs. 4-10, the optimization, Section IV's trim and a report.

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

Times are in orbits, eigenvalues per radian of orbit angle (docs/model.md 1).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ggopt.configs.files import ensure_dir

from ggopt.configs.files import versions, write_text_atomic
import numpy as np

from .data import FREE, FULL, Grids, OptimizationPath, PAPER, QUICK, ReproduceError, _columns_csv, _csv, fig10_data, fig4_modes, fig5_data, fig6_data, fig7_data, fig89_data, figure_facts, headline, optimization_data
from .report import ReportRow, report_markdown, report_rows, spread
from .solar import SensitivityCase, SolarTrim, headroom, plot_solar, sensitivity_data, solar_rows, solar_trim_data
from .figures import fig7b_data, plot_fig10, plot_fig4, plot_fig5, plot_fig6, plot_fig7, plot_fig8, plot_fig9, plot_optimization, resonances, rigid_resonance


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


def _fig4_csv(modes) -> str:
    """fig4.csv: each mode's eigenvalue, t_half, period and shape (re, im per coordinate)."""
    coords = ("theta", "alpha", "beta")
    rows = [[m.symmetry, m.eigenvalue.real, m.eigenvalue.imag, m.t_half_orbits, m.period_orbits]
            + [x for c in coords for x in (m.shape[c].real, m.shape[c].imag)] for m in modes]
    return _csv(["symmetry", "re", "im", "t_half_orbits", "period_orbits"]
                + [f"shape_{c}_{p}" for c in coords for p in ("re", "im")], rows)


def _optimization_csv(opt: OptimizationPath) -> str:
    """optimization.csv: the descent's iterations, then the global optimum (no rows when it did not run)."""
    cols = ["iteration", "t_half"] + list(FREE)
    if not opt.available:
        return _csv(cols, [])
    rows = [[r["iteration"], r["t_half"]] + [r[k] for k in FREE] for r in opt.iterations]
    rows.append(["global", opt.global_t_half] + [opt.global_design[k] for k in FREE])
    return _csv(cols, rows)


def reproduce(out: str | Path = "reproduce", quick: bool = False, *, seed: int = 0,
              progress: Callable[[str], None] | None = None) -> ReproduceResult:
    """Compute and write Figs. 4-10, ``optimization.png``, Section IV's ``solar_trim.png`` and ``report.md``.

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
    final = ensure_dir(out, ReproduceError)
    # Everything is made in a hidden staging folder inside ``out`` and moved into place at the end:
    # an interrupted or failed run leaves no half-made report.
    out = Path(tempfile.mkdtemp(prefix=".reproduce-", dir=final))
    try:
        result = _reproduce(out, final, quick, seed, progress, t0)
        for p in result.files:
            os.replace(out / p.name, p)
        return result
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _provenance(seed: int, quick: bool) -> str:
    """report.md's last section: the versions and the seed that made it."""
    v = versions()
    return ("\n\n## Reproducibility\n\nMade by ggopt " + str(v["ggopt"]) + " with Python " + str(v["python"])
            + ", numpy " + str(v["numpy"]) + ", scipy " + str(v["scipy"]) + ", nlopt " + str(v["nlopt"])
            + f"; global-search seed {seed}" + (" (--quick grids)" if quick else "") + ".\n")


def _solar(out: Path, emit, quick: bool, h: dict) -> tuple[list, str]:
    """Section IV (docs/solar.md section 9): solar_trim.png and .csv, solar_sensitivity.csv; its rows and text.

    Adds the trims (deg) and the 20 deg altitude (km) to the headline numbers ``h``.
    """
    from .solar import sensitivity_csv, solar_csv, solar_markdown

    d = solar_trim_data(quick)
    emit(plot_solar(d, out / "solar_trim.png"))
    emit(write_text_atomic(out / "solar_trim.csv", solar_csv(d)))
    cases = sensitivity_data()
    emit(write_text_atomic(out / "solar_sensitivity.csv", sensitivity_csv(cases)))
    factor = headroom()
    h.update({"solar_trim_low_deg": d.low_deg, "solar_trim_geo_deg": d.geo_deg, "solar_trim_worst_low_deg":
              d.worst_low_deg, "solar_reach_20_km": d.reach_km, "solar_headroom": factor})
    return solar_rows(d), solar_markdown(d, cases, factor)


def _reproduce(out: Path, final: Path, quick: bool, seed: int, progress, t0: float) -> ReproduceResult:
    """Write every file into the staging folder ``out``; their final paths are in ``final``."""
    grids = QUICK if quick else FULL
    files: list[Path] = []

    def emit(p: Path) -> None:
        files.append(final / p.name)
        if progress:
            progress(str(final / p.name))

    h = headline()
    design, modes = fig4_modes()
    emit(plot_fig4(design, modes, out / "fig4.png"))
    emit(write_text_atomic(out / "fig4.csv", _fig4_csv(modes)))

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

    from .figures import chart_data, plot_stability_chart  # the rigid-body chart (docs/simulate.md)

    chart = chart_data(quick)
    emit(plot_stability_chart(chart, out / "stability_chart.png"))
    emit(write_text_atomic(out / "stability_chart.csv", _csv(
        ["sigma_p", "e", "trace", "stable", "amplitude_rad"],
        [[s, e, chart.trace[i, j], bool(chart.stable[i, j]), chart.amplitude[i, j]]
         for i, s in enumerate(chart.sigma) for j, e in enumerate(chart.e)])))

    opt = optimization_data(grids, seed)
    emit(plot_optimization(opt, h, out / "optimization.png"))
    emit(write_text_atomic(out / "optimization.csv", _optimization_csv(opt)))

    solar_rows_, solar_text = _solar(out, emit, quick, h)
    h.update(figure_facts(d5, d7, d89))
    rows = report_rows(h, opt) + solar_rows_
    elapsed = time.perf_counter() - t0
    emit(write_text_atomic(out / "report.md", report_markdown(rows, h, opt, quick, elapsed).rstrip("\n")
                           + "\n" + solar_text.rstrip("\n") + _provenance(seed, quick)))
    return ReproduceResult(final, files, rows, h, opt, time.perf_counter() - t0)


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
    "SolarTrim",
    "SensitivityCase",
    "solar_trim_data",
    "sensitivity_data",
    "headroom",
    "solar_rows",
    "plot_solar",
    "reproduce",
]
