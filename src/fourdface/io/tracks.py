"""A sequence's landmark track (thesis 5.5) as a named landmark table:
``frame, landmark, x, y, z`` (mm, on the frame's surface), ``u, v`` (the point in that
frame's UTM, from barycentric coordinates, 5.2.1), ``score`` (the best window's SSD or PCA
distance, the dense map's ICP residual or the optical flow's error; 0 on the annotated
frame) and ``source_frame`` (the cleaned frame tracked on). It reads back with
:func:`fourdface.io.landmarks.read_landmark_track`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.io.landmarks import LANDMARK_NAMES, write_landmark_track
from fourdface.track.sequence import Tracks


def write_tracks(path: str | Path, tracks: Tracks) -> Path:
    """Write ``tracks`` as the named landmark table of the module docstring."""
    frames = np.arange(tracks.n_frames)
    extras = pd.DataFrame(
        {
            "frame": np.repeat(frames, len(LANDMARK_NAMES)),
            "landmark": np.tile(LANDMARK_NAMES, tracks.n_frames),
            "u": tracks.uv[..., 0].ravel(),
            "v": tracks.uv[..., 1].ravel(),
            "score": tracks.score.ravel(),
            "source_frame": np.repeat(tracks.source_frame, len(LANDMARK_NAMES)),
        }
    )
    return write_landmark_track(path, frames, tracks.points, extras)
