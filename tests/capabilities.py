"""Every command on every description: the matrix of tests/test_every_description.py and its table.

One model path (docs/spacecraft.md): the paper's presets, the shipped descriptions and a user's file
go through the same commands. Each case runs in-process (click's CliRunner) with tiny budgets; the
result is a success or a one-line refusal (exit 2, ``Error: ...``), never a traceback.

    python -m tests.capabilities [OUT.md]     # the capability table (command x description)
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs.spacecraft import load_spacecraft

#: The paper's presets and the shipped descriptions (configs/presets, configs/descriptions).
SHIPPED = ("etkin-longitudinal", "etkin-lateral", "three-axis", "damped-boom", "skewed-hinges", "typical-rod",
           "etkin-tip-masses", "rigid-body")

#: A user's file: two booms of unequal length on universal joints with springs and dampers, tip masses.
USER_FILE = """\
description = "a user's spacecraft: unequal booms with tip masses on sprung, damped universal joints"

[parameters]
L1    = { value = 5.0, min = 0, min_open = true, description = "upper boom length, a" }
L2    = { value = 3.5, min = 0, min_open = true, description = "lower boom length, a" }
mu    = { value = 0.004, min = 0, description = "boom mass per unit length, m_b/a" }
m_tip = { value = 0.02, min = 0, description = "tip mass of each boom, m_b" }
c     = { value = 0.3, min = 0, max = 5, description = "hinge damping per axis, m_b a^2 omega_0" }
k     = { value = 0.1, min = 0, max = 5, description = "hinge spring per axis, m_b a^2 omega_0^2 per rad" }

[[body]]
name  = "hub"
parts = [ { solid = { at = [0, 0, 0], mass = 1, inertia = [0.5, 0.6, 0.4] } } ]

[[body]]
name   = "upper boom"
parent = "hub"
hinge  = [0, 0, -1]
joint  = "universal"
axes   = ["y", "x"]
coordinates = ["a1", "b1"]
damping   = ["c", "c"]
stiffness = ["k", "k"]
parts  = [ { rod = { from = [0, 0, 0], to = [0, 0, "-L1"], mass_per_length = "mu" } },
           { point = { at = [0, 0, "-L1"], mass = "m_tip" } } ]

[[body]]
name   = "lower boom"
parent = "hub"
hinge  = [0, 0, 1]
joint  = "universal"
axes   = ["y", "x"]
coordinates = ["a2", "b2"]
damping   = ["c", "c"]
stiffness = ["k", "k"]
parts  = [ { rod = { from = [0, 0, 0], to = [0, 0, "L2"], mass_per_length = "mu" } },
           { point = { at = [0, 0, "L2"], mass = "m_tip" } } ]
"""

#: Tiny budgets: the cases check that each command runs, not what it finds.
TINY_OPT = ["--max-evals", "6", "--max-iter", "2"]


def _group(name: str) -> str:
    return load_spacecraft(name).group


def _key(name: str) -> str:
    """A key that enters the description's group, free by default where it has one (for sweeps, spreads)."""
    from ggopt.optimizers.problem import description_free

    sc = load_spacecraft(name)
    free = description_free(sc, sc.group)
    return free[0] if free else sc.keys[0]


def _grid(name: str) -> str:
    k = _key(name)
    v = load_spacecraft(name).defaults[k]
    lo, hi = (v * 0.9, v * 1.1) if v else (0.0, 0.1)
    return f"{k}={lo:g}:{hi:g}:3"


def commands(name: str, folder: Path) -> dict[str, list[str]]:
    """The command lines of every case for the description ``name`` (a shipped name or a FILE.toml)."""
    g, p = _group(name), ["--preset", name]
    forced_group = "longitudinal" if g == "longitudinal" else "three-axis"
    sweep_out = folder / "sweep.csv"
    k = _key(name)
    cases = {
        "modes": ["modes", g, *p, "--format", "json"],
        "modes --sensitivity": ["modes", g, *p, "--sensitivity", "--format", "json"],
        "modes --altitude": ["modes", g, *p, "--altitude", "700", "--format", "json"],
        "modes --eccentricity": ["modes", g, *p, "--eccentricity", "0.01", "--format", "json"],
        "forced": ["forced", forced_group, *p, "--format", "json"],
        "linearize": ["linearize", g, *p, "--format", "json"],
        "sweep": ["sweep", g, *p, "--grid", _grid(name), "--out", str(sweep_out)],
        "plot": ["plot", str(sweep_out), "--out", str(folder / "sweep.png")],
        "optimize steepest-descent": ["optimize", g, *p, *TINY_OPT, "--format", "json"],
        "optimize epigraph": ["optimize", g, *p, "--method", "epigraph", *TINY_OPT, "--format", "json"],
        "optimize minimax": ["optimize", g, *p, "--method", "minimax", *TINY_OPT, "--format", "json"],
        "optimize global": ["optimize", g, *p, "--method", "global", "--max-evals", "40", "--seed", "0",
                            "--format", "json"],
        "optimize nlopt:LN_COBYLA": ["optimize", g, *p, "--method", "nlopt:LN_COBYLA", "--max-evals", "6",
                                     "--format", "json"],
        "optimize --tolerance": ["optimize", g, *p, "--tolerance", "0.01", *TINY_OPT, "--format", "json"],
        "pareto": ["pareto", g, *p, "--objectives", "t_half,period", "--points", "2", "--anchor-evals", "20",
                   "--evals-per-point", "10", "--format", "json"],
        "yield": ["yield", g, *p, "--spread", f"{k}=1%", "--require", "t_half<=1000", "--samples", "8",
                  "--format", "json"],
        "yield --optimize": ["yield", g, *p, "--spread", f"{k}=1%", "--require", "t_half<=1000", "--samples", "8",
                             "--optimize", "--max-evals", "3", "--format", "json"],
        "simulate": ["simulate", g, *p, "--orbits", "0.05", "--rtol", "1e-6", "--format", "json"],
        "check": ["check", g, *p, "--orbits", "0.2", "--format", "json"],
        "solar trim": ["solar", "trim", *p, "--altitude", "20000", "--format", "json"],
        "batch": ["batch", str(folder / "batch.toml"), "--out", str(folder / "batch-out")],
    }
    return cases


def write_batch(name: str, folder: Path, preset: str) -> None:
    """A batch file in ``folder`` whose studies name the description (a file: relative to the batch file)."""
    g = _group(name)
    (folder / "batch.toml").write_text(
        f'description = "every kind on {name}"\n'
        f'[[study]]\nname = "m"\nkind = "modes"\ngroup = "{g}"\npreset = "{preset}"\n'
        f'[[study]]\nname = "o"\nkind = "optimize"\ngroup = "{g}"\npreset = "{preset}"\nmax_evals = 4\n',
        encoding="utf-8")


def run_case(args: list[str], cwd: Path | None = None) -> tuple[int, str, float]:
    """(exit code, output, seconds) of one command line, in-process."""
    import os

    t0 = time.perf_counter()
    here = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        r = CliRunner().invoke(cli, args, catch_exceptions=True)
    finally:
        os.chdir(here)
    out = r.output
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        import traceback

        out += "".join(traceback.format_exception(r.exception))
    return r.exit_code, out, time.perf_counter() - t0


def summary(code: int, out: str) -> str:
    """One cell of the table: a result in a few words, or the refusal's text."""
    if code == 0:
        try:
            doc = json.loads(out)
        except ValueError:
            return "ok"
        for k in ("t_half_orbits", "yield", "hypervolume", "objective_value"):
            if isinstance(doc, dict) and k in doc:
                v = doc[k]
                return f"ok ({k} {v:.4g})" if isinstance(v, float) else f"ok ({k} {v})"
        return "ok"
    lines = [x for x in out.strip().splitlines() if x.strip()]
    return (lines[-1] if lines else f"exit {code}").replace("|", "/")


def table(names, tmp: Path) -> str:
    """The capability table as Markdown (rows: commands; columns: descriptions)."""
    results: dict[str, dict[str, str]] = {}
    cols = []
    for name in names:
        col = Path(name).name
        cols.append(col)
        folder = tmp / col.replace(".toml", "")
        folder.mkdir(parents=True, exist_ok=True)
        write_batch(name, folder, name if not name.endswith(".toml") else str(Path(name).resolve()))
        for case, args in commands(name, folder).items():
            code, out, dt = run_case(args)
            results.setdefault(case, {})[col] = f"{summary(code, out)} [{dt:.1f} s]"
    head = "| command | " + " | ".join(cols) + " |\n|---|" + "---|" * len(cols) + "\n"
    rows = "".join(f"| {case} | " + " | ".join(results[case][c] for c in cols) + " |\n" for case in results)
    return head + rows


def main(argv=None) -> None:
    import tempfile

    argv = sys.argv[1:] if argv is None else argv
    with tempfile.TemporaryDirectory(prefix="ggopt-capabilities-") as tmp:
        user = Path(tmp) / "my-spacecraft.toml"
        user.write_text(USER_FILE, encoding="utf-8")
        text = ("# Every command on every description (generated by `python -m tests.capabilities`)\n\n"
                "Each cell: the command's result with tiny budgets, or its refusal (one line, exit 2), and the "
                "wall time. `my-spacecraft.toml` is a user's file (unequal booms, tip masses, sprung and damped "
                "universal joints; tests/capabilities.py).\n\n" + table(list(SHIPPED) + [str(user)], Path(tmp)))
    if argv:
        Path(argv[0]).write_text(text, encoding="utf-8")
    else:
        print(text)


if __name__ == "__main__":
    main()
