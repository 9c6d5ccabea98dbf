"""fourdface.io.cleaned: the cleaning QC tables (a chunk's and the sequence's ``qc.csv``)
and the cleaned file standing for each frame (4.7)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from fourdface import layout
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.cleaned import (
    cleaned_frame_paths,
    read_chunk_qc,
    read_clean_qc,
    write_chunk_qc,
    write_clean_qc,
)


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


def test_a_chunk_qc_table_round_trips_with_empty_reasons_as_text(tmp_path: Path) -> None:
    table = pd.DataFrame(
        {
            "frame": [0, 1],
            "raw": ["a.obj", "b.obj"],
            "ok": [True, False],
            "reason": ["", "no face"],
            "hole_fill_s": [0.01, 0.0],
        }
    )
    assert write_chunk_qc(tmp_path / "0000", table) == layout.qc_file(tmp_path / "0000")
    back = read_chunk_qc(tmp_path / "0000")
    pd.testing.assert_frame_equal(back, table)
    assert back.loc[0, "reason"] == ""


def test_a_chunk_qc_table_without_a_column_or_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match=r"no qc\.csv"):
        read_chunk_qc(tmp_path)
    pd.DataFrame({"frame": [0], "raw": ["a.obj"], "ok": [True]}).to_csv(
        layout.qc_file(tmp_path), index=False
    )
    with pytest.raises(CaptureFormatError, match="reason") as error:
        read_chunk_qc(tmp_path)
    assert error.value.path == layout.qc_file(tmp_path)


def test_a_sequence_qc_table_round_trips_and_names_a_missing_column(tmp_path: Path) -> None:
    table = pd.DataFrame(
        {
            "frame": [0, 1],
            "raw": ["a.obj", "b.obj"],
            "ok": [True, False],
            "source_frame": [0, 0],
            "source_chunk": ["0000", "0000"],
        }
    )
    path = write_clean_qc(tmp_path / "qc.csv", table)
    pd.testing.assert_frame_equal(read_clean_qc(path, ("frame", "raw", "ok")), table)
    with pytest.raises(CaptureFormatError, match="replaced") as error:
        read_clean_qc(path, ("frame", "replaced"))
    assert error.value.path == path
