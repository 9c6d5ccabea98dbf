"""The compiled kernels of the cleaning give what the numpy code they replace gave.

Cleaning must stay byte-identical when its repairs get faster (issue #36): the fills'
self-intersection test (:mod:`fourdface.mesh._fill_kernel`) is checked against the
vectorised test it replaced (kept here as the reference), answers and work counts alike,
and the union-find components (:mod:`fourdface.mesh._graph_kernel`) against
:func:`scipy.sparse.csgraph.connected_components`.
"""

from __future__ import annotations

import numpy as np
from mesh_cases import grid
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from fourdface.mesh import _fill_kernel
from fourdface.mesh.geometry import MeshTopology, cross_rows, vertex_components
from fourdface.mesh.holes import anchor_vertex_fill
from fourdface.mesh.intersect import (
    FIRST_ROUND,
    SCAN_PAIRS,
    FaceIndex,
    _any_corner,
    _in_box,
    corners_box,
    fills_intersect,
    loop_regions,
    triangle_pairs_intersect,
)


def _reference_cross(positions, new_faces, i, others):
    mine = new_faces[i]
    shared = np.zeros(len(i), dtype=bool)
    for a in range(3):
        for b in range(3):
            shared |= mine[:, a] == others[:, b]
    crosses = ~shared
    tested = np.flatnonzero(crosses)
    crosses[tested] = triangle_pairs_intersect(
        positions[new_faces[i[tested]]], positions[others[tested]]
    )
    return crosses, len(tested)


def reference_fills_intersect(positions, faces, fills, index):
    """The vectorised ``fills_intersect`` of commit 29b44f6 (numpy only)."""
    c, q = fills.shape[:2]
    index.tests += c
    index.new_faces += c * q
    new_faces = fills.reshape(-1, 3)
    owner = np.repeat(np.arange(c), q)
    corners = positions[new_faces]
    side = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).reshape(c, -1)
    pad = side.max(axis=1)[:, None]
    low, high = corners.min(axis=1), corners.max(axis=1)
    lo = low.reshape(c, q, 3).min(axis=1) - pad
    hi = high.reshape(c, q, 3).max(axis=1) + pad
    hit = np.zeros(c, dtype=bool)
    fan = (fills == fills[:, :1, :1]).any(axis=2).all(axis=1)
    own = np.flatnonzero(~fan)
    box_low, box_high = low.reshape(c, q, 3)[own], high.reshape(c, q, 3)[own]
    overlap = np.all(
        (box_low[:, :, None] <= box_high[:, None]) & (box_low[:, None] <= box_high[:, :, None]),
        axis=3,
    )
    f, a, b = np.nonzero(overlap & np.triu(np.ones((q, q), dtype=bool), 1))
    a, b = own[f] * q + a, own[f] * q + b
    hit[owner[a[_reference_cross(positions, new_faces, a, new_faces[b])[0]]]] = True
    scanned = None
    if index.tree is None and index.tests <= index.scan_tests:
        inside = _in_box(positions, lo.min(axis=0), hi.max(axis=0))
        scanned = np.flatnonzero(_any_corner(inside, faces))
        if len(scanned) * len(new_faces) > SCAN_PAIRS:
            scanned = None
    if scanned is not None:
        near_low, near_high = corners_box(positions, faces[scanned])
    else:
        normal = cross_rows(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        offset = np.einsum("ij,ij->i", normal, corners[:, 0])
    size = (high - low).max(axis=1).reshape(c, q)
    order = np.argsort(-size, axis=1, kind="stable")
    start, chunk = 0, FIRST_ROUND
    while start < q:
        alive = np.flatnonzero(~hit)
        if not len(alive):
            break
        rows = (alive[:, None] * q + order[alive, start : start + chunk]).ravel()
        start, chunk = start + chunk, 2 * chunk
        if scanned is not None:
            index.candidates += len(scanned) * len(rows)
            overlap = np.all(
                (low[rows, None] <= near_high[None]) & (near_low[None] <= high[rows, None]),
                axis=2,
            )
            i, j = np.nonzero(overlap)
            i, j = rows[i], scanned[j]
        else:
            i, j = index.near(low[rows], high[rows], (normal[rows], offset[rows]))
            i = rows[i]
        near = positions[faces[j]]
        box = owner[i]
        keep = (
            _in_box(near[:, 0], lo[box], hi[box])
            | _in_box(near[:, 1], lo[box], hi[box])
            | _in_box(near[:, 2], lo[box], hi[box])
        )
        i, j = i[keep], j[keep]
        crosses, tested = _reference_cross(positions, new_faces, i, faces[j])
        index.tested += tested
        hit[owner[i[crosses]]] = True
    return hit


def test_kernel_sums_in_numpys_order() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(20000, 3)) * np.exp(rng.uniform(-30, 30, size=(20000, 1)))
    y = rng.normal(size=(20000, 3))
    norms = np.array([_fill_kernel._norm3(*row) for row in x[:2000].tolist()])
    np.testing.assert_array_equal(norms, np.linalg.norm(x[:2000], axis=1))
    dots = np.array([_fill_kernel._dot3(*a, *b) for a, b in zip(x[:2000], y[:2000], strict=True)])
    np.testing.assert_array_equal(dots, np.einsum("ij,ij->i", x[:2000], y[:2000]))


def _bumpy(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = grid(n)
    vertices = vertices.astype(float)
    vertices[:, 2] = rng.normal(scale=rng.choice([0.0, 0.1, 0.8, 2.0]), size=len(vertices))
    if rng.random() < 0.3:  # rounded: exact contacts and coplanar pairs
        vertices = np.round(vertices * 2.0) / 2.0
    return vertices, faces[rng.random(len(faces)) < 0.9]


def test_compiled_fill_test_answers_and_counts_as_the_vectorised_one() -> None:
    rng = np.random.default_rng(1)
    crossing = 0
    for _ in range(120):
        vertices, faces = _bumpy(rng, int(rng.integers(4, 20)))
        k = len(vertices)
        q = int(rng.integers(1, min(40, k - 3)))
        fills = []
        for _ in range(int(rng.integers(1, 6))):
            if rng.random() < 0.5:  # an anchor fan of a random loop
                loop = rng.choice(k, size=q + 2, replace=False)
                fills.append(anchor_vertex_fill(loop, int(rng.integers(q + 2))))
            else:  # random triangles
                fills.append(np.array([rng.choice(k, 3, replace=False) for _ in range(q)]))
        fills = np.stack(fills)
        regions = None
        if rng.random() < 0.5:
            regions = loop_regions(vertices, [np.unique(f) for f in fills])
        for scan_tests in (0, 16):
            expected = FaceIndex(vertices, faces, scan_tests=scan_tests, regions=regions)
            got = FaceIndex(vertices, faces, scan_tests=scan_tests, regions=regions)
            for _ in range(2):  # the second call with the tree the first built, if any
                want = reference_fills_intersect(vertices, faces, fills, expected)
                assert fills_intersect(vertices, faces, fills, got).tolist() == want.tolist()
                crossing += int(want.sum())
                for name in ("candidates", "tested", "tests", "new_faces"):
                    assert getattr(got, name) == getattr(expected, name), name
    assert crossing > 100


def test_union_find_components_are_scipys() -> None:
    rng = np.random.default_rng(2)
    for _ in range(300):
        n = int(rng.integers(3, 60))
        faces = np.array(
            [rng.choice(n, 3, replace=False) for _ in range(int(rng.integers(0, 120)))],
            dtype=np.int64,
        ).reshape(-1, 3)
        topology = MeshTopology(faces, n)
        count, label = topology.corner_fans()  # scipy over the corner graph
        vertex_of_fan = np.empty(count, dtype=np.int64)
        vertex_of_fan[label] = faces.ravel()
        fans = topology.fan_count()
        np.testing.assert_array_equal(fans, np.bincount(vertex_of_fan, minlength=n))
        assert fans.dtype == np.int64
        edges = topology.edges
        graph = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), (n, n))
        expected = connected_components(graph, directed=False)[1]
        got = vertex_components(edges, n)
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)
        a, b = topology.pair_sides
        m = len(faces)
        graph = sparse.coo_matrix((np.ones(len(a)), (a // 3, b // 3)), (m, m))
        np.testing.assert_array_equal(
            topology.face_components(), connected_components(graph, directed=False)[1]
        )


def test_independent_issues_are_the_greedy_choice_over_two_rings() -> None:
    from fourdface.mesh._graph_kernel import independent_issues
    from fourdface.mesh.geometry import vertex_adjacency

    rng = np.random.default_rng(3)
    for _ in range(200):
        vertices, faces = grid(int(rng.integers(3, 12)))
        faces = faces[rng.random(len(faces)) < 0.8]
        n = len(vertices)
        edges = MeshTopology(faces, n).edges
        width = int(rng.integers(1, 3))
        issues = [rng.choice(n, width, replace=False).tolist() for _ in range(rng.integers(1, 15))]
        ring = vertex_adjacency(edges, n, itself=True).tolil().rows
        claimed, expected = set(), []
        for issue in issues:  # the set-based reading of Repairer._independent
            near = {w for v in issue for u in ring[v] for w in ring[u]} | set(issue)
            if near & claimed:
                continue
            claimed |= near
            expected.append(issue)
        taken = independent_issues(edges, n, np.array(issues, dtype=np.int64))
        assert [i for i, t in zip(issues, taken, strict=True) if t] == expected
