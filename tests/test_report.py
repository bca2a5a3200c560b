"""``ggopt report``: the page opens in a real browser, its numbers are the library's, its commands reproduce them.

The browser test runs headless Chromium (Debian's ``chromium`` package; .ci/run installs it). Without it the
test is skipped, unless ``CI`` or ``GGOPT_REQUIRE_BROWSER`` is set: then it fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from .paper import PAPER
from click.testing import CliRunner

from ggopt.cli.main import cli

#: One xdist worker runs this module, so its module-scoped fixtures are computed once (pyproject: --dist loadgroup).
pytestmark = pytest.mark.xdist_group("test_report")

#: Cheap sections: two figures (the drawing and the solar trim), no simulation or Floquet (seconds each).
SECTIONS = "drawing,design,modes,forced,margins,sensitivity,solar"


def run(*args):
    return CliRunner().invoke(cli, list(args), catch_exceptions=False)


@pytest.fixture(scope="session")
def typical_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    res = run("report", "three-axis", "--preset", "typical-rod", "--sections", SECTIONS, "-o", str(out))
    assert res.exit_code == 0, res.output
    return out, res.output


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
          "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def test_report_opens_in_a_browser_with_every_figure(typical_report, tmp_path):
    """Chromium loads the page, decodes both embedded figures (the page's script counts the decoded images
    into the title) and draws a screenshot that is not blank."""
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI") or os.environ.get("GGOPT_REQUIRE_BROWSER"):
            pytest.fail("chromium is not installed (apt-get install -y chromium), and CI/GGOPT_REQUIRE_BROWSER is set")
        pytest.skip("chromium not installed (apt-get install -y chromium)")
    out, _ = typical_report
    url = (out / "report.html").resolve().as_uri()
    shot = tmp_path / "shot.png"
    res = subprocess.run([exe, *_FLAGS, f"--user-data-dir={tempfile.mkdtemp(dir=tmp_path)}", "--dump-dom",
                          f"--screenshot={shot}", "--window-size=1000,1400", url],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and shot.exists(), res.stderr[-2000:]
    title = re.search(r"<title>(.*?)</title>", res.stdout, re.S)
    assert title is not None and "(2 figures shown)" in title.group(1), title and title.group(1)
    assert res.stdout.count("<figure>") == 2
    from matplotlib.image import imread

    img = imread(str(shot))[..., :3]
    assert img.shape[:2] == (1400, 1000)
    ink = np.mean(np.any(img < 0.8, axis=2))  # pixels darker than light grey: text, lines, figures
    assert 0.02 < ink < 0.6, ink
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50  # colour: the figures


def test_report_numbers_are_the_librarys_and_its_commands_reproduce_them(typical_report):
    """The modes section's t_half is ggopt.core.evaluate's; running the section's own command prints it."""
    from ggopt.configs import resolve_design
    from ggopt.core import evaluate

    out, _ = typical_report
    md = (out / "report.md").read_text()
    r = resolve_design("three-axis", "typical-rod", None, ())
    t = float(evaluate("three-axis", r.design, spacecraft=r.spacecraft).t_half()[0])
    section = md[md.index("## Modes"):md.index("## Forced")]
    cmd = re.search(r"reproduce: `ggopt (.*?)`", section).group(1).split()
    assert cmd == ["modes", "three-axis", "--preset", "typical-rod"]
    assert f"t_half {t:.4g} orbits" in section
    res = run(*cmd)
    assert res.exit_code == 0 and f"t_half {t:.4g} orbits" in res.output
    html = (out / "report.html").read_text()
    assert 'src="http' not in html and "<link" not in html  # self-contained: no external resource
    assert sorted(p.name for p in (out / "figures").iterdir()) == ["drawing.svg", "solar.svg"]
    assert "(figures/drawing.svg)" in md


@pytest.mark.parametrize("group,preset,expect", [("three-axis", "typical-rod", ("bp_a", 1)),
                                                  ("lateral", None, ("B_b0", 0))])
def test_stability_limits_bracket_a_change_of_stability(group, preset, expect):
    """Each limit of the margins table: the design is stable on its side and not beyond (evaluate, both sides).
    On the paper's preset the scan stops at the body's triangle inequality (it raised for A_b0 > B_b0 + C_b0)."""
    from ggopt.configs import resolve_design
    from ggopt.configs.spacecraft import load_spacecraft
    from ggopt.core import evaluate
    from ggopt.reproduce.design_report import stability_limits

    r = resolve_design(group, preset, None, ())
    ev = evaluate(group, r.design, spacecraft=r.spacecraft)
    ctx = {"group": group, "r": r, "sc": load_spacecraft(r.preset), "ev": ev}
    lim = stability_limits(ctx)
    found = [(k, side, v) for k, pair in lim["limits"].items() for side, v in enumerate(pair) if v is not None]
    assert any((k, side) == expect for k, side, _ in found)  # typical-rod: longer yaw rods lose pitch (B vs A-C)
    for k, side, (mid, err) in found:
        inner, outer = (mid + err, mid - err) if side == 0 else (mid - err, mid + err)
        st = evaluate(group, {**r.design, k: np.array([inner, outer])}, spacecraft=r.spacecraft).stable()
        assert bool(st[0]) and not bool(st[1]), (k, side, mid, err)


def test_drawing_follows_the_description():
    """Rod tips at z = -+(1 + 2 b/a) and yaw-rod tips at x = +-(1 + 2 b'/a), hinges at z = -+1 (docs/model.md
    section 2: hinges at radius a on the local vertical, rods of length 2b, yaw rods from radius a to a + 2b')."""
    from ggopt.configs.spacecraft import load_spacecraft
    from ggopt.reproduce.plots import spacecraft_geometry

    sc = load_spacecraft("etkin-tip-masses")
    g = spacecraft_geometry(sc, {**sc.defaults, "b_a": 2.5, "bp_a": 1.25})
    ends = sorted(float(b[2]) for _, a, b, _ in g["rods"] if abs(b[2]) > 0)
    assert ends == pytest.approx([-6.0, 6.0], abs=1e-12)
    yaw = sorted(float(b[0]) for _, a, b, _ in g["rods"] if abs(b[0]) > 0)
    assert yaw == pytest.approx([-3.5, 3.5], abs=1e-12)
    assert sorted(float(p[2]) for _, p, _ in g["hinges"]) == pytest.approx([-1.0, 1.0], abs=1e-12)
    tips = sorted((float(p[2]), m) for _, p, m in g["points"])
    assert [t for t, _ in tips] == pytest.approx([-6.0, 6.0], abs=1e-12) and [m for _, m in tips] == [0.01, 0.01]


def test_compare_puts_two_designs_side_by_side(tmp_path):
    res = run("report", "longitudinal", "--sections", "design,modes", "--compare", "etkin-longitudinal",
              "--compare-set", "gamma1=1.0", "-o", str(tmp_path))
    assert res.exit_code == 0, res.output
    html = (tmp_path / "report.html").read_text()
    assert html.count('class="cols"') == 2 and "etkin-longitudinal, gamma1=1.0" in html
    md = (tmp_path / "report.md").read_text()
    assert md.count("### etkin-longitudinal") == 4  # two designs x two sections


def test_output_folder_checked_before_computing(tmp_path, monkeypatch):
    """A folder that cannot be made is a one-line usage error before any section is computed; no file appears."""
    import ggopt.reproduce.design_report as dr

    def boom(*a, **k):  # pragma: no cover - must not be reached
        raise AssertionError("computed before checking the output folder")

    monkeypatch.setattr(dr, "build_report", boom)
    f = tmp_path / "file"
    f.write_text("x")
    res = CliRunner().invoke(cli, ["report", "longitudinal", "-o", str(f)])
    assert res.exit_code == 2 and "is a file" in res.output and res.output.count("\n") == 1
    res = CliRunner().invoke(cli, ["report", "longitudinal", "--sections", "modes,nope", "-o", str(tmp_path / "d")])
    assert res.exit_code == 2 and "unknown section nope" in res.output
    assert not (tmp_path / "d").exists()


def test_a_failing_section_leaves_no_page(tmp_path, monkeypatch):
    """Everything is computed before the first write: an error mid-way leaves the folder empty."""
    import ggopt.reproduce.design_report as dr

    def fail(ctx):
        raise RuntimeError("disk on fire")

    monkeypatch.setitem(dr._BUILDERS, "modes", fail)
    res = CliRunner().invoke(cli, ["report", "longitudinal", "--sections", "design,modes", "-o", str(tmp_path)])
    assert res.exit_code == 70 and "disk on fire" in res.output
    assert list(tmp_path.iterdir()) == []


def test_sensitivity_of_a_description_is_the_papers():
    """design_sensitivity on a description (its generated matrices, docs/spacecraft.md) equals the paper's closed
    form (docs/model.md section 4) for the same design: typical-rod with k_h = 0 is the preset three-axis."""
    from ggopt.configs import resolve_design
    from ggopt.optimizers.sensitivity import design_sensitivity

    b = resolve_design("three-axis", "typical-rod", None, ())
    paper = {k: v for k, v in b.design.items() if k != "k_h"}
    sa = design_sensitivity("three-axis", paper, spacecraft=PAPER)
    sb = design_sensitivity("three-axis", b.design, spacecraft=b.spacecraft)
    assert set(sb["t_half_orbits"]) == set(sa["t_half_orbits"]) | {"k_h"}
    for k, d in sa["t_half_orbits"].items():
        assert sb["t_half_orbits"][k] == pytest.approx(d, rel=1e-5, abs=1e-6), k
