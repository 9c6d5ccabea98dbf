"""Hole filling (thesis 4.4.5, min-area 4.1.4), self-intersection and new-face uv (4.4.6)."""

from __future__ import annotations

import numpy as np
import pytest
from mesh_cases import capture

from fourdface.mesh.holes import (
    anchor_vertex_fill,
    choose_new_face_uv,
    fill_hole,
    min_area_fill,
    scale_to_perimeter,
    trace_loop,
    uv_perimeter,
)
from fourdface.mesh.intersect import fills_intersect, triangle_pairs_intersect
from fourdface.mesh.structures import KeptDuplicateStructures


def test_anchor_fan_uses_the_loop_vertices_only_and_reverses_loop_sides() -> None:
    loop = np.array([10, 11, 12, 13, 14])
    faces = anchor_vertex_fill(loop, 2)
    assert faces.tolist() == [[12, 14, 13], [12, 10, 14], [12, 11, 10]]
    sides = {(a, b) for f in faces.tolist() for a, b in zip(f, f[1:] + f[:1], strict=True)}
    loop_sides = set(zip(loop.tolist(), np.roll(loop, -1).tolist(), strict=True))
    assert {(b, a) for a, b in loop_sides} <= sides


def test_min_area_picks_the_smaller_diagonal_of_a_bent_quad() -> None:
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 1.5], [0, 1, 0]])
    faces = min_area_fill(np.arange(4), positions)
    assert sorted(map(sorted, faces.tolist())) == [[0, 1, 3], [1, 2, 3]]


def test_fill_rejects_a_fan_through_an_existing_edge() -> None:
    positions = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0.1], [1, 1, 0], [0, 1, 0.1]])
    loop = np.arange(5)
    # edge 0-2 exists elsewhere in the mesh: fans from 0 or 2 would duplicate it
    edge_keys = np.array([0 * 5 + 2])
    faces, _ = fill_hole(loop, positions, np.zeros((0, 3), np.int64), edge_keys)
    assert faces is not None and len(faces) == 3
    assert not any({0, 2} <= set(f) for f in faces.tolist())


def test_crossing_triangles_are_found_and_touching_ones_are_not() -> None:
    a = np.array([[[0.0, 0, 0], [2, 0, 0], [0, 2, 0]]])
    crossing = np.array([[[0.5, 0.5, -1], [0.5, 0.5, 1], [3, 3, 0]]])
    above = a + np.array([0.0, 0, 1])
    assert triangle_pairs_intersect(a, crossing).tolist() == [True]
    assert triangle_pairs_intersect(a, above).tolist() == [False]
    positions = np.concatenate([a[0], crossing[0]])
    fills = np.array([[[3, 4, 5]], [[2, 1, 5]]])
    assert fills_intersect(positions, np.array([[0, 1, 2]]), fills).tolist() == [True, False]


def test_trace_loop_follows_the_faces_sides() -> None:
    half_edges = np.array([[3, 1], [1, 7], [7, 3]])
    loop = trace_loop(half_edges[[2, 0, 1]])
    assert loop.tolist() in ([7, 3, 1], [3, 1, 7], [1, 7, 3])


def seam_structures(far_is_kept: bool) -> KeptDuplicateStructures:
    """Vertex 2 with two v lines: one uv next to vertices 0, 1, one in another view."""
    xyz = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0], [1, 1, 0]])
    near, far = [0.10, 0.12], [0.90, 0.95]
    uv = np.array([[0.10, 0.10], [0.12, 0.10], far if far_is_kept else near, near, [0.9, 0.9]])
    if not far_is_kept:
        uv[3] = far
    faces = np.array([[0, 1, 3], [1, 4, 2]])  # each line of vertex 2 used by one face
    return KeptDuplicateStructures.from_capture(capture(xyz, faces, uv))


@pytest.mark.parametrize("far_is_kept", [True, False])
def test_new_face_uv_takes_the_smallest_perimeter_combination(far_is_kept: bool) -> None:
    s = seam_structures(far_is_kept)
    uv, lines, scaled = choose_new_face_uv(s, np.array([[0, 1, 2]]), threshold=np.inf)
    assert np.allclose(uv[0, 2], [0.10, 0.12])
    assert lines[0, 2] == (3 if far_is_kept else 2)  # the v line that uv came from
    assert not scaled.any()


def test_over_threshold_uv_triangle_is_scaled_toward_the_other_corners() -> None:
    s = seam_structures(True)
    new = np.array([[0, 1, 3]])  # kept vertex 3 (v line 4) has one uv, in the far view
    before = np.array([[[0.10, 0.10], [0.12, 0.10], [0.9, 0.9]]])
    threshold = 0.1
    uv, _, scaled = choose_new_face_uv(s, new, threshold)
    assert scaled.tolist() == [True]
    assert np.allclose(uv[0, :2], before[0, :2])  # the two closest corners stay
    assert uv_perimeter(uv)[0] == pytest.approx(threshold, rel=1e-6)
    middle = before[0, :2].mean(axis=0)
    direction = before[0, 2] - middle
    moved = uv[0, 2] - middle
    cross = direction[0] * moved[1] - direction[1] * moved[0]
    assert abs(cross) < 1e-9 and np.dot(direction, moved) > 0


def test_scaling_stops_at_the_midpoint_when_the_short_side_is_too_long() -> None:
    uv = np.array([[[0.0, 0], [1, 0], [0.5, 5]]])
    out = scale_to_perimeter(uv, threshold=1.5)
    assert np.allclose(out[0, 2], [0.5, 0.0])
