"""Figures of the synthetic data set, for a person to check that it looks like faces."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import inter_ocular_distance, read_landmark_track
from fourdface.io.manifest import frame_name, read_manifest
from fourdface.io.obj import CaptureMesh, read_obj
from fourdface.render import render_textured_mesh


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


def smile_figure(
    data_root: str | Path, subject: str, out_png: str | Path, out_csv: str | Path
) -> pd.DataFrame:
    """A raw frame's multi-view atlas beside renders of a Duchenne and a non-Duchenne apex.

    Parameters
    ----------
    data_root
        A synthetic data root (with ``truth/``).
    subject
        Whose smiles to show.
    out_png, out_csv
        The figure, and the table of what it shows (sequence, type, apex frame, action
        units, mesh size, atlas layout).

    Returns
    -------
    pandas.DataFrame
        The table written to ``out_csv``.
    """
    root = Path(data_root)
    labels = pd.read_csv(root / "psych" / "labels.csv")
    manifest = read_manifest(root)
    rows, meshes, crops = [], [], []
    for sequence in smile_pair(labels, subject):
        seq = manifest.get("psych", sequence)
        truth = root / "truth" / "psych" / sequence
        frames_table = pd.read_csv(truth / "frames.csv")
        k = apex_frame(frames_table)
        mesh = read_obj(root / seq.path / f"{frame_name(k)}.obj")
        frame = frames_table.set_index("frame").loc[k]
        frames, points, _ = read_landmark_track(truth / "landmarks.csv")
        crops.append(face_crop(mesh, points[np.flatnonzero(frames == k)[0]]))
        label = labels.set_index("sequence").loc[sequence]
        rows.append(
            {
                "subject": subject,
                "sequence": sequence,
                "smile_type": label["smile_type"],
                "apex_frame": k,
                "au6": frame["au6"],
                "au12": frame["au12"],
                "au25": frame["au25"],
                "au26": frame["au26"],
                "v_lines": len(mesh.vertices),
                "faces": len(mesh.faces),
                "atlas_layout": frame["layout"],
            }
        )
        meshes.append(mesh)
    fig = Figure(figsize=(17, 4.6))
    axes = fig.subplots(1, 5, width_ratios=[1.25, 1, 1, 1, 1])
    axes[0].imshow(meshes[0].texture)
    axes[0].set_title(f"raw multi-view atlas ({rows[0]['atlas_layout']})", fontsize=9)
    for i, (mesh, row, crop) in enumerate(zip(meshes, rows, crops, strict=True)):
        kind = "Duchenne" if row["smile_type"].startswith("D_") else "non-Duchenne"
        for j, yaw in enumerate((0.0, 35.0)):
            image = render_textured_mesh(
                mesh.vertices,
                mesh.faces[crop],
                mesh.corner_uv[crop],
                mesh.texture,
                size=(400, 520),
                yaw_deg=yaw,
            )
            ax = axes[1 + 2 * i + j]
            ax.imshow(image)
            ax.set_title(
                f"{kind} apex, {row['sequence']} frame {row['apex_frame']}\n"
                f"AU6 {row['au6']:.2f}, AU12 {row['au12']:.2f}",
                fontsize=9,
            )
    for ax in axes:
        ax.axis("off")
    fig.suptitle(
        f"Synthetic subject {subject}: raw 3dMD-style frames (duplicate seam vertices, "
        "multi-view atlas, capture holes and defects)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    table = pd.DataFrame(rows)
    table.to_csv(out_csv, index=False)
    return table
