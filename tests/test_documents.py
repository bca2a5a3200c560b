"""The JSON documents (ggopt.configs.documents): one builder for the CLI, batch and the library.

The contract is README "Scripts and exit codes"; the numbers are docs/model.md section 7's."""

from __future__ import annotations

import json
import math

import pytest
from click.testing import CliRunner

from ggopt.cli.main import cli
from ggopt.configs import resolve_design
from ggopt.configs.documents import forced_document, modes_document, objectives_document, sweep_row_schema
from .paper import evaluate
from ggopt.core.objectives import OBJECTIVES
from .paper import KEYS, PAPER

#: README "Scripts and exit codes": the keys of ggopt modes --format json, and of each mode.
MODES_KEYS = {"group", "preset", "start", "design", "stable", "stability", "t_half_orbits", "period_orbits",
              "groups", "modes"}
MODE_KEYS = {"group", "symmetry", "eigenvalue", "t_half_orbits", "period_orbits", "oscillatory", "shape", "damping_ratio", "natural_frequency", "t_double_orbits", "near_real"}
FORCED_KEYS = {"group", "preset", "start", "design", "stable", "amplitude_over_e", "phase_deg"}


def cli_json(*args):
    r = CliRunner().invoke(cli, [*args, "--format", "json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.output)


def test_modes_document_keys_and_point_a():
    r = resolve_design("lateral", start="A")
    doc = modes_document(evaluate("lateral", r.design, vectors=True), r.preset, r.start_label)
    assert set(doc) == MODES_KEYS and all(set(m) == MODE_KEYS for m in doc["modes"])
    assert doc["t_half_orbits"] == pytest.approx(0.4680, abs=1e-4)  # docs/model.md section 7 row 10
    assert doc["groups"]["lateral"]["t_half_orbits"] == doc["t_half_orbits"]  # one group: the same mode


def test_cli_modes_is_the_library_document():
    r = resolve_design("three-axis", start="A")
    lib = modes_document(evaluate("three-axis", r.design, vectors=True), r.preset, r.start_label)
    from ggopt.configs.files import dumps_json

    assert cli_json("modes", "three-axis", "--start", "A") == json.loads(dumps_json(lib))


def test_batch_writes_the_same_documents_as_the_cli(tmp_path):
    """batch used to drop `groups` from modes.json; both now come from configs.documents."""
    f = tmp_path / "b.toml"
    f.write_text('[[study]]\nname = "m"\nkind = "modes"\ngroup = "three-axis"\nstart = "A"\n'
                 '[[study]]\nname = "f"\nkind = "forced"\ngroup = "longitudinal"\nstart = "fig5"\n')
    r = CliRunner().invoke(cli, ["batch", str(f), "--out", str(tmp_path / "o")])
    assert r.exit_code == 0, r.output
    assert json.loads((tmp_path / "o" / "m" / "modes.json").read_text()) == cli_json("modes", "three-axis",
                                                                                    "--start", "A")
    assert json.loads((tmp_path / "o" / "f" / "forced.json").read_text()) == cli_json("forced", "longitudinal",
                                                                                     "--start", "fig5")


def test_forced_document_with_eccentricity_is_first_order_in_e():
    r = resolve_design("longitudinal", sets={"b_a": 7.0, "gamma1": 1.0})
    doc = forced_document(evaluate("longitudinal", r.design), r.preset, None, eccentricity=0.012)
    assert set(doc) == FORCED_KEYS | {"eccentricity", "amplitude_deg"}
    for c, a in doc["amplitude_over_e"].items():  # theta0 = (theta0/e) e, in degrees
        assert doc["amplitude_deg"][c] == pytest.approx(math.degrees(a * 0.012), rel=1e-15)


def test_forced_document_has_no_steady_state_without_damping():
    """docs/model.md section 3: no steady state unless pitch decays; gamma1 = 0 leaves it marginal."""
    ev = evaluate("longitudinal", resolve_design("longitudinal", sets={"gamma1": 0.0}).design)
    doc = forced_document(ev)
    assert doc["stable"] is False and str(ev.stability(group="longitudinal")[0]) == "marginal"
    assert set(doc["amplitude_over_e"].values()) == {None} and set(doc["phase_deg"].values()) == {None}


def test_objectives_document_is_the_registry():
    doc = objectives_document()
    assert [d["name"] for d in doc] == list(OBJECTIVES)
    assert cli_json("objectives") == doc


def test_sweep_row_schema_names_the_columns_in_order():
    cols = sweep_row_schema("longitudinal", ["t_half", "forced_pitch"], PAPER)
    assert [c["name"] for c in cols] == list(KEYS) + ["t_half", "forced_pitch"]
    # docs/model.md section 4's normalizations, as the preset files give them
    assert [c["unit"] for c in cols[:len(KEYS)]] == ["b/a", "b'/a", "Gamma_1/B_b", "Gamma_2/A_b0", "I/A_b0", "m_b/a",
                                                     "m_b a^2", "m_b a^2", "m_b a^2"]
    assert cols[-1]["unit"] == "rad/e" and cols[-1]["kind"] == "objective"
