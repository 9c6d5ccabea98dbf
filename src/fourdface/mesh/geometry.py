"""Geometry and connectivity of triangle meshes: the library's one copy of each.

Normals, edges, adjacency, connected components and boundary edges of a mesh given as
``vertices (n, 3)`` (mm) and ``faces (m, 3)`` (0-based vertex indices), used by every
stage (cleaning, flattening, tracking, registration, rendering, the generator and the
landmarking server). The face normals and areas also take the faces' corners directly,
``triangles (m, 3, 3)`` mm (:func:`triangle_cross` and the ``triangle_*`` helpers), for
callers that hold those; :func:`uv_to_pixel` is the one conversion of OBJ texture
coordinates to image pixels. The module depends on numpy and scipy, and on the compiled
union-find of :mod:`fourdface.mesh._graph_kernel` (numba) for components, so that any
package of the library can import it.

Conventions: side ``k`` of a face runs from corner ``k`` to corner ``k + 1`` (mod 3); an
*edge* is a sorted vertex pair, listed once; components are labelled as
:func:`scipy.sparse.csgraph.connected_components` labels them (in order of their lowest
vertex or face index), so that the labels depend on the partition only.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from fourdface.mesh import _graph_kernel

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def cross_rows(first: FloatArray, second: FloatArray) -> FloatArray:
    """``(p, 3)`` row-wise cross products of ``(p, 3)`` vectors: the products and
    differences of :func:`numpy.cross`, in its order (the same bits), without its axis
    handling, which dominates on the few rows of one hole or one fill test."""
    x0, x1, x2 = first[:, 0], first[:, 1], first[:, 2]
    y0, y1, y2 = second[:, 0], second[:, 1], second[:, 2]
    out = np.empty(first.shape)
    out[:, 0] = x1 * y2 - x2 * y1
    out[:, 1] = x2 * y0 - x0 * y2
    out[:, 2] = x0 * y1 - x1 * y0
    return out


def triangle_cross(triangles: npt.ArrayLike) -> FloatArray:
    """``(m, 3)`` cross products ``(c1 - c0) x (c2 - c0)`` of triangles' corners.

    ``triangles (m, 3, 3)``: the corners ``c0, c1, c2`` of each triangle, mm. Each product
    is normal to its triangle (right-handed with the corner order) and as long as twice
    the triangle's area, mm^2.
    """
    corners = np.asarray(triangles, dtype=np.float64)
    return np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])


def triangle_doubled_areas(triangles: npt.ArrayLike) -> FloatArray:
    """``(m,)`` twice the area of each of ``triangles (m, 3, 3)``, mm^2."""
    return np.linalg.norm(triangle_cross(triangles), axis=1)


def triangle_normals(triangles: npt.ArrayLike) -> FloatArray:
    """``(m, 3)`` unit normals of ``triangles (m, 3, 3)`` (zero for those of zero area)."""
    cross = triangle_cross(triangles)
    return cross / np.maximum(np.linalg.norm(cross, axis=1), 1e-300)[:, None]


def face_cross(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """``(m, 3)`` :func:`triangle_cross` of the faces' corners (twice the area along the
    normal, mm^2)."""
    return triangle_cross(np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)])


def doubled_areas(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """``(m,)`` twice the area of each face, mm^2."""
    return np.linalg.norm(face_cross(vertices, faces), axis=1)


def face_normals(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """``(m, 3)`` unit face normals (zero for faces of zero area)."""
    return triangle_normals(
        np.asarray(vertices, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    )


def uv_to_pixel(uv: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """``(..., 2)`` OBJ texture coordinates (v up, origin bottom left) to ``(..., 2)`` pixel
    ``(column, row)`` positions in an image of ``shape (H, W, ...)``, row 0 at the top and
    pixel centres at integers: ``(u W - 0.5, (1 - v) H - 0.5)``."""
    p = np.asarray(uv, dtype=np.float64)
    height, width = shape[:2]
    return np.stack([p[..., 0] * width - 0.5, (1.0 - p[..., 1]) * height - 0.5], axis=-1)


def vertex_normals(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """``(n, 3)`` area-weighted unit vertex normals (zero at vertices no face uses).

    Each vertex sums the :func:`face_cross` of its faces, corner 0 of every face first,
    then corner 1, then corner 2 (one fixed order of the float sums), and is scaled to
    unit length.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    cross = face_cross(v, f)
    corner = f.T.ravel()
    n = len(v)
    total = np.stack(
        [np.bincount(corner, np.tile(cross[:, i], 3), minlength=n) for i in range(3)], axis=1
    )
    return total / np.maximum(np.linalg.norm(total, axis=1, keepdims=True), 1e-12)


def triangle_edges(faces: npt.ArrayLike) -> tuple[IntArray, IntArray]:
    """Undirected edges of triangles.

    Parameters
    ----------
    faces
        ``(m, 3)`` vertex indices.

    Returns
    -------
    edges
        ``(E, 2)`` sorted vertex pairs, each once, in lexicographic order.
    edge_of_side
        ``(m, 3)`` index into ``edges`` of each triangle's sides (corner k to k + 1).
    """
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    sides = np.sort(np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    base = int(sides.max(initial=0)) + 1
    keys, inverse = np.unique(sides[:, 0] * base + sides[:, 1], return_inverse=True)
    edges = np.stack([keys // base, keys % base], axis=1)
    return edges, inverse.reshape(-1, 3)


def boundary_edges(faces: npt.ArrayLike) -> IntArray:
    """``(b, 2)`` the edges used by exactly one face, sorted pairs in lexicographic order."""
    edges, side = triangle_edges(faces)
    return edges[np.bincount(side.ravel(), minlength=len(edges)) == 1]


def edge_length_graph(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> sparse.csr_matrix:
    """``(n, n)`` symmetric sparse matrix of the mesh's edge lengths, mm."""
    v = np.asarray(vertices, dtype=np.float64)
    edges, _ = triangle_edges(faces)
    length = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    n = len(v)
    graph = sparse.coo_matrix((length, (edges[:, 0], edges[:, 1])), shape=(n, n))
    return (graph + graph.T).tocsr()


def edge_adjacency(faces: npt.ArrayLike) -> sparse.csr_matrix:
    """``(m, m)`` symmetric 0/1 matrix of the faces that share an edge.

    On an edge with more than two faces, the faces are chained in index order (each
    joined to the next), which keeps the components and one entry per manifold edge.
    """
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    _, side = triangle_edges(f)
    order = np.argsort(side.ravel(), kind="stable")
    edge_ids = side.ravel()[order]
    face_ids = order // 3
    pair = np.flatnonzero(edge_ids[1:] == edge_ids[:-1])
    a, b = face_ids[pair], face_ids[pair + 1]
    m = len(f)
    ones = np.ones(2 * len(pair))
    return sparse.csr_matrix((ones, (np.r_[a, b], np.r_[b, a])), shape=(m, m))


def vertex_sharing(faces: npt.ArrayLike, n: int) -> sparse.csr_matrix:
    """``(m, m)`` graph of faces that share at least one vertex (entries: how many; the
    diagonal is each face itself, 3). ``n`` is the number of vertices."""
    f = np.asarray(faces, dtype=np.int64)
    m = len(f)
    incidence = sparse.csr_matrix(
        (np.ones(3 * m, dtype=np.int8), (np.repeat(np.arange(m), 3), f.ravel())), shape=(m, n)
    )
    return incidence @ incidence.T


def vertex_adjacency(edges: npt.ArrayLike, n: int, *, itself: bool = False) -> sparse.csr_matrix:
    """``(n, n)`` symmetric 0/1 CSR matrix of the vertices joined by ``edges (E, 2)``
    (distinct pairs); with ``itself``, each vertex is also its own neighbour."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    loops = np.arange(n) if itself else np.zeros(0, dtype=np.int64)
    rows = np.r_[e[:, 0], e[:, 1], loops]
    cols = np.r_[e[:, 1], e[:, 0], loops]
    return sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))


def vertex_components(edges: npt.ArrayLike, n: int) -> IntArray:
    """``(n,)`` component label of each of ``n`` vertices joined by ``edges (E, 2)``
    (``int32``, :func:`~scipy.sparse.csgraph.connected_components`' labels, from a
    compiled union-find: :func:`fourdface.mesh._graph_kernel.component_labels`)."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    return _graph_kernel.component_labels(
        int(n), np.ascontiguousarray(e[:, 0]), np.ascontiguousarray(e[:, 1])
    )[1]


def face_components(faces: npt.ArrayLike, n: int) -> IntArray:
    """``(m,)`` label of the edge-connected component of each face (``n`` vertices)."""
    return MeshTopology(np.asarray(faces, dtype=np.int64), n).face_components()


_NO_REMAP = np.zeros(0, dtype=np.int64)

RADIX_VERTICES = 1 << 16
"""Meshes of at most this many vertices sort their sides by two 16-bit radix passes."""


def _side_pairs(faces: npt.NDArray[np.int64]) -> tuple[IntArray, IntArray]:
    """``(3f,)`` smaller and larger vertex of every side ``3 f + k``."""
    following = faces[:, [1, 2, 0]]
    return np.minimum(faces, following).ravel(), np.maximum(faces, following).ravel()


def _pair_order(low: IntArray, high: IntArray, n: int) -> IntArray:
    """``(s,)`` stable order of vertex pairs ``(low, high)`` (``n`` vertices) by
    ``(low, high)``: two stable radix sorts of 16-bit keys (``high``, then ``low``) where
    the indices fit, else one stable sort of ``low * n + high``."""
    if n <= RADIX_VERTICES:
        by_high = np.argsort(high.astype(np.uint16), kind="stable")
        return by_high[np.argsort(low[by_high].astype(np.uint16), kind="stable")]
    return np.argsort(low * np.int64(n) + high, kind="stable")


class MeshTopology:
    """Edges and adjacency of triangles with three distinct vertices, built with one
    (stable) ordering of the sides.

    A topology can follow its mesh through deletions (:meth:`without`) and appended faces
    (:meth:`with_faces`) without sorting the sides again: both give, element for element,
    the arrays a new build of the changed faces would.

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
        Two ``(P,)`` arrays of sides ``3 f + k``: consecutive faces on one edge (in side
        order), so that every edge's faces are chained.
    """

    def __init__(self, faces: npt.NDArray[np.int64], n: int) -> None:
        low, high = _side_pairs(faces)
        order = _pair_order(low, high, n)
        self._index(faces, n, order, low[order], high[order])

    def _index(
        self, faces: npt.NDArray[np.int64], n: int, order: IntArray, low: IntArray, high: IntArray
    ) -> None:
        """Set the attributes from the sides' stable ``order (3f,)`` by (low, high) and
        the sorted pairs ``low, high (3f,)``."""
        self.faces = faces
        self.n = n
        order, low, high = (np.ascontiguousarray(x, dtype=np.int64) for x in (order, low, high))
        self._order, self._low, self._high = order, low, high
        edges, count, side, pair_a, pair_b = _graph_kernel.index_sides(order, low, high)
        self.edges = edges
        self.edge_face_count = count
        self.edge_of_side = side.reshape(-1, 3)
        self.pair_sides = (pair_a, pair_b)

    def without(
        self,
        faces: npt.NDArray[np.int64],
        n: int,
        keep_face: npt.NDArray[np.bool_],
        remap: IntArray | None = None,
    ) -> MeshTopology:
        """The topology after a deletion, without sorting again.

        Parameters
        ----------
        faces
            ``(f', 3)`` the faces left: this topology's faces where ``keep_face``, in
            order, through ``remap``.
        n
            Number of vertices left.
        keep_face
            ``(f,) bool`` faces kept.
        remap
            ``(n,)`` new index of every vertex (-1: deleted; increasing over the kept
            ones, so that the sides' order is kept), or None when no vertex went.
        """
        order, low, high = _graph_kernel.kept_sides(
            self._order,
            self._low,
            self._high,
            np.ascontiguousarray(keep_face, dtype=np.bool_),
            _NO_REMAP if remap is None else np.ascontiguousarray(remap, dtype=np.int64),
            remap is not None,
        )
        topology = MeshTopology.__new__(MeshTopology)
        topology._index(faces, n, order, low, high)
        return topology

    def with_faces(self, faces: npt.NDArray[np.int64]) -> MeshTopology:
        """The topology after faces are appended, without sorting the old sides again.

        ``faces (f + q, 3)``: this topology's faces followed by ``q`` new ones.
        """
        m = len(self.faces)
        low, high = _side_pairs(faces[m:])
        order = _pair_order(low, high, self.n)
        low, high = low[order], high[order]
        n = np.int64(self.n)
        # after the old sides of the same pair: the new sides have larger indices
        at = np.searchsorted(self._low * n + self._high, low * n + high, side="right")
        topology = MeshTopology.__new__(MeshTopology)
        topology._index(
            faces,
            self.n,
            np.insert(self._order, at, 3 * m + order),
            np.insert(self._low, at, low),
            np.insert(self._high, at, high),
        )
        return topology

    def face_components(self) -> IntArray:
        """``(f,)`` component label of each face, faces joined through shared edges."""
        a, b = self.pair_sides
        return _graph_kernel.component_labels(len(self.faces), a // 3, b // 3)[1]

    def vertex_components(self) -> IntArray:
        """``(n,)`` component label of each vertex, vertices joined through edges."""
        return vertex_components(self.edges, self.n)

    def fan_count(self) -> IntArray:
        """``(n,)`` number of fans around each vertex (0 for unused vertices), see
        :meth:`corner_fans`."""
        a, b = self.pair_sides  # the fans of corner_fans, by a compiled union-find
        faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        return _graph_kernel.fan_count(faces, a, b, self.n)

    def corner_fans(self) -> tuple[int, IntArray]:
        """The fans of face corners: their number and the ``(3f,)`` fan of each corner
        ``3 f + k``.

        Face corners at one vertex are joined when their faces share an edge at the
        vertex; the fans are the groups of corners, numbered in the order of their lowest
        corner (so of their lowest face).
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
        count, label = connected_components(graph, directed=False)
        return int(count), label

    def boundary_half_edges(self) -> IntArray:
        """``(b, 2)`` boundary sides (a, b), oriented as in their one face."""
        face, corner = np.nonzero(self.edge_face_count[self.edge_of_side] == 1)
        following = np.array([1, 2, 0])[corner]
        return np.stack([self.faces[face, corner], self.faces[face, following]], axis=1)
