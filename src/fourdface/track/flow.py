"""The 2D baseline the thesis argues against (5.5): optical flow on rendered views.

Every cleaned frame is rendered, textured, from one fixed virtual camera (frontal,
orthographic, framed on the annotated frame). The landmarks are projected into the
annotated frame's view and followed from view to view by OpenCV's pyramidal Lucas-Kanade
optical flow, forwards and backwards as the 3D tracker does; each tracked pixel is lifted
back into 3D through the depth buffer and snapped onto the frame's surface. Points the
flow loses (status 0) or that fall off the surface keep their last position.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import check_landmark_array
from fourdface.mesh.frame import FrameSurface
from fourdface.render.offscreen import OrthoCamera, render_view
from fourdface.track.sequence import Tracks, source_frames

_LK = {
    "winSize": (21, 21),
    "maxLevel": 3,
    "criteria": (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01),
}


def _view(frame: FrameSurface, camera: OrthoCamera) -> tuple[np.ndarray, np.ndarray]:
    """The gray render of a cleaned frame and its depth buffer."""
    corner_uv = frame.uv[frame.faces]
    rgb, depth = render_view(frame.vertices, frame.faces, corner_uv, frame.utm, camera)
    return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), depth


def _lift(xy: np.ndarray, depth: np.ndarray, camera: OrthoCamera) -> tuple[np.ndarray, np.ndarray]:
    """3D points under pixel positions (nearest pixel's depth) and whether each hit."""
    h, w = depth.shape
    col = np.clip(np.rint(xy[:, 0]).astype(int), 0, w - 1)
    row = np.clip(np.rint(xy[:, 1]).astype(int), 0, h - 1)
    d = depth[row, col]
    return camera.unproject(xy, d), d < 1.0


def track_sequence_flow(
    frames: Sequence[FrameSurface],
    annotated_frame: int,
    landmarks: npt.ArrayLike,
    *,
    size: int = 512,
    source_frame: npt.ArrayLike | None = None,
) -> Tracks:
    """Track 28 landmarks by optical flow on fixed-camera renders of cleaned frames.

    Parameters are those of :func:`fourdface.track.sequence.track_sequence`; ``size`` is
    the side of the rendered views, pixels. Scores are the LK tracking errors.
    """
    n = len(frames)
    source = source_frames(source_frame, n)
    if not 0 <= annotated_frame < n:
        raise FourDFaceError(
            f"annotated frame {annotated_frame} lies outside the sequence's {n} frames (0..{n - 1})"
        )
    landmarks = check_landmark_array(landmarks, "annotated landmarks")
    start = time.perf_counter()
    anchor = frames[annotated_frame]
    camera = OrthoCamera.framing(anchor.vertices, (size, size))
    gray0, _ = _view(anchor, camera)
    snapped = anchor.closest_points(landmarks)
    points = np.empty((n, len(landmarks), 3))
    uv = np.empty((n, len(landmarks), 2))
    score = np.zeros((n, len(landmarks)))
    points[annotated_frame] = [p.xyz for p in snapped]
    uv[annotated_frame] = [p.uv for p in snapped]
    for direction in (range(annotated_frame + 1, n), range(annotated_frame - 1, -1, -1)):
        previous = gray0
        xy = camera.project(points[annotated_frame]).astype(np.float32)
        last = points[annotated_frame].copy()
        for k in direction:
            frame = frames[k]
            gray, depth = _view(frame, camera)
            moved, status, err = cv2.calcOpticalFlowPyrLK(
                previous, gray, xy.reshape(-1, 1, 2), None, **_LK
            )
            moved = moved.reshape(-1, 2)
            lifted, hit = _lift(moved, depth, camera)
            ok = status.ravel().astype(bool) & hit
            estimate = np.where(ok[:, None], lifted, last)
            surface = frame.closest_points(estimate)
            points[k] = [p.xyz for p in surface]
            uv[k] = [p.uv for p in surface]
            score[k] = np.where(ok, err.ravel(), np.inf)
            xy = np.where(ok[:, None], moved, camera.project(points[k])).astype(np.float32)
            last, previous = points[k], gray
    seconds = time.perf_counter() - start
    return Tracks(points, uv, score, source, annotated_frame, seconds)
