"""Texture resolution of a map: texels per mm^2 of surface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fourdface.mesh.geometry import doubled_areas


@dataclass(frozen=True)
class TexelDensity:
    """Texels per mm^2 of a texture map over a set of faces.

    Attributes
    ----------
    overall
        Total texel area over total surface area (the area-weighted mean density).
    mean
        Mean of the per-face densities ``uv area * W * H / 3D area``.
    faces
        Number of faces measured.
    """

    overall: float
    mean: float
    faces: int


def texel_density(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    corner_uv: npt.ArrayLike,
    image_shape: tuple[int, int],
    region: npt.ArrayLike | None = None,
) -> TexelDensity:
    """Texels per mm^2 a texture map gives the faces of ``region``.

    Parameters
    ----------
    vertices
        ``(k, 3)`` positions, mm.
    faces
        ``(f, 3)`` triangles.
    corner_uv
        ``(f, 3, 2)`` texture coordinates of each face corner, in ``[0, 1]``.
    image_shape
        ``(H, W)`` of the texture image, texels.
    region
        ``(f,) bool`` faces to measure (the face region); all faces when None.

    Returns
    -------
    TexelDensity
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    uv = np.asarray(corner_uv, dtype=np.float64)
    keep = np.ones(len(f), dtype=bool) if region is None else np.asarray(region, dtype=bool)
    area3d = 0.5 * doubled_areas(v, f[keep])
    a, b = uv[keep, 1] - uv[keep, 0], uv[keep, 2] - uv[keep, 0]
    texels = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) * image_shape[0] * image_shape[1]
    measured = area3d > 0
    return TexelDensity(
        overall=float(texels.sum() / area3d.sum()),
        mean=float(np.mean(texels[measured] / area3d[measured])),
        faces=int(keep.sum()),
    )
