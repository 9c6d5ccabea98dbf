"""The smile table and the FC -> BC interactions (6.5.2), on hand-made annotation files."""

from __future__ import annotations

import pandas as pd
import pytest

from fourdface.errors import CaptureFormatError
from fourdface.experiments.smiles import interaction_smiles, interactions, smile_table
from fourdface.io.elan import CCDB_TIERS, frame_to_ms, read_eaf, write_eaf
from fourdface.io.labels import read_labels
from fourdface.io.manifest import Manifest, Sequence
from fourdface.io.smiles import SMILE_COLUMNS, read_smile_table, write_smile_table

FPS = 10


def _manifest() -> Manifest:
    seqs = [
        Sequence("psych", "A_D_01", "A", 30, "psych/A_D_01"),
        Sequence("psych", "A_ND_01", "A", 25, "psych/A_ND_01"),
        Sequence("psych", "B_D_01", "B", 40, "psych/B_D_01"),
        Sequence("convo", "AB_1_C1", "A", 200, "convo/AB_1/AB_1_C1", 0, "AB_1", "C1"),
        Sequence("convo", "AB_1_C2", "B", 200, "convo/AB_1/AB_1_C2", 0, "AB_1", "C2"),
    ]
    return Manifest(fps=FPS, subjects=["A", "B"], sequences=seqs)


def _ms(frame: int) -> int:
    return int(frame_to_ms(frame, FPS))


def _span(start: int, stop: int, value: str = "") -> tuple[int, int, str]:
    return (_ms(start), _ms(stop), value)


@pytest.fixture
def root(tmp_path):
    (tmp_path / "psych").mkdir()
    pd.DataFrame(
        {
            "subject": ["A", "A", "B"],
            "sequence": ["A_D_01", "A_ND_01", "B_D_01"],
            "duchenne": ["True", "False", "True"],
            "validated": ["True", "True", "False"],
        }
    ).to_csv(tmp_path / "psych" / "labels.csv", index=False)
    conv = tmp_path / "convo" / "AB_1"
    conv.mkdir(parents=True)
    # C1 speaks 0-60 and smiles (FC) at 10-30; a BC smile of C2 starts 15 frames later
    # (inside 2 s = 20 frames); C1 also has a BC smile at 120-140 during C2's turn.
    write_eaf(
        conv / "AB_1_C1.eaf",
        {
            "Frontchannel": [_span(0, 60, "speaker")],
            "Backchannel": [_span(118, 145, "smile")],
            "Smile": [_span(10, 30, "Smile"), _span(120, 140, "Smile"), _span(170, 180)],
        },
        tiers=CCDB_TIERS,
    )
    # C2: BC smile 25-40 answers C1's FC (offset 15); speaks 100-160 with an FC smile at
    # 110-130; C1's BC at 120 answers it (offset 10); a late BC smile at 70-80 answers
    # nothing (offset 60 > 20 frames).
    write_eaf(
        conv / "AB_1_C2.eaf",
        {
            "Frontchannel": [_span(100, 160, "speaker")],
            "Backchannel": [_span(25, 40, "smile"), _span(70, 80, "smile")],
            "Smile": [_span(25, 40), _span(70, 80), _span(110, 130)],
        },
        tiers=CCDB_TIERS,
    )
    return tmp_path


def _table(root, **kw) -> pd.DataFrame:
    eafs = {p: read_eaf(p) for p in sorted((root / "convo").glob("*/*.eaf"))}
    labels = root / "psych" / "labels.csv"
    return smile_table(
        _manifest(), labels=read_labels(labels), eafs=eafs, labels_source=labels, **kw
    )


def test_psych_smiles_are_whole_sequences_validated_only(root) -> None:
    table = _table(root)
    psych = table[table["role"] == "psych"]
    assert list(table.columns) == list(SMILE_COLUMNS)
    assert psych["sequence"].tolist() == ["A_D_01", "A_ND_01"]  # B_D_01 not validated
    assert psych["start"].tolist() == [0, 0]
    assert psych["stop"].tolist() == [30, 25]
    assert psych["duchenne"].tolist() == [True, False]
    everything = _table(root, validated_only=False)
    assert (everything["role"] == "psych").sum() == 3


def test_convo_roles_and_frames_follow_the_tiers(root) -> None:
    convo = _table(root).query("dataset == 'convo'")
    got = list(zip(convo["sequence"], convo["role"], convo["start"], convo["stop"], strict=True))
    # C1's third smile (170-180) overlaps neither tier: left out.
    assert got == [
        ("AB_1_C1", "FC", 10, 30),
        ("AB_1_C1", "BC", 120, 140),
        ("AB_1_C2", "BC", 25, 40),
        ("AB_1_C2", "BC", 70, 80),
        ("AB_1_C2", "FC", 110, 130),
    ]
    assert convo["duchenne"].isna().all()
    assert convo["subject"].tolist() == ["A", "A", "B", "B", "B"]


def test_interactions_within_the_window_across_sides(root) -> None:
    table = _table(root)
    pairs = interactions(table, _manifest(), window_s=2.0)
    assert list(zip(pairs["fc_smile"], pairs["bc_smile"], pairs["offset"], strict=True)) == [
        ("AB_1_C1_s01", "AB_1_C2_s01", 15),
        ("AB_1_C2_s03", "AB_1_C1_s02", 10),
    ]
    assert pairs["fc_subject"].tolist() == ["A", "B"]
    # a shorter window drops the 15-frame offset
    assert len(interactions(table, _manifest(), window_s=1.2)) == 1
    used = interaction_smiles(table, pairs)
    assert sorted(used["smile"]) == ["AB_1_C1_s01", "AB_1_C1_s02", "AB_1_C2_s01", "AB_1_C2_s03"]


def test_round_trip(root, tmp_path) -> None:
    table = _table(root)
    back = read_smile_table(write_smile_table(tmp_path / "out" / "smiles.csv", table))
    pd.testing.assert_frame_equal(back, table, check_dtype=False)
    assert back["duchenne"].tolist()[:2] == [True, False]
    assert back["duchenne"].tolist()[2:] == [None] * 5


def test_bad_files_name_the_file(root, tmp_path) -> None:
    labels = root / "psych" / "labels.csv"
    labels.write_text("subject,sequence,duchenne,validated\nA,A_D_01,maybe,True\n")
    with pytest.raises(CaptureFormatError, match=r"labels\.csv:2.*duchenne"):
        _table(root)
    labels.write_text("subject,sequence,duchenne,validated\nA,Z_99,True,True\n")
    with pytest.raises(CaptureFormatError, match="Z_99"):
        _table(root)
    bad = tmp_path / "smiles.csv"
    bad.write_text(",".join(SMILE_COLUMNS) + "\npsych,A,A,A,5,5,True,psych,True\n")
    with pytest.raises(CaptureFormatError, match="stop <= start"):
        read_smile_table(bad)
