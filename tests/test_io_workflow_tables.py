"""The smaller workflow files' readers: a synthetic sequence's ``frames.csv``
(fourdface.io.truth), experiment 1's confusion table (fourdface.io.confusion), a
registered frame's uv (fourdface.io.registered)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fourdface import layout
from fourdface.errors import CaptureFormatError
from fourdface.experiments.exp1 import CONFUSION_COLUMNS
from fourdface.io.confusion import read_confusion, write_confusion
from fourdface.io.registered import read_registered_uv, read_shape
from fourdface.io.truth import TRUTH_FRAME_COLUMNS, read_truth_frames, write_truth_frames


def test_truth_frames_round_trip_and_a_missing_column_is_named(tmp_path: Path) -> None:
    table = pd.DataFrame(
        {
            "frame": [0, 1],
            "layout": ["stacked", "side_by_side"],
            "au6": [0.0, 0.4],
            "au12": [0.0, 0.9],
            "au25": [0.0, 0.2],
            "au26": [0.0, 0.1],
        }
    )
    assert tuple(table.columns) == TRUTH_FRAME_COLUMNS
    path = write_truth_frames(tmp_path, table)
    assert path == layout.truth_frames(tmp_path)
    pd.testing.assert_frame_equal(read_truth_frames(tmp_path), table)
    table.drop(columns="au12").to_csv(path, index=False)
    with pytest.raises(CaptureFormatError, match="au12") as error:
        read_truth_frames(tmp_path)
    assert error.value.path == path
    with pytest.raises(CaptureFormatError, match="do not exist"):
        read_truth_frames(tmp_path / "other")


def test_the_confusion_table_round_trips_and_a_missing_column_is_named(tmp_path: Path) -> None:
    counts = pd.DataFrame(
        [["convo", "A", True, True, 3], ["convo", "A", True, False, 1]],
        columns=list(CONFUSION_COLUMNS),
    )
    path = write_confusion(tmp_path / "exp1_confusion.csv", counts)
    pd.testing.assert_frame_equal(read_confusion(path), counts)
    counts.drop(columns="count").to_csv(path, index=False)
    with pytest.raises(CaptureFormatError, match="count") as error:
        read_confusion(path)
    assert error.value.path == path


def test_a_registered_frames_uv_reads_back_and_one_without_uv_is_refused(tmp_path: Path) -> None:
    uv = np.array([[0.25, 0.5], [0.75, 1.0]], dtype=np.float32)
    vertices = np.zeros((2, 3), dtype=np.float32)
    with_uv, without = tmp_path / "frame_00000.npz", tmp_path / "frame_00001.npz"
    np.savez_compressed(with_uv, vertices=vertices, uv=uv)
    np.savez_compressed(without, vertices=vertices)
    back = read_registered_uv(with_uv)
    assert back.dtype == np.float64 and np.array_equal(back, uv)
    assert np.array_equal(read_shape(without), vertices)
    with pytest.raises(CaptureFormatError, match="no 'uv'") as error:
        read_registered_uv(without)
    assert error.value.path == without
