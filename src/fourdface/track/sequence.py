"""Tracking the 28 landmarks through a sequence of cleaned frames (thesis 5.5).

The frames of a sequence share no correspondence (each was captured and cleaned on its
own); the one annotated frame gives the 28 landmarks, which are tracked forwards to the
last frame and backwards to the first, each direction starting afresh from the
annotation. A frame whose cleaning failed has been replaced by the nearest cleaned frame
(4.7; the clean stage's ``qc.csv`` says which), so it is tracked on that frame's surface.

The result is :class:`Tracks`, written as a named landmark table by
:func:`fourdface.io.tracks.write_tracks`. The rule's file-to-file entry point is
:func:`fourdface.stages.track.track_cleaned_sequence`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import LANDMARK_NAMES, check_landmark_array
from fourdface.mesh.frame import FrameSurface
from fourdface.register.dense import DenseParams, DenseReference
from fourdface.track.search import LandmarkTracker, SearchParams

log = logging.getLogger(__name__)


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


def _check_annotation(annotated_frame: int, n: int, landmarks: npt.ArrayLike) -> np.ndarray:
    """The ``(28, 3)`` annotated landmarks, checked, and the frame inside ``0..n-1``."""
    if not 0 <= annotated_frame < n:
        raise FourDFaceError(
            f"annotated frame {annotated_frame} lies outside the sequence's {n} frames (0..{n - 1})"
        )
    return check_landmark_array(landmarks, "annotated landmarks")


def source_frames(source_frame: npt.ArrayLike | None, n: int) -> np.ndarray:
    """``(n,) int64``: ``source_frame`` checked, or each frame itself."""
    if source_frame is None:
        return np.arange(n, dtype=np.int64)
    out = np.asarray(source_frame, dtype=np.int64)
    if out.shape != (n,):
        raise ValueError(f"source_frame must have shape ({n},), got {out.shape}")
    return out


def track_sequence(
    frames: Sequence[FrameSurface],
    annotated_frame: int,
    landmarks: npt.ArrayLike,
    params: SearchParams | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    source_frame: npt.ArrayLike | None = None,
) -> Tracks:
    """Track 28 landmarks through a sequence, forwards and backwards from its annotation.

    Parameters
    ----------
    frames
        The cleaned frame of every frame, index = frame: a list, or
        :class:`fourdface.io.cleaned.CleanedFrames` (each read when it is used).
    annotated_frame
        Index of the annotated frame.
    landmarks
        ``(28, 3)`` annotated landmarks, mm (snapped onto the annotated frame's surface).
    params
        Search parameters (default: thesis 7.2).
    progress
        Called with (frames done, frames in all) after every frame.
    source_frame
        ``(F,)`` the cleaned frame each entry is (a failed frame's is its 4.7
        replacement); default each frame itself.

    Raises
    ------
    FourDFaceError
        If the annotated frame lies outside the sequence.
    CaptureFormatError
        If ``landmarks`` is not 28 finite points.
    """
    n = len(frames)
    source = source_frames(source_frame, n)
    landmarks = _check_annotation(annotated_frame, n, landmarks)
    params = params or SearchParams()
    start = time.perf_counter()
    points = np.empty((n, len(LANDMARK_NAMES), 3))
    uv = np.empty((n, len(LANDMARK_NAMES), 2))
    score = np.zeros((n, len(LANDMARK_NAMES)))
    anchor = frames[annotated_frame]
    done = 1
    for direction in (range(annotated_frame + 1, n), range(annotated_frame - 1, -1, -1)):
        tracker = LandmarkTracker(anchor, landmarks, params)
        points[annotated_frame] = [q.xyz for q in tracker.points]
        uv[annotated_frame] = [q.uv for q in tracker.points]
        for k in direction:
            results = tracker.step(frames[k])
            points[k] = [res.point.xyz for res in results]
            uv[k] = [res.point.uv for res in results]
            score[k] = [res.score for res in results]
            done += 1
            if progress is not None:
                progress(done, n)
    seconds = time.perf_counter() - start
    return Tracks(points, uv, score, source, annotated_frame, seconds)


def track_sequence_dense(
    frames: Sequence[FrameSurface],
    annotated_frame: int,
    landmarks: npt.ArrayLike,
    params: DenseParams | None = None,
    *,
    progress: Callable[[int, int], None] | None = None,
    source_frame: npt.ArrayLike | None = None,
) -> Tracks:
    """The 28 landmarks of every frame through the dense map from the annotated frame.

    Each frame is mapped from the annotated frame on its own
    (:class:`fourdface.register.dense.DenseReference`), so no error passes from one
    frame to the next. ``score`` is the map's ICP residual (median distance of the
    aligned face region to the frame's surface, mm). Parameters as
    :func:`track_sequence`; frames with the same ``source_frame`` are one cleaned frame,
    mapped once.
    """
    n = len(frames)
    source = source_frames(source_frame, n)
    landmarks = _check_annotation(annotated_frame, n, landmarks)
    start = time.perf_counter()
    anchor = frames[annotated_frame]
    reference = DenseReference(anchor, landmarks, params)
    on_anchor, _ = anchor.closest(landmarks)
    uv_anchor = on_anchor.uv(anchor.uv, anchor.faces)
    points = np.empty((n, len(LANDMARK_NAMES), 3))
    uv = np.empty((n, len(LANDMARK_NAMES), 2))
    score = np.zeros((n, len(LANDMARK_NAMES)))
    # consecutive failed frames share one replacement (4.7): it is mapped once
    previous = (source[annotated_frame], on_anchor, anchor, 0.0)
    for k in range(n):
        if source[k] == source[annotated_frame]:
            found, target, residual = on_anchor, anchor, 0.0
        elif source[k] == previous[0]:
            _, found, target, residual = previous
        else:
            target = frames[k]
            mapped = reference.map_to(target)
            found, _ = mapped.surface_points(uv_anchor)
            residual = mapped.icp_residual
            previous = (source[k], found, target, residual)
        score[k] = residual
        points[k] = found.xyz(target.vertices, target.faces)
        uv[k] = found.uv(target.uv, target.faces)
        if progress is not None:
            progress(k + 1, n)
    seconds = time.perf_counter() - start
    return Tracks(points, uv, score, source, annotated_frame, seconds)
