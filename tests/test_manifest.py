"""The data root's manifest and the synthetic set's plan."""

from __future__ import annotations

import pytest
import yaml

from fourdface.config import load_config, synth_config
from fourdface.errors import CaptureFormatError
from fourdface.io.manifest import (
    chunk_frames_range,
    chunks,
    frame_files,
    manifest_from_dict,
    read_manifest,
    write_manifest,
)
from fourdface.synth import plan_manifest


def test_chunks_cover_every_frame_once() -> None:
    n, size = 131, 60
    ids = chunks(n, size)
    assert ids == ["0000", "0001", "0002"]
    frames = [f for c in ids for f in chunk_frames_range(c, size, n)]
    assert frames == list(range(n))
    with pytest.raises(ValueError, match="outside"):
        chunk_frames_range("0003", size, n)


def test_default_plan_has_the_thesis_sequence_counts() -> None:
    manifest = plan_manifest(synth_config(load_config(preset="default")))
    psych = manifest.select("psych")
    assert len(psych) == 42  # validated smiles, Table 3.1
    counts = {s: len(manifest.select("psych", s)) for s in "ABCD"}
    assert counts == {"A": 9, "B": 9, "C": 12, "D": 12}
    convo = manifest.select("convo")
    assert len(convo) == 2 * 6
    assert {s.side for s in convo} == {"C1", "C2"}


def test_thesis_plan_has_all_captures() -> None:
    manifest = plan_manifest(synth_config(load_config(preset="thesis")))
    assert len(manifest.select("psych")) == 107  # Table 3.1, captured
    assert len(manifest.select("convo")) == 34  # 17 one-minute conversations, 3.3.1


def test_plan_is_deterministic_and_seeded() -> None:
    config = load_config(preset="tiny")
    first, again = plan_manifest(synth_config(config)), plan_manifest(synth_config(config))
    assert first.to_dict() == again.to_dict()
    config["seed"] = 1
    other = plan_manifest(synth_config(config))
    assert [s.n_frames for s in other.sequences] != [s.n_frames for s in first.sequences]


def test_manifest_round_trip(tmp_path) -> None:
    manifest = plan_manifest(synth_config(load_config(preset="tiny")))
    path = write_manifest(manifest, tmp_path)
    assert read_manifest(tmp_path).to_dict() == manifest.to_dict()
    assert path.name == "manifest.yaml"


def _entry(**changes):
    entry = {
        "dataset": "psych",
        "sequence": "A_01",
        "subject": "A",
        "n_frames": 10,
        "path": "psych/A_01",
        "annotated_frame": 0,
    }
    entry.update(changes)
    return {"format": "fourdface-manifest/1", "fps": 60, "sequences": [entry]}


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"dataset": "video"}, r"sequences\[0\]\]: dataset 'video' is not one of"),
        ({"n_frames": 0}, r"n_frames must be a positive integer"),
        ({"annotated_frame": 10}, r"annotated_frame 10 is outside the sequence's 10 frames"),
        ({"sequence": "A 01"}, r"sequence name 'A 01' cannot be a workflow wildcard"),
        ({"subject": 7}, r"subject 7 is a YAML int, not text: quote it"),
        ({"camera": 1}, r"unknown key\(s\) camera"),
        ({"dataset": "convo"}, r"convo sequences need 'conversation' and 'side'"),
    ],
)
def test_bad_manifest_entries_are_named(changes, message) -> None:
    with pytest.raises(CaptureFormatError, match=message):
        manifest_from_dict(_entry(**changes), "m.yaml")


def test_bad_manifest_files(tmp_path) -> None:
    path = tmp_path / "manifest.yaml"
    path.write_text(yaml.safe_dump({"format": "other", "fps": 60, "sequences": []}))
    with pytest.raises(CaptureFormatError, match=r"manifest\.yaml \[format\]: format is 'other'"):
        read_manifest(tmp_path)
    with pytest.raises(CaptureFormatError, match="cannot read manifest"):
        read_manifest(tmp_path / "absent")
    data = _entry()
    data["sequences"].append(dict(data["sequences"][0]))
    with pytest.raises(CaptureFormatError, match="duplicate sequence psych/A_01"):
        manifest_from_dict(data)


def test_frame_files_checks_the_count(tmp_path) -> None:
    manifest = manifest_from_dict(_entry(n_frames=3))
    seq = manifest.sequences[0]
    with pytest.raises(CaptureFormatError, match="frame folder of sequence psych/A_01 not found"):
        frame_files(tmp_path, seq)
    folder = tmp_path / "psych" / "A_01"
    folder.mkdir(parents=True)
    for k in (10, 2, 1):
        (folder / f"cap.{k}.obj").write_text("")
    assert [p.name for p in frame_files(tmp_path, seq)] == ["cap.1.obj", "cap.2.obj", "cap.10.obj"]
    (folder / "cap.11.obj").write_text("")
    with pytest.raises(CaptureFormatError, match="manifest says 3 frames, folder holds 4"):
        frame_files(tmp_path, seq)
