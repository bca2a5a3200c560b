"""`ggopt reproduce`: every file written, real PNGs, CSV data beside each
figure, and the report's values against docs/model.md section 7.

Reference values are docs/model.md section 7 rows (the model's own error is below 1e-7);
tolerances are half a unit of the last digit quoted there.
"""

from __future__ import annotations

import csv
import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.core import inertias
from .paper import as_batch, evaluate
from ggopt.reproduce import (
    QUICK,
    fig6_data,
    headline,
    resonances,
    rigid_resonance,
)
from ggopt.configs.files import write_bytes_atomic, write_text_atomic

#: One xdist worker runs this module, so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_reproduce")

#: Wall time of the module's one reproduce run, s (measured around the CLI call).
WALL: dict[str, float] = {}
#: What the library's Section IV functions returned to that run: (name, args, result) per call.
CALLS: list[tuple] = []

FIGURES = ["fig4", "fig5", "fig6", "fig7", "fig8", "fig9", "fig10", "optimization", "stability_chart", "solar_trim"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def out(tmp_path_factory) -> Path:
    """One quick reproduce through the CLI, shared by the tests of this module.

    The run's calls of the library functions ``solar_trim_data`` and ``headroom`` are recorded (in
    :data:`CALLS`, the functions themselves called through), so the tests of those values check what the
    library returned to this run instead of computing the trims a second time (about 3.5 s of CPU)."""
    import ggopt.reproduce as rp

    folder = tmp_path_factory.mktemp("reproduce")

    def spy(name):
        real = getattr(rp, name)

        def call(*args, **kw):
            result = real(*args, **kw)
            CALLS.append((name, args, kw, result))
            return result
        return call

    with pytest.MonkeyPatch.context() as mp:
        for name in ("solar_trim_data", "headroom"):
            mp.setattr(rp, name, spy(name))
        t0 = time.perf_counter()
        r = CliRunner().invoke(cli, ["reproduce", "--quick", "--out", str(folder)])
        WALL["reproduce"] = time.perf_counter() - t0
    assert r.exit_code == 0, r.output
    assert "report:" in r.stdout
    return folder


@pytest.fixture(scope="module")
def h() -> dict:
    return headline()


def report_table(path: Path) -> dict[str, list[str]]:
    """The rows of report.md's table: quantity -> [paper, computed, difference]."""
    rows = {}
    for line in path.read_text().splitlines():
        if line.startswith("| ") and not line.startswith("| quantity") and not line.startswith("|---"):
            cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows[cells[0]] = cells[1:]
    return rows


def test_every_file_is_written(out):
    names = {p.name for p in out.iterdir()}
    for f in FIGURES:
        assert f"{f}.png" in names and f"{f}.csv" in names, f
    assert "report.md" in names
    assert not [n for n in names if n.endswith(".tmp")], "a temporary file was left behind"


@pytest.mark.parametrize("name", FIGURES)
def test_images_are_real_pngs(out, name):
    data = (out / f"{name}.png").read_bytes()
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    # Readable at 100 %: at least 600 x 400 pixels (100 dpi), and not a blank canvas.
    assert width >= 600 and height >= 400, (width, height)
    assert len(data) > 20_000, len(data)


def test_csv_data_beside_each_figure(out):
    with open(out / "fig5.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(QUICK.b_a) * len(QUICK.gamma1)
    assert set(rows[0]) == {"b_a", "gamma1", "t_half_antisymmetric", "t_half_symmetric"}
    # The row at b_a 5 nearest gamma1 0.4 matches evaluate() directly (same model, same numbers).
    r = min((r for r in rows if float(r["b_a"]) == 5.0), key=lambda r: abs(float(r["gamma1"]) - 0.4))
    ev = evaluate("longitudinal", _fig5_design(float(r["gamma1"])))
    assert float(r["t_half_antisymmetric"]) == pytest.approx(ev.t_half(symmetry="antisymmetric")[0], rel=1e-12)
    with open(out / "fig4.csv") as fh:
        modes = list(csv.DictReader(fh))
    # docs/model.md 7: b_a 5, gamma1 0.4 has two antisymmetric modes and the symmetric one.
    assert sorted(m["symmetry"] for m in modes) == ["antisymmetric", "antisymmetric", "symmetric"]
    with open(out / "optimization.csv") as fh:
        opt = list(csv.DictReader(fh))
    assert [r["iteration"] for r in opt[:13]] == [str(i) for i in range(13)]
    assert opt[-1]["iteration"] == "global"
    assert float(opt[0]["t_half"]) == pytest.approx(0.4680, abs=5e-5)  # docs/model.md 7: point A


def _fig5_design(gamma1: float) -> dict:
    from ggopt.configs import resolve_design

    return resolve_design("longitudinal", None, None, [("b_a", 5.0), ("gamma1", gamma1)]).design


# docs/model.md section 7: (report row key, model value, tolerance).
MODEL_ROWS = [
    ("one_third", 0.3408, 5e-5),
    ("ratio", 0.6437, 5e-5),
    ("two_e", 2.0058, 5e-5),
    ("two_e_b5", 4.2115, 5e-5),
    ("resonance", 15.600, 5e-4),
    ("lateral_best", 1.3530, 5e-5),
    ("lateral_period", 1.71, 5e-3),
    ("coupler_0", 1.353, 5e-4),
    ("coupler_min", 0.468, 1e-3),
    ("A", 0.4680, 5e-5),
    ("optimum", 0.3099, 5e-5),
]


@pytest.mark.parametrize("key,value,tol", MODEL_ROWS)
def test_report_values_match_model(out, h, key, value, tol):
    from ggopt.reproduce import OptimizationPath, report_rows

    rows = {r.key: r for r in report_rows(h, OptimizationPath(False))}
    assert rows[key].computed == pytest.approx(value, abs=tol)
    # ... and report.md shows that value in its computed column.
    table = report_table(out / "report.md")
    (cells,) = [c for q, c in table.items() if q == rows[key].quantity]
    shown = float(re.match(r"[-+0-9.]+", cells[1]).group())
    assert shown == pytest.approx(value, abs=max(tol, 5e-4))


def test_report_covers_every_quoted_number(out):
    table = report_table(out / "report.md")
    papers = " ; ".join(c[0] for c in table.values())
    for quoted in ("1/3", "0.645", "0.4", "about 2", "1.35", "less than 0.5", "0.28", "1.5 to 2"):
        assert quoted in papers, quoted
    text = (out / "report.md").read_text()
    assert "reconstructed" in text  # point A is named as reconstructed
    assert "## Discussion" in text
    # The 0.28 rows: the paper's optimum evaluated (0.3099, docs/model.md 7), and ggopt's own descent
    # from A, which reaches the paper's 0.28 in its 12 iterations (docs/model.md section 7).
    descent = [c for q, c in table.items() if q.startswith("steepest descent from A")]
    assert descent and float(descent[0][1].split()[0]) <= 0.28


def test_paper_optimum_parameters_in_report(out):
    table = report_table(out / "report.md")
    (q,) = [q for q in table if q.startswith("the paper's optimum evaluated")]
    for p in ("b_a 3.32", "bp_a 3.09", "gamma2 0.637", "i_hat 0.218"):  # the paper's quoted parameters
        assert p in q


def test_jump_is_where_the_antisymmetric_dampings_cross(h):
    """Invariant: at the computed jump the two periodic antisymmetric modes have equal Re s."""
    j = h["jump_gamma1"]
    assert 0.35 <= j <= 0.45  # the paper's "jump at 0.4", quoted to one digit
    s = evaluate("longitudinal", _fig5_design(j)).eigenvalues(symmetry="antisymmetric")[0]
    re_parts = np.sort(np.real(s[np.imag(s) > 0]))
    assert len(re_parts) == 2
    assert re_parts[1] - re_parts[0] == pytest.approx(0.0, abs=1e-8)
    assert abs(h["jump_period_below"] - h["jump_period_above"]) > 0.1


def test_fig6_shows_the_jump_for_b5():
    d = fig6_data(QUICK)
    sel = d["b_a"] == 5.0
    g, p = d["gamma1"][sel], d["period_antisymmetric"][sel]
    k = int(np.argmax(np.abs(np.diff(p))))
    assert abs(p[k + 1] - p[k]) > 0.1
    assert 0.35 <= g[k] <= 0.45 and 0.35 <= g[k + 1] <= 0.45 + 0.03


def test_resonances_are_where_a_period_is_one_orbit():
    """Invariant: at the undamped resonance |Im s| = 1; at the rigid one 3 B4/B = 1 (docs/model.md 3)."""
    (b,) = resonances(np.linspace(1.5, 10.0, 60))
    d = dict(_fig5_design(0.0), b_a=b)
    w = np.abs(np.imag(evaluate("longitudinal", d).eigenvalues(symmetry="antisymmetric")[0]))
    assert np.min(np.abs(w - 1.0)) < 1e-8
    r = rigid_resonance()
    c = inertias(as_batch(dict(_fig5_design(0.4), b_a=r))[0])
    assert 3.0 * c.B4[0] / c.B[0] == pytest.approx(1.0, abs=1e-9)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    p = write_text_atomic(tmp_path / "a.csv", "old\n")

    def boom(tmp):
        Path(tmp).write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_bytes_atomic(p, boom)
    assert p.read_text() == "old\n"
    assert [x.name for x in tmp_path.iterdir()] == ["a.csv"]


def test_out_that_is_a_file_is_a_one_line_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    r = CliRunner().invoke(cli, ["reproduce", "--quick", "--out", str(f)])
    assert r.exit_code == 2
    assert r.stderr.startswith("Error: --out") and r.stderr.count("\n") == 1
    assert "Traceback" not in r.output


def test_report_names_its_grids(out):
    """The report says which grids it used (quick here) and how long it took."""
    text = (out / "report.md").read_text()
    m = re.search(r"Grids: quick \(coarse\); computed in ([0-9.]+) s", text)
    assert m, "report.md names its grids and elapsed time"
    # Invariant: the report times the run from inside it, so its time (rounded to 0.1 s) is at most the
    # wall time around the command, and the computation is most of that wall time.
    shown, wall = float(m.group(1)), WALL["reproduce"]
    assert 0.5 * wall - 0.05 <= shown <= wall + 0.05, (shown, wall)


def test_report_records_versions_and_seed(out):
    """docs/conventions.md: every result file records the ggopt, Python, numpy, scipy and nlopt versions and the seed."""
    import importlib.metadata as md
    import platform

    import ggopt

    tail = (out / "report.md").read_text().split("## Reproducibility", 1)[1]
    for text in (f"ggopt {ggopt.__version__}", f"Python {platform.python_version()}", f"numpy {md.version('numpy')}",
                 f"scipy {md.version('scipy')}", f"nlopt {md.version('nlopt')}", "global-search seed 0"):
        assert text in tail, text
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # the staging folder is gone


# -- Section IV: the typical rod's trim (docs/solar.md section 9) ------------------------------------------------

def _typical_rod():
    from ggopt.configs.solar import parse_physical
    from ggopt.configs.spacecraft import load_spacecraft
    from ggopt.core.spacecraft.multibody import nonlinear_equations
    from ggopt.core.environment.solar import SolarEquations

    sc = load_spacecraft("typical-rod")
    ph = parse_physical(sc)
    return sc, ph, SolarEquations(nonlinear_equations(sc), ph)


def test_solar_rows_are_the_core_trim(out):
    """The Section IV rows against core.environment.solar.trim / worst_trim called here (the same model: to 1e-9 deg), the
    report's table showing them, and each row's verdict following from its numbers and the paper's 20 and 80 deg."""
    from ggopt.core.environment.solar import solar_params, trim, worst_trim

    sc, ph, eqs = _typical_rod()
    p = solar_params(sc.defaults, ph, [6437.0, 35786.0], shadow=False)
    low, geo = np.degrees(trim(eqs, p).angle)
    _, worst = worst_trim(eqs, solar_params(sc.defaults, ph, [6437.0], shadow=False))
    table = report_table(out / "report.md")
    rows = {q: c for q, c in table.items() if q.startswith("typical rod:")}
    assert len(rows) == 4, list(table)
    by = {k: next(c for q, c in rows.items() if word in q) for k, word in
          (("low", "largest trim from 500"), ("reach", "reaches 20"), ("worst", "worst of 24"), ("geo", "synchronous"))}
    assert float(by["low"][1].split()[0]) == pytest.approx(low, abs=5e-3)  # shown to 2 decimals
    assert by["low"][0] == "under 20" and by["low"][2] == ("holds" if low < 20.0 else "does not hold")
    assert float(by["geo"][1]) == pytest.approx(geo, abs=5e-3)
    assert by["geo"][0] == "near 80" and by["geo"][2].startswith(f"{geo - 80.0:+.4f}")
    assert float(by["worst"][1]) == pytest.approx(np.degrees(worst[0]), abs=5e-3)
    # The 20 deg altitude: the trim there is 20 deg (its definition), to the root's tolerance.
    reach = float(by["reach"][1].replace(",", ""))
    at = np.degrees(trim(eqs, solar_params(sc.defaults, ph, [reach], shadow=False)).angle[0])
    assert at == pytest.approx(20.0, abs=0.01)  # the shown km is rounded to 1 km: about 0.004 deg


def _returned(name: str):
    """What the library function ``name`` returned to the module's reproduce run (called once, as --quick asks)."""
    (call,) = [c for c in CALLS if c[0] == name]
    return call


def test_solar_library_values_match_core_trim(out):
    """The data function itself (the library side of ggopt reproduce, as the --quick run called it:
    solar_trim_data(True) and headroom()), to 1e-9 deg of core.environment.solar.trim."""
    from ggopt.core.environment.solar import solar_params, trim

    _, args, kw, d = _returned("solar_trim_data")
    assert (args, kw) == ((True,), {})  # the quick grid
    sc, ph, eqs = _typical_rod()
    ref = np.degrees(trim(eqs, solar_params(sc.defaults, ph, [6437.0, 35786.0], shadow=False)).angle)
    np.testing.assert_allclose([d.low_deg, d.geo_deg], ref, rtol=0, atol=1e-9)
    assert np.all(np.diff(d.across_deg) > 0)  # the trim grows with altitude (eps grows as r^3, Eq. (5.1))
    # The headroom on d / (mu L): the radiation strength times it (Eq. (5.1)) puts the trim at 6,437 km at 20 deg.
    from ggopt.core.environment.solar import EPS_KEY

    _, args, kw, f = _returned("headroom")
    assert (args, kw) == ((), {})  # the default target, the paper's 20 deg
    p = solar_params(sc.defaults, ph, [6437.0], shadow=False)
    p[EPS_KEY] = p[EPS_KEY] * f
    assert np.degrees(trim(eqs, p).angle[0]) == pytest.approx(20.0, abs=1e-3)


def test_solar_sensitivity_csv(out):
    """solar_sensitivity.csv: the trim depends on the rod only through d / (mu L) and the optics (docs/solar.md
    section 9, from Eq. (5.1)): a diameter change at the same wall changes nothing, halving the wall is halving the
    rods, and a larger d / (mu L) means a larger trim; the shipped row is the trim itself."""
    with open(out / "solar_sensitivity.csv") as fh:
        rows = {r["change"]: r for r in csv.DictReader(fh)}
    cols = ["trim_500_km_deg", "trim_6437_km_deg", "trim_35786_km_deg"]
    val = lambda name: np.array([float(rows[name][c]) for c in cols])
    base = val("as shipped")
    for name in ("diameter halved (6.35 mm), same wall", "diameter doubled (25.4 mm), same wall"):
        np.testing.assert_allclose(val(name), base, rtol=1e-7)
    np.testing.assert_allclose(val("wall (so mass per length) halved"), val("rods halved (15.25 m), spacecraft scaled"),
                               rtol=1e-7)
    assert np.all(val("wall (so mass per length) halved") > base) and np.all(val("wall (so mass per length) doubled") < base)
    # The closed form Eq. (4.4) scales tan(delta) by the d / (mu L) factor: exact for the shipped row.
    np.testing.assert_allclose(float(rows["as shipped"]["closed_form_6437_km_deg"]), base[1], rtol=1e-12)
    from ggopt.core.environment.solar import solar_params, trim

    sc, ph, eqs = _typical_rod()
    ref = np.degrees(trim(eqs, solar_params(sc.defaults, ph, [500.0, 6437.0, 35786.0], shadow=False)).angle)
    np.testing.assert_allclose(base, ref, rtol=0, atol=1e-9)
