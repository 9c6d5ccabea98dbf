"""Registered texture maps (thesis 5.6.2, Fig. 5.21): the frame's UTM in the mask's layout.

Each mask triangle is drawn at its mask uv and samples the frame's Unified Texture Map at
its corners' snapped uv (their position in the frame's UTM): a piecewise-affine warp, on
the GPU or Mesa's llvmpipe, through the library's one headless context
(:func:`fourdface.render.offscreen.gl_context`), as :mod:`fourdface.utm.render` does for
the UTM itself. All registered frames thus share one texture layout.

Texels outside every mask triangle (the corners of the square, the eye and mouth
openings of the reference frame) are black in every registered map. Which texels the mask
covers is the same for every frame: :func:`mask_coverage`, saved once with the mask, is
the valid-texel mask a texture model (the AAM's texture PCA) should use.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fourdface.render.offscreen import warp_triangles


def warp_texture(
    mask_uv: npt.ArrayLike,
    mask_faces: npt.ArrayLike,
    frame_uv: npt.ArrayLike,
    utm: npt.ArrayLike,
    size: int,
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_]]:
    """Render a frame's UTM into the mask's texture layout.

    Parameters
    ----------
    mask_uv
        ``(n, 2)`` mask uv of every mask vertex in ``[0, 1]^2`` (v up).
    mask_faces
        ``(m, 3)`` mask triangles.
    frame_uv
        ``(n, 2)`` uv in the frame's UTM of every snapped mask vertex (v up).
    utm
        ``(H, W, 3) uint8`` the frame's UTM, row 0 at the top.
    size
        Side of the registered texture map, texels.

    Returns
    -------
    texture : numpy.ndarray
        ``(size, size, 3) uint8`` RGB, row 0 at the top (v = 1); black outside the mask.
    covered : numpy.ndarray
        ``(size, size) bool``: texels inside some mask triangle.
    """
    f = np.asarray(mask_faces, dtype=np.int64)
    return warp_triangles(
        np.asarray(mask_uv, dtype=np.float64)[f],
        np.asarray(frame_uv, dtype=np.float64)[f],
        utm,
        size,
    )


def mask_coverage(
    mask_uv: npt.ArrayLike, mask_faces: npt.ArrayLike, size: int
) -> npt.NDArray[np.bool_]:
    """``(size, size) bool`` texels inside a mask triangle (row 0 = v 1): the valid texels."""
    white = np.full((2, 2, 3), 255, dtype=np.uint8)
    uv = np.asarray(mask_uv, dtype=np.float64)
    return warp_texture(uv, mask_faces, np.full_like(uv, 0.5), white, size)[1]


def psnr(a: npt.ArrayLike, b: npt.ArrayLike, where: npt.ArrayLike | None = None) -> float:
    """Peak signal-to-noise ratio of two ``uint8`` images (over ``where`` texels), dB."""
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    sel = np.ones(x.shape[:2], bool) if where is None else np.asarray(where, dtype=bool)
    mse = float(np.mean((x[sel] - y[sel]) ** 2))
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0**2 / mse)
