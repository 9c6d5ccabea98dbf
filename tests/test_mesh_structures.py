"""Kept/duplicate structures (thesis 4.2): welding and the updating/shifting process."""

from __future__ import annotations

import numpy as np
from mesh_cases import capture, grid

from fourdface.mesh.geometry import MeshTopology
from fourdface.mesh.structures import KeptDuplicateStructures, weld_positions


def seam_mesh():
    """A grid whose right half repeats its v lines (a texture seam, second view's uv)."""
    vertices, faces = grid(5)
    n = len(vertices)
    right = vertices[:, 0] >= 2
    duplicate_of = np.flatnonzero(right)
    lines = np.concatenate([vertices, vertices[duplicate_of]])
    uv = np.concatenate([vertices[:, :2] / 100, vertices[duplicate_of, :2] / 100 + 0.5])
    line_of = np.arange(n)
    line_of[duplicate_of] = n + np.arange(len(duplicate_of))
    upper = vertices[faces].mean(axis=1)[:, 0] > 2.5
    faces = np.where(upper[:, None], line_of[faces], faces)
    return capture(lines, faces, uv), n, duplicate_of


def test_weld_keeps_first_instance_and_points_duplicates_to_it() -> None:
    mesh, n, duplicate_of = seam_mesh()
    s = KeptDuplicateStructures.from_capture(mesh)
    assert s.n_vertices == n
    assert np.array_equal(s.source_vertex, np.arange(n))
    assert np.array_equal(s.duplicate_vertex, duplicate_of)
    assert np.array_equal(s.duplicate_line, n + np.arange(len(duplicate_of)))
    assert np.array_equal(s.vertices[s.faces], mesh.vertices[mesh.faces])
    assert np.array_equal(s.corner_uv, mesh.corner_uv)
    assert np.array_equal(s.corner_line, mesh.faces)
    # a seam vertex used by both views has both uv options
    seam = int(duplicate_of[0])
    uv, lines = s.uv_options_of(seam)
    assert len(uv) == 2 and set(lines.tolist()) == {seam, n}


def test_weld_positions_treats_signed_zero_as_one_place() -> None:
    kept, source = weld_positions(np.array([[0.0, 1, 2], [-0.0, 1, 2], [3, 4, 5]]))
    assert kept.tolist() == [0, 0, 1] and source.tolist() == [0, 2]


def test_remove_updates_and_shifts_every_structure() -> None:
    mesh, n, _ = seam_mesh()
    s = KeptDuplicateStructures.from_capture(mesh)
    before_xyz = s.vertices[s.faces]
    drop = np.zeros(n, dtype=bool)
    drop[[3, 12, 20]] = True
    uses = drop[s.faces].any(axis=1)
    lines_before = s.corner_line[~uses]
    remap = s.remove(vertices=drop)
    assert s.n_vertices == n - 3
    assert (remap[drop] == -1).all() and np.array_equal(remap[~drop], np.arange(n - 3))
    assert np.array_equal(s.vertices[s.faces], before_xyz[~uses])
    assert np.array_equal(s.corner_line, lines_before)
    assert np.isin(s.duplicate_vertex, np.arange(s.n_vertices)).all()
    assert np.array_equal(s.vertices[s.duplicate_vertex], mesh.vertices[s.duplicate_line])
    assert np.array_equal(s.vertices[s.uv_owner], mesh.vertices[s.uv_line])
    assert np.all(np.diff(s.uv_owner) >= 0)


def assert_same_topology(a: MeshTopology, b: MeshTopology) -> None:
    assert a.n == b.n and np.array_equal(a.faces, b.faces)
    for name in ("edges", "edge_of_side", "edge_face_count"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for x, y in zip(a.pair_sides, b.pair_sides, strict=True):
        assert np.array_equal(x, y)


def test_topology_follows_removals_and_new_faces() -> None:
    """The carried topology is, array for array, a new build of the faces as they are,
    through removals of faces and of vertices, pending ones composed, appended faces
    (repeating old edges and adding a non-manifold one) and a flip."""
    mesh, *_ = seam_mesh()
    s = KeptDuplicateStructures.from_capture(mesh)
    rng = np.random.default_rng(3)
    assert_same_topology(s.topology(), MeshTopology(s.faces, s.n_vertices))
    for step in range(6):
        s.remove(faces=rng.random(len(s.faces)) < 0.1)
        if step % 2:  # two deletions before the next look
            s.remove(vertices=rng.random(s.n_vertices) < 0.05)
        new = s.faces[rng.integers(0, len(s.faces), 3)][:, ::-1]
        s.add_faces(new, np.zeros((3, 3, 2)), np.zeros((3, 3), dtype=np.int64))
        assert_same_topology(s.topology(), MeshTopology(s.faces, s.n_vertices))
    s.flip(rng.random(len(s.faces)) < 0.5)
    assert_same_topology(s.topology(), MeshTopology(s.faces, s.n_vertices))


def test_to_capture_round_trips_corner_uv() -> None:
    mesh, _, _ = seam_mesh()
    s = KeptDuplicateStructures.from_capture(mesh)
    out = s.to_capture()
    assert np.array_equal(out.corner_uv, mesh.corner_uv)
    assert np.array_equal(out.vertices[out.faces], mesh.vertices[mesh.faces])
