"""The work tree's layout: one entry per file, filled the way the rules and stages fill it."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from fourdface import layout
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.cleaned import cleaned_frame_paths


def test_a_template_fills_the_given_wildcards_and_keeps_the_others() -> None:
    assert layout.CLEAN_CHUNK.wildcards == ("dataset", "sequence", "chunk")
    partial = layout.CLEAN_CHUNK.path("work/tiny", dataset="psych", sequence="A_01")
    assert partial == Path("work/tiny/clean/psych/A_01/{chunk}")
    rows = [{"dataset": "convo", "sequence": "c_1_C2", "chunk": c} for c in ("0000", "0001")]
    assert layout.CLEAN_CHUNK.expand("w", rows) == [
        "w/clean/convo/c_1_C2/0000",
        "w/clean/convo/c_1_C2/0001",
    ]
    with pytest.raises(KeyError, match="subject"):
        layout.CLEAN_QC.path("w", subject="A")


def test_every_file_has_one_place_and_a_writer() -> None:
    entries = layout.entries()
    assert {"CLEAN_CHUNK", "CLEAN_QC", "TRACK", "SMILES", "MASK", "TRUTH"} <= set(entries)
    places = [(e.tree, e.template) for e in entries.values()]
    assert len(places) == len(set(places))
    assert all(e.writer and e.tree in ("data", "work", "results") for e in entries.values())
    table = layout.describe().splitlines()
    assert len(table) == 2 + len(entries)
    assert any("| `clean/{dataset}/{sequence}/qc.csv` | clean_qc |" in row for row in table)


def _clean_folder(root: Path, replaced: bool) -> Path:
    """A clean folder of three frames in two chunks; frame 1 failed and, if ``replaced``,
    stands in for frame 0 of chunk 0000."""
    for chunk, frames in (("0000", (0, 1)), ("0001", (2,))):
        for k in frames:
            path = layout.frame_file(root / chunk, k, ".obj")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text("v 0 0 0\n")
    qc = pd.DataFrame(
        {
            "frame": [0, 1, 2],
            "source_frame": [0, 0 if replaced else None, 2],
            "source_chunk": ["0000", "0000" if replaced else None, "0001"],
        }
    )
    qc.to_csv(layout.qc_file(root), index=False)
    return layout.qc_file(root)


def test_the_qc_table_names_the_file_standing_for_each_frame(tmp_path: Path) -> None:
    qc = _clean_folder(tmp_path, replaced=True)
    paths = cleaned_frame_paths(qc)
    assert paths == [
        tmp_path / "0000" / "frame_00000.obj",
        tmp_path / "0000" / "frame_00000.obj",
        tmp_path / "0001" / "frame_00002.obj",
    ]
    assert cleaned_frame_paths(tmp_path) == paths  # the folder holding the table


def test_a_sequence_without_any_cleaned_frame_is_refused(tmp_path: Path) -> None:
    qc = _clean_folder(tmp_path, replaced=False)
    with pytest.raises(FourDFaceError, match="no frame of the sequence could be cleaned"):
        cleaned_frame_paths(qc)
    with pytest.raises(CaptureFormatError, match="does not exist"):
        cleaned_frame_paths(tmp_path / "other" / "qc.csv")


def test_a_folder_without_a_qc_table_is_its_frames_in_order(tmp_path: Path) -> None:
    for k in (1, 0):
        layout.frame_file(tmp_path / "0000", k, ".obj").parent.mkdir(exist_ok=True)
        layout.frame_file(tmp_path / "0000", k, ".obj").write_text("v 0 0 0\n")
    assert [p.name for p in cleaned_frame_paths(tmp_path)] == [
        "frame_00000.obj",
        "frame_00001.obj",
    ]
    layout.frame_file(tmp_path / "0000", 3, ".obj").write_text("v 0 0 0\n")
    with pytest.raises(FourDFaceError, match="without gaps"):
        cleaned_frame_paths(tmp_path)


def test_the_layout_document_lists_every_file() -> None:
    """docs/layout.md carries the table of :func:`layout.describe` (regenerate it there)."""
    document = (Path(__file__).parents[1] / "docs" / "layout.md").read_text()
    missing = [row for row in layout.describe().splitlines() if row not in document]
    assert not missing, f"docs/layout.md lacks {missing[:3]}"
