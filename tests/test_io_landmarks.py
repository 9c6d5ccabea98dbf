"""Tests of the 28-point scheme and landmark tables (fourdface.io.landmarks)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import (
    LANDMARK_COLUMNS,
    LANDMARK_NAMES,
    N_LANDMARKS,
    TRACK_COLUMNS,
    check_landmark_array,
    inter_ocular_distance,
    is_landmark_track,
    landmark_groups,
    landmark_scheme,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
    write_landmarks,
)

RNG = np.random.default_rng(7)
POINTS = RNG.normal(scale=40.0, size=(N_LANDMARKS, 3))
FRAMES = np.array([3, 0, 1, 7])
TRACK = RNG.normal(scale=40.0, size=(len(FRAMES), N_LANDMARKS, 3))


def _one_frame_table(points: np.ndarray = POINTS) -> pd.DataFrame:
    return pd.DataFrame(
        {"landmark": LANDMARK_NAMES, "x": points[:, 0], "y": points[:, 1], "z": points[:, 2]}
    )


def _write(path: Path, table: pd.DataFrame) -> Path:
    table.to_csv(path, index=False)
    return path


def test_scheme_is_28_points_in_the_thesis_groups() -> None:
    scheme = landmark_scheme()
    assert list(scheme.columns) == ["index", "name", "group", "description"]
    assert scheme["index"].tolist() == list(range(28))
    assert tuple(scheme["name"]) == LANDMARK_NAMES and len(set(LANDMARK_NAMES)) == 28
    assert scheme["description"].str.len().min() > 10
    sizes = {group: len(names) for group, names in landmark_groups().items()}
    assert sizes == {"eyes": 8, "nose": 3, "lips_outer": 8, "lips_inner": 8, "chin": 1}
    assert LANDMARK_NAMES[0] == "eye_r_outer" and LANDMARK_NAMES[-1] == "chin"
    assert [n for names in landmark_groups().values() for n in names] == list(LANDMARK_NAMES)


def test_scheme_copy_does_not_alias_the_resource() -> None:
    scheme = landmark_scheme()
    scheme.loc[0, "name"] = "changed"
    assert landmark_scheme().loc[0, "name"] == "eye_r_outer"


def test_inter_ocular_distance_uses_the_outer_eye_corners() -> None:
    points = np.zeros((2, 5, N_LANDMARKS, 3))
    points[..., LANDMARK_NAMES.index("eye_r_outer"), :] = [-45.0, 0.0, 0.0]
    points[..., LANDMARK_NAMES.index("eye_l_outer"), :] = [45.0, 0.0, 0.0]
    points[..., LANDMARK_NAMES.index("eye_r_inner"), :] = [-15.0, 99.0, 0.0]
    iod = inter_ocular_distance(points)
    assert iod.shape == (2, 5)
    np.testing.assert_allclose(iod, 90.0)
    assert inter_ocular_distance(points[0, 0]) == pytest.approx(90.0)
    with pytest.raises(ValueError, match="shape"):
        inter_ocular_distance(np.zeros((27, 3)))


def test_one_frame_round_trip_is_exact(tmp_path: Path) -> None:
    path = write_landmarks(tmp_path / "lm.csv", POINTS)
    table = pd.read_csv(path)
    assert tuple(table.columns) == LANDMARK_COLUMNS
    assert tuple(table["landmark"]) == LANDMARK_NAMES
    read = read_landmarks(path)
    assert read.dtype == np.float64 and read.shape == (28, 3)
    np.testing.assert_array_equal(read, POINTS)


def test_rows_in_any_order_come_back_in_scheme_order(tmp_path: Path) -> None:
    shuffled = _one_frame_table().sample(frac=1.0, random_state=1)
    path = _write(tmp_path / "lm.csv", shuffled)
    np.testing.assert_array_equal(read_landmarks(path), POINTS)


def test_blank_lines_and_spaces_are_tolerated(tmp_path: Path) -> None:
    text = _one_frame_table().to_csv(index=False).replace("\n", "\n\n", 3).replace(",", ", ")
    path = tmp_path / "lm.csv"
    path.write_text(text)
    np.testing.assert_array_equal(read_landmarks(path), POINTS)


def test_track_round_trip_sorts_frames_and_keeps_extras(tmp_path: Path) -> None:
    extras = pd.DataFrame(
        {
            "frame": np.repeat(FRAMES, N_LANDMARKS),
            "landmark": np.tile(LANDMARK_NAMES, len(FRAMES)),
            "u": RNG.random(len(FRAMES) * N_LANDMARKS),
            "score": RNG.random(len(FRAMES) * N_LANDMARKS),
        }
    ).sample(frac=1.0, random_state=2)
    path = write_landmark_track(tmp_path / "track.csv", FRAMES, TRACK, extras)
    assert tuple(pd.read_csv(path).columns) == (*TRACK_COLUMNS, "u", "score")
    frames, points, read_extras = read_landmark_track(path)
    order = np.argsort(FRAMES)
    np.testing.assert_array_equal(frames, FRAMES[order])
    assert frames.dtype == np.int64
    np.testing.assert_array_equal(points, TRACK[order])
    assert list(read_extras.columns) == ["frame", "landmark", "u", "score"]
    expected = extras.sort_values(["frame", "landmark"], key=_scheme_key).reset_index(drop=True)
    pd.testing.assert_frame_equal(read_extras, expected, check_dtype=False)
    again = write_landmark_track(tmp_path / "again.csv", frames, points, read_extras)
    assert again.read_text() == path.read_text()


def _scheme_key(column: pd.Series) -> pd.Series:
    if column.name == "landmark":
        return column.map(LANDMARK_NAMES.index)
    return column


def test_track_without_extras_returns_key_columns(tmp_path: Path) -> None:
    path = write_landmark_track(tmp_path / "track.csv", FRAMES, TRACK)
    frames, _, extras = read_landmark_track(path)
    assert list(extras.columns) == ["frame", "landmark"]
    assert extras["frame"].tolist() == np.repeat(frames, N_LANDMARKS).tolist()
    assert extras["landmark"].tolist() == list(LANDMARK_NAMES) * len(frames)


def test_one_frame_of_a_track(tmp_path: Path) -> None:
    path = write_landmark_track(tmp_path / "track.csv", FRAMES, TRACK)
    np.testing.assert_array_equal(read_landmarks(path, frame=7), TRACK[3])
    with pytest.raises(CaptureFormatError, match="holds 4 frames"):
        read_landmarks(path)
    with pytest.raises(CaptureFormatError, match="no landmarks for frame 5") as info:
        read_landmarks(path, frame=5)
    assert info.value.element == "frame 5"
    single = write_landmark_track(tmp_path / "single.csv", [12], TRACK[:1])
    np.testing.assert_array_equal(read_landmarks(single), TRACK[0])


def test_a_track_is_told_from_one_frames_table_by_its_frame_column(tmp_path: Path) -> None:
    assert is_landmark_track(write_landmark_track(tmp_path / "track.csv", FRAMES, TRACK))
    assert not is_landmark_track(write_landmarks(tmp_path / "lm.csv", POINTS))
    assert not is_landmark_track(tmp_path / "absent.csv")
    (tmp_path / "empty.csv").write_text("")
    assert not is_landmark_track(tmp_path / "empty.csv")


def test_frame_is_required_to_pick_from_a_table_without_frames(tmp_path: Path) -> None:
    path = write_landmarks(tmp_path / "lm.csv", POINTS)
    with pytest.raises(CaptureFormatError, match="lacks column\\(s\\) frame"):
        read_landmarks(path, frame=0)


def _line_of(table: pd.DataFrame, name: str) -> int:
    return int(np.flatnonzero(table["landmark"].to_numpy() == name)[0]) + 2


def test_missing_landmarks_are_listed(tmp_path: Path) -> None:
    table = _one_frame_table()
    table = table[~table["landmark"].isin(["nose_tip", "chin"])]
    with pytest.raises(
        CaptureFormatError, match="has 26 of the 28 landmarks; missing nose_tip, chin"
    ):
        read_landmarks(_write(tmp_path / "lm.csv", table))


def test_unknown_landmark_name_is_named_with_its_line(tmp_path: Path) -> None:
    table = _one_frame_table()
    table.loc[5, "landmark"] = "left_eyebrow"
    path = _write(tmp_path / "lm.csv", table)
    with pytest.raises(
        CaptureFormatError, match="unknown landmark name\\(s\\) 'left_eyebrow'"
    ) as info:
        read_landmarks(path)
    assert info.value.line == 7 and info.value.element == "left_eyebrow"
    assert str(path) in str(info.value)


def test_extra_landmark_row_is_refused(tmp_path: Path) -> None:
    table = pd.concat(
        [
            _one_frame_table(),
            pd.DataFrame({"landmark": ["glabella"], "x": [0.0], "y": [0.0], "z": [0.0]}),
        ]
    )
    with pytest.raises(CaptureFormatError, match="'glabella'") as info:
        read_landmarks(_write(tmp_path / "lm.csv", table))
    assert info.value.line == 30


def test_duplicate_landmark_is_refused(tmp_path: Path) -> None:
    table = _one_frame_table()
    table.loc[10, "landmark"] = "nose_tip"  # nose_alar_l is now missing, nose_tip repeated
    with pytest.raises(CaptureFormatError, match="nose_tip appears more than once") as info:
        read_landmarks(_write(tmp_path / "lm.csv", table))
    assert info.value.line == 12 and "first on line 10" in info.value.problem


def test_unnamed_row_is_refused(tmp_path: Path) -> None:
    table = _one_frame_table()
    table.loc[3, "landmark"] = ""
    with pytest.raises(CaptureFormatError, match="row without a landmark name") as info:
        read_landmarks(_write(tmp_path / "lm.csv", table))
    assert info.value.line == 5


def test_wrong_count_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match="has 5 of the 28 landmarks"):
        read_landmarks(_write(tmp_path / "lm.csv", _one_frame_table().head(5)))
    (tmp_path / "header.csv").write_text("landmark,x,y,z\n")
    with pytest.raises(CaptureFormatError, match="no landmark rows"):
        read_landmarks(tmp_path / "header.csv")


@pytest.mark.parametrize("bad", ["", "nan", "abc", "inf"])
def test_bad_coordinate_names_the_landmark(tmp_path: Path, bad: str) -> None:
    table = _one_frame_table().astype({"y": object})
    table.loc[LANDMARK_NAMES.index("lip_upper_mid"), "y"] = bad
    with pytest.raises(CaptureFormatError, match="landmark lip_upper_mid has coordinates") as info:
        read_landmarks(_write(tmp_path / "lm.csv", table))
    assert info.value.element == "lip_upper_mid"
    assert info.value.line == LANDMARK_NAMES.index("lip_upper_mid") + 2


def test_missing_columns_are_listed(tmp_path: Path) -> None:
    table = _one_frame_table().drop(columns="z").rename(columns={"landmark": "name"})
    with pytest.raises(CaptureFormatError, match="lacks column\\(s\\) landmark, z") as info:
        read_landmarks(_write(tmp_path / "lm.csv", table))
    assert info.value.element == "landmark"


@pytest.mark.parametrize(
    ("content", "match"), [("", "not a readable CSV"), ('a,b\n1,2,3,"\n', "not a readable CSV")]
)
def test_unparsable_file_is_refused(tmp_path: Path, content: str, match: str) -> None:
    path = tmp_path / "lm.csv"
    path.write_text(content)
    with pytest.raises(CaptureFormatError, match=match):
        read_landmarks(path)


def test_missing_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match="cannot read"):
        read_landmarks(tmp_path / "absent.csv")


def _track_table() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "frame": np.repeat(FRAMES, N_LANDMARKS),
            "landmark": np.tile(LANDMARK_NAMES, len(FRAMES)),
            "x": TRACK[..., 0].ravel(),
            "y": TRACK[..., 1].ravel(),
            "z": TRACK[..., 2].ravel(),
        }
    )


def test_track_frames_missing_landmarks_are_named(tmp_path: Path) -> None:
    table = _track_table()
    drop = ((table["frame"] == 1) & (table["landmark"] == "eye_l_inner")) | (
        (table["frame"] == 7) & (table["landmark"].isin(["chin", "nose_tip"]))
    )
    with pytest.raises(CaptureFormatError) as info:
        read_landmark_track(_write(tmp_path / "track.csv", table[~drop]))
    problem = info.value.problem
    assert "has 27 of the 28 landmarks in frame 1; missing eye_l_inner" in problem
    assert "2 frames are incomplete: 1, 7" in problem
    assert info.value.element == "frame 1"


def test_same_name_in_different_frames_is_fine_but_not_twice_in_one(tmp_path: Path) -> None:
    table = _track_table()
    table.loc[28 + 5, "frame"] = 3  # a frame-0 row relabelled into frame 3
    with pytest.raises(CaptureFormatError, match="appears more than once in frame 3"):
        read_landmark_track(_write(tmp_path / "track.csv", table))


def test_track_coordinate_error_names_the_frame(tmp_path: Path) -> None:
    table = _track_table()
    table.loc[3 * 28 + 27, "x"] = np.nan
    with pytest.raises(CaptureFormatError, match="landmark chin in frame 7 has coordinates"):
        read_landmark_track(_write(tmp_path / "track.csv", table))


@pytest.mark.parametrize("frame", ["1.5", "", "first"])
def test_non_integer_frame_is_refused(tmp_path: Path, frame: str) -> None:
    table = _track_table().astype({"frame": object})
    table.loc[40, "frame"] = frame
    with pytest.raises(CaptureFormatError, match="is not an integer") as info:
        read_landmark_track(_write(tmp_path / "track.csv", table))
    assert info.value.line == 42


def test_check_landmark_array() -> None:
    checked = check_landmark_array(POINTS.astype(np.float32).tolist())
    assert checked.dtype == np.float64 and checked.shape == (28, 3)
    with pytest.raises(CaptureFormatError, match="shape \\(27, 3\\)") as info:
        check_landmark_array(POINTS[:27], source="tracker output")
    assert "tracker output" in str(info.value)
    with pytest.raises(CaptureFormatError, match="shape"):
        check_landmark_array(TRACK)
    bad = POINTS.copy()
    bad[[2, 20], 1] = [np.nan, np.inf]
    with pytest.raises(CaptureFormatError, match="eye_r_upper, lip_inner_upper_r") as info:
        check_landmark_array(bad)
    assert info.value.path is None and info.value.element == "eye_r_upper"


def test_writers_validate_their_input(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match="expected \\(28, 3\\)"):
        write_landmarks(tmp_path / "a.csv", POINTS[:, :2])
    bad = TRACK.copy()
    bad[2, 0, 0] = np.nan
    with pytest.raises(CaptureFormatError, match="eye_r_outer in frame 2"):
        write_landmark_track(tmp_path / "a.csv", FRAMES, bad)
    with pytest.raises(CaptureFormatError, match="repeated: \\[1\\]"):
        write_landmark_track(tmp_path / "a.csv", [1, 1, 2, 3], TRACK)
    with pytest.raises(CaptureFormatError, match="integer array"):
        write_landmark_track(tmp_path / "a.csv", [0.0, 1.0, 2.0, 3.0], TRACK)
    with pytest.raises(CaptureFormatError, match="3 frames but points for 4"):
        write_landmark_track(tmp_path / "a.csv", FRAMES[:3], TRACK)
    assert not (tmp_path / "a.csv").exists()


def test_extras_must_match_the_track_row_for_row(tmp_path: Path) -> None:
    keys = pd.DataFrame(
        {"frame": np.repeat(FRAMES, N_LANDMARKS), "landmark": np.tile(LANDMARK_NAMES, 4)}
    )
    path = tmp_path / "a.csv"
    with pytest.raises(CaptureFormatError, match="has 111 rows, the track has 112"):
        write_landmark_track(path, FRAMES, TRACK, keys.iloc[1:].assign(score=1.0))
    shifted = keys.assign(score=1.0)
    shifted.loc[0, "frame"] = 99
    with pytest.raises(CaptureFormatError, match="no row for landmark eye_r_outer of frame 3"):
        write_landmark_track(path, FRAMES, TRACK, shifted)
    repeated = keys.assign(score=1.0)
    repeated.loc[0, "landmark"] = "eye_r_inner"
    with pytest.raises(CaptureFormatError, match="repeated"):
        write_landmark_track(path, FRAMES, TRACK, repeated)
    with pytest.raises(CaptureFormatError, match="no x, y or z"):
        write_landmark_track(path, FRAMES, TRACK, keys.assign(x=1.0))
    with pytest.raises(CaptureFormatError, match="columns frame and landmark"):
        write_landmark_track(path, FRAMES, TRACK, keys.drop(columns="frame").assign(s=1))
