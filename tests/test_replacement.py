"""The failed-frame rule (thesis 4.7)."""

from __future__ import annotations

import pandas as pd
import pytest

from fourdface.mesh.replacement import (
    SequenceFailedError,
    apply_replacements,
    replacement_frames,
)


def test_failed_frames_take_the_nearest_cleaned_frame() -> None:
    ok = [False, True, True, False, False, False, True, False]
    assert replacement_frames(ok).tolist() == [1, 1, 2, 2, 2, 6, 6, 6]


def test_ties_take_the_previous_frame() -> None:
    assert replacement_frames([True, False, True]).tolist() == [0, 0, 2]


def test_a_sequence_with_no_cleaned_frame_is_an_error() -> None:
    with pytest.raises(SequenceFailedError, match="all 3 frames failed"):
        replacement_frames([False, False, False])


def test_qc_table_keeps_every_frame_and_says_which_replaces_it() -> None:
    qc = pd.DataFrame(
        {"frame": [2, 0, 1], "ok": [True, True, False], "reason": ["", "", "flatten failed"]}
    )
    table = apply_replacements(qc)
    assert table["frame"].tolist() == [0, 1, 2]
    assert table["source_frame"].tolist() == [0, 0, 2]
    assert table["replaced"].tolist() == [False, True, False]
    assert table.loc[1, "reason"] == "flatten failed"
    with pytest.raises(ValueError, match="one row per frame"):
        apply_replacements(qc.iloc[:2])
