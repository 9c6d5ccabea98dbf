"""Compiled kernel of :func:`fourdface.mesh.intersect.fills_intersect` (numba).

The vectorised test spent nearly all of its time in the overhead of a few hundred small
numpy calls per test (a repair round's fills hold tens of faces, and a frame makes tens of
tests), not in the work: the same test, fill by fill and face by face, in one compiled
call. Every floating-point operation is numpy's, in numpy's order, so every answer and
count is the vectorised test's: :func:`numpy.linalg.norm` over 3 coordinates sums
``(x0² + x1²) + x2²``, and ``einsum("ij,ij->i")`` over 3 sums ``(p0 + p2) + p1``
(checked bit for bit in ``tests/test_mesh_kernels.py``); numba does not contract
products and sums into fused multiply-adds unless asked (``fastmath``), and is not asked.

The kernels are compiled once per machine (``cache=True``: numba keeps the machine code
beside this file, about 7 CPU s in all) and loaded by a later process at its first call
(about 0.3 s for all the cleaning's kernels).
"""

from __future__ import annotations

import numpy as np
from numba import njit

_CACHE = True


@njit(cache=_CACHE)
def _norm3(x: float, y: float, z: float) -> float:
    """``numpy.linalg.norm`` of one 3-vector (its order of the sums)."""
    return np.sqrt((x * x + y * y) + z * z)


@njit(cache=_CACHE)
def _dot3(a0: float, a1: float, a2: float, b0: float, b1: float, b2: float) -> float:
    """``einsum("ij,ij->i")`` of one pair of 3-vectors (its order of the sums)."""
    return (a0 * b0 + a2 * b2) + a1 * b1


@njit(cache=_CACHE)
def _edges_pierce(p: np.ndarray, e: np.ndarray, t: np.ndarray, epsilon: float) -> bool:
    """An edge of triangle ``p[e]`` crosses the interior of triangle ``p[t]`` (vertex
    triples ``e, t``; :func:`fourdface.mesh.intersect._edges_pierce`, one pair)."""
    t0, t1, t2 = t[0], t[1], t[2]
    ax, ay, az = p[t0, 0], p[t0, 1], p[t0, 2]
    e1x, e1y, e1z = p[t1, 0] - ax, p[t1, 1] - ay, p[t1, 2] - az
    e2x, e2y, e2z = p[t2, 0] - ax, p[t2, 1] - ay, p[t2, 2] - az
    e1_length = _norm3(e1x, e1y, e1z)
    lo, hi = epsilon, 1.0 - epsilon
    for k in range(3):
        ek, ek1 = e[k], e[(k + 1) % 3]
        ox, oy, oz = p[ek, 0], p[ek, 1], p[ek, 2]
        dx, dy, dz = p[ek1, 0] - ox, p[ek1, 1] - oy, p[ek1, 2] - oz
        # p = direction x e2 (cross_rows' products and differences)
        px = dy * e2z - dz * e2y
        py = dz * e2x - dx * e2z
        pz = dx * e2y - dy * e2x
        det = _dot3(e1x, e1y, e1z, px, py, pz)
        scale = e1_length * _norm3(px, py, pz)
        ok = np.abs(det) > epsilon * max(scale, 1e-300)
        if not ok:
            continue
        inv = 1.0 / det
        sx, sy, sz = ox - ax, oy - ay, oz - az
        u = _dot3(sx, sy, sz, px, py, pz) * inv
        # q = s x e1
        qx = sy * e1z - sz * e1y
        qy = sz * e1x - sx * e1z
        qz = sx * e1y - sy * e1x
        v = _dot3(dx, dy, dz, qx, qy, qz) * inv
        w = _dot3(e2x, e2y, e2z, qx, qy, qz) * inv
        if (u > lo) and (v > lo) and (u + v < hi) and (w > lo) and (w < hi):
            return True
    return False


@njit(cache=_CACHE)
def _pair_crosses(
    positions: np.ndarray, mine: np.ndarray, other: np.ndarray, epsilon: float
) -> int:
    """-1: faces ``mine`` and ``other`` (vertex triples) share a vertex (not tested);
    else 1 when they cross (:func:`~fourdface.mesh.intersect.triangle_pairs_intersect`),
    0 when not."""
    for a in range(3):
        for b in range(3):
            if mine[a] == other[b]:
                return -1
    if _edges_pierce(positions, mine, other, epsilon) or _edges_pierce(
        positions, other, mine, epsilon
    ):
        return 1
    return 0


@njit(cache=_CACHE)
def fill_boxes(
    positions: np.ndarray, fills: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The boxes of the fills' faces and of the fills, enlarged, and each fill's faces
    by size.

    Returns
    -------
    low, high
        ``(c q, 3)`` corners of each new face's box.
    lo, hi
        ``(c, 3)`` each fill's box enlarged on every side by its longest side.
    order
        ``(c, q)`` each fill's faces, largest box side first (a stable order).
    fan
        ``(c,) bool``: every face of the fill has its first face's first vertex.
    """
    c, q = fills.shape[0], fills.shape[1]
    low = np.empty((c * q, 3))
    high = np.empty((c * q, 3))
    lo = np.empty((c, 3))
    hi = np.empty((c, 3))
    order = np.empty((c, q), dtype=np.int64)
    fan = np.empty(c, dtype=np.bool_)
    size = np.empty(q)
    for f in range(c):
        pad = 0.0
        anchor = fills[f, 0, 0]
        is_fan = True
        for j in range(q):
            row = f * q + j
            has = False
            for k in range(3):
                v = fills[f, j, k]
                if v == anchor:
                    has = True
                u = fills[f, j, (k + 2) % 3]  # the corner before (numpy.roll by 1)
                side = _norm3(
                    positions[v, 0] - positions[u, 0],
                    positions[v, 1] - positions[u, 1],
                    positions[v, 2] - positions[u, 2],
                )
                if side > pad:
                    pad = side
            if not has:
                is_fan = False
            for x in range(3):
                a = positions[fills[f, j, 0], x]
                b = positions[fills[f, j, 1], x]
                d = positions[fills[f, j, 2], x]
                low[row, x] = min(min(a, b), d)
                high[row, x] = max(max(a, b), d)
            size[j] = max(
                max(high[row, 0] - low[row, 0], high[row, 1] - low[row, 1]),
                high[row, 2] - low[row, 2],
            )
        fan[f] = is_fan
        for x in range(3):
            m, n = low[f * q, x], high[f * q, x]
            for j in range(1, q):
                m = min(m, low[f * q + j, x])
                n = max(n, high[f * q + j, x])
            lo[f, x] = m - pad
            hi[f, x] = n + pad
        # stable order by decreasing size (insertion sort: a fill has tens of faces)
        for j in range(q):
            order[f, j] = j
        for j in range(1, q):
            item = order[f, j]
            key = size[item]
            i = j - 1
            while i >= 0 and size[order[f, i]] < key:
                order[f, i + 1] = order[f, i]
                i -= 1
            order[f, i + 1] = item
    return low, high, lo, hi, order, fan


@njit(cache=_CACHE)
def _in_fill_box(positions: np.ndarray, face: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """A vertex of ``face`` lies in the box ``lo, hi (3,)`` (bounds included)."""
    for k in range(3):
        v = face[k]
        if (
            positions[v, 0] >= lo[0]
            and positions[v, 0] <= hi[0]
            and positions[v, 1] >= lo[1]
            and positions[v, 1] <= hi[1]
            and positions[v, 2] >= lo[2]
            and positions[v, 2] <= hi[2]
        ):
            return True
    return False


@njit(cache=_CACHE)
def _overlap(low_a, high_a, i, low_b, high_b, j) -> bool:
    """Boxes ``a[i]`` and ``b[j]`` overlap (touching counts)."""
    for x in range(3):
        if not (low_a[i, x] <= high_b[j, x] and low_b[j, x] <= high_a[i, x]):
            return False
    return True


@njit(cache=_CACHE)
def _reaches(normal, offset, magnitude, total, r, centre, half, extent, b, rtol) -> bool:
    """Box ``b`` (centre, half size, extent) reaches the plane of query ``r``
    (:func:`fourdface.mesh.boxtree._reaches`, one pair)."""
    distance = np.abs(
        _dot3(normal[r, 0], normal[r, 1], normal[r, 2], centre[b, 0], centre[b, 1], centre[b, 2])
        - offset[r]
    )
    reach = _dot3(
        magnitude[r, 0], magnitude[r, 1], magnitude[r, 2], half[b, 0], half[b, 1], half[b, 2]
    )
    return distance <= reach + rtol * (total[r] * extent[b])


@njit(cache=_CACHE)
def fills_cross(
    positions: np.ndarray,
    faces: np.ndarray,
    fills: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    order: np.ndarray,
    fan: np.ndarray,
    scanned: np.ndarray,
    use_scan: bool,
    node_low: np.ndarray,
    node_high: np.ndarray,
    node_centre: np.ndarray,
    node_half: np.ndarray,
    node_extent: np.ndarray,
    level_start: np.ndarray,
    item_order: np.ndarray,
    item_low: np.ndarray,
    item_high: np.ndarray,
    item_centre: np.ndarray,
    item_half: np.ndarray,
    item_extent: np.ndarray,
    item_face: np.ndarray,
    leaf_size: int,
    first_round: int,
    epsilon: float,
    plane_rtol: float,
) -> tuple[np.ndarray, int, int]:
    """The test of :func:`~fourdface.mesh.intersect.fills_intersect` after its boxes
    (:func:`fill_boxes`): each fill against itself, then against the mesh in rounds.

    The mesh's candidate faces come from the scan (``use_scan``: the faces ``scanned``,
    every box compared) or from the tree (its levels flattened root first: node ``j`` of
    level ``d`` is row ``level_start[d] + j``; leaves hold ``leaf_size`` consecutive
    items of ``item_order``; item ``i`` is face ``item_face[i]``), walked depth first:
    the same (query, node) pairs compared as the level-by-level walk of
    :meth:`~fourdface.mesh.boxtree.BoxTree.overlapping`, so the same counts.

    Returns
    -------
    hit
        ``(c,) bool``.
    candidates
        Box pairs compared with the mesh (tree nodes and items, or scanned faces).
    tested
        Pairs given to the exact test against the mesh.
    """
    c, q = fills.shape[0], fills.shape[1]
    hit = np.zeros(c, dtype=np.bool_)
    candidates = 0
    tested = 0
    # each fill against itself (pairs sharing no vertex, each once); none in a fan
    for f in range(c):
        if fan[f]:
            continue
        for a in range(q):
            if hit[f]:
                break
            for b in range(a + 1, q):
                if _overlap(low, high, f * q + a, low, high, f * q + b):
                    if _pair_crosses(positions, fills[f, a], fills[f, b], epsilon) == 1:
                        hit[f] = True
                        break
    # planes of the new faces (tree only)
    n_rows = c * q
    normal = np.empty((n_rows, 3))
    offset = np.empty(n_rows)
    magnitude = np.empty((n_rows, 3))
    total = np.empty(n_rows)
    if not use_scan:
        for f in range(c):
            for j in range(q):
                row = f * q + j
                v0, v1, v2 = fills[f, j, 0], fills[f, j, 1], fills[f, j, 2]
                ax = positions[v1, 0] - positions[v0, 0]
                ay = positions[v1, 1] - positions[v0, 1]
                az = positions[v1, 2] - positions[v0, 2]
                bx = positions[v2, 0] - positions[v0, 0]
                by = positions[v2, 1] - positions[v0, 1]
                bz = positions[v2, 2] - positions[v0, 2]
                normal[row, 0] = ay * bz - az * by
                normal[row, 1] = az * bx - ax * bz
                normal[row, 2] = ax * by - ay * bx
                offset[row] = _dot3(
                    normal[row, 0],
                    normal[row, 1],
                    normal[row, 2],
                    positions[v0, 0],
                    positions[v0, 1],
                    positions[v0, 2],
                )
                for x in range(3):
                    magnitude[row, x] = np.abs(normal[row, x])
                total[row] = (magnitude[row, 0] + magnitude[row, 1]) + magnitude[row, 2]
    levels = len(level_start) - 1
    n_items = len(item_order)
    stack_level = np.empty(2 * levels + 2, dtype=np.int64)  # a walk holds <= 2 per level
    stack_node = np.empty(2 * levels + 2, dtype=np.int64)
    # each fill against the mesh: in rounds of growing size, largest faces first
    for f in range(c):
        start, chunk = 0, first_round
        while start < q and not hit[f]:
            stop = min(start + chunk, q)
            for s in range(start, stop):
                j = order[f, s]
                row = f * q + j
                mine = fills[f, j]
                if use_scan:
                    candidates += len(scanned)
                    for t in range(len(scanned)):
                        face = scanned[t]
                        if not _overlap(low, high, row, item_low, item_high, t):
                            continue
                        if not _in_fill_box(positions, faces[face], lo[f], hi[f]):
                            continue
                        answer = _pair_crosses(positions, mine, faces[face], epsilon)
                        if answer >= 0:
                            tested += 1
                            if answer == 1:
                                hit[f] = True
                    continue
                if levels == 0:
                    continue
                # depth-first walk from the root
                top = 0
                stack_level[0] = 0
                stack_node[0] = 0
                while top >= 0:
                    depth, node = stack_level[top], stack_node[top]
                    top -= 1
                    at = level_start[depth] + node
                    candidates += 1
                    if not _overlap(low, high, row, node_low, node_high, at):
                        continue
                    if not _reaches(
                        normal,
                        offset,
                        magnitude,
                        total,
                        row,
                        node_centre,
                        node_half,
                        node_extent,
                        at,
                        plane_rtol,
                    ):
                        continue
                    if depth + 1 < levels:
                        width = level_start[depth + 2] - level_start[depth + 1]
                        for child in (2 * node + 1, 2 * node):  # popped in order
                            if child < width:
                                top += 1
                                stack_level[top] = depth + 1
                                stack_node[top] = child
                        continue
                    first = node * leaf_size
                    last = min(first + leaf_size, n_items)
                    for slot in range(first, last):
                        item = item_order[slot]
                        candidates += 1
                        if not _overlap(low, high, row, item_low, item_high, item):
                            continue
                        if not _reaches(
                            normal,
                            offset,
                            magnitude,
                            total,
                            row,
                            item_centre,
                            item_half,
                            item_extent,
                            item,
                            plane_rtol,
                        ):
                            continue
                        face = item_face[item]
                        if not _in_fill_box(positions, faces[face], lo[f], hi[f]):
                            continue
                        answer = _pair_crosses(positions, mine, faces[face], epsilon)
                        if answer >= 0:
                            tested += 1
                            if answer == 1:
                                hit[f] = True
            start, chunk = stop, 2 * chunk
    return hit, candidates, tested


# --- the face tree of a repair round -------------------------------------------------------


@njit(cache=_CACHE)
def faces_in_boxes(
    positions: np.ndarray,
    faces: np.ndarray,
    by_x: np.ndarray,
    first: np.ndarray,
    last: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
) -> np.ndarray:
    """Increasing indices of the faces with a vertex in one of the boxes ``low, high``
    ``(l, 3)``; box ``b`` is tested on the vertices ``by_x[first[b]:last[b]]`` (its slab
    along x) only (:func:`fourdface.mesh.intersect._faces_in_regions`)."""
    inside = np.zeros(len(positions), dtype=np.bool_)
    for b in range(len(low)):
        for s in range(first[b], last[b]):
            v = by_x[s]
            if (
                positions[v, 0] >= low[b, 0]
                and positions[v, 0] <= high[b, 0]
                and positions[v, 1] >= low[b, 1]
                and positions[v, 1] <= high[b, 1]
                and positions[v, 2] >= low[b, 2]
                and positions[v, 2] <= high[b, 2]
            ):
                inside[v] = True
    count = 0
    for f in range(len(faces)):
        if inside[faces[f, 0]] or inside[faces[f, 1]] or inside[faces[f, 2]]:
            count += 1
    out = np.empty(count, dtype=np.int64)
    count = 0
    for f in range(len(faces)):
        if inside[faces[f, 0]] or inside[faces[f, 1]] or inside[faces[f, 2]]:
            out[count] = f
            count += 1
    return out


@njit(cache=_CACHE)
def face_boxes(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(f, 3)`` lower and upper corners of the faces' boxes
    (:func:`fourdface.mesh.intersect.corners_box`)."""
    low = np.empty((len(faces), 3))
    high = np.empty((len(faces), 3))
    for f in range(len(faces)):
        a, b, c = faces[f, 0], faces[f, 1], faces[f, 2]
        for x in range(3):
            low[f, x] = min(min(positions[a, x], positions[b, x]), positions[c, x])
            high[f, x] = max(max(positions[a, x], positions[b, x]), positions[c, x])
    return low, high


@njit(cache=_CACHE)
def box_shapes(low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres, half sizes and extents of boxes (:func:`fourdface.mesh.boxtree._shape`:
    the same operations)."""
    n = len(low)
    centre = np.empty((n, 3))
    half = np.empty((n, 3))
    extent = np.empty(n)
    for i in range(n):
        top_centre, top_half = 0.0, 0.0
        for x in range(3):
            centre[i, x] = 0.5 * (low[i, x] + high[i, x])
            half[i, x] = 0.5 * (high[i, x] - low[i, x])
            a = np.abs(centre[i, x])
            if x == 0 or a > top_centre:
                top_centre = a
            if x == 0 or half[i, x] > top_half:
                top_half = half[i, x]
        extent[i] = top_centre + top_half
    return centre, half, extent


@njit(cache=_CACHE)
def tree_levels(
    low: np.ndarray, high: np.ndarray, order: np.ndarray, leaf_size: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The node boxes of a :class:`~fourdface.mesh.boxtree.BoxTree`, leaves first, every
    level in one array: leaf ``j`` bounds items ``order[j leaf_size:(j + 1) leaf_size]``,
    node ``j`` of a level above bounds nodes ``2 j`` and ``2 j + 1`` of the level below.

    Returns
    -------
    node_low, node_high
        ``(N, 3)`` the levels one after the other, leaves first.
    level_start
        ``(L + 1,)`` first row of each level (leaves first) and the total.
    """
    n = len(order)
    leaves = (n + leaf_size - 1) // leaf_size
    total, width, levels = 0, leaves, 0
    while True:
        total += width
        levels += 1
        if width <= 1:
            break
        width = (width + 1) // 2
    node_low = np.empty((total, 3))
    node_high = np.empty((total, 3))
    level_start = np.empty(levels + 1, dtype=np.int64)
    level_start[0] = 0
    for j in range(leaves):
        for x in range(3):
            item = order[j * leaf_size]
            lo, hi = low[item, x], high[item, x]
            for s in range(j * leaf_size + 1, min((j + 1) * leaf_size, n)):
                item = order[s]
                lo = min(lo, low[item, x])
                hi = max(hi, high[item, x])
            node_low[j, x] = lo
            node_high[j, x] = hi
    start, width = 0, leaves
    for level in range(1, levels):
        above = start + width
        level_start[level] = above
        parents = (width + 1) // 2
        for j in range(parents):
            a = start + 2 * j
            for x in range(3):
                if 2 * j + 1 < width:
                    b = a + 1
                    node_low[above + j, x] = min(node_low[a, x], node_low[b, x])
                    node_high[above + j, x] = max(node_high[a, x], node_high[b, x])
                else:  # the odd node pairs with an empty box
                    node_low[above + j, x] = min(node_low[a, x], np.inf)
                    node_high[above + j, x] = max(node_high[a, x], -np.inf)
        start, width = above, parents
    level_start[levels] = total
    return node_low, node_high, level_start
