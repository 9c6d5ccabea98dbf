"""Snapping the TPS-warped mask onto the frame's surface (thesis 5.6.2, Fig. 5.20).

For each warped vertex ``v_i`` of ``M_new`` the closest vertex ``V_c`` of the frame ``M_k``
is found (a k-d tree over the frame's vertices); only the faces and edges attached to
``V_c`` are then considered:

case 1 (face)
    the orthogonal projection of ``v_i`` onto the plane of an attached face falls inside
    the face: ``v_r`` is that foot (the nearest such face when several qualify);
case 2 (edge)
    otherwise, the orthogonal projection onto an attached edge falls inside the edge:
    ``v_r`` is that foot (the nearest such edge);
case 3 (vertex)
    otherwise ``v_r = V_c``.

Everything is vectorised over the vertices (the attached faces of every vertex are a
padded table). The result is a face index and barycentric coordinates per vertex, which
give both its 3D position and its uv in the frame's Unified Texture Map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from fourdface.mesh.surface import SurfacePoints, barycentric

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

CASE_FACE, CASE_EDGE, CASE_VERTEX = 1, 2, 3
CASE_NAMES = {CASE_FACE: "face", CASE_EDGE: "edge", CASE_VERTEX: "vertex"}
INSIDE_TOLERANCE = 1e-9
"""Barycentric (and edge-parameter) slack for "the foot lies inside"."""


@dataclass(frozen=True)
class Snapped:
    """Snapped points.

    Attributes
    ----------
    surface
        The points on the frame: face indices ``(n,)`` and barycentric ``(n, 3)``.
    case
        ``(n,) int8``: 1 face, 2 edge, 3 vertex (Fig. 5.20 a-c).
    distance
        ``(n,)`` distance from each input point to its snapped position, mm.
    """

    surface: SurfacePoints
    case: npt.NDArray[np.int8]
    distance: FloatArray

    def case_counts(self) -> dict[str, int]:
        """Number of points snapped by each case: ``{"face": ., "edge": ., "vertex": .}``."""
        counts = np.bincount(self.case, minlength=4)
        return {name: int(counts[k]) for k, name in CASE_NAMES.items()}


def vertex_face_table(faces: npt.ArrayLike, n_vertices: int) -> IntArray:
    """``(n_vertices, k)`` faces attached to each vertex, padded with -1.

    Parameters
    ----------
    faces
        ``(m, 3)`` triangles.
    n_vertices
        Number of vertices.
    """
    f = np.asarray(faces, dtype=np.int64)
    corner_vertex = f.ravel()
    order = np.argsort(corner_vertex, kind="stable")
    counts = np.bincount(corner_vertex, minlength=n_vertices)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(len(order)) - np.repeat(starts, counts)
    table = np.full((n_vertices, max(1, int(counts.max(initial=0)))), -1, dtype=np.int64)
    table[corner_vertex[order], slot] = order // 3
    return table


class SurfaceSnapper:
    """The snapping of 5.6.2 onto one frame mesh (tree and adjacency built once).

    Parameters
    ----------
    vertices
        ``(V, 3)`` frame positions, mm.
    faces
        ``(F, 3)`` frame triangles.
    """

    def __init__(self, vertices: npt.ArrayLike, faces: npt.ArrayLike) -> None:
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        used = np.unique(self.faces)
        self._used = used
        self._tree = cKDTree(self.vertices[used])
        self._table = vertex_face_table(self.faces, len(self.vertices))

    def __call__(self, points: npt.ArrayLike) -> Snapped:
        """Snap ``points (n, 3)`` (mm) onto the frame; see the module notes."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        n = len(p)
        _, nearest = self._tree.query(p)
        vc = self._used[nearest]  # (n,) closest vertex V_c
        attached = self._table[vc]  # (n, k) faces attached to V_c, -1 padded
        valid = attached >= 0
        fa = np.where(valid, attached, self._table[vc, :1])  # pad with a real face
        corners = self.faces[fa]  # (n, k, 3)
        tri = self.vertices[corners]  # (n, k, 3, 3)
        k = fa.shape[1]
        rows = np.arange(n)

        # case 1: orthogonal foot inside an attached face
        pk = np.broadcast_to(p[:, None, :], (n, k, 3)).reshape(-1, 3)
        bary = barycentric(pk, tri.reshape(-1, 3, 3)).reshape(n, k, 3)
        foot = np.einsum("nkc,nkcd->nkd", bary, tri)
        d_face = np.linalg.norm(foot - p[:, None, :], axis=2)
        inside = valid & (bary >= -INSIDE_TOLERANCE).all(axis=2)
        d_face = np.where(inside, d_face, np.inf)
        best_face = np.argmin(d_face, axis=1)
        has_face = np.isfinite(d_face[rows, best_face])

        # case 2: orthogonal foot inside an edge V_c-o of an attached face
        at_vc = corners == vc[:, None, None]  # (n, k, 3) which corner is V_c
        vc_slot = np.argmax(at_vc, axis=2)  # (n, k)
        others = (vc_slot[..., None] + np.array([1, 2])) % 3  # (n, k, 2) the other corners
        origin = self.vertices[vc][:, None, None, :]  # (n, 1, 1, 3)
        ends = np.take_along_axis(tri, others[..., None], axis=2)  # (n, k, 2, 3)
        edge = ends - origin
        length2 = np.maximum(np.einsum("nkjd,nkjd->nkj", edge, edge), 1e-300)
        t = np.einsum("nkjd,nkjd->nkj", p[:, None, None, :] - origin, edge) / length2
        edge_foot = origin + t[..., None] * edge
        d_edge = np.linalg.norm(edge_foot - p[:, None, None, :], axis=3)
        ok_edge = valid[..., None] & (t >= -INSIDE_TOLERANCE) & (t <= 1.0 + INSIDE_TOLERANCE)
        d_edge = np.where(ok_edge, d_edge, np.inf).reshape(n, 2 * k)
        best_edge = np.argmin(d_edge, axis=1)
        has_edge = np.isfinite(d_edge[rows, best_edge])

        case = np.full(n, CASE_VERTEX, dtype=np.int8)
        case[has_edge] = CASE_EDGE
        case[has_face] = CASE_FACE

        # case 3 (default): V_c itself, in its first attached face
        face = fa[:, 0].copy()
        out = np.zeros((n, 3))
        out[rows, vc_slot[:, 0]] = 1.0
        e_face, e_which = np.divmod(best_edge, 2)
        sel = case == CASE_EDGE
        te = np.clip(t.reshape(n, 2 * k)[rows, best_edge], 0.0, 1.0)
        face[sel] = fa[rows, e_face][sel]
        slot_vc = vc_slot[rows, e_face]
        slot_o = others[rows, e_face, e_which]
        edge_bary = np.zeros((n, 3))
        edge_bary[rows, slot_vc] = 1.0 - te
        edge_bary[rows, slot_o] = te
        out[sel] = edge_bary[sel]
        sel = case == CASE_FACE
        face[sel] = fa[rows, best_face][sel]
        face_bary = np.clip(bary[rows, best_face], 0.0, 1.0)
        face_bary /= face_bary.sum(axis=1, keepdims=True)
        out[sel] = face_bary[sel]
        surface = SurfacePoints(face, out)
        distance = np.linalg.norm(surface.xyz(self.vertices, self.faces) - p, axis=1)
        return Snapped(surface, case, distance)


def snap_to_surface(
    points: npt.ArrayLike, vertices: npt.ArrayLike, faces: npt.ArrayLike
) -> Snapped:
    """Snap ``points (n, 3)`` onto the mesh ``vertices (V, 3)``, ``faces (F, 3)`` (5.6.2)."""
    return SurfaceSnapper(vertices, faces)(points)
