"""Tracking error against ground truth, in % of the inter-ocular distance (thesis 5.7.1).

Errors are Euclidean distances between tracked and true landmarks, divided by the true
inter-ocular distance of the frame (outer eye corners). Besides mean and 95th percentile
per landmark group, the thesis's own protocols are reproduced on synthetic truth:
every 20th frame of 4 smile sequences (thesis: 4.08 % IOD) and the first, middle and last
frame of every psych smile (thesis: 3.96 %); its repeated manual annotation differed by
3.52 %. Drift is the least-squares slope of the per-frame mean error over time.

The *motion error* is the error of each landmark's displacement from the annotated frame,
|(p_t - p_a) - (q_t - q_a)| for tracked p and true q: the annotation's own error, which the
tracker carries through the sequence unchanged, cancels, and what is left is how well the
tracker follows the face's motion (what the sequence's curves are made of, 6.4).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    inter_ocular_distance,
    landmark_groups,
)

THESIS_PCT_IOD = {
    "every_20th_4_sequences": 4.08,
    "first_middle_last": 3.96,
    "repeat_annotation": 3.52,
}
"""The thesis's figures (5.7.1), % IOD."""


def landmark_group_of() -> dict[str, str]:
    """The group (eyes, nose, lips_outer, lips_inner, chin) of every landmark name."""
    return {name: group for group, names in landmark_groups().items() for name in names}


def tracking_errors(
    tracked: npt.ArrayLike, truth: npt.ArrayLike, annotated: int | None = None
) -> pd.DataFrame:
    """Per-frame, per-landmark error of a track.

    Parameters
    ----------
    tracked, truth
        ``(F, 28, 3)`` landmarks, mm, frames 0..F-1.
    annotated
        The annotated frame: adds the motion error (see the module docstring).

    Returns
    -------
    pandas.DataFrame
        ``frame, landmark, group, error_mm, error_pct_iod`` (and ``motion_error_pct_iod``
        with ``annotated``), ``F * 28`` rows.
    """
    tracked = np.asarray(tracked, dtype=np.float64)
    truth = np.asarray(truth, dtype=np.float64)
    if tracked.shape != truth.shape:
        raise ValueError(f"tracked {tracked.shape} and truth {truth.shape} differ in shape")
    error = np.linalg.norm(tracked - truth, axis=2)
    iod = np.asarray(inter_ocular_distance(truth)).reshape(-1, 1)
    n = len(tracked)
    groups = landmark_group_of()
    table = pd.DataFrame(
        {
            "frame": np.repeat(np.arange(n), len(LANDMARK_NAMES)),
            "landmark": np.tile(LANDMARK_NAMES, n),
            "group": np.tile([groups[name] for name in LANDMARK_NAMES], n),
            "error_mm": error.ravel(),
            "error_pct_iod": (100.0 * error / iod).ravel(),
        }
    )
    if annotated is not None:
        if not 0 <= annotated < n:
            raise ValueError(f"annotated frame {annotated} outside the track's {n} frames")
        moved = (tracked - tracked[annotated]) - (truth - truth[annotated])
        table["motion_error_pct_iod"] = (100.0 * np.linalg.norm(moved, axis=2) / iod).ravel()
    return table


def drift_per_s(errors: pd.DataFrame, fps: float) -> float:
    """Slope of the per-frame mean error over time, % IOD per second."""
    per_frame = errors.groupby("frame")["error_pct_iod"].mean()
    if len(per_frame) < 2:
        return 0.0
    return float(np.polyfit(per_frame.index.to_numpy() / fps, per_frame.to_numpy(), 1)[0])


def summarise(errors: pd.DataFrame) -> pd.DataFrame:
    """Mean and 95th percentile error per landmark group and over all landmarks.

    ``errors`` may hold several sequences (any extra columns are ignored).
    """
    rows = []
    for group, part in [*errors.groupby("group", sort=False), ("all", errors)]:
        e = part["error_pct_iod"]
        row = {
            "group": group,
            "n": len(e),
            "mean_pct_iod": e.mean(),
            "p95_pct_iod": e.quantile(0.95),
            "mean_mm": part["error_mm"].mean(),
        }
        if "motion_error_pct_iod" in part:
            row["mean_motion_pct_iod"] = part["motion_error_pct_iod"].mean()
        rows.append(row)
    return pd.DataFrame(rows)


def thesis_protocols(errors: Mapping[str, pd.DataFrame], psych: list[str]) -> dict[str, float]:
    """The thesis's evaluation protocols (5.7.1) on per-sequence errors, % IOD.

    ``errors`` maps sequence name to :func:`tracking_errors`; ``psych`` lists the psych
    smile sequences in order (the first four make the every-20th-frame protocol).
    """
    every, fml = [], []
    for name in psych:
        e = errors[name]
        n = int(e["frame"].max()) + 1
        if name in psych[:4]:
            every.append(e.loc[e["frame"] % 20 == 0, "error_pct_iod"])
        fml.append(e.loc[e["frame"].isin([0, n // 2, n - 1]), "error_pct_iod"])
    out = {}
    if every:
        out["every_20th_4_sequences"] = float(pd.concat(every).mean())
    if fml:
        out["first_middle_last"] = float(pd.concat(fml).mean())
    return out


def evaluate_tracks(
    tracks: Mapping[str, tuple[npt.ArrayLike, npt.ArrayLike]],
    truth: Mapping[str, tuple[npt.ArrayLike, npt.ArrayLike]],
    annotated: Mapping[str, int] | None = None,
) -> pd.DataFrame:
    """Per-frame, per-landmark errors of several sequences' tracks against the truth.

    ``tracks`` and ``truth`` map sequence name to ``(frames (F,), points (F, 28, 3))``
    (:func:`fourdface.io.landmarks.read_landmark_track`'s first two), ``annotated`` to
    the annotated frame (for the motion error). Returns :func:`tracking_errors` with a
    ``sequence`` column first.

    Raises
    ------
    FourDFaceError
        A sequence's tracked frames are not its true frames.
    """
    parts = []
    for name, (frames, points) in tracks.items():
        frames, (true_frames, true_points) = np.asarray(frames), truth[name]
        true_frames = np.asarray(true_frames)
        if not np.array_equal(frames, true_frames):
            raise FourDFaceError(
                f"{name}: tracks frames {frames[0]}..{frames[-1]} ({len(frames)}) but the truth "
                f"has {true_frames[0]}..{true_frames[-1]} ({len(true_frames)})"
            )
        errors = tracking_errors(
            points, true_points, None if annotated is None else annotated[name]
        )
        errors.insert(0, "sequence", name)
        parts.append(errors)
    return pd.concat(parts, ignore_index=True)


def tracking_summary(errors: pd.DataFrame, psych: list[str], fps: float) -> pd.DataFrame:
    """The summary table beside ``results/eval/tracking_<dataset>.csv``.

    Rows ``metric, group, value, thesis``: mean and p95 error per landmark group and
    overall (% IOD), and the mean motion error where ``errors`` has it; the thesis
    protocols over ``psych`` (psych smile sequences, if any); the drift (% IOD per
    second) of the longest sequence; values the thesis reported beside them.
    """
    rows = []
    for _, r in summarise(errors).iterrows():
        for metric in ("mean_pct_iod", "p95_pct_iod", "mean_motion_pct_iod"):
            if metric in r:
                rows.append({"metric": metric, "group": r["group"], "value": r[metric]})
    by_sequence = {name: part for name, part in errors.groupby("sequence", sort=False)}
    for name, value in thesis_protocols(
        by_sequence, [s for s in psych if s in by_sequence]
    ).items():
        rows.append({"metric": name, "group": "all", "value": value})
    longest = max(by_sequence, key=lambda name: by_sequence[name]["frame"].max())
    drift = drift_per_s(by_sequence[longest], fps)
    rows.append({"metric": f"drift_pct_iod_per_s:{longest}", "group": "all", "value": drift})
    table = pd.DataFrame(rows)
    table["thesis"] = table["metric"].map(THESIS_PCT_IOD)
    return table
