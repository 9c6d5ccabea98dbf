"""Figures of chapter 3: the synthetic data set, for a person to check that it looks like
faces (thesis Figs. 3.9 and 3.12)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.figure import Figure

from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import inter_ocular_distance
from fourdface.mesh.capture import CaptureMesh

RENDER_SIZE = (400, 520)
"""``(width, height)`` of each apex render, pixels."""
YAWS_DEG = (0.0, 35.0)
"""The views of each apex: front and three-quarter."""


def apex_frame(frames: pd.DataFrame) -> int:
    """The frame of a synthetic smile with the strongest lip-corner pull (AU12), from its
    ground-truth ``frames.csv`` table."""
    return int(frames.loc[frames["au12"].idxmax(), "frame"])


def face_crop(mesh: CaptureMesh, landmarks: np.ndarray) -> np.ndarray:
    """Faces of ``mesh`` in the head's box around its 28 landmarks ``(28, 3)``: ``(k,)``.

    The box reaches 0.45 inter-ocular distances beyond the landmarks sideways, 0.25 below
    the chin and 1.2 above the eyes (the forehead).
    """
    iod = float(inter_ocular_distance(landmarks))
    low = landmarks.min(axis=0) - np.array([0.45, 0.25, np.inf]) * iod
    high = landmarks.max(axis=0) + np.array([0.45, 1.2, np.inf]) * iod
    centroids = mesh.vertices[mesh.faces].mean(axis=1)
    return np.flatnonzero(np.all((centroids >= low) & (centroids <= high), axis=1))


def smile_pair(labels: pd.DataFrame, subject: str) -> tuple[str, str]:
    """A validated Duchenne and non-Duchenne smile of one subject (closed mouth first)."""
    rows = labels[(labels["subject"] == subject) & labels["validated"]]
    picks = []
    for duchenne in (True, False):
        candidates = rows[rows["duchenne"] == duchenne].sort_values("open_mouth")
        if candidates.empty:
            raise CaptureFormatError(
                None,
                f"subject {subject} has no validated {'Duchenne' if duchenne else 'non-Duchenne'}"
                " smile to show",
            )
        picks.append(str(candidates.iloc[0]["sequence"]))
    return picks[0], picks[1]


def synthetic_smiles_figure(
    atlas: npt.NDArray[np.uint8],
    renders: Sequence[Sequence[npt.NDArray[np.uint8]]],
    table: pd.DataFrame,
    subject: str,
) -> Figure:
    """Fig. 3.12: a raw frame's multi-view atlas beside renders of two smiles' apexes.

    Parameters
    ----------
    atlas
        ``(H, W, 3) uint8`` the first smile's raw texture atlas.
    renders
        Per smile (rows of ``table``), one ``(h, w, 3) uint8`` render per view of
        :data:`YAWS_DEG`.
    table
        Per smile: ``sequence, smile_type, apex_frame, au6, au12, atlas_layout``.
    subject
        Whose smiles they are (for the title).
    """
    n_views = sum(len(r) for r in renders)
    fig = Figure(figsize=(17, 4.6))
    axes = fig.subplots(1, 1 + n_views, width_ratios=[1.25] + [1] * n_views)
    axes[0].imshow(atlas)
    axes[0].set_title(f"raw multi-view atlas ({table.iloc[0]['atlas_layout']})", fontsize=9)
    panel = 1
    for images, row in zip(renders, table.itertuples(index=False), strict=True):
        kind = "Duchenne" if row.smile_type.startswith("D_") else "non-Duchenne"
        for image in images:
            axes[panel].imshow(image)
            axes[panel].set_title(
                f"{kind} apex, {row.sequence} frame {row.apex_frame}\n"
                f"AU6 {row.au6:.2f}, AU12 {row.au12:.2f}",
                fontsize=9,
            )
            panel += 1
    for ax in axes:
        ax.axis("off")
    fig.suptitle(
        f"Synthetic subject {subject}: raw 3dMD-style frames (duplicate seam vertices, "
        "multi-view atlas, capture holes and defects)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return fig
