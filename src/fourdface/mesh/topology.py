"""Fast topological counts of a triangle mesh, after welding its seam duplicates.

Conventions (those of :mod:`fourdface.synth.defects`, so a cleaner's counts can be held
against the defects injected): ``v`` lines with identical coordinates are one vertex; a
*degenerate* face has a repeated (welded) vertex index or zero area; a *duplicate* face has
the vertex set of an earlier face. Edges, non-manifold edges and vertices, components and
boundary loops are counted over the faces with three distinct vertices, duplicates set
aside. A *non-manifold vertex* has several fans (its faces, joined through the edges at
the vertex, fall into more than one group). An *isolated vertex* is a welded vertex no
face uses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from fourdface.io.obj import CaptureMesh
from fourdface.mesh.structures import weld_positions

ZERO_AREA_RTOL = 1e-10
"""A face is of zero area when its doubled area is at most this times its longest edge
squared (collinear corners, up to rounding)."""


@dataclass(frozen=True)
class MeshCounts:
    """What ``fourdface inspect`` reports about a mesh (module conventions)."""

    vertices: int
    unique_positions: int
    duplicate_vertices: int
    faces: int
    components: int
    face_components: int
    isolated_vertices: int
    non_manifold_edges: int
    non_manifold_vertices: int
    boundary_loops: int
    degenerate_faces: int
    duplicate_faces: int

    def to_dict(self) -> dict[str, int]:
        """The counts by name."""
        return asdict(self)


def count_topology(mesh: CaptureMesh) -> MeshCounts:
    """Count vertices, faces, components and every mesh issue of a capture mesh.

    Parameters
    ----------
    mesh
        Any capture mesh; seam duplicates are welded by position first.

    Returns
    -------
    MeshCounts
    """
    kept_of_line, source = weld_positions(mesh.vertices)
    positions = mesh.vertices[source]
    faces = kept_of_line[mesh.faces]
    n = len(positions)
    repeated = repeated_index(faces)
    duplicate = duplicate_faces(faces, n) & ~repeated
    topology = MeshTopology(faces[~repeated & ~duplicate], n)
    used = np.zeros(n, dtype=bool)
    used[faces.ravel()] = True
    return MeshCounts(
        vertices=len(mesh.vertices),
        unique_positions=n,
        duplicate_vertices=len(mesh.vertices) - n,
        faces=len(mesh.faces),
        components=count_labels(topology.vertex_components()[topology.faces[:, 0]]),
        face_components=count_labels(topology.face_components()),
        isolated_vertices=int(np.count_nonzero(~used)),
        non_manifold_edges=int(np.count_nonzero(topology.edge_face_count > 2)),
        non_manifold_vertices=int(np.count_nonzero(topology.fan_count() > 1)),
        boundary_loops=boundary_loop_count(topology.edges[topology.edge_face_count == 1]),
        degenerate_faces=int(np.count_nonzero(degenerate_faces(positions, faces))),
        duplicate_faces=int(np.count_nonzero(duplicate)),
    )


class MeshTopology:
    """Edges and adjacency of triangles with three distinct vertices, built with one sort.

    Parameters
    ----------
    faces
        ``(f, 3)`` vertex indices.
    n
        Number of vertices.

    Attributes
    ----------
    edges
        ``(E, 2)`` sorted vertex pairs, each once, lexicographic.
    edge_of_side
        ``(f, 3)`` index into ``edges`` of side k (corner k to corner k + 1) of each face.
    edge_face_count
        ``(E,)`` number of faces on each edge.
    pair_sides
        Two ``(P,)`` arrays of sides ``3 f + k``: consecutive faces on one edge, so that
        every edge's faces are chained.
    """

    def __init__(self, faces: npt.NDArray[np.int64], n: int) -> None:
        self.faces = faces
        self.n = n
        following = np.roll(faces, -1, axis=1)
        sides = np.stack([np.minimum(faces, following), np.maximum(faces, following)], axis=2)
        sides = sides.reshape(-1, 2)
        keys = sides[:, 0] * np.int64(max(n, 1)) + sides[:, 1]
        order = np.argsort(keys)
        sorted_keys = keys[order]
        first = np.ones(len(keys), dtype=bool)
        first[1:] = sorted_keys[1:] != sorted_keys[:-1]
        side = np.empty(len(keys), dtype=np.int64)
        side[order] = np.cumsum(first) - 1
        self.edges = sides[order[first]]
        self.edge_of_side = side.reshape(-1, 3)
        self.edge_face_count = np.bincount(side, minlength=len(self.edges))
        pair = np.flatnonzero(~first[1:])
        self.pair_sides = (order[pair], order[pair + 1])

    def face_components(self) -> npt.NDArray[np.int64]:
        """``(f,)`` component label of each face, faces joined through shared edges."""
        m = len(self.faces)
        a, b = self.pair_sides
        graph = sparse.coo_matrix((np.ones(len(a)), (a // 3, b // 3)), shape=(m, m))
        return connected_components(graph, directed=False)[1]

    def vertex_components(self) -> npt.NDArray[np.int64]:
        """``(n,)`` component label of each vertex, vertices joined through edges."""
        e = self.edges
        graph = sparse.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(self.n, self.n))
        return connected_components(graph, directed=False)[1]

    def fan_count(self) -> npt.NDArray[np.int64]:
        """``(n,)`` number of fans around each vertex (0 for unused vertices).

        Face corners at one vertex are joined when their faces share an edge at the
        vertex; the fans are the groups of corners.
        """
        faces = self.faces
        m = len(faces)
        f1, k1 = np.divmod(self.pair_sides[0], 3)
        f2, k2 = np.divmod(self.pair_sides[1], 3)
        same = faces[f1, k1] == faces[f2, k2]
        c1a, c1b = 3 * f1 + k1, 3 * f1 + (k1 + 1) % 3
        c2a = 3 * f2 + np.where(same, k2, (k2 + 1) % 3)
        c2b = 3 * f2 + np.where(same, (k2 + 1) % 3, k2)
        rows, cols = np.r_[c1a, c1b], np.r_[c2a, c2b]
        graph = sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
        label = connected_components(graph, directed=False)[1]
        fans = np.unique(faces.ravel() * np.int64(3 * m) + label)
        return np.bincount(fans // (3 * m), minlength=self.n)

    def boundary_half_edges(self) -> npt.NDArray[np.int64]:
        """``(b, 2)`` boundary sides (a, b), oriented as in their one face."""
        on_boundary = self.edge_face_count[self.edge_of_side] == 1
        sides = np.stack([self.faces, np.roll(self.faces, -1, axis=1)], axis=2)
        return sides[on_boundary]


def repeated_index(faces: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces using one vertex twice."""
    a, b, c = faces.T
    return (a == b) | (b == c) | (a == c)


def degenerate_faces(
    positions: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces with a repeated index or zero area (:data:`ZERO_AREA_RTOL`)."""
    corners = positions[faces]
    doubled_area = np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    )
    longest = np.max(np.sum((corners - np.roll(corners, 1, axis=1)) ** 2, axis=2), axis=1)
    return repeated_index(faces) | (doubled_area <= ZERO_AREA_RTOL * longest)


def duplicate_faces(faces: npt.NDArray[np.int64], n: int) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces with the vertex set of an earlier face (any orientation).

    ``n`` is the number of vertices (below 2**21, so that a vertex set is one int64).
    """
    corners = np.sort(faces, axis=1)
    keys = (corners[:, 0] * n + corners[:, 1]) * n + corners[:, 2]
    _, first = np.unique(keys, return_index=True)
    duplicate = np.ones(len(faces), dtype=bool)
    duplicate[first] = False
    return duplicate


def boundary_loop_count(boundary_edges: npt.NDArray[np.int64]) -> int:
    """Number of boundary loops: connected components of the boundary edges.

    Loops touching at a (pinched, non-manifold) vertex count as one.
    """
    if len(boundary_edges) == 0:
        return 0
    vertices, index = np.unique(boundary_edges, return_inverse=True)
    index = index.reshape(-1, 2)
    k = len(vertices)
    graph = sparse.coo_matrix((np.ones(len(index)), (index[:, 0], index[:, 1])), shape=(k, k))
    return int(connected_components(graph, directed=False)[0])


def count_labels(labels: npt.NDArray[np.int64]) -> int:
    """Number of distinct labels."""
    return int(np.unique(labels).size)
