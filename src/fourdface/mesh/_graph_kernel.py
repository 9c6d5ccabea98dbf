"""Compiled connected components (numba): union-find over an edge list.

:func:`scipy.sparse.csgraph.connected_components` is fast once it has its graph, but
building that graph (a sparse matrix, sorted into rows) is most of its cost on a mesh,
and the cleaning asks for components of the vertices and of the face corners in every
repair round. A union-find pass over the edges gives the same partition, and labels
numbered in the order of each component's lowest node are scipy's labels exactly (scipy
labels the nodes in index order, a new label at each node not reached yet).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_CACHE = True


@njit(cache=_CACHE)
def _find(parent: np.ndarray, x: int) -> int:
    """The root of ``x``, halving the path on the way."""
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@njit(cache=_CACHE)
def _union(parent: np.ndarray, a: int, b: int) -> None:
    """Join the sets of ``a`` and ``b``; the smaller root becomes the root, so that each
    set's root is its lowest node."""
    ra, rb = _find(parent, a), _find(parent, b)
    if ra < rb:
        parent[rb] = ra
    elif rb < ra:
        parent[ra] = rb


@njit(cache=_CACHE)
def component_labels(n: int, first: np.ndarray, second: np.ndarray) -> tuple[int, np.ndarray]:
    """Components of ``n`` nodes joined by edges ``first[i]``-``second[i]``: their number
    and the ``(n,) int32`` label of each node, in the order of their lowest node (the
    labels of :func:`scipy.sparse.csgraph.connected_components`)."""
    parent = np.arange(n)
    for e in range(len(first)):
        _union(parent, first[e], second[e])
    label = np.empty(n, dtype=np.int32)
    count = 0
    for v in range(n):
        root = _find(parent, v)
        if root == v:
            label[v] = count
            count += 1
        else:
            label[v] = label[root]  # the root is lower, so labelled already
    return count, label


@njit(cache=_CACHE)
def fan_count(faces: np.ndarray, side_a: np.ndarray, side_b: np.ndarray, n: int) -> np.ndarray:
    """``(n,) int64`` fans of face corners at each of ``n`` vertices.

    Corners ``3 f + k`` at one vertex are joined when their faces share an edge there:
    each pair of sides ``side_a[i]``, ``side_b[i]`` (``3 f + k``, consecutive faces on
    one edge) joins the corners at the edge's two ends
    (:meth:`~fourdface.mesh.geometry.MeshTopology.corner_fans`); a vertex's fans are the
    sets of corners there.
    """
    m = faces.shape[0]
    parent = np.arange(3 * m)
    for i in range(len(side_a)):
        f1, k1 = side_a[i] // 3, side_a[i] % 3
        f2, k2 = side_b[i] // 3, side_b[i] % 3
        k1b, k2b = (k1 + 1) % 3, (k2 + 1) % 3
        if faces[f1, k1] == faces[f2, k2]:  # the faces run the edge the same way
            _union(parent, 3 * f1 + k1, 3 * f2 + k2)
            _union(parent, 3 * f1 + k1b, 3 * f2 + k2b)
        else:
            _union(parent, 3 * f1 + k1, 3 * f2 + k2b)
            _union(parent, 3 * f1 + k1b, 3 * f2 + k2)
    fans = np.zeros(n, dtype=np.int64)
    for corner in range(3 * m):
        if _find(parent, corner) == corner:
            fans[faces[corner // 3, corner % 3]] += 1
    return fans


@njit(cache=_CACHE)
def index_sides(
    order: np.ndarray, low: np.ndarray, high: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arrays of :meth:`fourdface.mesh.geometry.MeshTopology._index` in one pass over
    the sides sorted by ``(low, high)`` (``order``: side of each sorted position).

    Returns
    -------
    edges, edge_face_count, edge_of_side, pair_a, pair_b
        ``(E, 2)``, ``(E,)``, ``(s,)`` (the edge of each side, by side index) and the
        consecutive sides on one edge.
    """
    s = len(order)
    count = 0
    for i in range(s):
        if i == 0 or low[i] != low[i - 1] or high[i] != high[i - 1]:
            count += 1
    edges = np.empty((count, 2), dtype=np.int64)
    edge_face_count = np.zeros(count, dtype=np.int64)
    edge_of_side = np.empty(s, dtype=np.int64)
    pair_a = np.empty(s - count, dtype=np.int64)
    pair_b = np.empty(s - count, dtype=np.int64)
    edge, pairs = -1, 0
    for i in range(s):
        if i == 0 or low[i] != low[i - 1] or high[i] != high[i - 1]:
            edge += 1
            edges[edge, 0] = low[i]
            edges[edge, 1] = high[i]
        else:
            pair_a[pairs] = order[i - 1]
            pair_b[pairs] = order[i]
            pairs += 1
        edge_face_count[edge] += 1
        edge_of_side[order[i]] = edge
    return edges, edge_face_count, edge_of_side, pair_a, pair_b


@njit(cache=_CACHE)
def kept_sides(
    order: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    keep_face: np.ndarray,
    remap: np.ndarray,
    has_remap: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sorted sides left after a deletion (:meth:`MeshTopology.without`): their new
    side indices in the old order, and their ends (through ``remap`` when
    ``has_remap``)."""
    m = len(keep_face)
    new_side = np.empty(3 * m, dtype=np.int64)
    running = 0
    for side in range(3 * m):
        new_side[side] = running  # read only where kept
        if keep_face[side // 3]:
            running += 1
    out_order = np.empty(running, dtype=np.int64)
    out_low = np.empty(running, dtype=np.int64)
    out_high = np.empty(running, dtype=np.int64)
    k = 0
    for i in range(len(order)):
        side = order[i]
        if keep_face[side // 3]:
            out_order[k] = new_side[side]
            if has_remap:
                out_low[k] = remap[low[i]]
                out_high[k] = remap[high[i]]
            else:
                out_low[k] = low[i]
                out_high[k] = high[i]
            k += 1
    return out_order, out_low, out_high


@njit(cache=_CACHE)
def independent_issues(edges: np.ndarray, n: int, issues: np.ndarray) -> np.ndarray:
    """``(k,) bool``: the issues (rows of vertices, ``(k, w)``) taken in order whose
    two-ring neighbourhoods (the vertices within two edges of ``edges (E, 2)``, the
    issue's own included) meet no neighbourhood taken before
    (:meth:`fourdface.mesh.repair.Repairer._independent`)."""
    start = np.zeros(n + 1, dtype=np.int64)
    for e in range(len(edges)):
        start[edges[e, 0] + 1] += 1
        start[edges[e, 1] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    fill = start[:-1].copy()
    neighbour = np.empty(start[n], dtype=np.int64)
    for e in range(len(edges)):
        a, b = edges[e, 0], edges[e, 1]
        neighbour[fill[a]] = b
        fill[a] += 1
        neighbour[fill[b]] = a
        fill[b] += 1
    claimed = np.zeros(n, dtype=np.bool_)
    chosen = np.zeros(len(issues), dtype=np.bool_)
    near = np.empty(n, dtype=np.int64)
    seen = np.full(n, -1, dtype=np.int64)
    for i in range(len(issues)):
        count = 0
        for k in range(issues.shape[1]):  # the issue and its one ring
            v = issues[i, k]
            if seen[v] != i:
                seen[v] = i
                near[count] = v
                count += 1
        begin = 0
        for _ in range(2):  # one ring out from the vertices added last, twice
            stop = count
            for s in range(begin, stop):
                v = near[s]
                for t in range(start[v], start[v + 1]):
                    w = neighbour[t]
                    if seen[w] != i:
                        seen[w] = i
                        near[count] = w
                        count += 1
            begin = stop
        free = True
        for s in range(count):
            if claimed[near[s]]:
                free = False
                break
        if free:
            chosen[i] = True
            for s in range(count):
                claimed[near[s]] = True
    return chosen
