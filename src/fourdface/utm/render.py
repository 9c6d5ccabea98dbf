"""Rendering the Unified Texture Map: the flattened mesh drawn with its atlas texture.

Each triangle is drawn at its uv position and samples the multi-view atlas at its own
corners' atlas coordinates, so a seam between views (adjacent triangles textured from
different atlas images) becomes continuous in the UTM: a piecewise-affine texture transfer
on the GPU (or Mesa's llvmpipe): :func:`fourdface.render.offscreen.warp_triangles`, on the
library's rendering core (:mod:`fourdface.render.gl`).
"""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.render.offscreen import warp_triangles

DILATION_TEXELS = 2
"""Rings of texels outside the mesh filled from their covered neighbours."""


def render_utm(
    uv: npt.ArrayLike,
    faces: npt.ArrayLike,
    atlas_corner_uv: npt.ArrayLike,
    atlas: npt.ArrayLike,
    size: int,
    *,
    dilation: int = DILATION_TEXELS,
) -> npt.NDArray[np.uint8]:
    """Draw the Unified Texture Map of a flattened frame.

    Parameters
    ----------
    uv
        ``(k, 2)`` flattened position of every vertex in ``[0, 1]^2`` (v up).
    faces
        ``(f, 3)`` triangles.
    atlas_corner_uv
        ``(f, 3, 2)`` atlas texture coordinates of each face corner (OBJ: v up, origin
        bottom left); adjacent faces may take theirs from different views.
    atlas
        ``(H, W, 3) uint8`` multi-view atlas, row 0 at the top.
    size
        Side of the square UTM, texels.
    dilation
        Rings of uncovered texels (outside the outline, inside holes) given the mean of
        their covered neighbours, so bilinear sampling at the mesh's edge does not bleed
        the black background.

    Returns
    -------
    numpy.ndarray
        ``(size, size, 3) uint8`` RGB, row 0 at the top; texel ``(row, col)`` covers uv
        ``((col + 0.5) / size, 1 - (row + 0.5) / size)``. Black where nothing is drawn.
    """
    f = np.asarray(faces, dtype=np.int64)
    rgb, covered = warp_triangles(np.asarray(uv, dtype=np.float64)[f], atlas_corner_uv, atlas, size)
    return dilate(rgb, covered, dilation)


def dilate(
    rgb: npt.NDArray[np.uint8], covered: npt.NDArray[np.bool_], rings: int
) -> npt.NDArray[np.uint8]:
    """Fill ``rings`` rings of uncovered texels with the mean of their covered 3x3 neighbours.

    Parameters
    ----------
    rgb
        ``(S, S, 3) uint8`` image.
    covered
        ``(S, S) bool``: texels that hold a colour.
    rings
        Number of one-texel growth steps.

    Returns
    -------
    numpy.ndarray
        ``(S, S, 3) uint8``; covered texels unchanged.
    """
    out = rgb * covered[..., None]
    colour = out.astype(np.float32)
    mask = covered.astype(np.float32)
    for _ in range(rings):
        total = cv2.boxFilter(colour, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
        count = cv2.boxFilter(mask, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
        grow = np.nonzero((mask == 0) & (count > 0))
        colour[grow] = total[grow] * (np.float32(1.0) / count[grow])[:, None]
        mask[grow] = 1.0
        out[grow] = np.rint(colour[grow])
    return out
