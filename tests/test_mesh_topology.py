"""Topological counts (``fourdface inspect``) on hand-made meshes and synthetic frames."""

from __future__ import annotations

import numpy as np
from mesh_cases import capture, grid, vid, without_faces_at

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
