"""b-vectors of registered frames as a wide CSV ``dataset, sequence, frame, b1..bk``
(thesis 6.3): :func:`write_bvectors` / :func:`read_bvectors`, which returns
``(dataset, sequence) -> (frames (F,) int64, B (F, k) float64)``, rows by frame."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError

BVECTOR_KEYS = ("dataset", "sequence", "frame")


def write_bvectors(
    path: str | Path,
    table: dict[tuple[str, str], tuple[npt.ArrayLike, npt.ArrayLike]],
) -> Path:
    """Write b-vectors as a wide CSV ``dataset, sequence, frame, b1..bk``.

    Parameters
    ----------
    path
        Output CSV.
    table
        ``(dataset, sequence) -> (frames (F,) int, B (F, k))``: frame indices of the
        sequence and their b-vectors (rows in frame order).

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    widths = {np.asarray(b).shape[1] for _, b in table.values()}
    if len(widths) > 1:
        raise FourDFaceError(f"b-vectors of different lengths {sorted(widths)}")
    k = widths.pop() if widths else 0
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*BVECTOR_KEYS, *(f"b{i + 1}" for i in range(k))])
        for (dataset, sequence), (frames, b) in table.items():
            for frame, row in zip(np.asarray(frames, dtype=np.int64), np.asarray(b), strict=True):
                writer.writerow([dataset, sequence, int(frame), *(f"{v:.7g}" for v in row)])
    return path


def read_bvectors(
    path: str | Path,
) -> dict[tuple[str, str], tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]]:
    """Read a CSV of :func:`write_bvectors`.

    Returns
    -------
    dict
        ``(dataset, sequence) -> (frames (F,) int64, B (F, k) float64)``, rows sorted by
        frame.
    """
    path = Path(path)
    try:
        table = pd.read_csv(path, dtype={"dataset": str, "sequence": str})
    except (OSError, ValueError) as exc:
        raise CaptureFormatError(path, f"cannot read b-vectors CSV ({exc})") from exc
    missing = [c for c in BVECTOR_KEYS if c not in table.columns]
    columns = [c for c in table.columns if c not in BVECTOR_KEYS]
    if missing or any(c != f"b{i + 1}" for i, c in enumerate(columns)):
        raise CaptureFormatError(
            path, f"expected columns dataset, sequence, frame, b1..bk; got {list(table.columns)}"
        )
    out = {}
    for (dataset, sequence), group in table.groupby(["dataset", "sequence"], sort=False):
        group = group.sort_values("frame")
        out[(dataset, sequence)] = (
            group["frame"].to_numpy(np.int64),
            group[columns].to_numpy(np.float64),
        )
    return out
