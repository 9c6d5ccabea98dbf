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
