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
    *,
    areas: npt.ArrayLike | None = None,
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
    areas
        ``(f,)`` surface area of every face, mm^2, when already known (two maps of one
        mesh measure the same areas); computed from ``vertices`` when None.

    Returns
    -------
    TexelDensity
    """
    f = np.asarray(faces, dtype=np.int64)
    uv = np.asarray(corner_uv, dtype=np.float64)
    if areas is None:
        areas = face_areas(vertices, f)
    area3d = np.asarray(areas, dtype=np.float64)
    if region is not None:
        keep = np.asarray(region, dtype=bool)
        uv, area3d = uv[keep], area3d[keep]
    a, b = uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]
    texels = 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]) * image_shape[0] * image_shape[1]
    measured = area3d > 0
    return TexelDensity(
        overall=float(texels.sum() / area3d.sum()),
        mean=float(np.mean(texels[measured] / area3d[measured])),
        faces=len(area3d),
    )


def face_areas(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """``(f,)`` surface area of every face, mm^2."""
    return 0.5 * doubled_areas(vertices, faces)
