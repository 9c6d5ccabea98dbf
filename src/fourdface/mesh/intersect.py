"""Triangle-triangle intersection tests, vectorised, for rejecting hole fills (4.1.4).

A fill's faces are tested against the mesh faces near them only. Which faces are near
comes from a :class:`FaceIndex`, a tree of the faces' bounding boxes built once per repair
round (the faces do not change while one round's holes are filled) and queried with the
boxes of the fill's triangles, so one test costs time in the fill's neighbourhood, not in
the size of the mesh.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fourdface.mesh import _fill_kernel
from fourdface.mesh.boxtree import LEAF_SIZE, PLANE_RTOL, BoxTree
from fourdface.mesh.geometry import cross_rows

EPSILON = 1e-9
"""Relative tolerance: contacts this close to an edge or corner do not count."""
SCAN_TESTS = 16
"""Fills tested per repair round that may scan the vertex array before the tree is
built."""
SCAN_PAIRS = 200_000
"""A scanning test whose new faces times nearby faces exceed this builds the tree."""
FIRST_ROUND = 16
"""Faces of each fill tested against the mesh in the first round; each later round tests
twice as many, of the fills not found crossing yet."""


def triangle_pairs_intersect(
    first: npt.NDArray[np.float64], second: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """Whether paired triangles cross each other (an edge of one pierces the other).

    Coplanar overlaps and contacts at edges or corners are not counted.

    Parameters
    ----------
    first, second
        ``(p, 3, 3)`` corner positions of ``p`` triangle pairs.

    Returns
    -------
    numpy.ndarray
        ``(p,) bool``.
    """
    return _edges_pierce(first, second) | _edges_pierce(second, first)


def _edges_pierce(
    edges_of: npt.NDArray[np.float64], triangle: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """``(p,) bool``: an edge of ``edges_of[i]`` crosses the interior of ``triangle[i]``."""
    a, b, c = triangle[:, 0], triangle[:, 1], triangle[:, 2]
    e1, e2 = b - a, c - a
    e1_length = np.linalg.norm(e1, axis=1)
    hit = np.zeros(len(triangle), dtype=bool)
    for k in range(3):
        origin = edges_of[:, k]
        direction = edges_of[:, (k + 1) % 3] - origin
        p = cross_rows(direction, e2)
        det = np.einsum("ij,ij->i", e1, p)
        scale = e1_length * np.linalg.norm(p, axis=1)
        ok = np.abs(det) > EPSILON * np.maximum(scale, 1e-300)
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = cross_rows(s, e1)
        v = np.einsum("ij,ij->i", direction, q) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        lo, hi = EPSILON, 1.0 - EPSILON
        hit |= ok & (u > lo) & (v > lo) & (u + v < hi) & (t > lo) & (t < hi)
    return hit


class FaceIndex:
    """The faces of a mesh, indexed by position for :func:`fills_intersect`.

    A :class:`~fourdface.mesh.boxtree.BoxTree` of the faces' axis-aligned bounding
    boxes, made once per repair round (the faces do not change while one round's holes
    are filled) and queried with the boxes of the fills' triangles: a query's work is the
    number of tree boxes its boxes overlap, so it depends on the fills and their
    neighbourhood, not on the size of the mesh. The tree is built at the first test that
    needs it: the tests of the first :data:`SCAN_TESTS` fills of a round whose enlarged
    boxes hold few faces scan the vertex array instead (a millisecond on a thesis frame,
    less than building the tree), so rounds with a few small holes cost what they did.

    Parameters
    ----------
    positions
        ``(k, 3)`` vertex positions.
    faces
        ``(f, 3)`` the mesh's faces.
    scan_tests
        Fills tested that may scan the vertex array before the tree is built.

    Attributes
    ----------
    candidates
        Number of (new face, mesh face) candidate pairs whose boxes were compared: the
        (query box, tree node) and (query box, face) pairs of the tree queries, or the
        pairs of the scans; the work of the tests, which depends on the fills'
        neighbourhoods only.
    tested
        Number of (new face, face) pairs given to the exact triangle test.
    tests
        Number of fills tested with this index.
    new_faces
        Number of their faces (the queries).
    tree
        The tree, once built (None before).
    """

    def __init__(
        self,
        positions: npt.NDArray[np.float64],
        faces: npt.NDArray[np.int64],
        *,
        scan_tests: int | None = None,
        regions: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None,
    ) -> None:
        self.positions = positions
        self.faces = faces
        self.scan_tests = SCAN_TESTS if scan_tests is None else scan_tests
        self.regions = regions
        self.candidates = 0
        self.tested = 0
        self.tests = 0
        self.new_faces = 0
        self.tree: BoxTree | None = None
        self._items: npt.NDArray[np.int64] | None = None
        self._flat: tuple[npt.NDArray, ...] | None = None

    def build(self) -> BoxTree:
        """The tree of the faces' boxes (built by the first query that needs it); with
        ``regions``, of the faces with a vertex in one of them only."""
        if self.tree is None:
            positions = np.ascontiguousarray(self.positions, dtype=np.float64)
            faces = np.ascontiguousarray(self.faces, dtype=np.int64)
            if self.regions is not None:
                self._items = _faces_in_regions(positions, faces, *self.regions)
                faces = faces[self._items]
            self.tree = BoxTree(*_fill_kernel.face_boxes(positions, faces))
        return self.tree

    def flat(self) -> tuple[npt.NDArray, ...]:
        """The tree (built if need be) as the arrays of
        :func:`~fourdface.mesh._fill_kernel.fills_cross`: its nodes root first (boxes,
        centres, half sizes, extents of :func:`~fourdface.mesh.boxtree._shape`), each
        level's first row, the items' leaf order, boxes and shapes, and the face of each
        item (made once per tree)."""
        if self._flat is None:
            tree = self.build()
            if not tree.levels:
                self._flat = _EMPTY_TREE
            else:
                node_low, node_high, centre, half, extent, start, *items = tree.flat()
                face = np.arange(len(tree.order)) if self._items is None else self._items
                self._flat = (
                    node_low,
                    node_high,
                    centre,
                    half,
                    extent,
                    start,
                    tree.order.astype(np.int64),
                    tree.low,
                    tree.high,
                    *items,
                    face.astype(np.int64),
                )
        return self._flat

    def near(
        self,
        low: npt.NDArray[np.float64],
        high: npt.NDArray[np.float64],
        planes: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None,
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Pairs (query box, face) whose boxes overlap (and reach the query's plane).

        Parameters
        ----------
        low, high
            ``(q, 3)`` corners of the query boxes.
        planes
            ``(normal (q, 3), offset (q,))`` of the query triangles, or None
            (:meth:`~fourdface.mesh.boxtree.BoxTree.overlapping`).

        Returns
        -------
        query, face
            ``(p,)`` each: box ``query[i]`` overlaps the box of mesh face ``face[i]``.
        """
        query, face, visited = self.build().overlapping(low, high, planes)
        self.candidates += visited
        return query, (face if self._items is None else self._items[face])


def fills_intersect(
    positions: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    fills: npt.NDArray[np.int64],
    index: FaceIndex | None = None,
) -> npt.NDArray[np.bool_]:
    """Whether each of several fills crosses the mesh near it or itself, in one test.

    For each fill, only faces with a vertex in the fill's bounding box, enlarged on every
    side by the fill's longest side, are tested (a face reaching into the box from
    farther away would need a longer side), only pairs whose bounding boxes overlap can
    cross, and pairs sharing a vertex are skipped (they meet there by construction). The
    fills are tested independently (each against the mesh, not against the others), all
    in the same vectorised calls: the candidate fills of one hole cost one test. A fill
    is tested against the mesh in rounds (:data:`FIRST_ROUND` faces, then twice as many
    each round), its largest faces first, until one crosses: a fill rejected at its
    first long face costs that round only (issue #36).

    Parameters
    ----------
    positions
        ``(k, 3)`` vertex positions.
    faces
        ``(f, 3)`` the mesh's faces.
    fills
        ``(c, q, 3)`` the faces of ``c`` fills of ``q`` faces each.
    index
        A :class:`FaceIndex` of ``positions`` and ``faces`` (built here when None; pass
        one to test several fills of one round).

    Returns
    -------
    numpy.ndarray
        ``(c,) bool``: fill ``i`` crosses the mesh or itself.
    """
    if index is None:
        index = FaceIndex(positions, faces)
    c, q = fills.shape[:2]
    index.tests += c
    index.new_faces += c * q
    if c == 0 or q == 0:
        return np.zeros(c, dtype=bool)
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    fills = np.ascontiguousarray(fills, dtype=np.int64)
    low, high, lo, hi, order, fan = _fill_kernel.fill_boxes(positions, fills)
    # each fill against the mesh: faces with a vertex in its enlarged box, boxes overlapping
    scanned = None
    if index.tree is None and index.tests <= index.scan_tests:
        inside = _in_box(positions, lo.min(axis=0), hi.max(axis=0))
        scanned = np.flatnonzero(_any_corner(inside, faces))
        if len(scanned) * c * q > SCAN_PAIRS:
            scanned = None  # many faces near: the tree pays for itself
    if scanned is not None:  # the scanned faces' boxes in the place of the items'
        near_low, near_high = corners_box(positions, faces[scanned])
        tree = (*_EMPTY_TREE[:7], near_low, near_high, *_EMPTY_TREE[9:])
    else:
        tree = index.flat()
    hit, candidates, tested = _fill_kernel.fills_cross(
        positions,
        faces,
        fills,
        low,
        high,
        lo,
        hi,
        order,
        fan,
        _EMPTY_INDEX if scanned is None else scanned,
        scanned is not None,
        *tree,
        LEAF_SIZE,
        FIRST_ROUND,
        EPSILON,
        PLANE_RTOL,
    )
    index.candidates += candidates
    index.tested += tested
    return hit


_EMPTY_INDEX = np.zeros(0, dtype=np.int64)
_EMPTY_BOXES = np.zeros((0, 3))
_EMPTY_TREE = (
    _EMPTY_BOXES,
    _EMPTY_BOXES,
    _EMPTY_BOXES,
    _EMPTY_BOXES,
    np.zeros(0),
    np.zeros(1, dtype=np.int64),
    _EMPTY_INDEX,
    _EMPTY_BOXES,
    _EMPTY_BOXES,
    _EMPTY_BOXES,
    _EMPTY_BOXES,
    np.zeros(0),
    _EMPTY_INDEX,
)
"""A tree of no item, as :meth:`FaceIndex.flat`'s arrays."""


def _cross(
    positions: npt.NDArray[np.float64],
    new_faces: npt.NDArray[np.int64],
    i: npt.NDArray[np.int64],
    others: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.bool_], int]:
    """``(p,) bool``: new face ``i[p]`` crosses face ``others[p]`` (``(p, 3)``) and
    shares no vertex with it; and the number of pairs given to the exact test."""
    mine = new_faces[i]
    shared = np.zeros(len(i), dtype=bool)
    for a in range(3):  # 9 column comparisons: faster than one reduction over (p, 3, 3)
        for b in range(3):
            shared |= mine[:, a] == others[:, b]
    crosses = ~shared
    tested = np.flatnonzero(crosses)
    crosses[tested] = triangle_pairs_intersect(
        positions[new_faces[i[tested]]], positions[others[tested]]
    )
    return crosses, len(tested)


def loop_regions(
    positions: npt.NDArray[np.float64], loops: list[npt.NDArray[np.int64]]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(l, 3)`` lower and upper corners of the region each loop's fills are tested in.

    A fill of a loop has only the loop's vertices, so its bounding box lies in the
    loop's, and its longest side (the enlargement of :func:`fills_intersect`) is at most
    the diagonal of that box: the loop's box enlarged by a little more than its diagonal
    holds every fill's enlarged box, so every mesh face a fill of the loop is tested
    against has a vertex in it.
    """
    low = np.array([positions[loop].min(axis=0) for loop in loops]).reshape(-1, 3)
    high = np.array([positions[loop].max(axis=0) for loop in loops]).reshape(-1, 3)
    pad = (1.01 * np.linalg.norm(high - low, axis=1))[:, None]
    return low - pad, high + pad


def _faces_in_regions(
    positions: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    low: npt.NDArray[np.float64],
    high: npt.NDArray[np.float64],
) -> npt.NDArray[np.int64]:
    """Increasing indices of the faces with a vertex in one of the boxes ``low, high``
    ``(l, 3)`` (each box tested on the vertices of its slab along x only)."""
    by_x = np.argsort(positions[:, 0], kind="stable")
    x = positions[by_x, 0]
    first = np.searchsorted(x, low[:, 0], side="left")
    last = np.searchsorted(x, high[:, 0], side="right")
    return _fill_kernel.faces_in_boxes(
        np.ascontiguousarray(positions, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
        by_x,
        first.astype(np.int64),
        last.astype(np.int64),
        np.ascontiguousarray(low, dtype=np.float64),
        np.ascontiguousarray(high, dtype=np.float64),
    )


def _in_box(
    points: npt.NDArray[np.float64], low: npt.NDArray[np.float64], high: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """``(p,) bool``: ``low <= points <= high`` on every axis (``low``, ``high``: ``(3,)``
    or ``(p, 3)``), column by column (the reduction over 3 is what costs)."""
    low, high = np.broadcast_to(low, points.shape), np.broadcast_to(high, points.shape)
    inside = (points[:, 0] >= low[:, 0]) & (points[:, 0] <= high[:, 0])
    for axis in (1, 2):
        inside &= (points[:, axis] >= low[:, axis]) & (points[:, axis] <= high[:, axis])
    return inside


def _any_corner(
    vertex: npt.NDArray[np.bool_], faces: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: a corner of the face is a ``vertex`` (``(n,) bool``)."""
    return vertex[faces[:, 0]] | vertex[faces[:, 1]] | vertex[faces[:, 2]]


def corners_box(
    positions: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(f, 3)`` lower and upper corners of the faces' bounding boxes."""
    corners = positions[faces]
    return corners.min(axis=1), corners.max(axis=1)
