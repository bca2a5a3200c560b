"""Every console example of the README and docs/ runs and prints what the page shows.

The rules are documented in docs/conventions.md ("Examples in these pages"):

- A console example is a fenced block whose first line starts with ``$ ``. Each ``$ `` line is
  a command; the lines after it, up to the next command, are its output (stdout and stderr,
  as a terminal shows them). A block fenced as ``text``, or preceded by the HTML comment
  ``<!-- illustrative -->``, is not run.
- A fenced block preceded by ``<!-- file: NAME -->`` is written to NAME first; the examples of
  one page share one temporary folder and run in page order.
- A ``ggopt ...`` command runs in-process through click's CliRunner and must exit 0, unless it
  ends in ``; echo "exit $?"``, which shows its exit code; ``| PIPELINE`` after it runs in bash
  on its stdout. Any other command (``cat``, ``sed``, a redirection) runs in bash.
- Output is compared line by line, exactly, except: a number followed by `` s`` is a timing
  and is masked; a float with more than 10 significant digits is compared to a relative 1e-9
  (LAPACK builds differ in the last digits); a line ``...`` matches any number of lines.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli

CHECKOUT = Path(__file__).resolve().parent.parent
PAGES = [CHECKOUT / "README.md", *sorted((CHECKOUT / "docs").rglob("*.md"))]

FENCE = re.compile(r"^(`{3,})\s*([\w+-]*)")
COMMENT = re.compile(r"^<!--\s*(illustrative|file:\s*(\S+))\s*-->\s*$")
TIMING = re.compile(r"\d+(?:\.\d+)? s\b")
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
LONG_DIGITS = 10  # floats with more significant digits than this are compared with REL_TOL
REL_TOL = 1e-9


@dataclass
class Command:
    line: int  # 1-based line in the page
    command: str
    expected: list[str] = field(default_factory=list)


@dataclass
class Page:
    path: Path
    steps: list = field(default_factory=list)  # ("file", name, text) or ("run", Command)
    illustrative: int = 0


def parse(path: Path) -> Page:
    """The files and commands of one markdown page, in order."""
    page = Page(path)
    lines = path.read_text().splitlines()
    pending = None  # the HTML comment just before a fence
    i = 0
    while i < len(lines):
        m = COMMENT.match(lines[i].strip())
        if m:
            pending = m
            i += 1
            continue
        f = FENCE.match(lines[i])
        if not f:
            if lines[i].strip():
                pending = None
            i += 1
            continue
        ticks, lang = f.group(1), f.group(2)
        start = i + 1
        j = start
        while j < len(lines) and not lines[j].startswith(ticks):
            j += 1
        body = lines[start:j]
        i = j + 1
        if pending is not None and pending.group(2):
            page.steps.append(("file", pending.group(2), "\n".join(body) + "\n"))
        elif body and body[0].startswith("$ "):
            if lang == "text" or (pending is not None and pending.group(1) == "illustrative"):
                page.illustrative += 1
            else:
                for k, text in enumerate(body):
                    if text.startswith("$ "):
                        page.steps.append(("run", Command(start + k + 1, text[2:])))
                    else:
                        page.steps[-1][1].expected.append(text)
        pending = None
    return page


#: One shell word that splits the same with shlex as in bash: no character bash treats specially outside
#: quotes, and quoted parts either '...' (literal) or "..." without what bash expands there ($ ` \ !).
WORD = r'''(?:[^\s|;&<>$`'"(){}*?\\]|'[^']*'|"[^"$`\\!]*")+'''
#: ``ggopt ARGS`` optionally followed by one shell tail that the test can emulate without a
#: second Python process: ``| PIPELINE`` (ggopt's stdout is piped into bash), ``; echo "exit $?"``
#: or ``|| exit 1``. (Quoted arguments such as ``--require "t_half<=0.5"`` ran in bash, so each such
#: example started a Python process and imported ggopt: about 1.2 s of CPU each.)
IN_PROCESS = re.compile(rf'^ggopt(?P<args>(?:\s+{WORD})*?)\s*'
                        r'(?:(?P<echo>;\s*echo "exit \$\?")|(?P<or_exit>\|\|\s*exit 1)|\|(?P<pipe>[^|].*))?$')


def run(command: str, cwd: Path) -> str:
    """The output a terminal would show (stdout and stderr)."""
    m = IN_PROCESS.match(command.split(" #")[0].strip())
    if m is None:
        return _bash(command, cwd)
    result = CliRunner().invoke(cli, shlex.split(m.group("args")), prog_name="ggopt")
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    if m.group("echo"):
        return result.output + f"exit {result.exit_code}\n"
    assert result.exit_code == 0, f"exit {result.exit_code}: {result.output}"
    if m.group("pipe"):
        return result.stderr + _bash(m.group("pipe"), cwd, stdin=result.stdout)
    return result.output


def _bash(command: str, cwd: Path, stdin: str | None = None) -> str:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("GGOPT_TRACEBACK", None)
    proc = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, input=stdin, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=60)
    return proc.stdout


def _significant(token: str) -> int:
    mantissa = re.split(r"[eE]", token)[0].lstrip("+-").replace(".", "").lstrip("0")
    return len(mantissa)


def line_matches(expected: str, actual: str) -> bool:
    """Exact after masking timings, with a tolerance for full-precision floats."""
    expected, actual = TIMING.sub("<s> s", expected.rstrip()), TIMING.sub("<s> s", actual.rstrip())
    if expected == actual:
        return True
    e_parts, a_parts = NUMBER.split(expected), NUMBER.split(actual)
    e_nums, a_nums = NUMBER.findall(expected), NUMBER.findall(actual)
    if e_parts != a_parts or len(e_nums) != len(a_nums):
        return False
    for e, a in zip(e_nums, a_nums):
        if e == a:
            continue
        if _significant(e) <= LONG_DIGITS:
            return False
        if abs(float(e) - float(a)) > REL_TOL * abs(float(e)):
            return False
    return True


def output_matches(expected: list[str], actual: list[str]) -> bool:
    """Line by line; a line ``...`` matches any number of lines (backtracking)."""
    if not expected:
        return not actual
    if expected[0].strip() == "...":
        return any(output_matches(expected[1:], actual[k:]) for k in range(len(actual) + 1))
    return bool(actual) and line_matches(expected[0], actual[0]) and output_matches(expected[1:], actual[1:])


def _strip_blank_tail(lines: list[str]) -> list[str]:
    while lines and not lines[-1].strip():
        lines = lines[:-1]
    return lines


PARSED = [parse(p) for p in PAGES]
RUNNABLE = [p for p in PARSED if any(kind == "run" for kind, *_ in p.steps)]


@pytest.mark.parametrize("page", RUNNABLE, ids=[str(p.path.relative_to(CHECKOUT)) for p in RUNNABLE])
def test_console_examples(page, tmp_path, monkeypatch):
    """docs/conventions.md: the page's examples print what the page shows."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLUMNS", "100")
    failures = []
    for kind, *rest in page.steps:
        if kind == "file":
            name, text = rest
            (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / name).write_text(text)
            continue
        (cmd,) = rest
        actual = _strip_blank_tail(run(cmd.command, tmp_path).splitlines())
        expected = _strip_blank_tail(cmd.expected)
        if not output_matches(expected, actual):
            failures.append(f"{page.path.name}:{cmd.line}: $ {cmd.command}\n--- shown\n"
                            + "\n".join(expected) + "\n--- printed\n" + "\n".join(actual))
    assert not failures, "\n\n".join(failures)


def test_every_page_with_examples_is_found():
    """The README and the user guide have examples that run (a parser that finds none cannot fail)."""
    names = {p.path.relative_to(CHECKOUT).as_posix() for p in RUNNABLE}
    assert {"README.md", "docs/guide/modes.md", "docs/guide/sweep.md", "docs/guide/batch.md"} <= names


# -- the comparison rules themselves (docs/conventions.md) ---------------------------------

def test_rule_timings_are_masked():
    assert line_matches("wrote 9 designs (csv; 0.30 s)", "wrote 9 designs (csv; 12.5 s)")
    assert not line_matches("t_half 0.4680 orbits", "t_half 0.4681 orbits")


def test_rule_long_floats_have_a_relative_tolerance():
    assert line_matches("3,0.4680215243799901,1", "3,0.4680215243799911,1")  # 2e-15 relative
    assert not line_matches("3,0.4680215243799901,1", "3,0.4680216243799901,1")  # 2e-7 relative
    assert not line_matches("measured 0.468022", "measured 0.468023")  # 6 digits: exact


def test_rule_ellipsis_matches_any_lines():
    assert output_matches(["a", "...", "d"], ["a", "b", "c", "d"])
    assert output_matches(["a", "...", "d"], ["a", "d"])
    assert not output_matches(["a", "...", "d"], ["a", "b", "c"])


def test_rule_illustrative_and_text_blocks_are_skipped(tmp_path):
    md = tmp_path / "x.md"
    md.write_text("<!-- illustrative -->\n```console\n$ ggopt nothing\n```\n\n"
                  "```text\n$ ggopt nothing\n```\n\n<!-- file: a.csv -->\n```text\nb_a\n3\n```\n\n"
                  "```console\n$ ggopt presets\nout\n```\n")
    page = parse(md)
    assert page.illustrative == 2
    assert [s[0] for s in page.steps] == ["file", "run"]
    assert page.steps[0][1:] == ("a.csv", "b_a\n3\n")
    assert page.steps[1][1].command == "ggopt presets" and page.steps[1][1].expected == ["out"]
