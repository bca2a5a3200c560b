"""The documentation site builds strictly: a broken link, a missing page or a reference
mkdocstrings cannot resolve is an error (mkdocs.yml, ``strict: true``; docs/layout.md)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

CHECKOUT = Path(__file__).resolve().parent.parent
NEEDED = ("mkdocs", "mkdocstrings_handlers.python", "mkdocs_click", "pymdownx")
MISSING = [m for m in NEEDED if importlib.util.find_spec(m.split(".")[0]) is None
           or importlib.util.find_spec(m) is None]


def _readme_docs_command() -> str:
    """The documentation build command the README gives, as written (a code span with mkdocs build)."""
    readme = (CHECKOUT / "README.md").read_text()
    spans = [s for s in re.findall(r"`([^`\n]+)`", readme) if "mkdocs build" in s]
    assert len(spans) == 1, spans  # one documented way to build the docs
    return spans[0]


def test_mkdocs_build_strict():
    """The README's docs command, as written, exits 0 with no warning; the model page, the CLI
    reference and an API page are built. (It used to run mkdocs with -q, which hid a cross-reference
    warning that made the README's own command fail.)

    Skipped when the docs extra is not installed, except under CI (``.ci/run`` sets
    GGOPT_REQUIRE_DOCS=1), where a missing mkdocs is a failure, not a skip.
    """
    if MISSING:
        message = f"the docs extra is not installed ({', '.join(MISSING)}): pip install -e '.[docs]'"
        if os.environ.get("GGOPT_REQUIRE_DOCS"):
            pytest.fail(message)
        pytest.skip(message)
    command = _readme_docs_command()
    install, build = command.split(" && ")
    assert install == 'pip install -e ".[docs]"' and build == "mkdocs build --strict", command
    # the build half as written, from the checkout, with this interpreter's scripts on PATH
    env = dict(os.environ, PATH=str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", ""))
    proc = subprocess.run(["bash", "-c", build], cwd=CHECKOUT, capture_output=True, text=True, timeout=300,
                          env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "WARNING" not in proc.stderr + proc.stdout, proc.stderr
    site = CHECKOUT / "site"  # mkdocs.yml's site_dir
    model = (site / "model" / "index.html").read_text()
    assert "Reference values" in model and "0.4680" in model  # docs/model.md section 7, row 10
    cli = (site / "cli" / "index.html").read_text()
    assert "--max-iter" in cli  # generated from click (ggopt optimize's option)
    core = (site / "api" / "core" / "index.html").read_text()
    assert 'id="ggopt.core.solve_modes"' in core  # generated from the docstrings


# -- the commands table of docs/conventions.md is the CLI's ------------------------------------

import re  # noqa: E402


def _leaf_commands():
    import click

    from ggopt.cli.main import cli

    ctx = click.Context(cli)

    def walk(cmd, name):
        if isinstance(cmd, click.Group):
            for sub in cmd.list_commands(ctx):
                yield from walk(cmd.get_command(ctx, sub), f"{name} {sub}")
        else:
            yield name, cmd

    return dict(walk(cli, "ggopt"))


def _commands_table(page: str) -> dict[str, list[str]]:
    text = (CHECKOUT / "docs" / page).read_text()
    block = text[text.index("<!-- commands-table:begin -->"):text.index("<!-- commands-table:end -->")]
    rows = {}
    for line in block.splitlines():
        if line.startswith("| `ggopt "):
            cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows[" ".join(cells[0].strip("`").split()[:3 if cells[0].startswith("`ggopt solar") else 2])] = cells
    return rows


def test_conventions_commands_table_is_the_cli():
    """docs/conventions.md, "Commands": every command is listed once, with the --format choices it
    really has and the option that really names its files (the page used to promise --format
    table|json|csv and -o/--out everywhere, which six commands do not have)."""
    rows = _commands_table("conventions.md")
    commands = _leaf_commands()
    assert set(rows) == set(commands), (sorted(set(commands) - set(rows)), sorted(set(rows) - set(commands)))
    outputs = ("-o", "--out", "--figure", "--output")
    for name, cmd in commands.items():
        fmt = next((p for p in cmd.params if "--format" in getattr(p, "opts", ())), None)
        choices = "-" if fmt is None else ", ".join(fmt.type.choices)
        assert rows[name][2] == choices, (name, rows[name][2], choices)
        opts = [p for p in cmd.params if any(o in outputs for o in getattr(p, "opts", ()))
                and p.name != "output"]  # sweep --output: the old name, documented beside the table
        documented = rows[name][3]
        if not opts:
            assert documented == "-", (name, documented)
        else:
            spelled = "/".join(opts[0].opts)
            assert documented.strip("`").startswith(spelled + " ") or documented.strip("`") == spelled, \
                (name, documented, spelled)


def test_every_command_has_a_guide_page_that_names_it():
    """docs/index.md lists the same commands as docs/conventions.md, and each row's guide page exists
    and is about that command (plot, simulate, check, linearize, pareto, yield and solar had none)."""
    conventions = _commands_table("conventions.md")
    index = (CHECKOUT / "docs" / "index.md").read_text()
    for name, cells in conventions.items():
        assert f"`{name}" in index, name
        link = re.search(r"\]\(([^)]+)\)", cells[4])
        assert link, (name, cells[4])
        page = (CHECKOUT / "docs" / link.group(1)).read_text()
        assert page.startswith(f"# {' '.join(name.split()[:2])}"), (name, link.group(1))


def test_modes_csv_columns_are_documented_in_order():
    """docs/guide/modes.md lists every CSV column of ggopt modes, in the order written (with and
    without physical units); the shape columns follow the group's coordinates."""
    from click.testing import CliRunner

    from ggopt.cli.main import cli

    text = (CHECKOUT / "docs" / "guide" / "modes.md").read_text()
    block = text[text.index("<!-- modes-csv-columns:begin -->"):text.index("<!-- modes-csv-columns:end -->")]
    documented = re.findall(r"^\| `([a-z_]+)` \|", block, re.MULTILINE)
    assert "shape_<q>_re" in block
    for extra in ([], ["--altitude", "500"]):
        r = CliRunner().invoke(cli, ["modes", "lateral", "--start", "A", "--format", "csv", *extra])
        assert r.exit_code == 0, r.output
        header = r.output.splitlines()[0].split(",")
        plain = [c for c in header if not c.startswith("shape_")]
        si = {"re_per_s", "im_rad_s", "natural_frequency_rad_s", "t_half_s", "period_s", "t_double_s"}
        assert plain == [c for c in documented if extra or c not in si], (plain, documented)
        shapes = [c for c in header if c.startswith("shape_")]
        assert shapes == [f"shape_{q}_{p}" for q in ("phi", "psi", "kappa", "lambda") for p in ("re", "im")]


# -- every citation of docs/model.md names content that exists --------------------------------

MODEL = CHECKOUT / "docs" / "model.md"
SKIP_DIRS = {".git", ".venv", "site", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis"}
NUMBERS = r"\d+(?:\.\d+)?(?:\s*(?:-|,|and)\s*\d+(?:\.\d+)?)*"
CITATION = re.compile(
    r"docs/model\.md,?\s+(?:(?P<eq>eqs?\.)\s*(?P<eqs>" + NUMBERS + r")"
    r"|(?P<rowword>rows?)\s+(?P<rows>" + NUMBERS + r")"
    r"|(?:sections?\s+)?(?P<sections>" + NUMBERS + r")(?:,?\s+rows?\s+(?P<secrows>" + NUMBERS + r"))?)",
    re.IGNORECASE,
)


def _numbers(text: str) -> list[str]:
    """'2-3, 6' -> ['2', '3', '6']; '1-4' -> ['1', '2', '3', '4']; '7.1' stays '7.1'."""
    out = []
    for part in re.split(r"\s*(?:,|and)\s*", text.strip()):
        if "-" in part:
            lo, hi = (int(x) for x in part.split("-"))
            out += [str(k) for k in range(lo, hi + 1)]
        elif part:
            out.append(part)
    return out


def _citing_files():
    import os

    for root, dirs, files in os.walk(CHECKOUT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        for name in files:
            path = Path(root) / name
            if path.suffix in {".py", ".toml", ".md"} and path != MODEL:
                yield path


def test_model_citations_exist():
    """Each "docs/model.md section N", "... section 7, rows 1-4", "... row R" and "... eq. E" in the
    code, tests, configs and docs names a section heading, a row of section 7's table or an
    equation that docs/model.md has."""
    model = MODEL.read_text()
    sections = set(re.findall(r"^#{2,3} (\d+(?:\.\d+)?)[. ]", model, re.MULTILINE))
    table = model[model.index("## 7."):model.index("## 8.")]
    rows = {int(r) for r in re.findall(r"^\| (\d+) \|", table, re.MULTILINE)}
    assert sections >= {str(k) for k in range(1, 9)} and rows == set(range(1, 14))
    bad, seen = [], 0
    for path in _citing_files():
        text = re.sub(r"\s*\n\s*(?:#+\s*)?", " ", path.read_text(errors="replace"))  # join comment lines
        for m in CITATION.finditer(text):
            seen += 1
            where = f"{path.relative_to(CHECKOUT)}: {m.group(0)!r}"
            if m.group("eqs"):
                bad += [where for e in _numbers(m.group("eqs")) if f"Eq. {e}" not in model and f"Eqs. {e}" not in model]
            cited_rows = m.group("rows") or m.group("secrows")
            if m.group("sections"):
                bad += [where for s in _numbers(m.group("sections")) if s not in sections]
            if cited_rows:
                bad += [where for r in _numbers(cited_rows) if int(float(r)) not in rows]
    assert seen >= 50, seen  # the code, tests and configs cite the model throughout
    assert not bad, bad
