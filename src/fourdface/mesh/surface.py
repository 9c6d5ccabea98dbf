"""Points on a triangle-mesh surface: closest-point queries and barycentric coordinates.

A point *on* a frame's surface is a face index and barycentric coordinates in that face
(thesis 5.2.1): they give both its 3D position and, through the per-vertex uv of a cleaned
frame, its position in the frame's Unified Texture Map. Tracking (5.5), registration
snapping (5.6.2) and landmark initialisation all use these helpers; closest-point queries
go through libigl's AABB tree. :func:`scan_triangles` finds the surface points under the
pixel centres of a grid (the descriptors' tangent-plane rasters, the dense map's UTM grid),
and :func:`cleaned_frame_maps` checks that a mesh is a cleaned frame (one uv per vertex,
its UTM).
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError
from fourdface.mesh.capture import CaptureMesh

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


def aabb_tree(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> igl.AABB:
    """libigl's AABB tree of a mesh, for repeated closest-point queries on it.

    ``vertices (V, 3)`` and ``faces (F, 3)`` must be the C-contiguous float64 and int64
    arrays the queries will pass.
    """
    tree = igl.AABB()
    tree.init(vertices, faces)
    return tree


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


INSIDE_EPS = 1e-9
"""A pixel centre this far outside a triangle, in barycentric units, still lies inside it
(so that the centres on a shared edge are found in both triangles)."""


def scan_triangles(
    col: FloatArray, row: FloatArray, size: int, min_area: float
) -> tuple[IntArray, IntArray, IntArray, FloatArray]:
    """The pixel centres of a ``size`` x ``size`` grid inside each of ``m`` triangles.

    Parameters
    ----------
    col, row
        ``(m, 3)`` the corners' fractional column and row (pixel centres at integers).
    size
        Side of the grid, pixels.
    min_area
        Triangles whose doubled signed area (pixels^2) is at most this in magnitude are
        skipped (degenerate projections).

    Returns
    -------
    triangle, pixel_row, pixel_col : numpy.ndarray
        ``(k,)`` one entry per (triangle, pixel centre inside it, within
        :data:`INSIDE_EPS`), triangles in order, pixels row-major within each.
    bary : numpy.ndarray
        ``(k, 3)`` the pixel centre's barycentric coordinates in the triangle (unclipped).
    """
    area = (col[:, 1] - col[:, 0]) * (row[:, 2] - row[:, 0]) - (col[:, 2] - col[:, 0]) * (
        row[:, 1] - row[:, 0]
    )
    keep = np.abs(area) > min_area
    c0 = np.clip(np.ceil(_corner_min(col)), 0, size).astype(np.int64)
    c1 = np.clip(np.floor(-_corner_min(-col)), -1, size - 1).astype(np.int64)
    r0 = np.clip(np.ceil(_corner_min(row)), 0, size).astype(np.int64)
    r1 = np.clip(np.floor(-_corner_min(-row)), -1, size - 1).astype(np.int64)
    nc = np.where(keep, np.maximum(c1 - c0 + 1, 0), 0)
    nr = np.where(keep, np.maximum(r1 - r0 + 1, 0), 0)
    counts = nc * nr
    total = int(counts.sum())
    t = np.repeat(np.arange(len(col)), counts)
    local = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    pc = c0[t] + local % nc[t]
    pr = r0[t] + local // nc[t]
    x0, x1, x2 = col[t, 0], col[t, 1], col[t, 2]
    y0, y1, y2 = row[t, 0], row[t, 1], row[t, 2]
    a = area[t]
    b1 = ((pc - x0) * (y2 - y0) - (x2 - x0) * (pr - y0)) / a
    b2 = ((x1 - x0) * (pr - y0) - (pc - x0) * (y1 - y0)) / a
    b0 = 1.0 - b1 - b2
    inside = (b0 >= -INSIDE_EPS) & (b1 >= -INSIDE_EPS) & (b2 >= -INSIDE_EPS)
    bary = np.stack([b0[inside], b1[inside], b2[inside]], axis=1)
    return t[inside], pr[inside], pc[inside], bary


def _corner_min(values: FloatArray) -> FloatArray:
    """``values.min(axis=1)`` of an ``(m, 3)`` array (elementwise, faster on 3 columns)."""
    return np.minimum(np.minimum(values[:, 0], values[:, 1]), values[:, 2])


def cleaned_frame_maps(mesh: CaptureMesh) -> tuple[FloatArray, npt.NDArray[np.uint8]]:
    """The per-vertex uv ``(V, 2)`` (v up) and the UTM ``(S, S, 3) uint8`` of a cleaned
    frame (as :func:`fourdface.stages.clean.preprocess_frame` writes it), its texture
    decoded (:func:`~fourdface.io.obj.read_obj`'s default).

    Raises
    ------
    CaptureFormatError
        Naming the mesh's file: it has no uv for some vertex, or no decoded UTM texture.
    """
    uv = mesh.vertex_uv()
    if uv is None or np.isnan(uv).any():
        raise CaptureFormatError(mesh.source, "a cleaned frame needs one uv per vertex")
    texture = mesh.texture
    if texture is None:
        raise CaptureFormatError(mesh.source, "the cleaned frame has no UTM texture")
    return uv, texture
