"""Tracking the 28 landmarks through a sequence of cleaned frames (thesis 5.5).

The frames of a sequence share no correspondence (each was captured and cleaned on its
own); the one annotated frame gives the 28 landmarks, which are tracked forwards to the
last frame and backwards to the first, each direction starting afresh from the
annotation. A frame whose cleaning failed has been replaced by the nearest cleaned frame
(4.7; the clean stage's ``qc.csv`` says which), so it is tracked on that frame's surface.

The result is a named landmark table: ``frame, landmark, x, y, z`` (mm, on the frame's
surface), ``u, v`` (the point in that frame's UTM, from barycentric coordinates, 5.2.1),
``score`` (the best window's SSD or PCA distance; 0 on the annotated frame) and
``source_frame`` (the cleaned frame tracked on). The rule's file-to-file entry point is
:func:`fourdface.stages.track.track_cleaned_sequence`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    check_landmark_array,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
)
from fourdface.register.dense import DenseParams, DenseReference, dense_frame
from fourdface.track.descriptor import TrackFrame
from fourdface.track.search import LandmarkTracker, SearchParams

log = logging.getLogger(__name__)


def read_annotation(path: str | Path, frame: int | None = None) -> tuple[int, np.ndarray]:
    """The annotated frame index and its ``(28, 3)`` landmarks from a landmark file.

    A file with a ``frame`` column names its frame (it must hold exactly one unless
    ``frame`` picks one); a file without one needs ``frame``.

    Raises
    ------
    CaptureFormatError
        If the file is malformed (missing, extra, unnamed or duplicated landmarks, bad
        coordinates), holds several frames and none is chosen, or has no frame index.
    """
    path = Path(path)
    header = pd.read_csv(path, nrows=0).columns if path.is_file() else []
    if "frame" not in header:
        if frame is None:
            raise CaptureFormatError(path, "has no frame column; say which frame it annotates")
        return int(frame), read_landmarks(path)
    frames, points, _ = read_landmark_track(path)
    if frame is None:
        if len(frames) != 1:
            raise CaptureFormatError(
                path, f"holds {len(frames)} frames ({frames[0]}..{frames[-1]}); choose one"
            )
        return int(frames[0]), points[0]
    hit = np.flatnonzero(frames == frame)
    if hit.size == 0:
        raise CaptureFormatError(path, f"has no landmarks for frame {frame}")
    return int(frame), points[hit[0]]


@dataclass(frozen=True)
class Tracks:
    """The 28 landmarks of every frame of a sequence.

    ``points (F, 28, 3)`` mm, ``uv (F, 28, 2)`` in each frame's UTM, ``score (F, 28)``,
    ``source_frame (F,)`` the cleaned frame tracked on; frames are 0..F-1.
    """

    points: np.ndarray
    uv: np.ndarray
    score: np.ndarray
    source_frame: np.ndarray
    annotated_frame: int
    seconds: float

    @property
    def n_frames(self) -> int:
        return len(self.points)

    def write(self, path: str | Path) -> Path:
        """Write the named landmark table (see the module docstring)."""
        frames = np.arange(self.n_frames)
        extras = pd.DataFrame(
            {
                "frame": np.repeat(frames, len(LANDMARK_NAMES)),
                "landmark": np.tile(LANDMARK_NAMES, self.n_frames),
                "u": self.uv[..., 0].ravel(),
                "v": self.uv[..., 1].ravel(),
                "score": self.score.ravel(),
                "source_frame": np.repeat(self.source_frame, len(LANDMARK_NAMES)),
            }
        )
        return write_landmark_track(path, frames, self.points, extras)


def source_frames(frames: Sequence[Path | TrackFrame]) -> np.ndarray:
    """The cleaned frame index of each entry: from ``frame_NNNNN.obj`` names, or the
    position of frames given in memory."""
    return np.array(
        [
            k if isinstance(f, TrackFrame) else int(f.stem.split("_")[-1])
            for k, f in enumerate(frames)
        ],
        dtype=np.int64,
    )


def _check_annotation(annotated_frame: int, n: int, landmarks: npt.ArrayLike) -> np.ndarray:
    """The ``(28, 3)`` annotated landmarks, checked, and the frame inside ``0..n-1``."""
    if not 0 <= annotated_frame < n:
        raise FourDFaceError(
            f"annotated frame {annotated_frame} lies outside the sequence's {n} frames (0..{n - 1})"
        )
    return check_landmark_array(landmarks, "annotated landmarks")


def _frame(entry: Path | TrackFrame) -> TrackFrame:
    return entry if isinstance(entry, TrackFrame) else TrackFrame.read(entry)


def track_sequence(
    paths: Sequence[str | Path | TrackFrame],
    annotated_frame: int,
    landmarks: npt.ArrayLike,
    params: SearchParams | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Tracks:
    """Track 28 landmarks through a sequence, forwards and backwards from its annotation.

    Parameters
    ----------
    paths
        The cleaned OBJ of every frame, index = frame
        (:func:`fourdface.layout.cleaned_frame_paths`), or
        the frames already read.
    annotated_frame
        Index of the annotated frame.
    landmarks
        ``(28, 3)`` annotated landmarks, mm (snapped onto the annotated frame's surface).
    params
        Search parameters (default: thesis 7.2).
    progress
        Called with (frames done, frames in all) after every frame.

    Raises
    ------
    FourDFaceError
        If the annotated frame lies outside the sequence.
    CaptureFormatError
        If ``landmarks`` is not 28 finite points.
    """
    paths = [p if isinstance(p, TrackFrame) else Path(p) for p in paths]
    n = len(paths)
    landmarks = _check_annotation(annotated_frame, n, landmarks)
    params = params or SearchParams()
    start = time.perf_counter()
    points = np.empty((n, len(LANDMARK_NAMES), 3))
    uv = np.empty((n, len(LANDMARK_NAMES), 2))
    score = np.zeros((n, len(LANDMARK_NAMES)))
    anchor = _frame(paths[annotated_frame])
    done = 1
    for direction in (range(annotated_frame + 1, n), range(annotated_frame - 1, -1, -1)):
        tracker = LandmarkTracker(anchor, landmarks, params)
        points[annotated_frame] = [q.xyz for q in tracker.points]
        uv[annotated_frame] = [q.uv for q in tracker.points]
        for k in direction:
            results = tracker.step(_frame(paths[k]))
            points[k] = [res.point.xyz for res in results]
            uv[k] = [res.point.uv for res in results]
            score[k] = [res.score for res in results]
            done += 1
            if progress is not None:
                progress(done, n)
    seconds = time.perf_counter() - start
    return Tracks(points, uv, score, source_frames(paths), annotated_frame, seconds)


def track_sequence_dense(
    paths: Sequence[str | Path],
    annotated_frame: int,
    landmarks: npt.ArrayLike,
    params: DenseParams | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> Tracks:
    """The 28 landmarks of every frame through the dense map from the annotated frame.

    Each frame is mapped from the annotated frame on its own
    (:class:`fourdface.register.dense.DenseReference`), so no error passes from one
    frame to the next. ``score`` is the map's ICP residual (median distance of the
    aligned face region to the frame's surface, mm). Parameters as
    :func:`track_sequence`.
    """
    paths = [Path(p) for p in paths]
    n = len(paths)
    landmarks = _check_annotation(annotated_frame, n, landmarks)
    start = time.perf_counter()
    anchor = dense_frame(paths[annotated_frame])
    reference = DenseReference(anchor, landmarks, params)
    on_anchor, _ = anchor.closest(landmarks)
    uv_anchor = on_anchor.uv(anchor.uv, anchor.faces)
    points = np.empty((n, len(LANDMARK_NAMES), 3))
    uv = np.empty((n, len(LANDMARK_NAMES), 2))
    score = np.zeros((n, len(LANDMARK_NAMES)))
    # consecutive failed frames share one replacement (4.7): it is mapped once
    previous = (paths[annotated_frame], on_anchor, anchor, 0.0)
    for k, path in enumerate(paths):
        if path == paths[annotated_frame]:
            found, target, residual = on_anchor, anchor, 0.0
        elif path == previous[0]:
            _, found, target, residual = previous
        else:
            target = dense_frame(path)
            mapped = reference.map_to(target)
            found, _ = mapped.surface_points(uv_anchor)
            residual = mapped.icp_residual
            previous = (path, found, target, residual)
        score[k] = residual
        points[k] = found.xyz(target.vertices, target.faces)
        uv[k] = found.uv(target.uv, target.faces)
        if progress is not None:
            progress(k + 1, n)
    seconds = time.perf_counter() - start
    return Tracks(points, uv, score, source_frames(paths), annotated_frame, seconds)
