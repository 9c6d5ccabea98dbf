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

    Ring ``k`` is the uncovered texels next to a texel covered or filled before it
    (:func:`cv2.dilate` of the mask); its filled neighbours are all covered (``k = 1``) or
    all of ring ``k - 1`` (otherwise: a texel next to an earlier one would have been in
    ``k - 1``), so only the rings' texels are visited. Each sums its neighbours' colours in
    float64, rounded to float32: what an unnormalised ``cv2.boxFilter`` of the float32
    image gives (it sums float32 input in float64, and these sums are exact), at the cost
    of the rings instead of the whole image.

    Parameters
    ----------
    rgb
        ``(H, W, C) uint8`` image.
    covered
        ``(H, W) bool``: texels that hold a colour.
    rings
        Number of one-texel growth steps.

    Returns
    -------
    numpy.ndarray
        ``(H, W, C) uint8``; covered texels unchanged, uncovered ones beyond the rings 0.
    """
    height, width = covered.shape
    mask = covered.astype(np.uint8)
    image = np.ascontiguousarray(rgb, dtype=np.uint8)
    out = cv2.bitwise_and(image, image, mask=mask)  # uncovered texels black
    flat = out.reshape(height * width, -1)
    last_ring = last_colour = None
    for _ in range(rings):
        ring = np.flatnonzero(cv2.dilate(mask, _BOX) > mask)  # row-major: sorted
        rows, cols = np.divmod(ring, width)
        total = np.zeros((len(ring), flat.shape[1]))
        count = np.zeros(len(ring), dtype=np.float32)
        for dy, dx in _NEIGHBOURS:
            r, c = rows + dy, cols + dx
            inside = np.flatnonzero((r >= 0) & (r < height) & (c >= 0) & (c < width))
            near = r[inside] * width + c[inside]
            if last_ring is None:  # ring 1: the covered neighbours (others are black)
                total[inside] += flat[near]
                count[inside] += mask.ravel()[near]
            else:
                at = np.minimum(np.searchsorted(last_ring, near), len(last_ring) - 1)
                hit = last_ring[at] == near
                total[inside[hit]] += last_colour[at[hit]]
                count[inside[hit]] += 1.0
        colour = total.astype(np.float32) * (np.float32(1.0) / count)[:, None]
        flat[ring] = np.rint(colour)
        mask.ravel()[ring] = 1
        last_ring, last_colour = ring, colour
    return out


_BOX = np.ones((3, 3), dtype=np.uint8)
_NEIGHBOURS = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]
"""The 8 neighbours of a texel (the texel itself is unfilled: it adds nothing)."""
