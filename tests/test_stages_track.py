"""The track stage's file-to-file entry points (rules track_eval, import_annotation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fourdface import layout
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.landmarks import (
    inter_ocular_distance,
    read_landmark_track,
    write_landmark_track,
    write_landmarks,
)
from fourdface.stages.track import import_annotation, track_eval
from fourdface.synth import face
from fourdface.synth.identity import make_identity


def _sequence(root: Path, name: str, n: int, shift_mm: float) -> tuple[Path, Path]:
    """A true track of ``n`` frames (the template face, drifting along x) and a track
    ``shift_mm`` off it on every frame but the first."""
    truth = face.landmarks(make_identity("template", "female", 0))
    frames = np.arange(n)
    points = truth[None] + np.arange(n)[:, None, None] * np.array([0.5, 0.0, 0.0])
    truth_dir = layout.TRUTH.path(root, dataset="psych", sequence=name)
    truth_dir.mkdir(parents=True)
    write_landmark_track(layout.truth_landmarks(truth_dir), frames, points)
    tracked = points + (frames > 0)[:, None, None] * np.array([0.0, shift_mm, 0.0])
    track = layout.TRACK.path(root, dataset="psych", sequence=name)
    track.parent.mkdir(parents=True, exist_ok=True)
    write_landmark_track(track, frames, tracked)
    return track, truth_dir


def test_track_eval_measures_each_sequence_against_its_truth(tmp_path: Path) -> None:
    a = _sequence(tmp_path, "A_01", 5, 0.0)
    b = _sequence(tmp_path, "B_01", 8, 1.0)
    errors_out, summary_out = tmp_path / "errors.csv", tmp_path / "summary.csv"
    summary = track_eval(
        ["A_01", "B_01"],
        [a[0], b[0]],
        [a[1], b[1]],
        [0, 0],
        ["A_01"],
        10.0,
        errors_out,
        summary_out,
    )
    errors = pd.read_csv(errors_out)
    assert len(errors) == (5 + 8) * 28
    assert np.allclose(errors.loc[errors["sequence"] == "A_01", "error_mm"], 0.0)
    b_errors = errors[errors["sequence"] == "B_01"]
    assert np.allclose(b_errors.loc[b_errors["frame"] > 0, "error_mm"], 1.0)
    assert pd.read_csv(summary_out).equals(summary.reset_index(drop=True))


def test_track_eval_names_a_track_whose_frames_are_not_the_truths(tmp_path: Path) -> None:
    track, truth_dir = _sequence(tmp_path, "A_01", 5, 0.0)
    write_landmark_track(track, np.arange(4), np.zeros((4, 28, 3)))
    with pytest.raises(FourDFaceError, match=f"{track}.*0..3"):
        track_eval(
            ["A_01"], [track], [truth_dir], [0], [], 10.0, tmp_path / "e.csv", tmp_path / "s.csv"
        )


def test_an_annotation_in_metres_is_imported_in_mm(tmp_path: Path, caplog) -> None:
    """Rule import_annotation: a data root's annotation in metres becomes the work tree's
    one-frame table in mm, on the manifest's annotated frame; one that annotates another
    frame is refused naming the file, and one whose units are wrong is reported."""
    mm = face.landmarks(make_identity("template", "female", 0))
    source = tmp_path / "annotations" / "psych" / "A_01.csv"
    source.parent.mkdir(parents=True)
    write_landmark_track(source, [12], (mm / 1000.0)[None])
    out = tmp_path / "imported.csv"
    points = import_annotation(source, 12, out, mm_per_unit=1000.0)
    frames, written, _ = read_landmark_track(out)
    assert frames.tolist() == [12]
    np.testing.assert_allclose(written[0], mm, rtol=1e-12)
    np.testing.assert_allclose(points, mm, rtol=1e-12)
    assert 80 < inter_ocular_distance(written[0]) < 110
    with pytest.raises(CaptureFormatError, match=r"A_01\.csv.*annotated_frame is 3"):
        import_annotation(source, 3, out, mm_per_unit=1000.0)
    # a table without a frame column is the annotated frame's; read in mm, it is 1/1000 off
    write_landmarks(source, mm / 1000.0)
    import_annotation(source, 3, out)
    assert read_landmark_track(out)[0].tolist() == [3]
    assert "is the manifest's `units` right?" in caplog.text
