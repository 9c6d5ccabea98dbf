"""The fast paths of the hole fills give what the direct computations give (issue #36).

Cleaning must stay byte-identical when its repairs get faster; these check the pieces
against the straightforward computations they replace.
"""

from __future__ import annotations

import numpy as np
from mesh_cases import grid

from fourdface.mesh.geometry import vertex_components
from fourdface.mesh.holes import _gap_areas, boundary_components
from fourdface.mesh.intersect import FaceIndex, fills_intersect, loop_regions
from fourdface.mesh.topology import ZERO_AREA_RTOL


def test_boundary_components_are_the_full_graph_labels() -> None:
    rng = np.random.default_rng(0)
    for _ in range(300):
        n = int(rng.integers(3, 50))
        half_edges = rng.integers(0, n, size=(int(rng.integers(1, 30)), 2))
        expected = vertex_components(half_edges, n)[half_edges[:, 0]]
        got = boundary_components(half_edges, n)
        assert got.dtype == expected.dtype
        np.testing.assert_array_equal(got, expected)


def test_gap_areas_are_the_areas_of_every_triple() -> None:
    rng = np.random.default_rng(1)
    for k in (3, 4, 9, 40):
        points = rng.normal(size=(k, 3)) * 20.0
        points[2 % k] = 0.5 * (points[0] + points[1])  # a zero-area triangle
        areas, start = _gap_areas(points)
        for gap in range(2, k):
            i = np.arange(k - gap)
            m = i[:, None] + np.arange(1, gap)
            j = np.broadcast_to((i + gap)[:, None], m.shape)
            d_m, d_j = points[m] - points[i][:, None], points[j] - points[i][:, None]
            doubled = np.linalg.norm(np.cross(d_m, d_j), axis=2)
            longest = np.maximum(
                np.maximum(np.sum(d_m**2, axis=2), np.sum(d_j**2, axis=2)),
                np.sum((points[j] - points[m]) ** 2, axis=2),
            )
            expected = np.where(doubled <= ZERO_AREA_RTOL * longest, np.inf, 0.5 * doubled)
            block = areas[start[gap] : start[gap + 1]].reshape(k - gap, gap - 1)
            np.testing.assert_array_equal(block, expected)


def test_tree_of_the_loops_regions_answers_as_the_whole_mesh_tree() -> None:
    vertices, faces = grid(30)
    rng = np.random.default_rng(2)
    vertices = vertices.astype(float)
    vertices[:, 2] = rng.normal(scale=0.8, size=len(vertices))
    loops, fills = [], []
    for _ in range(12):  # fans over vertices of a 6 x 6 window: some cross the bumpy grid
        x0, y0 = rng.integers(0, 24, size=2)
        window = ((vertices[:, 0] >= x0) & (vertices[:, 0] < x0 + 6)) & (
            (vertices[:, 1] >= y0) & (vertices[:, 1] < y0 + 6)
        )
        loop = rng.choice(np.flatnonzero(window), size=int(rng.integers(4, 9)), replace=False)
        loops.append(loop)
        fills.append(np.stack([np.full(len(loop) - 2, loop[0]), loop[2:], loop[1:-1]], axis=1))
    for loop, fill in zip(loops, fills, strict=True):
        regions = loop_regions(vertices, [loop])
        whole = FaceIndex(vertices, faces, scan_tests=0)
        near = FaceIndex(vertices, faces, scan_tests=0, regions=regions)
        expected = fills_intersect(vertices, faces, fill[None], whole)
        assert fills_intersect(vertices, faces, fill[None], near).tolist() == expected.tolist()
        assert near.tested == whole.tested
        assert near.tree is not None and len(near.tree.order) < len(faces)
    assert any(
        fills_intersect(vertices, faces, f[None], FaceIndex(vertices, faces))[0] for f in fills
    )
