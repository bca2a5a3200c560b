"""Figures fit to publish (issue 20, items 6-9): format by extension, resolution, facets, labels, contour
maps, simulation overlays, Pareto and ceiling presentation. Each test names the old behaviour it replaces."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli

from .conftest import COMPILED

#: One xdist worker runs this module (the "compiled" group, tests/conftest.py: the kernels compile there only),
#: so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = COMPILED


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def _png_size_and_dpi(data: bytes) -> tuple[tuple[int, int], float]:
    """(width, height) from IHDR and the dots per inch from the pHYs chunk (PNG specification 11.2.2, 11.3.5.3)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    i = data.index(b"pHYs")
    ppm_x, _, unit = struct.unpack(">IIB", data[i + 4:i + 13])
    assert unit == 1  # per metre
    return (w, h), ppm_x * 0.0254


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweeps")
    # Fig. 9's three swept keys (b_a, bp_a, gamma2), coarse
    assert run("sweep", "lateral", "--set", "i_hat=0", "--grid", "b_a=2:4:3", "--grid", "bp_a=1.5:3.5:5",
               "--grid", "gamma2=0.1:2:12", "-o", d / "fig9.parquet", "--quiet").exit_code == 0
    # a description sweep: its own keys L and c_hinge
    assert run("sweep", "three-axis", "--preset", "damped-boom", "--grid", "L=4:8:3", "--grid", "c_hinge=0.1:0.5:3",
               "-o", d / "boom.csv", "--quiet").exit_code == 0
    # a 2-D grid crossing the stability boundary (typical-rod: b'/a above about 1.59 loses pitch stability)
    assert run("sweep", "three-axis", "--preset", "typical-rod", "--grid", "bp_a=1:2:9", "--grid",
               "i_hat=0.1:0.3:7", "-o", d / "grid.csv", "--quiet").exit_code == 0
    return d


# -- item 6: format follows the extension, --dpi, --size ---------------------------------------------------

def test_figure_format_follows_the_extension(sweeps, tmp_path):
    """Old: ``ggopt plot -o x.jpg`` wrote PNG bytes into x.jpg. Now: .svg is SVG, .pdf is PDF, .jpg a one-line
    usage error before the file is read (exit 2), nothing written."""
    src = sweeps / "boom.csv"
    for ext, magic in ((".svg", b"<?xml"), (".pdf", b"%PDF")):
        res = run("plot", src, "-o", tmp_path / f"f{ext}")
        assert res.exit_code == 0, res.output
        assert (tmp_path / f"f{ext}").read_bytes().startswith(magic)
    res = run("plot", tmp_path / "missing.csv", "-o", tmp_path / "x.jpg")
    assert res.exit_code == 2 and res.output.strip() == (  # the shared check of every output option, when parsed
        f"Error: --out {tmp_path / 'x.jpg'} is not a .png or .svg or .pdf file name; valid: FILE.png or FILE.svg "
        "or FILE.pdf")
    assert not (tmp_path / "x.jpg").exists()


def test_png_is_300_dpi_by_default_and_dpi_size_are_honoured(sweeps, tmp_path):
    """Old: 150 dpi, fixed 6.4 x 4.4 in. Now 300 dpi by default; --dpi and --size WxH (inches) set pixels =
    inches x dpi (the pHYs chunk records the dpi)."""
    src = sweeps / "boom.csv"
    assert run("plot", src, "-o", tmp_path / "a.png").exit_code == 0
    (w, h), dpi = _png_size_and_dpi((tmp_path / "a.png").read_bytes())
    assert (w, h) == (1920, 1320) and dpi == pytest.approx(300, abs=0.5)
    assert run("plot", src, "-o", tmp_path / "b.png", "--dpi", "100", "--size", "3.5x2.5").exit_code == 0
    (w, h), dpi = _png_size_and_dpi((tmp_path / "b.png").read_bytes())
    assert (w, h) == (350, 250) and dpi == pytest.approx(100, abs=0.5)
    res = run("plot", src, "-o", tmp_path / "c.png", "--size", "big")
    assert res.exit_code == 2 and "--size 'big' is invalid; valid: WxH in inches" in res.output


# -- item 7: a third key faceted, description keys, labels, colours, contour ------------------------------

def _axes_of(monkeypatch, *args):
    """Run ``ggopt plot`` and return the Figure it saved (the save is intercepted, nothing written)."""
    import ggopt.reproduce.style as style

    seen = {}

    def fake_save(fig, path, dpi=None, option="-o"):
        seen["fig"] = fig
        return Path(path)

    monkeypatch.setattr(style, "save_figure", fake_save)
    res = run("plot", *args)
    assert res.exit_code == 0, res.output
    return seen["fig"], res.output


def test_third_swept_key_is_faceted_not_zigzagged(sweeps, monkeypatch, tmp_path):
    """Old: fig9.parquet plotted t_half against gamma2 by b'/a and joined the points of all three b/a into one
    zig-zag per curve. Now one panel per b/a, and each curve is a function of gamma2 (x strictly increasing)."""
    fig, out = _axes_of(monkeypatch, sweeps / "fig9.parquet", "-o", tmp_path / "f.png")
    assert "a panel per b_a" in out
    axes = [a for a in fig.axes if a.get_visible() and a.get_label() != "<colorbar>"]
    assert [a.get_title() for a in axes] == ["$b/a$ = 2", "$b/a$ = 3", "$b/a$ = 4"]
    for ax in axes:
        lines = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 1]
        assert len(lines) == 5
        for ln in lines:
            assert np.all(np.diff(ln.get_xdata()) > 0)
    res = run("plot", sweeps / "fig9.parquet", "--where", "b_a=3", "-o", tmp_path / "g.png")
    assert res.exit_code == 0 and "a panel per" not in res.output


def test_description_sweep_finds_its_keys_and_labels_them_in_words(sweeps, monkeypatch, tmp_path):
    """Old: "no design key varies" for a description sweep (L, c_hinge), and a literal "c\\_h" label. Now the
    keys are found and labelled with the description's words and unit (damped-boom: "boom length, a")."""
    fig, out = _axes_of(monkeypatch, sweeps / "boom.csv", "-o", tmp_path / "b.png")
    assert "t_half against L, by c_hinge" in out
    ax = fig.axes[0]
    assert ax.get_xlabel() == "boom length L [a]"
    assert all("\\_" not in t.get_text() for t in ax.get_legend().get_texts())


def test_more_than_eight_curves_never_share_colour_and_marker():
    """Old: six colours and six markers cycled together, so curve 7 looked like curve 1. Now 8 colours and 7
    markers (coprime): the first 56 curves each have their own pair."""
    from ggopt.reproduce.style import style

    pairs = [(style(i)["color"], style(i)["marker"]) for i in range(56)]
    assert len(set(pairs)) == 56


def test_contour_map_marks_the_stable_region(sweeps, monkeypatch, tmp_path):
    """--contour: filled contours of t_half over the grid, the unstable region hatched, and the boundary drawn
    where decay_rate (-max Re s, docs/model.md section 1) is zero: between b'/a 1.5 and 1.625 at i_hat 0.1."""
    fig, out = _axes_of(monkeypatch, sweeps / "grid.csv", "--contour", "-o", tmp_path / "c.png")
    assert "contour map" in out
    ax = fig.axes[0]
    hatched = [c for c in ax.collections if "////" in (list(getattr(c, "hatches", None) or []) + [c.get_hatch()])]
    assert hatched, "the unstable region is hatched"
    boundary = [c for c in ax.collections if c not in hatched and not getattr(c, "filled", True)]
    assert boundary
    verts = np.concatenate([p.vertices for c in boundary for p in c.get_paths() if len(p.vertices)])
    at_bottom = verts[np.isclose(verts[:, 1], 0.1)]
    assert np.any((1.5 < at_bottom[:, 0]) & (at_bottom[:, 0] < 1.625)), at_bottom
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["not asymptotically stable",
                                                                  "stability boundary (black line)"]


# -- item 8: the simulate figure ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def tumble_run():
    """A rigid body with C > A tumbles in pitch (docs/model.md section 3: pitch needs A_b > C_b); the linear
    theory grows without bound (5.6e6 deg at 2 orbits)."""
    from ggopt.configs import resolve_design
    from ggopt.core.analysis.simulate import design_params, run as simulate_run

    r = resolve_design("longitudinal", None, None, ["b_a=0.2", "C_b0=1.0", "A_b0=0.4", "B_b0=1.2"])
    return simulate_run("longitudinal", design_params(r.design, r.spacecraft), orbits=2, model="rigid",
                        spacecraft=r.spacecraft)


@pytest.fixture(scope="module")
def steady_run():
    from ggopt.configs import resolve_design
    from ggopt.core.analysis.simulate import design_params, run as simulate_run

    r = resolve_design("longitudinal", None, None, [])
    return simulate_run("longitudinal", design_params(r.design, r.spacecraft), orbits=1, e=0.1, steady=True,
                        spacecraft=r.spacecraft)


def test_after_a_tumble_the_linear_overlay_is_clipped_to_the_motion(tumble_run):
    """Old: the angle axis ran to the linear theory's 2.5e6 deg and flattened the real motion. Now the axis is
    the simulated range (+-8 %), and the tumble line's text names the angle that tumbled."""
    from ggopt.reproduce.plots import simulation_figure

    res = tumble_run
    assert res.sim.tumbled[0] and np.nanmax(np.abs(np.degrees(res.linear_x))) > 1e5  # the old axis
    x = np.degrees(res.sim.x[0][:, :3])
    lo, hi = np.nanmin(x), np.nanmax(x)
    ax = simulation_figure(res).axes[0]
    y0, y1 = ax.get_ylim()
    span = hi - lo
    assert lo - 0.1 * span <= y0 <= lo and hi <= y1 <= hi + 0.1 * span
    texts = [t.get_text() for t in ax.texts]
    assert any(t.startswith(" tumbled: theta reached 85 deg at orbit 0.60") for t in texts), texts


def test_coinciding_curves_stay_visible_and_steady_overlay_is_periodic(steady_run):
    """Old: alpha and beta (equal in the forced motion) were one line; the linear overlay under --steady
    started from the nonlinear state, with a transient; the legend covered the curve. Now each coordinate has
    its own marker at staggered samples, the linear line is thinner and on top, the legend is outside the
    axes, and the linear overlay is the linear periodic motion: equal one orbit later (docs/model.md
    section 3, q = e Im(Q e^{i gamma}))."""
    from ggopt.reproduce.plots import simulation_figure

    res = steady_run
    fig = simulation_figure(res, steady=True)
    ax = fig.axes[0]
    assert ax.get_legend() is None and len(fig.legends) == 1
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    a, b = lines["alpha"], lines["beta"]
    assert np.allclose(a.get_ydata(), b.get_ydata(), atol=1e-6)  # they coincide
    assert a.get_marker() != b.get_marker() and a.get_markevery()[0] != b.get_markevery()[0]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() not in ("-", "None") and len(ln.get_xdata()) > 2
              and ln.get_label().startswith("_")]
    assert len(dashed) == 3
    for ln in dashed:
        assert ln.get_zorder() > a.get_zorder() and ln.get_linewidth() < a.get_linewidth()
        t, y = np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata())
        assert np.interp(t[0] + 1.0, t, y) == pytest.approx(y[0], abs=1e-6 * max(1.0, np.max(np.abs(y))))
    Q = res.lin.forced()[0]
    theta = [ln for ln in dashed if ln.get_color() == lines["theta"].get_color()][0]
    assert theta.get_ydata()[0] == pytest.approx(math.degrees(res.e * np.imag(Q[0] * np.exp(1j * res.sim.gamma[0]))),
                                                 rel=1e-9)


# -- item 9: the Pareto table and figure, the ceiling figure ------------------------------------------------

def _front():
    from ggopt.optimizers.pareto import ParetoFront, ParetoPoint

    pts = [ParetoPoint({"b_a": 3.0 + 0.5 * i, "gamma1": 0.4, "i_hat": v}, (0.3 + 0.1 * i, 4.0 - 0.5 * i),
                       0.3 + 0.1 * i, None if i in (0, 4) else 4.0 - 0.5 * i, "anchor" if i in (0, 4) else "epsilon")
           for i, v in enumerate([9.502e-20, 0.05, 0.123456789, 0.2, 0.3])]
    return ParetoFront("longitudinal", ("t_half", "forced_pitch"), pts, (0.77, 4.4), 1.234, 500,
                       free=("b_a", "i_hat"))


def test_pareto_table_names_each_objective_once_with_its_unit_and_rounds():
    """Old header: "point  t_half  forced_pitch  t_half [orbits]  b_a  i_hat" (t_half twice, units once) and
    i_hat printed as 9.502e-20. Now "t_half [orbits]" and "forced_pitch [rad/e]" once each (the registry's
    units), the free keys at the precision of their column: 9.502e-20 beside 0.3 is 0."""
    from ggopt.cli.pareto import front_text, round_column

    text = front_text(_front())
    header = text.splitlines()[2].split()
    assert header == ["point", "level", "t_half", "[orbits]", "forced_pitch", "[rad/e]", "converged", "b_a", "i_hat"]
    body = [ln.split() for ln in text.splitlines()[4:]]
    assert [r[-1] for r in body] == ["0", "0.05000", "0.12346", "0.20000", "0.30000"]
    assert round_column([1234.5678, 1e-9]) == ["1234.6", "0"]


def test_front_png_at_publication_size_with_words_units_and_caption(tmp_path):
    """Old: 640 x 460 px at 100 dpi, axes "t_half" and "forced_pitch [abs(theta0)/e]", hypervolume in the title.
    Now 5.2 x 3.8 in at 300 dpi, the axes in words with units, no title, the hypervolume in the caption."""
    from ggopt.cli import pareto as cp

    seen = {}
    import ggopt.reproduce.style as style

    real = style.save_figure

    def keep(fig, path, dpi=None, option="-o"):
        seen["fig"] = fig
        return real(fig, path, dpi, option)

    style.save_figure = keep
    try:
        cp._plot(_front(), "longitudinal", None, tmp_path / "front.png")
    finally:
        style.save_figure = real
    (w, h), dpi = _png_size_and_dpi((tmp_path / "front.png").read_bytes())
    assert (w, h) == (1560, 1140) and dpi == pytest.approx(300, abs=0.5)
    ax = seen["fig"].axes[0]
    assert ax.get_title() == "" and "[orbits]" in ax.get_xlabel() and "forced pitch" in ax.get_ylabel()
    assert "hypervolume 1.234" in seen["fig"]._supxlabel.get_text()


def _ceiling_rows(springs):
    """Rows as ``ggopt solar ceiling`` makes them (cli/solar.py _ceiling_row), from a made-up error law."""
    rows = []
    for k, top in zip(springs, (6756.0, 9262.0, 14416.0)):
        alts = np.geomspace(500, 40000, 8)
        err = 5.0 * (alts / top) ** 1.5
        rows.append({"spring_N_m_per_rad": k, "ceiling_km": top, "bracket_km": [top * 0.98, top * 1.02],
                     "crossings": [{"altitude_km": top, "direction": "up"}], "windows_km": [],
                     "grid": [{"altitude_km": float(a), "error_deg": float(e) if e < 10 else float("nan"),
                               "periodicity": 1e-6, "over_limit": bool(e >= 10)} for a, e in zip(alts, err)],
                     "t_half_500km": 4.4 - k * 1e4 if k else 4.4})
    return rows


def test_ceiling_figure_with_one_spring_is_readable(tmp_path):
    """Old: one spring drew one point on a -0.04..0.04 N m/rad axis, the t_half marker over the ceiling's, no
    legend, no bracket. Now one spring draws the pointing error against altitude with the budget, the ceiling
    and its bracket, and a legend; several springs draw the ceiling (bracket as error bars) against the spring."""
    from ggopt.reproduce.plots import ceiling_figure

    fig = ceiling_figure(_ceiling_rows([None]), 5.0)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_xlim()[0] >= 100
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("budget 5 deg" in t for t in labels) and any("bracket" in t for t in labels)
    assert any("ceiling 6,756 km" in t for t in labels)
    fig = ceiling_figure(_ceiling_rows([0.0, 3e-5, 1e-4]), 5.0)
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    assert lo <= 0.0 and hi >= 1e-4 and hi - lo < 2e-4
    assert ax.get_legend() is not None or fig.legends


def test_ceiling_figure_format_follows_the_extension(tmp_path):
    """Old: `solar ceiling --figure` took only FILE.png. Now its format follows the extension as every figure's
    (reproduce/style.py FORMATS): an SVG file is SVG text, a PDF file starts with %PDF; another extension is a
    one-line usage error before the search."""
    from ggopt.cli.solar import _figure

    rows = _ceiling_rows([0.0, 3e-5, 1e-4])
    _figure(str(tmp_path / "c.svg"), rows, 5.0)
    assert b"<svg" in (tmp_path / "c.svg").read_bytes()[:400]
    _figure(str(tmp_path / "c.pdf"), rows, 5.0)
    assert (tmp_path / "c.pdf").read_bytes().startswith(b"%PDF")
    r = CliRunner().invoke(cli, ["solar", "ceiling", "--budget", "5", "--figure", str(tmp_path / "c.jpg")])
    assert r.exit_code == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "FILE.png or FILE.svg or FILE.pdf" in r.stderr and not (tmp_path / "c.jpg").exists()
