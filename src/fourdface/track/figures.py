"""Thesis Fig. 5.17: tracked frames of a smile, and tracking error over time."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from fourdface.io.obj import read_obj
from fourdface.render.offscreen import OrthoCamera, render_view
from fourdface.track.evaluate import landmark_group_of

_COLOURS = {
    "eyes": "#4fc3f7",
    "nose": "#ffd54f",
    "lips_outer": "#ef5350",
    "lips_inner": "#ab47bc",
    "chin": "#66bb6a",
}


def tracked_smile_figure(
    frames: Sequence[str | Path],
    points: np.ndarray,
    labels: Sequence[str],
    errors: Mapping[str, pd.DataFrame],
    fps: float,
    png: str | Path,
    *,
    size: int = 384,
) -> Path:
    """Fig. 5.17: cleaned frames with their tracked landmarks, and error over time.

    Parameters
    ----------
    frames
        Cleaned OBJ files to show (e.g. first, middle and last frame of a smile).
    points
        ``(len(frames), 28, 3)`` their tracked landmarks, mm.
    labels
        A title per frame.
    errors
        Method name -> :func:`fourdface.track.evaluate.tracking_errors` of one long
        sequence (the tracker and the optical-flow baseline), plotted over time.
    fps
        Capture rate, frames per second.
    png
        The figure to write.
    """
    groups = landmark_group_of()
    colours = [_COLOURS[g] for g in groups.values()]
    fig = plt.figure(figsize=(3.2 * len(frames), 6.4), dpi=110)
    for i, (path, pts, label) in enumerate(zip(frames, points, labels, strict=True)):
        mesh = read_obj(path)
        low, high = pts.min(axis=0), pts.max(axis=0)  # the face: landmarks + a margin
        margin = 0.45 * (high - low)
        camera = OrthoCamera.framing(np.stack([low - margin, high + margin]), (size, size))
        rgb, _ = render_view(mesh.vertices, mesh.faces, mesh.corner_uv, mesh.texture, camera)
        xy = camera.project(pts)
        ax = fig.add_subplot(2, len(frames), i + 1)
        ax.imshow(rgb)
        ax.scatter(xy[:, 0], xy[:, 1], s=9, c=colours, edgecolors="black", linewidths=0.3)
        ax.set_title(label, fontsize=9)
        ax.set_axis_off()
    ax = fig.add_subplot(2, 1, 2)
    for name, e in errors.items():
        per_frame = e.groupby("frame")["error_pct_iod"].mean()
        ax.plot(per_frame.index / fps, per_frame.to_numpy(), label=name, lw=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mean landmark error (% IOD)")
    ax.legend(frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png)
    plt.close(fig)
    return png
