"""File-to-file entry points of the figure rules of ``workflow/rules/figures.smk``:
Fig. 3.12 (the synthetic data set) and the contact sheet of every figure."""

from __future__ import annotations

import importlib
import inspect
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fourdface import layout
from fourdface.figures.ch3 import (
    RENDER_SIZE,
    YAWS_DEG,
    apex_frame,
    face_crop,
    smile_pair,
    synthetic_smiles_figure,
)
from fourdface.figures.sheet import (
    FIGURE_NAME,
    contact_sheet_figure,
    figure_label,
    thesis_order,
    thumbnail,
)
from fourdface.io.figures import save_figure
from fourdface.io.labels import read_labels
from fourdface.io.landmarks import read_landmark_track
from fourdface.io.manifest import frame_name, read_manifest
from fourdface.io.obj import read_obj
from fourdface.io.texture import read_texture
from fourdface.io.truth import read_truth_frames
from fourdface.render import render_textured_mesh

PathLike = str | Path
THUMBNAIL_PX = (320, 240)
"""``(width, height)`` box each figure is shrunk into on the contact sheet, pixels."""


def fig3_12_synthetic_smiles(
    data_root: PathLike, subject: str, png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 3.12 of a synthetic data root: a raw frame's atlas and the raw meshes at the
    apex of a Duchenne and a non-Duchenne smile of ``subject``, front and three-quarter.

    Returns
    -------
    pandas.DataFrame
        The table written to ``csv``: per smile its sequence, type, apex frame, action
        units, mesh size and atlas layout.
    """
    root = Path(data_root)
    labels = read_labels(layout.PSYCH_LABELS.path(root))
    manifest = read_manifest(root)
    rows, renders, atlas = [], [], None
    for sequence in smile_pair(labels, subject):
        seq = manifest.get("psych", sequence)
        truth = root / "truth" / "psych" / sequence
        frames_table = read_truth_frames(truth)
        k = apex_frame(frames_table)
        mesh = read_obj(root / seq.path / f"{frame_name(k)}.obj")
        frame = frames_table.set_index("frame").loc[k]
        frames, points, _ = read_landmark_track(truth / "landmarks.csv")
        crop = face_crop(mesh, points[np.flatnonzero(frames == k)[0]])
        atlas = mesh.texture if atlas is None else atlas
        renders.append(
            [
                render_textured_mesh(
                    mesh.vertices,
                    mesh.faces[crop],
                    mesh.corner_uv[crop],
                    mesh.texture,
                    size=RENDER_SIZE,
                    yaw_deg=yaw,
                )
                for yaw in YAWS_DEG
            ]
        )
        rows.append(
            {
                "subject": subject,
                "sequence": sequence,
                "smile_type": labels.set_index("sequence").loc[sequence, "smile_type"],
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
    table = pd.DataFrame(rows)
    return save_figure(synthetic_smiles_figure(atlas, renders, table, subject), png, table, csv)


def contact_sheet(
    figures: Sequence[PathLike], png: PathLike, csv: PathLike, *, columns: int = 6
) -> pd.DataFrame:
    """Every figure PNG at thumbnail size with its thesis number, in thesis order.

    Parameters
    ----------
    figures
        Figure files named ``figC_N[_M]_<slug>.png``, in any order.
    png, csv
        The sheet, and its table: per figure in sheet order ``position, figure, file,
        width, height`` (the figure's pixels).
    """
    rows, thumbs, labels = [], [], []
    for position, path in enumerate(thesis_order(figures), start=1):
        image = read_texture(path)
        label = figure_label(path)
        slug = FIGURE_NAME.sub("", path.stem).replace("_", " ")
        thumbs.append(thumbnail(image, THUMBNAIL_PX))
        labels.append(f"Fig. {label}\n{slug}")
        rows.append(
            {
                "position": position,
                "figure": label,
                "file": path.name,
                "width": image.shape[1],
                "height": image.shape[0],
            }
        )
    fig = contact_sheet_figure(thumbs, labels, columns=columns)
    return save_figure(fig, png, pd.DataFrame(rows), csv)


def draw_figure(figure: str, named: Mapping[str, Any]) -> pd.DataFrame:
    """Draw the thesis figure ``figure`` (``figC_N_<slug>``) by its entry point in
    ``fourdface.stages.figures_chC``: that module's ``entry_point(figure)`` where it has
    one, else its function of that name, called with those of ``named`` (a rule's named
    inputs, params and outputs) that the function takes. Returns the figure's data."""
    chapter = re.match(r"fig(\d+)_", figure)
    if chapter is None:
        raise ValueError(f"{figure!r} is not a thesis figure's name (figC_N_<slug>)")
    module = importlib.import_module(f"fourdface.stages.figures_ch{chapter.group(1)}")
    draw = module.entry_point(figure) if hasattr(module, "entry_point") else getattr(module, figure)
    wanted = inspect.signature(draw).parameters
    return draw(**{k: v for k, v in named.items() if k in wanted})
