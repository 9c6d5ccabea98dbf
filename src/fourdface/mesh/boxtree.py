"""A bounding-box tree over a mesh's faces, queried with boxes (numpy, vectorised).

The faces are sorted along a Morton (Z-order) curve of their box centres and grouped into
leaves of :data:`LEAF_SIZE` consecutive faces; each level above joins pairs of nodes, up to
one root. A query walks all its boxes down the levels at once, keeping the (box, node)
pairs whose boxes overlap, so its cost grows with the number of face boxes the query boxes
overlap (times the tree's depth), never with the size of the mesh, whatever the shape of
the query boxes.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import numpy.typing as npt

from fourdface.mesh import _fill_kernel

LEAF_SIZE = 8
"""Faces per leaf."""
PLANE_RTOL = 1e-9
"""Relative margin of the plane test: a box this close to a plane (relative to the
coordinates' size) reaches it."""
_MORTON_BITS = 10
"""Bits per axis of the Morton code (a 1024³ grid over the faces' bounding box)."""


def _spread_table() -> npt.NDArray[np.int64]:
    """``(1024,)``: the 10 bits of each index moved to every third bit (bit ``k`` to
    bit ``3k``)."""
    index = np.arange(1 << _MORTON_BITS, dtype=np.int64)
    spread = np.zeros_like(index)
    for k in range(_MORTON_BITS):
        spread |= ((index >> k) & 1) << (3 * k)
    return spread


_SPREAD = _spread_table()


def morton_order(points: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """``(n,)`` an order of ``points (n, 3)`` along the Z-order curve of a 1024³ grid
    spanning them."""
    if not len(points):
        return np.zeros(0, dtype=np.int64)
    low = points.min(axis=0)
    top = (1 << _MORTON_BITS) - 1
    scale = top / np.maximum(points.max(axis=0) - low, 1e-300)
    cell = np.clip(((points - low) * scale).astype(np.int64), 0, top)
    code = (_SPREAD[cell[:, 0]] << 2) | (_SPREAD[cell[:, 1]] << 1) | _SPREAD[cell[:, 2]]
    return np.argsort(code)


class BoxTree:
    """A tree of axis-aligned boxes for box-overlap queries.

    Parameters
    ----------
    low, high
        ``(f, 3)`` lower and upper corners of the items' boxes (mm).

    Attributes
    ----------
    order
        ``(f,)`` the items in leaf order.
    levels
        ``[(low, high), ...]``: the node boxes of each level, leaves first, root last;
        node ``j`` of a level has children ``2j`` and ``2j + 1`` of the level below.
    """

    def __init__(self, low: npt.NDArray[np.float64], high: npt.NDArray[np.float64]) -> None:
        self.low, self.high = low, high
        self.order = morton_order(0.5 * (low + high))
        n = len(self.order)
        self.levels: list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
        if not n:
            return
        # every level's boxes in one compiled pass (the same minima and maxima as
        # reduceat over the leaves and pairwise above, an empty box with an odd last node)
        node_low, node_high, start = _fill_kernel.tree_levels(
            np.ascontiguousarray(low, dtype=np.float64),
            np.ascontiguousarray(high, dtype=np.float64),
            self.order.astype(np.int64),
            LEAF_SIZE,
        )
        self.levels = [(node_low[a:b], node_high[a:b]) for a, b in pairwise(start.tolist())]
        self._shapes: list[_Shape] | None = None

    def _plane_shapes(self) -> list[_Shape]:
        """:func:`_shape` of every level's boxes, root first, then of the items (made
        at the first query with planes)."""
        if self._shapes is None:
            self._shapes = [_shape(lo, hi) for lo, hi in reversed(self.levels)]
            self._shapes.append(_shape(self.low, self.high))
        return self._shapes

    def flat(self) -> tuple[npt.NDArray[np.float64], ...]:
        """The nodes root first, one array each: boxes ``low, high (N, 3)``, their
        :func:`_shape` (centres, half sizes, extents), each level's first row ``(L + 1,)``
        (root first), and the items' :func:`_shape`, for a compiled walk."""
        levels = self.levels[::-1]
        node_low = np.concatenate([lo for lo, _ in levels]).reshape(-1, 3)
        node_high = np.concatenate([hi for _, hi in levels]).reshape(-1, 3)
        sizes = [len(lo) for lo, _ in levels]
        start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        return (
            node_low,
            node_high,
            *_fill_kernel.box_shapes(node_low, node_high),
            start,
            *_fill_kernel.box_shapes(
                np.ascontiguousarray(self.low, dtype=np.float64),
                np.ascontiguousarray(self.high, dtype=np.float64),
            ),
        )

    def overlapping(
        self,
        low: npt.NDArray[np.float64],
        high: npt.NDArray[np.float64],
        planes: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None,
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], int]:
        """Pairs (query box, item) whose boxes overlap (touching counts).

        Parameters
        ----------
        low, high
            ``(q, 3)`` corners of the query boxes.
        planes
            ``(normal (q, 3), offset (q,))``, or None: also keep only the boxes that
            reach plane ``normal[i] . x = offset[i]`` of their query box, give or take
            :data:`PLANE_RTOL` (a box wholly on one side cannot hold a triangle crossing
            a triangle of that plane).

        Returns
        -------
        query, item
            ``(p,)`` each: box ``query[i]`` overlaps the box of item ``item[i]``.
        visited
            (query, node) and (query, item) pairs whose boxes were compared: the work
            of the query.
        """
        empty = np.zeros(0, dtype=np.int64)
        if not self.levels or not len(low):
            return empty, empty, 0
        query = np.arange(len(low))
        node = np.zeros(len(low), dtype=np.int64)
        visited = 0
        shapes = self._plane_shapes() if planes is not None else None
        if planes is not None:
            planes = _query_planes(planes)
        for depth, (level_low, level_high) in enumerate(reversed(self.levels)):
            if depth:  # the children of the nodes kept on the level above
                query, node = np.repeat(query, 2), np.repeat(2 * node, 2)
                node[1::2] += 1
                inside = node < len(level_low)
                query, node = query[inside], node[inside]
            visited += len(query)
            hit = _overlap(low[query], high[query], level_low[node], level_high[node])
            if planes is not None and shapes is not None:
                hit &= _reaches(planes, query, shapes[depth], node)
            query, node = query[hit], node[hit]
        # leaves to items
        n = len(self.order)
        first = node * LEAF_SIZE
        count = np.minimum(first + LEAF_SIZE, n) - first
        query = np.repeat(query, count)
        slot = np.repeat(first - np.cumsum(count) + count, count) + np.arange(len(query))
        item = self.order[slot]
        visited += len(query)
        hit = _overlap(low[query], high[query], self.low[item], self.high[item])
        if planes is not None and shapes is not None:
            hit &= _reaches(planes, query, shapes[-1], item)
        return query[hit], item[hit], visited


def _overlap(
    low_a: npt.NDArray[np.float64],
    high_a: npt.NDArray[np.float64],
    low_b: npt.NDArray[np.float64],
    high_b: npt.NDArray[np.float64],
) -> npt.NDArray[np.bool_]:
    """``(p,) bool``: boxes ``a[i]`` and ``b[i]`` (corners ``(p, 3)``) overlap."""
    hit = (low_a[:, 0] <= high_b[:, 0]) & (low_b[:, 0] <= high_a[:, 0])
    for axis in (1, 2):  # column by column: the reduction over 3 is what costs
        hit &= (low_a[:, axis] <= high_b[:, axis]) & (low_b[:, axis] <= high_a[:, axis])
    return hit


_Shape = tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]
_Planes = tuple[
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
    npt.NDArray[np.float64],
]


def _shape(low: npt.NDArray[np.float64], high: npt.NDArray[np.float64]) -> _Shape:
    """``centre, half, extent`` of boxes ``low, high (p, 3)``, for :func:`_reaches`:
    the centres and half sizes, and the largest absolute centre coordinate plus the
    largest half size."""
    centre, half = 0.5 * (low + high), 0.5 * (high - low)
    return centre, half, np.abs(centre).max(axis=1) + half.max(axis=1)


def _query_planes(
    planes: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]],
) -> _Planes:
    """``normal, offset, |normal|, sum |normal|`` of the query planes."""
    normal, offset = planes
    magnitude = np.abs(normal)
    return normal, offset, magnitude, magnitude.sum(axis=1)


def _reaches(
    planes: _Planes, query: npt.NDArray[np.int64], shape: _Shape, box: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """``(p,) bool``: box ``box[i]`` of ``shape`` (:func:`_shape`) reaches the plane of
    ``query[i]`` (:func:`_query_planes`), give or take :data:`PLANE_RTOL` times the
    coordinates' size (the same operations, and bits, as on the boxes' corners)."""
    normal, offset, magnitude, total = (x[query] for x in planes)
    centre, half, extent = shape[0][box], shape[1][box], shape[2][box]
    distance = np.abs(np.einsum("ij,ij->i", normal, centre) - offset)
    reach = np.einsum("ij,ij->i", magnitude, half)
    return distance <= reach + PLANE_RTOL * (total * extent)
