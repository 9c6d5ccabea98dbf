"""Unified Texture Map creation (thesis 4.5): flatten a cleaned frame, render its atlas.

:func:`make_utm` is the whole stage: :func:`~fourdface.utm.flatten.parameterize` maps the
cleaned mesh onto the unit square (the uv of the cleaned OBJ), and
:func:`~fourdface.utm.render.render_utm` draws it with the original multi-view atlas as
texture (the UTM image), with the texel densities of both maps for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fourdface.utm.boundary import FlattenError, Loops, split_loops
from fourdface.utm.density import TexelDensity, face_areas, texel_density
from fourdface.utm.flatten import Flattening, Weights, count_bad_triangles, flatten, parameterize
from fourdface.utm.render import render_utm

__all__ = [
    "FlattenError",
    "Flattening",
    "Loops",
    "TexelDensity",
    "UnifiedTextureMap",
    "count_bad_triangles",
    "flatten",
    "make_utm",
    "parameterize",
    "render_utm",
    "split_loops",
    "texel_density",
]


@dataclass(frozen=True)
class UnifiedTextureMap:
    """A cleaned frame's UTM: its uv, image and quality figures.

    Attributes
    ----------
    uv
        ``(k, 2)`` uv of every vertex in ``[0, 1]^2`` (the cleaned OBJ's ``vt``, v up).
    image
        ``(size, size, 3) uint8`` UTM, row 0 at the top.
    flattening
        How the map was made: outline, holes, corners, weights used, lifted arcs.
    flipped, degenerate
        Numbers of flipped and degenerate uv triangles (zero for a valid map).
    density, atlas_density
        Texels per mm^2 of the UTM and of the original atlas over the same faces.
    """

    uv: npt.NDArray[np.float64]
    image: npt.NDArray[np.uint8]
    flattening: Flattening
    flipped: int
    degenerate: int
    density: TexelDensity
    atlas_density: TexelDensity


def make_utm(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    atlas_corner_uv: npt.ArrayLike,
    atlas: npt.ArrayLike,
    *,
    size: int,
    weights: Weights = "uniform",
    region: npt.ArrayLike | None = None,
) -> UnifiedTextureMap:
    """Flatten a cleaned frame and render its Unified Texture Map.

    Parameters
    ----------
    vertices
        ``(k, 3)`` positions of the cleaned frame, mm.
    faces
        ``(f, 3)`` its triangles (one oriented manifold component; holes allowed).
    atlas_corner_uv
        ``(f, 3, 2)`` per-corner uv into the multi-view atlas (OBJ convention, v up).
    atlas
        ``(H, W, 3) uint8`` multi-view atlas, row 0 at the top.
    size
        Side of the UTM, texels.
    weights
        Laplacian of the flattening: ``"uniform"`` (thesis) or ``"cotangent"``.
    region
        ``(f,) bool`` faces over which the texel densities are measured (the face
        region); all faces when None.

    Returns
    -------
    UnifiedTextureMap
    """
    f = np.asarray(faces, dtype=np.int64)
    atlas_image = np.asarray(atlas, dtype=np.uint8)
    corner_uv = np.asarray(atlas_corner_uv, dtype=np.float64)
    flat = parameterize(vertices, f, weights=weights)
    image = render_utm(flat.uv, f, corner_uv, atlas_image, size)
    areas = face_areas(vertices, f)
    return UnifiedTextureMap(
        uv=flat.uv,
        image=image,
        flattening=flat,
        flipped=flat.flipped,
        degenerate=flat.degenerate,
        density=texel_density(vertices, f, flat.uv[f], (size, size), region, areas=areas),
        atlas_density=texel_density(
            vertices, f, corner_uv, atlas_image.shape[:2], region, areas=areas
        ),
    )
