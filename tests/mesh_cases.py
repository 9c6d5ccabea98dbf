"""Hand-made meshes shared by the mesh tests: a grid and the defects of thesis 4.3-4.4
(helpers only; no tests here)."""

from __future__ import annotations

import numpy as np

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.clean import CleanedFrame
from fourdface.mesh.topology import count_topology


def grid(size: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """A ``size x size`` vertex grid on a gentle dome (mm) and its triangles (up = +z).

    Vertex ``(i, j)`` (column i, row j) has index ``j * size + i``; each square is split by
    its (i, j)-(i+1, j+1) diagonal, so vertex (i, j) neighbours (i+-1, j), (i, j+-1),
    (i+1, j+1) and (i-1, j-1).
    """
    i, j = np.meshgrid(np.arange(size), np.arange(size))
    x, y = i.ravel().astype(float), j.ravel().astype(float)
    c = (size - 1) / 2
    z = 2.0 - 0.02 * ((x - c) ** 2 + (y - c) ** 2)
    vertices = np.stack([x, y, z], axis=1)
    faces = []
    for row in range(size - 1):
        for col in range(size - 1):
            a, b = row * size + col, row * size + col + 1
            d, e = a + size, b + size
            faces += [(a, b, e), (a, e, d)]
    return vertices, np.array(faces, dtype=np.int64)


def vid(i: int, j: int, size: int = 9) -> int:
    """Index of grid vertex (column i, row j)."""
    return j * size + i


def capture(vertices: np.ndarray, faces: np.ndarray, uv: np.ndarray | None = None) -> CaptureMesh:
    """A 3dMD-style mesh: one ``vt`` per ``v`` (by default the xy position / 100)."""
    vertices = np.asarray(vertices, dtype=float)
    uv = vertices[:, :2] / 100.0 if uv is None else uv
    return CaptureMesh(vertices, faces, texcoords=uv, face_texcoords=np.array(faces))


def without_faces_at(faces: np.ndarray, *vertices: int) -> np.ndarray:
    """The faces not using any of ``vertices``."""
    return faces[~np.isin(faces, vertices).any(axis=1)]


def assert_clean(result: CleanedFrame, mesh: CaptureMesh) -> dict[str, int]:
    """Check every promise of clean_frame; returns the cleaned mesh's counts."""
    counts = count_topology(result.to_capture()).to_dict()
    for kind in (
        "non_manifold_edges",
        "non_manifold_vertices",
        "isolated_vertices",
        "degenerate_faces",
        "duplicate_faces",
        "duplicate_vertices",
    ):
        assert counts[kind] == 0, (kind, counts, result.qc)
    assert counts["components"] == counts["face_components"] == 1, (counts, result.qc)
    # vertices: a subset of the input positions, exact, none added, none moved
    assert np.array_equal(result.vertices, mesh.vertices[result.source_vertex])
    assert len(np.unique(result.source_vertex)) == len(result.source_vertex)
    assert result.faces.min() >= 0 and result.faces.max() < len(result.vertices)
    # consistently oriented: every directed edge once
    directed = np.stack([result.faces, np.roll(result.faces, -1, axis=1)], axis=2).reshape(-1, 2)
    assert len(np.unique(directed, axis=0)) == len(directed)
    # original faces keep their corner uv (3dMD style: one vt per v line)
    if len(mesh.texcoords):
        old = ~result.new_face
        uv = mesh.texcoords[result.corner_source_vertex[old]]
        assert np.array_equal(result.atlas_corner_uv[old], uv)
    assert result.qc["converged"]
    return counts
