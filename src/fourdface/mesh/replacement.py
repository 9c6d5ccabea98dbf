"""The failed-frame rule of thesis 4.7.

A frame whose cleaning fails is replaced by the closest successfully cleaned frame in
either direction (the previous one on a tie): at 60 fps adjacent frames differ
negligibly, and failures rarely come in runs. Nothing is dropped: the per-sequence QC
table keeps the failed frame, why it failed, and which frame stands in for it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import FourDFaceError


class SequenceFailedError(FourDFaceError):
    """No frame of a sequence could be cleaned, so no frame can stand in for the others."""


def replacement_frames(ok: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """For every frame, the frame whose cleaned mesh it uses.

    Parameters
    ----------
    ok
        ``(n,)`` bool: whether each frame was cleaned successfully.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` int64: the frame itself where ``ok``, else the nearest ``ok`` frame (the
        earlier one when two are equally near).

    Raises
    ------
    SequenceFailedError
        If no frame is ``ok``.
    """
    ok = np.asarray(ok, dtype=bool)
    good = np.flatnonzero(ok)
    if not good.size:
        raise SequenceFailedError(f"all {ok.size} frames failed; none can replace the others")
    frames = np.arange(ok.size)
    after = np.clip(np.searchsorted(good, frames), 0, good.size - 1)
    before = np.clip(after - 1, 0, good.size - 1)
    nearer_before = np.abs(frames - good[before]) <= np.abs(good[after] - frames)
    return np.where(ok, frames, np.where(nearer_before, good[before], good[after]))


def apply_replacements(qc: pd.DataFrame) -> pd.DataFrame:
    """Add the ``source_frame`` column to a per-sequence QC table.

    Parameters
    ----------
    qc
        One row per frame with columns ``frame`` (0..n-1 in any order) and ``ok`` (bool);
        other columns (the failure ``reason``, counts) are kept.

    Returns
    -------
    pandas.DataFrame
        Sorted by frame, with ``source_frame``: the frame whose cleaned mesh stands for
        this one (itself when it was cleaned), and ``replaced`` (bool).
    """
    table = qc.sort_values("frame").reset_index(drop=True)
    if table["frame"].tolist() != list(range(len(table))):
        raise ValueError("the QC table must have exactly one row per frame 0..n-1")
    table["source_frame"] = replacement_frames(table["ok"].to_numpy())
    table["replaced"] = table["source_frame"] != table["frame"]
    return table
