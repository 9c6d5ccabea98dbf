"""The synthetic data set's ground truth per sequence, ``truth/<dataset>/<sequence>/``:
``frame_NNNNN.npz`` (array ``canonical (n_v_lines, 2)``, the canonical chart coordinate of
every ``v`` line of the raw frame, NaN for clothing fragments), ``landmarks.csv`` (the true
landmark track, :mod:`fourdface.io.landmarks`) and ``frames.csv`` (one record per frame)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError

FloatArray = npt.NDArray[np.float64]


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
