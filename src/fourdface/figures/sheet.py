"""The contact sheet: every thesis figure the workflow draws at thumbnail size, labelled
with its number, in thesis order."""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure

FIGURE_NAME = re.compile(r"^fig(?P<chapter>\d+)_(?P<first>\d+)(?:_(?P<last>\d+))?(?:_|$)")
"""``figC_N[_M]_<slug>``: chapter ``C``, figure ``N`` (through ``M`` for one file of
several figures)."""


def figure_number(path: str | Path) -> tuple[int, int, int]:
    """``(chapter, first, last)`` of a figure file named ``figC_N[_M]_<slug>.png``.

    Raises
    ------
    ValueError
        If the name does not follow that pattern.
    """
    match = FIGURE_NAME.match(Path(path).stem)
    if match is None:
        raise ValueError(f"{path}: a figure file is named figC_N_<slug> (thesis chapter, number)")
    chapter, first = int(match["chapter"]), int(match["first"])
    return chapter, first, int(match["last"]) if match["last"] else first


def figure_label(path: str | Path) -> str:
    """The thesis number of a figure file: ``"3.12"``, or ``"7.11-7.14"`` for several."""
    chapter, first, last = figure_number(path)
    return f"{chapter}.{first}" if last == first else f"{chapter}.{first}-{chapter}.{last}"


def thesis_order(paths: Sequence[str | Path]) -> list[Path]:
    """``paths`` sorted by thesis figure number (then name)."""
    return sorted((Path(p) for p in paths), key=lambda p: (figure_number(p), p.name))


def thumbnail(image: npt.NDArray[np.uint8], box: tuple[int, int]) -> npt.NDArray[np.uint8]:
    """``image (h, w, 3)`` shrunk (area averaging) to fit ``box = (width, height)``
    pixels, its aspect kept; a smaller image is returned as it is."""
    h, w = image.shape[:2]
    scale = min(box[0] / w, box[1] / h, 1.0)
    if scale >= 1.0:
        return image
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return cv2.resize(image, size, interpolation=cv2.INTER_AREA)


def contact_sheet_figure(
    thumbnails: Sequence[npt.NDArray[np.uint8]],
    labels: Sequence[str],
    *,
    columns: int = 6,
    cell_inches: tuple[float, float] = (2.6, 2.2),
) -> Figure:
    """A grid of thumbnails, each titled with its label, row by row in the given order.

    Parameters
    ----------
    thumbnails
        ``(h, w, 3) uint8`` images.
    labels
        One title per thumbnail (``"Fig. 7.1 registration mask"``).
    columns
        Thumbnails per row.
    cell_inches
        ``(width, height)`` of one grid cell, inches.
    """
    if len(thumbnails) != len(labels):
        raise ValueError(f"{len(thumbnails)} thumbnails but {len(labels)} labels")
    if not thumbnails:
        raise ValueError("a contact sheet needs at least one figure")
    columns = min(columns, len(thumbnails))
    rows = -(-len(thumbnails) // columns)
    fig = Figure(figsize=(cell_inches[0] * columns, cell_inches[1] * rows))
    axes = np.atleast_1d(fig.subplots(rows, columns, squeeze=False).ravel())
    for ax in axes:
        ax.axis("off")
    for ax, image, label in zip(axes, thumbnails, labels, strict=False):
        ax.imshow(image)
        ax.set_title(label, fontsize=8)
    fig.tight_layout(pad=0.4, h_pad=0.6, w_pad=0.4)
    return fig
