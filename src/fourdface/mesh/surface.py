"""Points on a triangle-mesh surface: closest-point queries and barycentric coordinates.

A point *on* a frame's surface is a face index and barycentric coordinates in that face
(thesis 5.2.1): they give both its 3D position and, through the per-vertex uv of a cleaned
frame, its position in the frame's Unified Texture Map. Tracking (5.5), registration
snapping (5.6.2) and landmark initialisation all use these helpers; closest-point queries
go through libigl's AABB tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class SurfacePoints:
    """``n`` points on a mesh: ``face (n,)`` indices and ``bary (n, 3)`` coordinates."""

    face: IntArray
    bary: FloatArray

    def __len__(self) -> int:
        return len(self.face)

    def xyz(self, vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
        """``(n, 3)`` positions on the mesh ``vertices (V, 3)``, ``faces (F, 3)``."""
        return interpolate(vertices, faces, self)

    def uv(self, uv: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
        """``(n, 2)`` texture coordinates from per-vertex ``uv (V, 2)``."""
        return interpolate(uv, faces, self)


def interpolate(values: npt.ArrayLike, faces: npt.ArrayLike, points: SurfacePoints) -> FloatArray:
    """Per-vertex ``values (V, d)`` interpolated at ``points``: ``(n, d)``."""
    values = np.asarray(values, dtype=np.float64)
    corners = np.asarray(faces, dtype=np.int64)[points.face]
    return np.einsum("nk,nkd->nd", points.bary, values[corners])


def barycentric(points: npt.ArrayLike, triangles: npt.ArrayLike) -> FloatArray:
    """Barycentric coordinates ``(n, 3)`` of ``points (n, 3)`` in ``triangles (n, 3, 3)``.

    Points off a triangle's plane are projected onto it first; degenerate triangles give
    the coordinates of their first corner (1, 0, 0).
    """
    p = np.asarray(points, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.float64)
    e1 = t[:, 1] - t[:, 0]
    e2 = t[:, 2] - t[:, 0]
    d = p - t[:, 0]
    d11 = np.einsum("ij,ij->i", e1, e1)
    d12 = np.einsum("ij,ij->i", e1, e2)
    d22 = np.einsum("ij,ij->i", e2, e2)
    d1 = np.einsum("ij,ij->i", d, e1)
    d2 = np.einsum("ij,ij->i", d, e2)
    det = d11 * d22 - d12 * d12
    ok = det > 1e-300 * np.maximum(d11 * d22, 1e-300)
    safe = np.where(ok, det, 1.0)
    b1 = np.where(ok, (d22 * d1 - d12 * d2) / safe, 0.0)
    b2 = np.where(ok, (d11 * d2 - d12 * d1) / safe, 0.0)
    return np.stack([1.0 - b1 - b2, b1, b2], axis=1)


def closest_surface_points(
    points: npt.ArrayLike,
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    tree: igl.AABB | None = None,
) -> tuple[SurfacePoints, FloatArray]:
    """The surface points of a mesh closest to ``points (n, 3)`` (libigl AABB tree).

    ``tree`` is an AABB already built on ``vertices, faces`` (for repeated queries on one
    mesh); ``None`` builds one for this query.

    Returns
    -------
    SurfacePoints, ndarray
        The closest points and their ``(n,)`` distances, mm.
    """
    p = np.ascontiguousarray(np.atleast_2d(points), dtype=np.float64)
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if tree is None:
        sq, face, closest = igl.point_mesh_squared_distance(p, v, f)
    else:
        sq, face, closest = tree.squared_distance(v, f, p)
    face = np.asarray(face, dtype=np.int64)
    bary = np.clip(barycentric(closest, v[f[face]]), 0.0, 1.0)
    bary /= bary.sum(axis=1, keepdims=True)
    return SurfacePoints(face, bary), np.sqrt(np.asarray(sq, dtype=np.float64))
