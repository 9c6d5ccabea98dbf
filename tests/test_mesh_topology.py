"""Topological counts (``fourdface inspect``) on hand-made meshes and synthetic frames, and
the geometry and connectivity of :mod:`fourdface.mesh.geometry`."""

from __future__ import annotations

import numpy as np
import pytest
from mesh_cases import capture, grid, vid, without_faces_at

from fourdface.errors import CaptureFormatError
from fourdface.mesh.geometry import (
    MeshTopology,
    boundary_edges,
    doubled_areas,
    edge_adjacency,
    edge_length_graph,
    face_components,
    face_cross,
    face_normals,
    triangle_cross,
    triangle_doubled_areas,
    triangle_edges,
    triangle_normals,
    uv_to_pixel,
    vertex_adjacency,
    vertex_components,
    vertex_normals,
    vertex_sharing,
)
from fourdface.mesh.surface import cleaned_frame_maps, scan_triangles
from fourdface.mesh.topology import count_topology


def test_clean_grid_counts() -> None:
    vertices, faces = grid()
    counts = count_topology(capture(vertices, faces)).to_dict()
    assert counts == {
        "vertices": 81,
        "unique_positions": 81,
        "duplicate_vertices": 0,
        "faces": 128,
        "components": 1,
        "face_components": 1,
        "isolated_vertices": 0,
        "non_manifold_edges": 0,
        "non_manifold_vertices": 0,
        "boundary_loops": 1,
        "degenerate_faces": 0,
        "duplicate_faces": 0,
    }


def test_every_issue_is_counted() -> None:
    vertices, faces = grid()
    tip = len(vertices)  # a fin on edge (4,4)-(5,4): 3 faces on an edge
    a, b = vid(4, 4), vid(5, 4)
    extra_v = [vertices[a] + [0.5, 0, 1], [40.0, 40, 40], vertices[vid(1, 1)]]
    faces = without_faces_at(faces, vid(2, 6))  # a regular hole
    fin = [(b, a, tip)]
    repeated = [(vid(6, 6), vid(7, 7), vid(7, 7))]
    duplicate = [tuple(np.roll(faces[0], 1))]
    seam = [(tip + 2, vid(2, 1), vid(2, 2))]  # uses a duplicate v line of (1, 1)
    all_faces = np.concatenate([faces, fin, repeated, duplicate, seam])
    counts = count_topology(capture(np.concatenate([vertices, extra_v]), all_faces))
    assert counts.non_manifold_edges == 1
    assert counts.isolated_vertices == 2  # the floating v line and the hole's centre
    assert counts.duplicate_vertices == 1
    assert counts.degenerate_faces == 1
    assert counts.duplicate_faces == 2  # the rotated copy and the seam copy of (1,1)-(2,1)-(2,2)
    assert counts.boundary_loops == 3  # outer, hole, and the fin's open sides
    assert counts.components == 1


def test_bowtie_and_pinched_hole_are_non_manifold_vertices() -> None:
    vertices, faces = grid()
    pinched = without_faces_at(faces, vid(2, 2), vid(4, 2))  # common neighbour (3, 2)
    counts = count_topology(capture(vertices, pinched))
    assert counts.non_manifold_vertices == 1
    assert counts.boundary_loops == 2  # outer + the pinched pair, counted once
    v = vid(5, 5)
    ring = faces[np.isin(faces, v).any(axis=1)]
    keep = ring[[0, 3]] if len(ring) == 6 else ring[:1]
    bowtie = np.concatenate([without_faces_at(faces, v), keep])
    assert count_topology(capture(vertices, bowtie)).non_manifold_vertices >= 1


# --- mesh.geometry: normals, edges, adjacency, components ----------------------------------

OCTAHEDRON = (
    np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float),
    np.array(
        [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
    ),
)


def test_normals_of_a_closed_surface_point_outwards() -> None:
    vertices, faces = OCTAHEDRON
    np.testing.assert_allclose(vertex_normals(vertices, faces), vertices, atol=1e-12)
    centroids = vertices[faces].mean(axis=1)
    normals = face_normals(vertices, faces)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert (np.sum(normals * centroids, axis=1) > 0).all()
    np.testing.assert_allclose(doubled_areas(vertices, faces), np.sqrt(3.0))


def test_vertex_normals_sum_corner_by_corner_and_leave_unused_vertices_zero() -> None:
    vertices, faces = grid(5)
    vertices = np.vstack([vertices, [[50.0, 50.0, 50.0]]])  # a vertex no face uses
    rng = np.random.default_rng(3)
    vertices[:-1] += rng.normal(0.0, 0.3, (len(vertices) - 1, 3))
    corners = vertices[faces]
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    total = np.zeros_like(vertices)
    for k in range(3):  # the documented order of the float sums, bit for bit
        np.add.at(total, faces[:, k], cross)
    expected = total / np.maximum(np.linalg.norm(total, axis=1, keepdims=True), 1e-12)
    assert np.array_equal(vertex_normals(vertices, faces), expected)
    assert (vertex_normals(vertices, faces)[-1] == 0).all()


def test_edges_sides_and_boundary_of_a_grid() -> None:
    vertices, faces = grid(4)  # 16 vertices, 18 triangles
    edges, side = triangle_edges(faces)
    assert len(edges) == 16 + 18 - 1  # Euler: V - E + F = 1 for a disk
    assert (edges[:, 0] < edges[:, 1]).all()
    assert np.array_equal(edges, np.unique(edges, axis=0))  # each once, lexicographic
    sides = np.sort(np.stack([faces, np.roll(faces, -1, axis=1)], axis=2), axis=2)
    assert np.array_equal(edges[side], sides)
    boundary = boundary_edges(faces)
    assert len(boundary) == 12  # the 4 x 4 grid's rim
    on_rim = (vertices[:, 0] % 3 == 0) | (vertices[:, 1] % 3 == 0)
    assert on_rim[boundary].all()
    assert len(boundary_edges(OCTAHEDRON[1])) == 0
    topology = MeshTopology(faces, len(vertices))
    assert np.array_equal(topology.edges, edges)
    assert np.array_equal(topology.edge_of_side, side)


def test_face_and_vertex_adjacency() -> None:
    vertices, faces = grid(3)  # 8 triangles
    shares_edge = edge_adjacency(faces).toarray()
    shares_vertex = vertex_sharing(faces, len(vertices)).toarray()
    for a in range(len(faces)):
        for b in range(len(faces)):
            common = len(set(faces[a]) & set(faces[b]))
            assert shares_edge[a, b] == (a != b and common == 2)
            assert shares_vertex[a, b] == common
    edges, _ = triangle_edges(faces)
    ring = vertex_adjacency(edges, len(vertices)).toarray()
    assert ring.sum() == 2 * len(edges) and np.array_equal(ring, ring.T)
    assert np.array_equal(
        vertex_adjacency(edges, len(vertices), itself=True).toarray(), ring + np.eye(9)
    )
    lengths = edge_length_graph(vertices, faces)
    a, b = edges[0]
    assert lengths[a, b] == lengths[b, a] == np.linalg.norm(vertices[a] - vertices[b])


def test_components_of_faces_and_vertices() -> None:
    # two triangles sharing only a vertex (a bowtie) and one apart
    faces = np.array([[0, 1, 2], [0, 3, 4], [5, 6, 7]])
    assert face_components(faces, 8).tolist() == [0, 1, 2]
    edges, _ = triangle_edges(faces)
    assert vertex_components(edges, 9).tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 2]


# --- mesh.surface: pixel centres in triangles, cleaned frames ------------------------------


def test_scan_triangles_finds_the_pixel_centres_inside_with_their_barycentrics() -> None:
    col = np.array([[0.2, 7.6, 0.2], [3.0, 3.0, 3.0]])  # a triangle and a degenerate one
    row = np.array([[0.4, 0.4, 5.9], [1.0, 2.0, 3.0]])
    t, pr, pc, bary = scan_triangles(col, row, 8, 1e-12)
    assert (t == 0).all()
    # every pixel centre of the grid in the triangle, each once
    r, c = np.mgrid[0:8, 0:8]
    inside = (c >= 0.2) & (r >= 0.4) & ((c - 0.2) / 7.4 + (r - 0.4) / 5.5 <= 1.0)
    assert sorted(zip(pr, pc, strict=True)) == sorted(zip(*np.nonzero(inside), strict=True))
    np.testing.assert_allclose(bary.sum(axis=1), 1.0)
    np.testing.assert_allclose(bary @ col[0], pc)
    np.testing.assert_allclose(bary @ row[0], pr)


def test_a_mesh_without_uv_or_utm_is_no_cleaned_frame(tmp_path) -> None:
    vertices, faces = grid(3)
    mesh = capture(vertices, faces)
    mesh.source = tmp_path / "frame_00000.obj"
    with pytest.raises(CaptureFormatError, match=r"frame_00000\.obj.*no UTM texture"):
        cleaned_frame_maps(mesh)
    mesh.texture = np.zeros((4, 4, 3), dtype=np.uint8)
    uv, texture = cleaned_frame_maps(mesh)
    assert uv.shape == (9, 2) and texture is mesh.texture
    mesh.face_texcoords = None
    with pytest.raises(CaptureFormatError, match=r"frame_00000\.obj.*one uv per vertex"):
        cleaned_frame_maps(mesh)


@pytest.mark.parametrize("offset", [0, 70_000])
def test_topology_edges_sides_and_fans_whatever_the_vertex_count(offset: int) -> None:
    """The edge table is the same with few vertices (two 16-bit radix sorts) and many
    (one sort of 64-bit keys): sorted unique edges, each side's edge, faces per edge, and
    each edge's faces chained by pairs; fans count a bowtie and a fin's vertices."""
    _, faces = grid(5)
    bowtie = np.array([[24, 25, 26], [24, 27, 28]])  # at the grid's corner 24 only
    fin = np.array([[0, 1, 29]])  # a third face on edge 0-1
    f = np.concatenate([faces, bowtie, fin]) + offset
    n = 30 + offset
    topology = MeshTopology(f, n)
    sides = np.sort(np.stack([f, f[:, [1, 2, 0]]], axis=2).reshape(-1, 2), axis=1)
    edges, inverse, counts = np.unique(sides, axis=0, return_inverse=True, return_counts=True)
    np.testing.assert_array_equal(topology.edges, edges)
    np.testing.assert_array_equal(topology.edge_of_side.ravel(), inverse.ravel())
    np.testing.assert_array_equal(topology.edge_face_count, counts)
    a, b = topology.pair_sides
    side_edge = topology.edge_of_side.ravel()
    np.testing.assert_array_equal(side_edge[a], side_edge[b])
    assert len(a) == np.sum(counts - 1)
    fans = topology.fan_count()
    assert fans.shape == (n,) and fans[offset + 24] == 3  # the grid's and two triangles
    assert np.all(np.delete(fans, [offset + 24])[offset:] <= 1)
    count, fan_of_corner = topology.corner_fans()
    assert fan_of_corner.shape == (3 * len(f),) and count == fans.sum()
    at_24 = np.flatnonzero(f.ravel() == offset + 24)
    groups = [at_24[fan_of_corner[at_24] == k] // 3 for k in np.unique(fan_of_corner[at_24])]
    grid_faces = np.flatnonzero((f[: len(faces)] == offset + 24).any(axis=1))
    assert [g.tolist() for g in groups] == [grid_faces.tolist(), [len(faces)], [len(faces) + 1]]
    first_corner = [np.flatnonzero(fan_of_corner == k)[0] for k in range(count)]
    assert first_corner == sorted(first_corner)  # fans numbered by their lowest corner


def test_triangle_helpers_are_the_face_helpers_on_corners() -> None:
    """Normals and areas from ``triangles (m, 3, 3)`` equal, bit for bit, those from
    vertices and faces (one cross product, ``(c1 - c0) x (c2 - c0)``)."""
    vertices, faces = grid(5)
    vertices = vertices + np.random.default_rng(0).normal(0.0, 0.1, vertices.shape)
    triangles = vertices[faces]
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    assert np.array_equal(triangle_cross(triangles), np.cross(b - a, c - a))
    assert np.array_equal(triangle_cross(triangles), face_cross(vertices, faces))
    assert np.array_equal(triangle_doubled_areas(triangles), doubled_areas(vertices, faces))
    assert np.array_equal(triangle_normals(triangles), face_normals(vertices, faces))
    assert np.array_equal(triangle_cross(triangles[:1])[0], np.cross(b[0] - a[0], c[0] - a[0]))


def test_uv_to_pixel_puts_v_up_at_row_zero() -> None:
    xy = uv_to_pixel(np.array([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]]), (40, 80, 3))
    assert xy.tolist() == [[-0.5, -0.5], [79.5, 39.5], [39.5, 19.5]]
