"""Scenarios of the synthetic sequences and their annotation files (synth.scenario/annotate)."""

from __future__ import annotations

import dataclasses
import itertools
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest

from fourdface.config import load_config, synth_config
from fourdface.io.elan import CCDB_TIERS, ms_to_frame, read_eaf
from fourdface.io.labels import LABEL_COLUMNS, write_labels
from fourdface.stages.synth import synth_conversation
from fourdface.synth import annotate, plan, scenario
from fourdface.synth.scenario import Interval, SequenceScenario, SmileEvent

#: Table 3.1, validated D-closed / D-open / ND-closed / ND-open smiles per subject.
TABLE_3_1_VALIDATED = {"A": [3, 4, 2, 0], "B": [5, 2, 2, 0], "C": [5, 5, 1, 1], "D": [2, 3, 3, 4]}
#: Table 3.1, captured smiles per subject (the thesis preset captures them all).
TABLE_3_1_CAPTURED = {"A": [7, 8, 8, 8], "B": [6, 8, 6, 7], "C": [6, 6, 6, 6], "D": [6, 7, 5, 7]}


@cache
def _config(preset: str) -> dict[str, Any]:
    return load_config(preset=preset)


def _with_seed(preset: str, seed: int) -> dict[str, Any]:
    return {**_config(preset), "seed": seed}


def _conversations(config: dict[str, Any]) -> list[str]:
    return list(dict.fromkeys(s.conversation for s in plan.convo_sequences(synth_config(config))))


@cache
def _scenarios(preset: str) -> list[tuple[SequenceScenario, SequenceScenario]]:
    config = _config(preset)
    return [
        scenario.conversation_scenario(synth_config(config), conv)
        for conv in _conversations(config)
    ]


def _interaction_keys(
    pairs: list[scenario.Interaction],
) -> list[tuple[str, int, int, str, int, int, int]]:
    return [
        (i.fc_side, i.fc.onset_start, i.fc.offset_end, i.bc_side, i.bc.onset_start,
         i.bc.offset_end, i.offset_frames)
        for i in pairs
    ]  # fmt: skip


def _overlaps(a: tuple[int, int], b: tuple[int, int]) -> bool:
    return a[0] < b[1] and b[0] < a[1]


def _span(item: SmileEvent | Interval) -> tuple[int, int]:
    if isinstance(item, SmileEvent):
        return item.onset_start, item.offset_end
    return item.start, item.end


# --- the data classes --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("phases", "intensity", "role"),
    [((0, 0, 2, 4), 0.5, "psych"), ((0, 2, 4, 4), 0.5, "psych"), ((0, 2, 3, 4), 0.0, "psych"),
     ((0, 2, 3, 4), 0.5, "laugh")],
)  # fmt: skip
def test_smile_event_rejects_bad_values(
    phases: tuple[int, int, int, int], intensity: float, role: str
) -> None:
    with pytest.raises(ValueError, match="smile"):
        SmileEvent(*phases, duchenne=True, open_mouth=False, intensity=intensity, role=role)


def test_interval_needs_positive_length() -> None:
    with pytest.raises(ValueError, match="start < end"):
        Interval(5, 5, "nod", "backchannel")


# --- psych -------------------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["tiny", "default", "thesis"])
def test_psych_smile_runs_neutral_to_neutral(preset: str) -> None:
    config = _config(preset)
    fps = config["synth"]["fps"]
    for seq, smile_type, _ in plan.psych_sequences(synth_config(config)):
        scn = scenario.psych_scenario(synth_config(config), seq.sequence)
        assert (scn.dataset, scn.subject, scn.n_frames, scn.fps) == (
            "psych",
            seq.subject,
            seq.n_frames,
            fps,
        )
        assert not (scn.speaking or scn.head or scn.other or scn.turns)
        (smile,) = scn.smiles
        assert smile.role == "psych"
        assert 0 < smile.onset_start < smile.apex_start < smile.apex_end < smile.offset_end
        assert smile.offset_end < seq.n_frames  # neutral at both ends
        assert 0.5 * seq.n_frames < smile.n_frames < 0.9 * seq.n_frames
        assert smile.open_mouth == smile_type.endswith("open")


def test_psych_scenario_is_deterministic_per_sequence() -> None:
    config = _config("default")
    names = [s.sequence for s, _, _ in plan.psych_sequences(synth_config(config))][:6]
    first = [scenario.psych_scenario(synth_config(config), n) for n in names]
    again = [scenario.psych_scenario(synth_config(config), n) for n in reversed(names)][::-1]
    assert first == again
    assert len({s.smiles[0] for s in first}) == len(first)
    other_seed = [scenario.psych_scenario(synth_config(_with_seed("default", 1)), n) for n in names]
    assert [s.smiles for s in other_seed] != [s.smiles for s in first]


def test_rejected_psych_smiles_show_the_wrong_duchenne_marker() -> None:
    config = _config("thesis")
    labels = annotate.psych_labels(synth_config(config)).set_index("sequence")
    for seq, _, validated in plan.psych_sequences(synth_config(config)):
        smile = scenario.psych_scenario(synth_config(config), seq.sequence).smiles[0]
        requested = bool(labels.loc[seq.sequence, "duchenne"])
        assert smile.duchenne == (requested if validated else not requested)
        assert smile.open_mouth == bool(labels.loc[seq.sequence, "open_mouth"])


def test_psych_scenario_unknown_sequence() -> None:
    with pytest.raises(KeyError, match="Z_D_closed_01"):
        scenario.psych_scenario(synth_config(_config("tiny")), "Z_D_closed_01")


# --- labels.csv --------------------------------------------------------------------------


def _counts(labels: pd.DataFrame) -> dict[str, list[int]]:
    order = [name for name, _, _ in plan.SMILE_TYPES]
    table = labels.groupby(["subject", "smile_type"]).size().unstack(fill_value=0)
    table = table.reindex(columns=order, fill_value=0)
    return {subject: row.tolist() for subject, row in table.iterrows()}


def test_labels_at_default_preset_match_table_3_1(tmp_path: Path) -> None:
    path = write_labels(
        tmp_path / "psych" / "labels.csv", annotate.psych_labels(synth_config(_config("default")))
    )
    labels = pd.read_csv(path)
    assert tuple(labels.columns) == LABEL_COLUMNS
    assert labels["validated"].all()
    assert _counts(labels) == TABLE_3_1_VALIDATED
    assert (labels["fps"] == _config("default")["synth"]["fps"]).all()
    types = {name: (d, o) for name, d, o in plan.SMILE_TYPES}
    for row in labels.itertuples():
        assert (row.duchenne, row.open_mouth) == types[row.smile_type]
        assert row.sequence.startswith(f"{row.subject}_{row.smile_type}_")


def test_labels_at_thesis_preset_hold_every_capture() -> None:
    labels = annotate.psych_labels(synth_config(_config("thesis")))
    assert len(labels) == 107
    assert _counts(labels) == TABLE_3_1_CAPTURED
    assert _counts(labels[labels["validated"]]) == TABLE_3_1_VALIDATED


# --- convo scenarios ---------------------------------------------------------------------


def test_conversation_scenario_is_deterministic_and_order_independent() -> None:
    config = _config("default")
    first, second = _conversations(config)[:2]
    a = scenario.conversation_scenario(synth_config(config), first)
    scenario.conversation_scenario(synth_config(config), second)
    assert scenario.conversation_scenario(synth_config(config), first) == a
    assert scenario.conversation_scenario(synth_config(config), second) != a
    assert scenario.conversation_scenario(synth_config(_with_seed("default", 1)), first) != a
    assert [s.side for s in a] == ["C1", "C2"]
    assert all(s.conversation == first and s.dataset == "convo" for s in a)


def test_conversation_scenario_unknown_conversation() -> None:
    with pytest.raises(KeyError, match="ZZ_9"):
        scenario.conversation_scenario(synth_config(_config("tiny")), "ZZ_9")


def _check_side(side: SequenceScenario) -> None:
    """Every timing rule of one conversation side."""
    for items in (side.smiles, side.speaking, side.head, side.turns):
        spans = [_span(x) for x in items]
        assert spans == sorted(spans)
        assert all(0 <= s < e <= side.n_frames for s, e in spans)
        assert all(a[1] <= b[0] for a, b in itertools.pairwise(spans)), "overlap in a track"
    turns = [_span(t) for t in side.turns]
    backchannels = [_span(i) for i in side.speaking + side.head + side.other if i.backchannel]
    for smile in side.smiles:
        if smile.role == "frontchannel":
            assert any(t[0] <= smile.onset_start < t[1] for t in turns)
            assert not any(_overlaps(_span(smile), b) for b in backchannels)
        else:
            assert smile.role == "backchannel"
            assert not any(_overlaps(_span(smile), t) for t in turns)
    assert not any(_overlaps(b, t) for b in backchannels for t in turns)
    for turn in side.turns:
        inside = [i for i in side.speaking if turn.start <= i.start < turn.end]
        assert inside[0].start == turn.start and inside[-1].end == turn.end
        assert inside[0].kind == inside[-1].kind == "speech"
    faces = sorted(
        [_span(s) for s in side.smiles] + [_span(i) for i in side.other if i.kind == "laugh"]
    )
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(faces)), "smile overlaps a laugh"


@pytest.mark.parametrize("preset", ["tiny", "default"])
def test_conversation_timing_rules(preset: str) -> None:
    for c1, c2 in _scenarios(preset):
        for side in (c1, c2):
            _check_side(side)
            assert side.turns, "every side speaks"
        assert not any(
            _overlaps((a.start, a.end), (b.start, b.end)) for a in c1.turns for b in c2.turns
        )


@pytest.mark.parametrize("preset", ["tiny", "default"])
def test_interaction_offsets_lie_in_the_window(preset: str) -> None:
    fps = _config(preset)["synth"]["fps"]
    for c1, c2 in _scenarios(preset):
        pairs = scenario.interactions(c1, c2, fps)
        assert all(0 <= i.offset_frames < 2.0 * fps for i in pairs)
        assert all(i.fc.role == "frontchannel" and i.bc.role == "backchannel" for i in pairs)
        assert all(i.fc_side != i.bc_side for i in pairs)
        # one answer per FC smile and one FC smile per answer
        assert len({(i.fc_side, i.fc) for i in pairs}) == len(pairs)
        assert len({(i.bc_side, i.bc) for i in pairs}) == len(pairs)


def test_durations_and_offsets_follow_the_config() -> None:
    """Means over the default preset's conversations, seed 0.

    Tolerances: the sampling error of ~40 FC / ~25 BC smiles and ~20 offsets, plus the
    shift of the truncated normal (FC mean 2.67 s for the configured 2.54 s).
    """
    config = _config("default")
    synth, fps = config["synth"], config["synth"]["fps"]
    sides = [side for pair in _scenarios("default") for side in pair]
    fc = [s.n_frames / fps for side in sides for s in side.smiles if s.role == "frontchannel"]
    bc = [s.n_frames / fps for side in sides for s in side.smiles if s.role == "backchannel"]
    pairs = [i for c1, c2 in _scenarios("default") for i in scenario.interactions(c1, c2, fps)]
    offsets_60fps = [i.offset_frames * 60 / fps for i in pairs]
    assert abs(np.mean(fc) - synth["fc_duration_s"]["mean"]) < 0.35
    assert abs(np.mean(bc) - synth["bc_duration_s"]["mean"]) < 0.25
    assert abs(np.mean(offsets_60fps) - synth["bc_offset_frames_60fps"]["mean"]) < 10
    assert np.mean(fc) > np.mean(bc)
    spec_fc, spec_bc = synth["fc_duration_s"], synth["bc_duration_s"]
    assert all(spec_fc["min"] - 1 / fps <= d <= spec_fc["max"] + 1 / fps for d in fc)
    assert all(spec_bc["min"] - 1 / fps <= d <= spec_bc["max"] + 1 / fps for d in bc)


def test_default_preset_has_about_the_thesis_interaction_count() -> None:
    fps = _config("default")["synth"]["fps"]
    pairs = [i for c1, c2 in _scenarios("default") for i in scenario.interactions(c1, c2, fps)]
    assert 16 <= len(pairs) <= 30  # the thesis: 22 FC and 22 BC smile sequences
    subjects = {s.subject for pair in _scenarios("default") for s in pair}
    fc_subjects = {
        (c1 if i.fc_side == "C1" else c2).subject
        for c1, c2 in _scenarios("default")
        for i in scenario.interactions(c1, c2, fps)
    }
    assert fc_subjects == subjects == {"A", "B", "C", "D"}


@pytest.mark.parametrize("seed", range(10))
def test_tiny_preset_has_an_interaction_per_conversation_side(seed: int) -> None:
    config = _with_seed("tiny", seed)
    total = 0
    for conv in _conversations(config):
        c1, c2 = scenario.conversation_scenario(synth_config(config), conv)
        pairs = scenario.interactions(c1, c2, config["synth"]["fps"])
        assert {i.fc_side for i in pairs} == {"C1", "C2"}
        total += len(pairs)
    assert total >= 4


def test_interactions_rule() -> None:
    fps = 10

    def side(name: str, *smiles: tuple[int, str]) -> SequenceScenario:
        events = [SmileEvent(s, s + 2, s + 4, s + 8, False, False, 0.5, role) for s, role in smiles]
        return SequenceScenario("convo", name, "A", 200, fps, events, [], [], [], side=name)

    c1 = side("C1", (10, "frontchannel"), (60, "frontchannel"), (120, "backchannel"))
    c2 = side("C2", (10, "backchannel"), (80, "backchannel"), (100, "frontchannel"))
    pairs = scenario.interactions(c1, c2, fps)
    # offset 0 is in, offset 20 (= 2 s) is out; C2's FC at 100 gets C1's BC at 120 (out).
    assert _interaction_keys(pairs) == [("C1", 10, 18, "C2", 10, 18, 0)]
    assert [i.offset_frames for i in scenario.interactions(c1, c2, fps, window_s=2.1)] == [
        0,
        20,
        20,
    ]


# --- ELAN files --------------------------------------------------------------------------


def _recovered(eaf_path: Path, fps: int) -> dict[str, list[tuple[int, int]]]:
    """FC and BC smiles (frame spans) of one ELAN file, by the rule of annotate's docstring."""
    eaf = read_eaf(eaf_path)

    def spans(tier: str) -> list[tuple[int, int]]:
        return [
            (int(ms_to_frame(a.start_ms, fps)), int(ms_to_frame(a.end_ms, fps)))
            for a in eaf.annotations(tier)
        ]

    smiles, fc_periods, bc_periods = spans("Smile"), spans("Frontchannel"), spans("Backchannel")
    out: dict[str, list[tuple[int, int]]] = {"frontchannel": [], "backchannel": []}
    for smile in smiles:
        is_fc = any(_overlaps(smile, p) for p in fc_periods)
        is_bc = any(_overlaps(smile, p) for p in bc_periods)
        assert is_fc != is_bc, f"smile {smile} is ambiguous"
        out["frontchannel" if is_fc else "backchannel"].append(smile)
    return out


def _recovered_interactions(
    smiles: dict[str, dict[str, list[tuple[int, int]]]], fps: int
) -> list[tuple[str, int, int, str, int, int, int]]:
    pairs = []
    for fc_side, bc_side in (("C1", "C2"), ("C2", "C1")):
        for fc in smiles[fc_side]["frontchannel"]:
            for bc in smiles[bc_side]["backchannel"]:
                if 0 <= bc[0] - fc[0] < 2.0 * fps:
                    pairs.append((fc_side, *fc, bc_side, *bc, bc[0] - fc[0]))
    return sorted(pairs, key=lambda p: (p[1], p[0], p[4]))


@pytest.mark.parametrize("preset", ["tiny", "default"])
def test_eaf_round_trip_recovers_smiles_and_interactions(preset: str, tmp_path: Path) -> None:
    config = _config(preset)
    fps = config["synth"]["fps"]
    for conv, (c1, c2) in zip(_conversations(config), _scenarios(preset), strict=True):
        paths = synth_conversation(
            synth_config(config),
            conv,
            tmp_path / conv / f"{conv}_C1.eaf",
            tmp_path / conv / f"{conv}_C2.eaf",
        )
        recovered = {
            side.side: _recovered(path, fps) for side, path in zip((c1, c2), paths, strict=True)
        }
        for side in (c1, c2):
            for role in ("frontchannel", "backchannel"):
                expected = [(s.onset_start, s.offset_end) for s in side.smiles if s.role == role]
                assert recovered[side.side][role] == expected
        assert _recovered_interactions(recovered, fps) == _interaction_keys(
            scenario.interactions(c1, c2, fps)
        )


def test_eaf_files_hold_every_ccdb_tier(tmp_path: Path) -> None:
    config = _config("tiny")
    conv = _conversations(config)[0]
    c1_path, _ = synth_conversation(
        synth_config(config), conv, tmp_path / f"{conv}_C1.eaf", tmp_path / f"{conv}_C2.eaf"
    )
    eaf = read_eaf(c1_path)
    assert eaf.tiers == CCDB_TIERS
    assert eaf.media == (f"./{conv}_C1/",)
    c1 = _scenarios("tiny")[0][0]
    for tier in ("Frontchannel", "Backchannel", "Utterance", "Verbal", "Smile", "Happy"):
        assert eaf.annotations(tier), f"tier {tier} is empty"
    assert len(eaf.annotations("Frontchannel")) == len(c1.turns)
    assert {a.value for a in eaf.annotations("Smile")} == {"Smile"}


def test_scenario_tiers_merge_overlaps_and_convert_frames_to_ms() -> None:
    nod = Interval(10, 20, "nod", "backchannel", backchannel=True)
    agree_nod = Interval(10, 20, "agree", "nod", backchannel=True)
    yeah = Interval(15, 25, "speech", "yeah", backchannel=True)
    agree_yeah = Interval(15, 25, "agree", "yeah", backchannel=True)
    smile = SmileEvent(30, 33, 36, 40, False, False, 0.4, "backchannel")
    scn = SequenceScenario(
        "convo", "XY_1_C1", "X", 100, 30, [smile], [yeah], [nod], [agree_nod, agree_yeah],
        turns=[Interval(50, 90, "turn", "speaker")], conversation="XY_1", side="C1",
    )  # fmt: skip
    tiers = annotate.scenario_tiers(scn)
    assert set(tiers) == set(CCDB_TIERS)
    assert tiers["Agree"] == [(334, 834, "nod+yeah")]
    assert tiers["Backchannel"] == [(334, 834, "nod+yeah"), (1000, 1334, "smile")]
    assert tiers["Smile"] == [(1000, 1334, "Smile")]
    assert tiers["Frontchannel"] == [(1667, 3000, "speaker")]
    assert tiers["Verbal"] == tiers["Utterance"] == [(500, 834, "yeah")]
    assert tiers["Non-Verbal"] == tiers["Confusion"] == []


def test_scenario_objects_are_plain_data() -> None:
    c1, _ = _scenarios("tiny")[0]
    assert dataclasses.asdict(c1)["smiles"][0]["role"] in scenario.ROLES
    with pytest.raises(dataclasses.FrozenInstanceError):
        c1.smiles[0].onset_start = 0  # type: ignore[misc]
