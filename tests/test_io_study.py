"""fourdface.io.study: the stimulus design and the study data files, read and written."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from fourdface.errors import CaptureFormatError
from fourdface.experiments.study import DESIGN_COLUMNS, RATING_COLUMNS
from fourdface.io.study import (
    read_ratings,
    read_ratings_file,
    read_study_design,
    write_ratings_file,
    write_study_design,
)


def _design() -> pd.DataFrame:
    return pd.DataFrame(
        [
            ["psych", 1, 1, "psych_A_e2_130", 2, "A_D_closed_01", "A", "D", "130"],
            ["psych", 1, 2, "psych_A_e4_original", 4, "A_D_closed_01", "A", "D", "original"],
        ],
        columns=list(DESIGN_COLUMNS),
    )


def test_a_design_round_trips_with_its_levels_as_text(tmp_path: Path) -> None:
    design = _design().iloc[:1]  # a numeric level alone still reads as text
    path = write_study_design(tmp_path / "study_design.csv", design)
    back = read_study_design(path)
    pd.testing.assert_frame_equal(back, design)
    assert back.loc[0, "level"] == "130"


def test_a_design_without_a_column_is_refused_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "study_design.csv"
    _design().drop(columns="smile_type").to_csv(path, index=False)
    with pytest.raises(CaptureFormatError, match="smile_type") as error:
        read_study_design(path)
    assert error.value.path == path


def test_a_ratings_file_round_trips_and_one_without_a_column_is_refused(tmp_path: Path) -> None:
    ratings = pd.DataFrame(
        [["P01", 1, "psych_A_e2_130", "130", 3, 5.5]], columns=list(RATING_COLUMNS)
    )
    path = write_ratings_file(tmp_path / "ratings.csv", ratings)
    pd.testing.assert_frame_equal(read_ratings_file(path), ratings)
    assert list(read_ratings([path])["file"]) == ["ratings.csv"]
    ratings.drop(columns="rating").to_csv(path, index=False)
    with pytest.raises(CaptureFormatError, match="rating") as error:
        read_ratings_file(path)
    assert error.value.path == path
