"""Identifying and filling holes (thesis 4.4) and the uv of the new faces (4.4.6).

Holes are found on the oriented boundary: the sides of faces that no other face shares.
Boundary edges joined through shared vertices form *boundary components*; a component
whose vertices all have two boundary edges is one closed loop, traced in order. The
thesis's hole cases map onto this as follows:

- regular holes (4.4.1): loops reached from the *neighbour list* (the vertices of removed
  elements that remain) are traced and filled;
- holes with faces (4.4.2): faces whose three vertices all lie on the hole are deleted
  before the hole is filled (:func:`faces_on_hole`);
- pinched holes (4.4.3): a hole vertex with more than two boundary edges is a
  non-manifold vertex joining two holes; it is removed like one (:func:`pinch_vertices`)
  and the merged hole is traced again;
- dangling boundaries: a hole vertex with one boundary edge (or any odd number) also lies
  on a non-manifold edge that a later repair round has not reached yet, so its hole is
  not a closed loop (a single boundary edge between two such vertices, a chain ending at
  one); it is removed like a pinch vertex (:func:`dangling_vertices`) and the merged hole
  is traced again. :func:`trace_loop` itself never fails: it returns None for anything
  but one closed loop;
- disconnected vertices (4.4.4): neighbour-list vertices that lie on the boundary but not
  on the hole are never part of it, because a hole is traced along boundary edges, not
  assembled from the neighbour list.

Holes are filled with existing vertices only: the *anchor vertex* fan (4.4.5) or a
minimum-area triangulation (dynamic programming, the thesis's future work 4.1.4). A fill
is valid when it adds no edge the mesh already has (which would make a non-manifold
edge), no zero-area face, and, when asked, no face crossing the mesh near the hole.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import numpy.typing as npt

from fourdface.mesh.geometry import cross_rows, vertex_components
from fourdface.mesh.intersect import FaceIndex, fills_intersect
from fourdface.mesh.structures import KeptDuplicateStructures
from fourdface.mesh.topology import ZERO_AREA_RTOL

HOLE_FILLING = ("anchor", "min_area")
"""Hole-filling methods: the thesis's anchor-vertex fan, or minimum-area triangulation."""
MIN_AREA_MAX_LOOP = 150
"""Longest loop (vertices) triangulated by minimum area; longer ones get anchor fans."""
_SCALE_STEPS = 60


def boundary_components(half_edges: npt.NDArray[np.int64], n: int) -> npt.NDArray[np.int64]:
    """``(b,)`` boundary component of each boundary half-edge ``(b, 2)`` (``n`` vertices).

    The labels of :func:`~fourdface.mesh.geometry.vertex_components` over all ``n``
    vertices (numbered in the order of each component's first vertex, every vertex off
    the boundary a component of its own), found on the boundary vertices alone: a
    component whose first vertex is the ``i``-th boundary vertex ``u[i]`` has below it the
    ``u[i] - i`` vertices off the boundary, each a component, and the boundary components
    found before it.
    """
    if len(half_edges) == 0:
        return vertex_components(half_edges, n)[:0]
    used, local = np.unique(half_edges, return_inverse=True)
    local = local.reshape(-1, 2)
    label = vertex_components(local, len(used))
    first = np.full(label.max() + 1, len(used))
    np.minimum.at(first, label, np.arange(len(used)))
    full = (used[first] - first + np.arange(len(first))).astype(label.dtype)
    return full[label[local[:, 0]]]


def pinch_vertices(half_edges: npt.NDArray[np.int64], n: int) -> npt.NDArray[np.int64]:
    """Vertices with more than two boundary edges among ``half_edges (b, 2)`` (4.4.3)."""
    degree = np.bincount(half_edges.ravel(), minlength=n)
    return np.flatnonzero(degree > 2)


def dangling_vertices(half_edges: npt.NDArray[np.int64], n: int) -> npt.NDArray[np.int64]:
    """Vertices with an odd number of boundary edges among ``half_edges (b, 2)``.

    The faces at a vertex use each of its edges twice in all, so an odd number of
    boundary edges means an odd number of edges with three or more faces there: the
    vertex is on a non-manifold edge, and its boundary is no closed loop.
    """
    degree = np.bincount(half_edges.ravel(), minlength=n)
    return np.flatnonzero(degree % 2 == 1)


def faces_on_hole(
    faces: npt.NDArray[np.int64], hole_vertices: npt.NDArray[np.bool_]
) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces whose three vertices all lie on a hole (4.4.2)."""
    return hole_vertices[faces[:, 0]] & hole_vertices[faces[:, 1]] & hole_vertices[faces[:, 2]]


def trace_loop(half_edges: npt.NDArray[np.int64]) -> npt.NDArray[np.int64] | None:
    """The vertices of one closed boundary loop in the direction of its half-edges.

    Parameters
    ----------
    half_edges
        ``(b, 2)`` the boundary sides of one component, every vertex on two of them.

    Returns
    -------
    numpy.ndarray or None
        ``(b,)`` loop vertices, each loop side ``l[i] -> l[i + 1]`` a side of a face
        (where the faces around the hole disagree, the majority's direction); None when
        the sides are not one closed loop (no side, a vertex on one side or on more than
        two, a repeated side, or several loops): such a boundary is not a hole to fill.
    """
    half_edges = np.asarray(half_edges, dtype=np.int64).reshape(-1, 2)
    if len(half_edges) < 3 or (half_edges[:, 0] == half_edges[:, 1]).any():
        return None
    _, degree = np.unique(half_edges.ravel(), return_counts=True)
    if (degree != 2).any():
        return None
    neighbours: dict[int, list[int]] = {}
    for a, b in half_edges.tolist():
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    start = int(half_edges[0, 0])
    loop, previous, current = [start], start, int(half_edges[0, 1])
    while current != start and len(loop) <= len(half_edges):
        loop.append(current)
        left, right = neighbours[current]
        previous, current = current, right if left == previous else left
    if current != start or len(loop) != len(half_edges):
        return None  # several loops, or sides repeated between two vertices
    loop_array = np.array(loop, dtype=np.int64)
    forward = set(zip(loop_array.tolist(), np.roll(loop_array, -1).tolist(), strict=True))
    agree = sum((a, b) in forward for a, b in half_edges.tolist())
    return loop_array if 2 * agree >= len(half_edges) else loop_array[::-1].copy()


def fill_hole(
    loop: npt.NDArray[np.int64],
    positions: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    edge_keys: npt.NDArray[np.int64],
    *,
    method: str = "anchor",
    reject_self_intersecting: bool = True,
    index: FaceIndex | None = None,
) -> tuple[npt.NDArray[np.int64] | None, str]:
    """Triangulate a hole with its own vertices, trying ``method`` and then the other.

    Parameters
    ----------
    loop
        ``(k,)`` ordered loop vertices (:func:`trace_loop`).
    positions
        ``(n, 3)`` vertex positions.
    faces
        ``(f, 3)`` the mesh's faces (for the self-intersection test).
    edge_keys
        Sorted keys ``min * n + max`` of the mesh's edges.
    method
        One of :data:`HOLE_FILLING`.
    reject_self_intersecting
        Reject fills whose new faces cross the mesh near the hole or each other.
    index
        A :class:`~fourdface.mesh.intersect.FaceIndex` of ``positions`` and ``faces``
        for the self-intersection tests (built here, once, when None and needed).

    Returns
    -------
    new_faces
        ``(k - 2, 3)`` faces oriented like the faces around the hole, or None when no
        valid fill was found.
    method
        The method that gave the fill, or ``"none"``.
    """
    return fill_holes(
        [loop],
        positions,
        faces,
        edge_keys,
        method=method,
        reject_self_intersecting=reject_self_intersecting,
        index=index,
    )[0]


def fill_holes(
    loops: list[npt.NDArray[np.int64]],
    positions: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    edge_keys: npt.NDArray[np.int64],
    *,
    method: str = "anchor",
    reject_self_intersecting: bool = True,
    index: FaceIndex | None = None,
) -> list[tuple[npt.NDArray[np.int64] | None, str]]:
    """:func:`fill_hole` of each of several holes, each tested against the mesh alone.

    Each hole's candidates are tried in the order of :func:`fill_hole`: ``method``'s
    first candidate alone (it usually passes), then its other candidates in one test,
    then the other method's. The holes are tested together, one such step of every hole
    not yet filled per :func:`~fourdface.mesh.intersect.fills_intersect` call (fills of
    similar size in one call), so a round of many small holes costs a few vectorised
    tests, not one per hole; each hole gets the fill :func:`fill_hole` gives it alone.

    Returns
    -------
    list
        ``(new_faces or None, method)`` per loop, as :func:`fill_hole`.
    """
    order = (method, *(m for m in HOLE_FILLING if m != method))
    results: list[tuple[npt.NDArray[np.int64] | None, str]] = [(None, "none")] * len(loops)
    steps = [_fill_steps(loop, positions, edge_keys, order) for loop in loops]
    pending = list(range(len(loops)))
    while pending:
        batch = []
        for hole in pending:
            step = next(steps[hole], None)
            if step is None:
                continue  # no candidate left: not filled
            if not reject_self_intersecting:
                results[hole] = (step[1][0], step[0])
            else:
                batch.append((hole, *step))
        if not batch:
            break
        if index is None:
            index = FaceIndex(positions, faces)
        crosses = _test_groups(positions, faces, [group for _, _, group in batch], index)
        pending = []
        for (hole, name, group), crossing in zip(batch, crosses, strict=True):
            if crossing.all():
                pending.append(hole)
            else:
                results[hole] = (group[int(np.argmin(crossing))], name)
    return results


def _fill_steps(
    loop: npt.NDArray[np.int64],
    positions: npt.NDArray[np.float64],
    edge_keys: npt.NDArray[np.int64],
    order: tuple[str, ...],
) -> Iterator[tuple[str, list[npt.NDArray[np.int64]]]]:
    """The groups of candidate fills of a hole, in the order they are tested: per method
    of ``order``, its first candidate, then the others (each method's candidates made
    only once the previous groups have failed)."""
    forbidden = _existing_diagonals(loop, edge_keys, len(positions))
    for name in order:
        if name == "anchor":
            candidates = _anchor_fills(loop, positions, forbidden)
        else:
            fill = min_area_fill(loop, positions, forbidden)
            candidates = [] if fill is None else [fill]
        for group in (candidates[:1], candidates[1:]):
            if group:
                yield name, group


def _test_groups(
    positions: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    groups: list[list[npt.NDArray[np.int64]]],
    index: FaceIndex,
) -> list[npt.NDArray[np.bool_]]:
    """``fills_intersect`` of every fill of ``groups`` (lists of ``(q, 3)`` fills),
    per group.

    While the index may still scan instead of building its tree (the first
    :data:`~fourdface.mesh.intersect.SCAN_TESTS` fills of a round), each group is one
    call, so each scan covers one hole's neighbourhood. Otherwise the tree is built and
    fills of up to twice each other's faces go in one call, the shorter padded with
    copies of their first face (which change no answer: a copy shares its vertices with
    the face it copies and crosses what it crosses).
    """
    fills = [fill for group in groups for fill in group]
    if index.tree is None and index.tests + len(fills) <= index.scan_tests:
        return [fills_intersect(positions, faces, np.stack(group), index) for group in groups]
    index.build()
    owner = np.repeat(np.arange(len(groups)), [len(group) for group in groups])
    size = np.array([len(fill) for fill in fills])
    bucket = np.ceil(np.log2(np.maximum(size, 1))).astype(np.int64)
    crosses = np.zeros(len(fills), dtype=bool)
    for b in np.unique(bucket).tolist():
        members = np.flatnonzero(bucket == b)
        width = int(size[members].max())
        stacked = np.stack(
            [
                np.concatenate([fills[m], np.repeat(fills[m][:1], width - size[m], axis=0)])
                for m in members.tolist()
            ]
        )
        crosses[members] = fills_intersect(positions, faces, stacked, index)
        index.new_faces -= width * len(members) - int(size[members].sum())  # the copies
    return [crosses[owner == g] for g in range(len(groups))]


def anchor_vertex_fill(loop: npt.NDArray[np.int64], anchor: int) -> npt.NDArray[np.int64]:
    """The anchor-vertex fan (4.4.5): every pair of loop vertices joined to the anchor.

    Parameters
    ----------
    loop
        ``(k,)`` ordered loop vertices.
    anchor
        Position of the anchor vertex in ``loop``.

    Returns
    -------
    numpy.ndarray
        ``(k - 2, 3)`` faces ``(anchor, l[i + 1], l[i])``.
    """
    ring = np.roll(loop, -anchor)
    return np.stack([np.full(len(ring) - 2, ring[0]), ring[2:], ring[1:-1]], axis=1)


def min_area_fill(
    loop: npt.NDArray[np.int64],
    positions: npt.NDArray[np.float64],
    forbidden: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.int64] | None:
    """Minimum-area triangulation of a loop by dynamic programming (Liepa's weight).

    Parameters
    ----------
    loop
        ``(k,)`` ordered loop vertices.
    positions
        ``(n, 3)`` vertex positions.
    forbidden
        ``(k, k) bool``: loop-vertex pairs that must not become an edge, or None.

    Returns
    -------
    numpy.ndarray or None
        ``(k - 2, 3)`` faces, or None when the loop is too long
        (:data:`MIN_AREA_MAX_LOOP`) or every triangulation uses a forbidden edge or a
        zero-area face.
    """
    k = len(loop)
    if k > MIN_AREA_MAX_LOOP:
        return None
    if forbidden is None:
        forbidden = np.zeros((k, k), dtype=bool)
    areas, start = _gap_areas(positions[loop])
    cost = np.full((k, k), np.inf)
    cost[np.arange(k - 1), np.arange(1, k)] = 0.0
    split = np.zeros((k, k), dtype=np.int64)
    for gap in range(2, k):
        i = np.arange(k - gap)
        j = i + gap
        m = i[:, None] + np.arange(1, gap)[None, :]
        area = areas[start[gap] : start[gap + 1]].reshape(k - gap, gap - 1)
        total = cost[i[:, None], m] + cost[m, j[:, None]] + area
        inner = (gap < k - 1) & forbidden[i, j]
        best = np.argmin(total, axis=1)
        cost[i, j] = np.where(inner, np.inf, total[np.arange(len(i)), best])
        split[i, j] = m[np.arange(len(i)), best]
    if not np.isfinite(cost[0, k - 1]):
        return None
    triangles, stack = [], [(0, k - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        m = int(split[i, j])
        triangles.append((loop[j], loop[m], loop[i]))
        stack += [(i, m), (m, j)]
    return np.array(triangles, dtype=np.int64)


MAX_ANCHOR_TRIES = 8
"""Anchor fans tried per hole (nearest the centroid first) before the other method: the
self-intersection test of each costs time, and a far anchor rarely gives a better fill."""


def _anchor_fills(
    loop: npt.NDArray[np.int64],
    positions: npt.NDArray[np.float64],
    forbidden: npt.NDArray[np.bool_],
) -> list[npt.NDArray[np.int64]]:
    """Up to :data:`MAX_ANCHOR_TRIES` valid anchor fans, the anchor nearest the hole
    centroid first."""
    centroid = positions[loop].mean(axis=0)
    order = np.argsort(np.linalg.norm(positions[loop] - centroid, axis=1), kind="stable")
    k = len(loop)
    others = (order[:, None] + np.arange(2, k - 1)) % k
    order = order[~forbidden[order[:, None], others].any(axis=1)]
    fills: list[npt.NDArray[np.int64]] = []
    for first in range(0, len(order), MAX_ANCHOR_TRIES):  # usually the first chunk has all
        fans = np.stack([anchor_vertex_fill(loop, a) for a in order[first:][:MAX_ANCHOR_TRIES]])
        fills += list(fans[~_zero_area(positions, fans)])
        if len(fills) >= MAX_ANCHOR_TRIES:
            return fills[:MAX_ANCHOR_TRIES]
    return fills


def _existing_diagonals(
    loop: npt.NDArray[np.int64], edge_keys: npt.NDArray[np.int64], n: int
) -> npt.NDArray[np.bool_]:
    """``(k, k) bool``: loop-vertex pairs already joined by a mesh edge (not loop sides)."""
    low = np.minimum(loop[:, None], loop[None, :])
    high = np.maximum(loop[:, None], loop[None, :])
    keys = low * np.int64(n) + high
    where = np.clip(np.searchsorted(edge_keys, keys), 0, max(len(edge_keys) - 1, 0))
    exists = edge_keys[where] == keys if len(edge_keys) else np.zeros(keys.shape, dtype=bool)
    k = len(loop)
    index = np.arange(k)
    side = np.abs(index[:, None] - index[None, :]) % (k - 1) <= 1
    return exists & ~side


def _gap_areas(
    points: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The areas the dynamic programme of :func:`min_area_fill` reads, and only those
    (a sixth of all the triples; before, all ``k³`` were computed): triangle
    ``(i, m, j)`` of loop points ``(k, 3)`` for ``i < m < j``, inf at zero area
    (:data:`~fourdface.mesh.topology.ZERO_AREA_RTOL`), ordered by the gap ``j - i``, then
    ``i``, then ``m``; ``start``: gap ``g``'s are ``areas[start[g]:start[g + 1]]``,
    a ``(k - g, g - 1)`` block.
    """
    k = len(points)
    gaps = np.arange(k + 1)
    count = np.where(gaps >= 2, (k - gaps) * (gaps - 1), 0)
    start = np.concatenate([[0], np.cumsum(count)])
    i = np.concatenate([np.repeat(np.arange(k - g), g - 1) for g in range(2, k)] or [[]])
    m = np.concatenate(
        [(np.arange(k - g)[:, None] + np.arange(1, g)).ravel() for g in range(2, k)] or [[]]
    )
    j = i + np.repeat(np.arange(2, k), count[2:k]) if k > 2 else i
    i, m, j = (np.asarray(x, dtype=np.int64) for x in (i, m, j))
    d = points[None, :, :] - points[:, None, :]  # d[a, b] = points[b] - points[a]
    sq = np.sum(d**2, axis=2).ravel()
    d = d.reshape(-1, 3)
    im, ij = i * k + m, i * k + j
    c = cross_rows(d[im], d[ij])
    doubled = np.sqrt(c[:, 0] * c[:, 0] + c[:, 1] * c[:, 1] + c[:, 2] * c[:, 2])
    longest = np.maximum(np.maximum(sq[im], sq[ij]), sq[m * k + j])
    return np.where(doubled <= ZERO_AREA_RTOL * longest, np.inf, 0.5 * doubled), start


def _zero_area(
    positions: npt.NDArray[np.float64], fills: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """``(c,) bool``: fill ``i`` of ``fills (c, q, 3)`` has a zero-area face
    (:data:`ZERO_AREA_RTOL`)."""
    c = positions[fills]
    doubled = np.linalg.norm(
        np.cross(c[..., 1, :] - c[..., 0, :], c[..., 2, :] - c[..., 0, :]), axis=-1
    )
    longest = np.max(np.sum((c - np.roll(c, 1, axis=-2)) ** 2, axis=-1), axis=-1)
    return np.any(doubled <= ZERO_AREA_RTOL * longest, axis=-1)


# --- 4.4.6: the uv of new faces ---------------------------------------------------------


def uv_perimeter(uv: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(...)`` perimeters of uv triangles ``(..., 3, 2)``."""
    return np.linalg.norm(uv - np.roll(uv, -1, axis=-2), axis=-1).sum(axis=-1)


def uv_perimeter_threshold(corner_uv: npt.NDArray[np.float64], scale: float) -> float:
    """The threshold ``t = mean uv-triangle perimeter x scale`` (4.6 step i)."""
    if len(corner_uv) == 0:
        return np.inf
    return float(np.mean(uv_perimeter(corner_uv)) * scale)


def choose_new_face_uv(
    structures: KeptDuplicateStructures,
    new_faces: npt.NDArray[np.int64],
    threshold: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
    """Atlas uv of new faces: the duplicate combination of least uv perimeter (4.4.6).

    For each corner the candidates are every atlas uv its kept vertex had (kept and
    duplicate ``v`` lines, up to 3 per vertex with three views: up to 27 combinations).
    Where even the best combination's perimeter exceeds ``threshold``, the corner
    farthest from the two closest corners is moved toward their midpoint until the
    perimeter equals the threshold (Fig. 4.19).

    Parameters
    ----------
    structures
        The kept/duplicate structures (for the uv options).
    new_faces
        ``(q, 3)`` kept-vertex indices.
    threshold
        uv perimeter threshold ``t``.

    Returns
    -------
    corner_uv
        ``(q, 3, 2)`` the chosen uv.
    corner_line
        ``(q, 3)`` the ``v`` line each chosen uv came from.
    scaled
        ``(q,) bool``: faces whose uv triangle was scaled to the threshold.
    """
    q = len(new_faces)
    s = structures
    # every corner's options (:meth:`KeptDuplicateStructures.uv_options_of`), padded
    corner = np.asarray(new_faces, dtype=np.int64).reshape(-1)
    first = np.searchsorted(s.uv_owner, corner)
    count = np.searchsorted(s.uv_owner, corner + 1) - first
    width = int(max(count.max(initial=1), 1))
    slot = first[:, None] + np.arange(width)
    valid = np.arange(width) < np.maximum(count, 1)[:, None]
    take = np.clip(slot, 0, max(len(s.uv_line) - 1, 0))
    option_uv = np.where(
        (count > 0)[:, None, None], s.uv_options[take] if len(s.uv_line) else 0.0, 0.0
    )
    option_line = np.where(
        (count > 0)[:, None],
        s.uv_line[take] if len(s.uv_line) else 0,
        s.source_vertex[corner][:, None],
    )
    option_uv = option_uv.reshape(q, 3, width, 2)
    option_line, valid = option_line.reshape(q, 3, width), valid.reshape(q, 3, width)
    # the combinations in the order of the per-face meshgrid ("ij"), the first least kept
    pick = np.stack(np.meshgrid(*[np.arange(width)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    corners = np.arange(3)
    uv = option_uv[:, corners, pick]  # (q, width**3, 3, 2)
    perimeter = uv_perimeter(uv)
    perimeter[~valid[:, corners, pick].all(axis=2)] = np.inf
    best = np.argmin(perimeter, axis=1)
    rows = np.arange(q)
    corner_uv = uv[rows, best]
    corner_line = option_line[rows[:, None], corners, pick[best]]
    scaled = uv_perimeter(corner_uv) > threshold
    corner_uv[scaled] = scale_to_perimeter(corner_uv[scaled], threshold)
    return corner_uv, corner_line, scaled


def scale_to_perimeter(uv: npt.NDArray[np.float64], threshold: float) -> npt.NDArray[np.float64]:
    """Move each triangle's outlying uv corner toward the other two (Fig. 4.19).

    Parameters
    ----------
    uv
        ``(q, 3, 2)`` uv triangles with perimeters above ``threshold``.
    threshold
        Target perimeter.

    Returns
    -------
    numpy.ndarray
        ``(q, 3, 2)``: the corner opposite the shortest side moved along the line to that
        side's midpoint, to where the perimeter equals ``threshold`` (to the midpoint
        itself when even that is too long).
    """
    uv = uv.copy()
    side = np.linalg.norm(uv - np.roll(uv, -1, axis=1), axis=2)  # side k: corner k to k+1
    shortest = np.argmin(side, axis=1)
    rows = np.arange(len(uv))
    a, b = uv[rows, shortest], uv[rows, (shortest + 1) % 3]
    outlier = (shortest + 2) % 3
    c, middle = uv[rows, outlier], 0.5 * (a + b)
    low, high = np.zeros(len(uv)), np.ones(len(uv))
    for _ in range(_SCALE_STEPS):
        s = 0.5 * (low + high)
        point = middle + s[:, None] * (c - middle)
        perimeter = (
            np.linalg.norm(a - b, axis=1)
            + np.linalg.norm(point - a, axis=1)
            + np.linalg.norm(point - b, axis=1)
        )
        over = perimeter > threshold
        high = np.where(over, s, high)
        low = np.where(over, low, s)
    uv[rows, outlier] = middle + low[:, None] * (c - middle)
    return uv
