"""``fourdface manifest --init``: a manifest from a folder of captures (issue #24)."""

from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest
import yaml
from synthetic_config import micro_raw

from fourdface.cli import main
from fourdface.config import resolve_config, synth_config
from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import write_landmark_track
from fourdface.io.manifest import (
    default_conversation_pattern,
    frame_files,
    init_manifest,
    labels_stub,
    read_manifest,
    write_manifest_stubs,
)
from fourdface.stages.synth import generate_dataset

OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def _frames(folder: Path, n: int, stem: str = "frame_") -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        (folder / f"{stem}{k}.obj").write_text(OBJ)
        (folder / f"{stem}{k}.mtl").write_text("newmtl m\n")


def _annotation(path: Path, frame: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_landmark_track(path, [frame], [[[float(i), 0.0, 0.0] for i in range(28)]])


@pytest.fixture
def captures(tmp_path) -> Path:
    """A data root of a real-capture layout: two psych subjects, two sessions of a pair."""
    root = tmp_path / "captures"
    _frames(root / "psych" / "AL_D_closed_01", 12)
    _frames(root / "psych" / "AL_smile_take2", 3)
    _frames(root / "psych" / "B_ND_open_01", 5)
    _frames(root / "convo" / "ALB_2" / "ALB_2_C1", 7)
    _frames(root / "convo" / "ALB_2" / "ALB_2_C2", 7)
    _frames(root / "convo" / "ALB_1" / "ALB_1_C1", 4)
    _frames(root / "convo" / "ALB_1" / "ALB_1_C2", 4)
    (root / "convo" / "ALB_1" / "ALB_1_C1.eaf").write_text("<ANNOTATION_DOCUMENT/>")
    return root


def test_folders_give_sequences_subjects_and_frame_counts(captures) -> None:
    manifest = init_manifest(captures, fps=60)
    got = {s.sequence: (s.subject, s.n_frames, s.annotated_frame) for s in manifest.sequences}
    assert got == {
        "AL_D_closed_01": ("AL", 12, 0),
        "AL_smile_take2": ("AL", 3, 0),
        "B_ND_open_01": ("B", 5, 0),
        # session 1: the pair's first subject on C1; session 2: swapped (thesis 3.3)
        "ALB_1_C1": ("AL", 4, 2),
        "ALB_1_C2": ("B", 4, 2),
        "ALB_2_C1": ("B", 7, 3),
        "ALB_2_C2": ("AL", 7, 3),
    }
    # conversations in session order, whatever their names' order
    assert next(s.sequence for s in manifest.select("convo")) == "ALB_1_C1"
    assert manifest.subjects == ["AL", "B"]
    assert manifest.get("convo", "ALB_2_C1").path == "convo/ALB_2/ALB_2_C1"
    assert manifest.get("convo", "ALB_2_C1").conversation == "ALB_2"
    assert manifest.name == "captures"


def test_written_stubs_read_back_and_check(captures) -> None:
    _annotation(captures / "annotations" / "psych" / "AL_D_closed_01.csv", 9)
    manifest = init_manifest(captures, fps=30)
    manifest_file, labels_file = write_manifest_stubs(manifest, captures)
    back = read_manifest(manifest_file)
    assert back.sequences == manifest.sequences and back.fps == 30
    assert back.get("psych", "AL_D_closed_01").annotated_frame == 9
    for seq in back.sequences:
        assert len(frame_files(captures, seq)) == seq.n_frames
    labels = pd.read_csv(labels_file, dtype=str, keep_default_na=False).set_index("sequence")
    assert list(labels.index) == ["AL_D_closed_01", "AL_smile_take2", "B_ND_open_01"]
    assert labels.loc["AL_D_closed_01", ["smile_type", "duchenne", "open_mouth"]].tolist() == [
        "D_closed",
        "True",
        "False",
    ]
    assert labels.loc["B_ND_open_01", "duchenne"] == "False"
    # no smile type in the name: left to fill in, as is every capture's validation
    assert labels.loc["AL_smile_take2", "smile_type"] == ""
    assert set(labels["validated"]) == {""}
    assert labels.loc["AL_smile_take2", "n_frames"] == "3"
    with pytest.raises(FileExistsError, match=r"manifest\.yaml"):
        write_manifest_stubs(manifest, captures)


def test_pattern_overrides(captures) -> None:
    (captures / "convo" / "ALB_1").rename(captures / "convo" / "s1-AL-B")
    for side in ("C1", "C2"):
        old = captures / "convo" / "s1-AL-B" / f"ALB_1_{side}"
        old.rename(old.with_name(f"s1-AL-B_{side}"))
    with pytest.raises(CaptureFormatError, match="s1-AL-B: conversation name does not match"):
        init_manifest(captures)
    (captures / "convo" / "ALB_2").rename(captures / "convo" / "s2-B-AL")
    for side in ("C1", "C2"):
        old = captures / "convo" / "s2-B-AL" / f"ALB_2_{side}"
        old.rename(old.with_name(f"s2-B-AL_{side}"))
    manifest = init_manifest(
        captures,
        subject_pattern=r"(?P<subject>[A-Z])[A-Z]?_.*",
        conversation_pattern=r"s\d+-(?P<c1>[A-Z]+)-(?P<c2>[A-Z]+)",
    )
    subjects = {s.sequence: s.subject for s in manifest.sequences}
    assert subjects["AL_D_closed_01"] == "A"
    assert subjects["s1-AL-B_C1"] == "AL" and subjects["s2-B-AL_C1"] == "B"
    with pytest.raises(ValueError, match=r"--subject-pattern.*named group"):
        init_manifest(captures, subject_pattern=r"([A-Z]+)_.*")
    with pytest.raises(ValueError, match=r"--conversation-pattern.*not a regular expression"):
        init_manifest(captures, conversation_pattern="(?P<c1>")


@pytest.mark.parametrize(
    ("make", "where", "problem"),
    [
        (lambda r: _frames(r / "psych", 2), "psych/frame_0.obj", "directly in psych/"),
        (lambda r: _frames(r, 1), "frame_0.obj", "directly in the data root"),
        (lambda r: _frames(r / "convo" / "ALB_1", 1), "convo/ALB_1/frame_0.obj", "directly"),
        (lambda r: (r / "psych" / "B_empty").mkdir(), "psych/B_empty", "without OBJ"),
        (lambda r: _frames(r / "psych" / "nosubject", 2), "psych/nosubject", "subject pattern"),
        (lambda r: _frames(r / "psych" / "B take 3", 2), "psych/B take 3", "letters, digits"),
        (
            lambda r: _frames(r / "convo" / "ALB_1" / "ALB_1_C3", 2),
            "convo/ALB_1/ALB_1_C3",
            "ALB_1_C1 or ALB_1_C2",
        ),
        (lambda r: _frames(r / "convo" / "BB_1" / "BB_1_C1", 2), "convo/BB_1", "both sides"),
        (
            lambda r: _annotation(r / "annotations" / "convo" / "ALB_1_C2.csv", 4),
            "annotations/convo/ALB_1_C2.csv",
            "outside the sequence's 4 frames",
        ),
    ],
)
def test_refuses_what_it_cannot_place(captures, make, where, problem) -> None:
    make(captures)
    with pytest.raises(CaptureFormatError, match=problem) as info:
        init_manifest(captures)
    assert info.value.path == captures / where


def test_refuses_an_empty_root(tmp_path) -> None:
    (tmp_path / "psych").mkdir()
    with pytest.raises(CaptureFormatError, match="no sequences"):
        init_manifest(tmp_path)


def test_cli_init(captures, capsys) -> None:
    assert main(["manifest", "--init", str(captures), "--fps", "50"]) == 0
    out = capsys.readouterr().out
    assert "psych: 3 sequences, 20 frames" in out and "convo: 4 sequences, 22 frames" in out
    assert yaml.safe_load((captures / "manifest.yaml").read_text())["fps"] == 50
    assert main(["manifest", "--init", str(captures)]) == 2
    assert "--force overwrites it" in capsys.readouterr().err
    assert main(["manifest", "--init", str(captures), "--force"]) == 0
    # the stub leaves validated (and a smile type the name does not say) to fill in
    assert main(["manifest", str(captures), "--check"]) == 1
    assert "labels.csv:2: validated is empty" in capsys.readouterr().out
    _frames(captures / "psych" / "x", 1)
    assert main(["manifest", "--init", str(captures), "--force"]) == 2
    assert f"{captures / 'psych' / 'x'}: folder name does not match" in capsys.readouterr().err


@pytest.mark.slow
def test_synthetic_root_gives_the_generators_manifest(tmp_path) -> None:
    raw = micro_raw()
    raw["presets"]["micro"]["synth"].update(
        psych_validated={"A": [1, 0, 0, 1], "B": [0, 1, 0, 0]},
        psych_unvalidated={"B": [0, 0, 1, 0]},
        psych_duration_s={"mean": 1.0, "sd": 0.1, "min": 0.9, "max": 1.2},
        conversations=2,  # AB_1, then AB_2 with the sides swapped
        conversation_s=1.0,
        vertices=300,
    )
    config = resolve_config(raw, "micro")
    root = tmp_path / "synthetic"
    generated = generate_dataset(synth_config(config), root)
    (root / "annotations" / "convo" / "AB_2_C1.csv").unlink()  # placed automatically later
    labels = pd.read_csv(root / "psych" / "labels.csv", dtype=str, keep_default_na=False)
    (root / "manifest.yaml").unlink()
    (root / "psych" / "labels.csv").unlink()

    assert main(["manifest", "--init", str(root), "--fps", str(config["synth"]["fps"])]) == 0
    written = read_manifest(root)
    # the generator alone knows its name and its provenance
    assert (written.name, written.generator) == ("synthetic", None)
    assert (written.subjects, written.fps) == (generated.subjects, generated.fps)
    assert generated.get("convo", "AB_2_C1").subject == "B"
    assert written.sequences == generated.sequences
    stub = pd.read_csv(root / "psych" / "labels.csv", dtype=str, keep_default_na=False)
    known = ["subject", "sequence", "smile_type", "duchenne", "open_mouth", "n_frames", "fps"]
    assert list(stub.columns) == list(labels.columns)
    assert stub[known].equals(labels[known])
    assert labels_stub(written)["validated"].eq("").all()


@pytest.mark.parametrize(
    ("name", "pair"),
    [("ALB_1", ("AL", "B")), ("AL_B_2", ("AL", "B")), ("P-07_p-12_1", ("P-07", "p-12"))],
)
def test_default_conversation_pattern_joins_names_directly_or_by_one_separator(name, pair):
    match = re.fullmatch(default_conversation_pattern(["AL", "B", "P-07", "p-12"]), name)
    assert match is not None and (match["first"], match["second"]) == pair
