"""The rating studies' files: where the workflow renders each trial's stimulus video
(under ``results/videos``), and the participants' data files (CSV downloads or JATOS's
``data.txt`` results, columns :data:`~fourdface.experiments.study.RATING_COLUMNS` at
least)."""

from __future__ import annotations

import glob
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.experiments.study import RATING_COLUMNS

PathLike = str | Path


def stimulus_sources(trials: pd.DataFrame, videos: PathLike) -> dict[str, Path]:
    """Where the workflow renders each trial's video, under ``results/videos``.

    Psych experiment 2: ``psych/<smile>_amplitude<L>.mp4`` (rule ``amplitude_videos``);
    convo experiment 2: ``convo/interactions/<bc_smile>_amplitude<L>.mp4``; experiment 4:
    ``<dataset>/predicted/<smile>_original_predicted.mp4``.

    Returns
    -------
    dict
        Trial ``video`` name -> source path.
    """
    root = Path(videos)
    out = {}
    for trial in trials.itertuples(index=False):
        folder = root / trial.dataset
        if int(trial.experiment) == 4:
            out[trial.video] = folder / "predicted" / f"{trial.smile}_original_predicted.mp4"
        elif trial.dataset == "convo":
            out[trial.video] = folder / "interactions" / f"{trial.smile}_amplitude{trial.level}.mp4"
        else:
            out[trial.video] = folder / f"{trial.smile}_amplitude{trial.level}.mp4"
    return out


def ratings_files(sources: Sequence[PathLike]) -> list[Path]:
    """The data files among ``sources``: files, folders (every ``*.csv`` below them, and
    JATOS's exported ``data.txt`` result files) and glob patterns.

    Raises
    ------
    FourDFaceError
        If a source matches no file.
    """
    found: list[Path] = []
    for source in map(str, sources):
        path = Path(source)
        if path.is_dir():
            matches = sorted([*path.rglob("*.csv"), *path.rglob("data.txt")])
        elif path.is_file():
            matches = [path]
        else:
            matches = sorted(
                Path(p) for p in glob.glob(source, recursive=True) if Path(p).is_file()
            )
        if not matches:
            raise FourDFaceError(f"{source}: no ratings file (a CSV, a folder of them, or a glob)")
        found += matches
    return list(dict.fromkeys(found))


def read_ratings(sources: Sequence[PathLike]) -> pd.DataFrame:
    """Read and stack the study's data files (:func:`ratings_files`).

    A participant's rows found in two files (a download saved twice) count once.

    Returns
    -------
    pandas.DataFrame
        Their rows, :data:`~fourdface.experiments.study.RATING_COLUMNS` at least, plus
        ``file`` (where each row came from).

    Raises
    ------
    CaptureFormatError
        Naming the file that cannot be read or lacks a column.
    """
    frames = []
    for path in ratings_files(sources):
        try:
            table = pd.read_csv(path, dtype={"participant": str, "level": str, "stimulus": str})
        except (OSError, ValueError) as exc:
            raise CaptureFormatError(path, f"cannot read the ratings ({exc})") from exc
        missing = [c for c in RATING_COLUMNS if c not in table.columns]
        if missing:
            raise CaptureFormatError(path, f"not a study data file: no column {', '.join(missing)}")
        frames.append(table.assign(file=path.name))
    ratings = pd.concat(frames, ignore_index=True)
    keys = [
        c for c in ("participant", "dataset", "position", "stimulus", "question") if c in ratings
    ]
    return ratings.drop_duplicates(keys).reset_index(drop=True)
