"""Figures of the registration (thesis Figs. 5.18, 5.21-5.25).

Per subject (one column each): the cleaned frame with the landmarks it was registered
with, the registered mesh (the mask's vertices and faces) with its registered texture, the
frame's Unified Texture Map (whose layout differs from frame to frame), and the registered
texture map (one layout shared by all frames and subjects).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.figure import Figure

from fourdface.io.landmarks import read_landmarks
from fourdface.io.obj import read_obj
from fourdface.preprocess import cleaned_frame_sources
from fourdface.register.frames import (
    read_registered_frame,
    registered_frame_paths,
)
from fourdface.register.mask import read_mask
from fourdface.render.offscreen import render_textured_mesh

RENDER_PX = 360


def project_orthographic(
    framing: npt.ArrayLike, points: npt.ArrayLike, size: int
) -> npt.NDArray[np.float64]:
    """Pixel ``(col, row)`` of ``points (n, 3)`` in :func:`render_textured_mesh`'s square view.

    ``framing`` is ``(V, 3)``: the rendered mesh's used vertices (they set the framing).
    """
    v = np.asarray(framing, dtype=np.float64)
    low, high = v.min(axis=0), v.max(axis=0)
    half = 0.5 * (high - low) * 1.05
    scale = 1.0 / max(half[0], half[1], 1e-9)
    centre = 0.5 * (low + high)
    p = (np.asarray(points, dtype=np.float64) - centre) * scale
    return np.stack([(p[:, 0] + 1.0) * 0.5 * size, (1.0 - p[:, 1]) * 0.5 * size], axis=1)


def registration_figure(
    registered_dirs: Sequence[str | Path],
    clean_qcs: Sequence[str | Path],
    landmark_files: Sequence[str | Path],
    mask_obj: str | Path,
    png: str | Path,
    csv: str | Path,
) -> pd.DataFrame:
    """Draw the registration figure from one registered chunk per subject.

    Parameters
    ----------
    registered_dirs
        One registered chunk folder per column (its first registered frame is shown).
    clean_qcs
        The cleaning ``qc.csv`` of each column's sequence.
    landmark_files
        The landmarks each sequence was registered with (a track, or a truth folder
        holding ``landmarks.csv``).
    mask_obj
        The registration mask (``<stem>_landmarks.csv`` beside it).
    png, csv
        The figure and the table of what it shows.

    Returns
    -------
    pandas.DataFrame
        Per column: ``sequence, frame, cleaned_vertices, registered_vertices``.
    """
    mask_obj = Path(mask_obj)
    mask = read_mask(mask_obj, mask_obj.with_name(f"{mask_obj.stem}_landmarks.csv"))
    n = len(registered_dirs)
    fig = Figure(figsize=(2.6 * n, 10.4))
    axes = fig.subplots(4, n, squeeze=False)
    rows = []
    for j, (folder, qc, lm) in enumerate(
        zip(registered_dirs, clean_qcs, landmark_files, strict=True)
    ):
        folder, lm = Path(folder), Path(lm)
        frame = registered_frame_paths([folder])[0][0]
        cleaned = read_obj(cleaned_frame_sources(qc).loc[frame, "path"])
        landmarks = read_landmarks(lm / "landmarks.csv" if lm.is_dir() else lm, frame=frame)
        vertices, texture = read_registered_frame(folder, frame)
        uv = cleaned.vertex_uv()
        original = render_textured_mesh(
            cleaned.vertices,
            cleaned.faces,
            uv[cleaned.faces],
            cleaned.texture,
            size=(RENDER_PX, RENDER_PX),
        )
        registered = render_textured_mesh(
            vertices, mask.faces, mask.uv[mask.faces], texture, size=(RENDER_PX, RENDER_PX)
        )
        px = project_orthographic(cleaned.vertices[np.unique(cleaned.faces)], landmarks, RENDER_PX)
        sequence = folder.parent.name
        panels = [
            (original, f"{sequence}\nframe {frame}: cleaned + landmarks"),
            (registered, "registered mesh"),
            (cleaned.texture, "unified texture map"),
            (texture, "registered texture map"),
        ]
        for i, (image, title) in enumerate(panels):
            axes[i, j].imshow(image)
            axes[i, j].set_title(title, fontsize=7)
            axes[i, j].axis("off")
        axes[0, j].scatter(px[:, 0], px[:, 1], s=4, c="red")
        rows.append(
            {
                "sequence": sequence,
                "frame": frame,
                "cleaned_vertices": len(cleaned.vertices),
                "registered_vertices": len(vertices),
            }
        )
    fig.tight_layout()
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=120)
    table = pd.DataFrame(rows)
    table.to_csv(csv, index=False)
    return table
