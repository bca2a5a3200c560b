"""The layer contract of docs/layout.md, checked by import-linter on this checkout.

cli -> (studies | reproduce) -> optimizers -> execution -> configs -> core: a module may import only
from the layers below its own (``[tool.importlinter]`` in pyproject.toml). The second
test is the contract's own check: with the layers reversed it must break, so the first
test cannot pass because import-linter saw no imports at all.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

pytest.importorskip("importlinter", reason="import-linter is not installed (pip install -e '.[test]')")
from importlinter.cli import lint_imports  # noqa: E402

CHECKOUT = Path(__file__).resolve().parent.parent
PYPROJECT = CHECKOUT / "pyproject.toml"
LAYERS = ["ggopt.cli", "ggopt.studies | ggopt.reproduce", "ggopt.optimizers", "ggopt.execution", "ggopt.configs",
          "ggopt.core"]


def _contract() -> tuple[dict, dict]:
    cfg = tomllib.loads(PYPROJECT.read_text())["tool"]["importlinter"]
    (contract,) = cfg["contracts"]
    return cfg, contract


def test_contract_is_the_documented_one():
    """docs/layout.md: the layers, top to bottom, and the root package."""
    cfg, contract = _contract()
    assert cfg["root_package"] == "ggopt"
    assert contract["type"] == "layers"
    assert contract["layers"] == LAYERS


def test_layers_are_kept(monkeypatch, tmp_path):
    """Every import in the checkout goes down the layers (exit 0 = every contract kept)."""
    monkeypatch.chdir(tmp_path)  # import-linter's cache, if any, stays out of the checkout
    assert lint_imports(config_filename=str(PYPROJECT), no_cache=True, no_logo=True) == 0


def test_reversed_layers_break(monkeypatch, tmp_path):
    """Invariant: core is imported by configs, so core above configs must be reported broken."""
    reversed_cfg = tmp_path / "reversed.ini"
    reversed_cfg.write_text(
        "[importlinter]\nroot_package = ggopt\n\n"
        "[importlinter:contract:reversed]\nname = reversed\ntype = layers\nlayers =\n"
        + "".join(f"    {layer}\n" for layer in reversed(LAYERS))
    )
    monkeypatch.chdir(tmp_path)
    assert lint_imports(config_filename=str(reversed_cfg), no_cache=True, no_logo=True) == 1
