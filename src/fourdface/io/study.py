"""The rating studies' files: the stimulus design (``results/stimuli/study_design.csv``,
columns :data:`~fourdface.experiments.study.DESIGN_COLUMNS`), where the workflow renders
each trial's stimulus video (under ``results/videos``), and the participants' data files
(CSV downloads or JATOS's ``data.txt`` results, or the simulated ratings; columns
:data:`~fourdface.experiments.study.RATING_COLUMNS` at least)."""

from __future__ import annotations

import glob
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.experiments.study import DESIGN_COLUMNS, RATING_COLUMNS
from fourdface.io.tables import require_columns, write_table

PathLike = str | Path


def write_study_design(path: PathLike, design: pd.DataFrame) -> Path:
    """Write the stimulus design (:data:`~fourdface.experiments.study.DESIGN_COLUMNS`);
    returns ``path``."""
    return write_table(path, design)


def read_study_design(path: PathLike) -> pd.DataFrame:
    """The stimulus design: one row per trial of every group, ``level`` as text (an
    amplitude such as ``"130"`` or ``"original"``).

    Raises
    ------
    CaptureFormatError
        The file cannot be read or lacks one of
        :data:`~fourdface.experiments.study.DESIGN_COLUMNS`.
    """
    path = Path(path)
    try:
        design = pd.read_csv(path, dtype={"level": str})
    except (OSError, ValueError) as exc:
        raise CaptureFormatError(path, f"cannot read the study design ({exc})") from exc
    require_columns(path, design, DESIGN_COLUMNS)
    return design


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


def write_ratings_file(path: PathLike, ratings: pd.DataFrame) -> Path:
    """Write a study data file (:data:`~fourdface.experiments.study.STUDY_COLUMNS`, as
    :func:`~fourdface.experiments.study.simulate_ratings` makes one); returns ``path``."""
    return write_table(path, ratings)


def read_ratings_file(path: PathLike) -> pd.DataFrame:
    """One study data file, ``participant``, ``level`` and ``stimulus`` as text.

    Raises
    ------
    CaptureFormatError
        Naming the file, where it cannot be read or lacks one of
        :data:`~fourdface.experiments.study.RATING_COLUMNS`.
    """
    path = Path(path)
    try:
        table = pd.read_csv(path, dtype={"participant": str, "level": str, "stimulus": str})
    except (OSError, ValueError) as exc:
        raise CaptureFormatError(path, f"cannot read the ratings ({exc})") from exc
    missing = [c for c in RATING_COLUMNS if c not in table.columns]
    if missing:
        raise CaptureFormatError(path, f"not a study data file: no column {', '.join(missing)}")
    return table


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
    frames = [read_ratings_file(path).assign(file=path.name) for path in ratings_files(sources)]
    ratings = pd.concat(frames, ignore_index=True)
    keys = [
        c for c in ("participant", "dataset", "position", "stimulus", "question") if c in ratings
    ]
    return ratings.drop_duplicates(keys).reset_index(drop=True)
