"""Configuration: presets, schema validation and the messages a bad key or value gives."""

from __future__ import annotations

import copy

import pytest
import yaml

from fourdface.config import (
    DEFAULT_CONFIG,
    REPO_ROOT,
    Settings,
    deep_merge,
    load_config,
    load_schema,
    resolve_config,
)
from fourdface.errors import ConfigError


@pytest.fixture
def raw() -> dict:
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


@pytest.mark.parametrize("preset", ["tiny", "default", "thesis"])
def test_every_preset_resolves(preset: str) -> None:
    config = load_config(preset=preset)
    assert config["preset"] == preset
    assert Settings.from_mapping(config).data_root.as_posix() == f"data/synthetic/{preset}"


def test_default_preset_is_default(raw: dict) -> None:
    assert raw["preset"] == "default"
    assert load_config()["preset"] == "default"


def test_thesis_preset_has_thesis_sizes() -> None:
    synth = load_config(preset="thesis")["synth"]
    assert synth["fps"] == 60  # 3.2
    assert synth["vertices"] == 30000  # 3.3.1
    validated = {s: sum(c) for s, c in synth["psych_validated"].items()}
    rejected = {s: sum(c) for s, c in synth["psych_unvalidated"].items()}
    assert validated == {"A": 9, "B": 9, "C": 12, "D": 12}  # Table 3.1
    assert sum(validated.values()) + sum(rejected.values()) == 107  # Table 3.1


def test_thesis_protocol_values() -> None:
    config = load_config(preset="default")
    assert config["track"] == {
        "method": "descriptor",  # the thesis's tracker (5.5)
        "initialisation": "annotation",
        "features": ["texture"],
        "measure": "lincomb",
        "coefficient": 2,
        "buffer": 10,
        "anchor": 0.5,  # beyond the thesis; 0 is its tracker
        "rings": 8,
        "descriptor_size": 21,
    }
    assert config["register"]["method"] == "dense"  # beyond the thesis; "tps" is its method
    assert config["aam"]["energy"] == 0.95
    assert config["clean"]["uv_perimeter_threshold_scale"] == 10.0
    assert (config["exp2"]["degree"], config["exp2"]["n_pcs"]) == (14, 3)
    assert config["exp2"]["amplitudes"] == [30, 70, 100, 130, 170]
    assert (config["exp3"]["degree"], config["exp3"]["k"]) == (7, 15)
    assert (config["exp4"]["psych_degree"], config["exp4"]["convo_degree"]) == (6, 7)
    assert config["interactions"]["window_s"] == 2.0


def test_preset_merges_deeply(raw: dict) -> None:
    tiny = resolve_config(raw, "tiny")
    assert tiny["synth"]["fps"] == raw["presets"]["tiny"]["synth"]["fps"]
    assert tiny["synth"]["views"] == raw["synth"]["views"]  # untouched base value


def test_unknown_preset_names_the_choices(raw: dict) -> None:
    with pytest.raises(ConfigError, match=r"preset: unknown preset 'huge'; available: default"):
        resolve_config(raw, "huge")


def test_unknown_key_is_named(raw: dict) -> None:
    bad = deep_merge(raw, {"track": {"ringz": 8}})
    with pytest.raises(ConfigError, match=r"track: unknown key\(s\) 'ringz'"):
        resolve_config(bad)


def test_bad_value_is_named(raw: dict) -> None:
    bad = deep_merge(raw, {"track": {"measure": "cosine"}})
    with pytest.raises(ConfigError, match=r"track\.measure: 'cosine' is not one of"):
        resolve_config(bad)


def test_bad_value_in_a_preset_is_named(raw: dict) -> None:
    bad = copy.deepcopy(raw)
    bad["presets"]["tiny"]["synth"]["fps"] = 0
    with pytest.raises(ConfigError, match=r"presets\.tiny\.synth\.fps: 0 is less than"):
        resolve_config(bad, "tiny")


def test_missing_key_is_named(raw: dict) -> None:
    bad = copy.deepcopy(raw)
    del bad["aam"]["energy"]
    with pytest.raises(ConfigError, match=r"aam: 'energy' is missing"):
        resolve_config(bad)


def test_preset_cannot_nest_presets(raw: dict) -> None:
    bad = copy.deepcopy(raw)
    bad["presets"]["tiny"]["presets"] = {}
    with pytest.raises(ConfigError, match=r"presets\.tiny: a preset cannot set presets"):
        resolve_config(bad, "tiny")


def test_unreadable_config_file(tmp_path) -> None:
    path = tmp_path / "c.yaml"
    path.write_text("a: [unclosed")
    with pytest.raises(ConfigError, match=r"c\.yaml: not valid YAML"):
        load_config(path)
    with pytest.raises(ConfigError, match=r"cannot read configuration"):
        load_config(tmp_path / "absent.yaml")


def test_a_preset_replaces_tables_keyed_by_subject(raw: dict) -> None:
    bad = copy.deepcopy(raw)
    bad["presets"]["tiny"]["synth"]["psych_validated"] = {"A": [1, 1, 1, 1], "B": [1, 1, 1, 1]}
    tiny = resolve_config(bad, "tiny")
    assert sorted(tiny["synth"]["psych_validated"]) == ["A", "B"]
    assert tiny["synth"]["defects"] == raw["synth"]["defects"]  # a section still merges


@pytest.mark.parametrize("preset", ["tiny", "default", "thesis"])
def test_settings_type_every_section_as_configured(preset: str) -> None:
    config = load_config(preset=preset)
    settings = Settings.from_mapping(config)
    assert settings.preset == preset and settings.chunk_frames == config["chunk_frames"]
    # the default run keeps work/default; the other presets have run folders (test_runs.py)
    work = "work/default" if preset == "default" else f"runs/synthetic-{preset}-seed0/work"
    assert settings.work_dir.as_posix() == work
    assert settings.clean.hole_filling == config["clean"]["hole_filling"]
    assert settings.utm.size == config["utm"]["size"]
    search = settings.track.search
    assert settings.track.method == config["track"]["method"]
    assert search.descriptor.rings == config["track"]["rings"]
    assert search.anchor == config["track"]["anchor"]
    assert search.features == tuple(config["track"]["features"])
    assert settings.dense.flow == config["dense"]["flow"]
    synth = settings.synth
    assert synth.seed == config["seed"] and synth.preset == preset
    assert synth.fps == config["synth"]["fps"] and synth.subjects == list(
        config["synth"]["psych_validated"]
    )
    assert synth.psych_duration_s.max == config["synth"]["psych_duration_s"]["max"]
    assert synth.duchenne.scale == config["synth"]["duchenne"]["scale"]
    assert synth.annotator.sequence_pct_iod == config["synth"]["annotator"]["sequence_pct_iod"]
    assert synth.defects.pinched_holes == config["synth"]["defects"]["pinched_holes"]
    assert settings.register.texture_size == config["register"]["texture_size"]
    assert settings.register.method == config["register"]["method"]
    assert settings.aam.energy == config["aam"]["energy"]
    assert settings.interactions.window_s == config["interactions"]["window_s"]
    assert settings.exp1.nu == tuple(config["exp1"]["nu"])
    assert settings.exp1.selection == config["exp1"]["selection"]
    assert settings.exp2.amplitudes == tuple(config["exp2"]["amplitudes"])
    assert settings.exp2.durations == tuple(config["exp2"]["durations"])
    assert settings.curves.bspline_control_points == config["curves"]["bspline_control_points"]
    assert settings.exp3.k == config["exp3"]["k"]
    # experiment 4 imputes as experiment 3 does (the thesis shares the parameter, 7.6)
    assert settings.exp4.imputation == config["exp3"]["imputation"]
    assert settings.exp4.convo_degree == config["exp4"]["convo_degree"]
    with pytest.raises(TypeError):
        settings.mapping["seed"] = 1  # read-only


def test_the_schema_ships_with_the_package_and_the_workflow_reads_the_same() -> None:
    workflow_copy = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
    assert yaml.safe_load(workflow_copy.read_text()) == load_schema()
    assert load_schema()["properties"]["utm"]["required"] == ["size", "weights"]
