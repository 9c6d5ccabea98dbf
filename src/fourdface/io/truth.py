"""The synthetic data set's ground truth per sequence, ``truth/<dataset>/<sequence>/``:
``frame_NNNNN.npz`` (array ``canonical (n_v_lines, 2)``, the canonical chart coordinate of
every ``v`` line of the raw frame, NaN for clothing fragments), ``landmarks.csv`` (the true
landmark track, :mod:`fourdface.io.landmarks`) and ``frames.csv`` (one record per frame:
:func:`write_truth_frames`, :func:`read_truth_frames`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.errors import CaptureFormatError
from fourdface.io.tables import require_columns, write_table

FloatArray = npt.NDArray[np.float64]

TRUTH_FRAME_COLUMNS: tuple[str, ...] = ("frame", "layout", "au6", "au12", "au25", "au26")
"""Columns of ``frames.csv`` its reader checks (what Fig. 3.12 reads: the atlas layout and
the action units of the apex); the record has more: the mesh sizes, ``view_order``, the
defects planted, the other action units, the head pose."""


def write_canonical(truth_npz: str | Path, canonical: npt.ArrayLike) -> Path:
    """Write a raw frame's ``canonical (n_v_lines, 2)`` chart coordinates (compressed)."""
    path = Path(truth_npz)
    np.savez_compressed(path, canonical=canonical)
    return path


def read_canonical(truth_npz: str | Path) -> FloatArray:
    """``(n_v_lines, 2)`` canonical ``st`` of every raw vertex of a synthetic frame."""
    path = Path(truth_npz)
    if not path.is_file():
        raise CaptureFormatError(path, "the ground-truth file does not exist")
    with np.load(path) as data:
        if "canonical" not in data:
            raise CaptureFormatError(path, "has no 'canonical' array", element="canonical")
        return np.asarray(data["canonical"], dtype=np.float64)


def write_truth_frames(truth_dir: str | Path, table: pd.DataFrame) -> Path:
    """Write a synthetic sequence's ``frames.csv`` (one record per frame); returns it."""
    return write_table(layout.truth_frames(truth_dir), table)


def read_truth_frames(truth_dir: str | Path) -> pd.DataFrame:
    """A synthetic sequence's ``frames.csv``: one record per frame.

    Raises
    ------
    CaptureFormatError
        The file does not exist or lacks one of :data:`TRUTH_FRAME_COLUMNS`.
    """
    path = layout.truth_frames(truth_dir)
    if not path.is_file():
        raise CaptureFormatError(path, "the ground-truth frame records do not exist")
    table = pd.read_csv(path)
    require_columns(path, table, TRUTH_FRAME_COLUMNS)
    return table
