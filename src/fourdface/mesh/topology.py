"""Fast topological counts of a triangle mesh, after welding its seam duplicates.

Conventions (those of :mod:`fourdface.synth.defects`, so a cleaner's counts can be held
against the defects injected): ``v`` lines with identical coordinates are one vertex; a
*degenerate* face has a repeated (welded) vertex index or zero area; a *duplicate* face has
the vertex set of an earlier face. Edges, non-manifold edges and vertices, components and
boundary loops are counted over the faces with three distinct vertices, duplicates set
aside. A *non-manifold vertex* has several fans (its faces, joined through the edges at
the vertex, fall into more than one group). An *isolated vertex* is a welded vertex no
face uses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import MeshTopology, doubled_areas, vertex_components
from fourdface.mesh.structures import weld_positions

__all__ = [
    "ZERO_AREA_RTOL",
    "MeshCounts",
    "MeshTopology",
    "count_topology",
    "degenerate_faces",
    "duplicate_faces",
    "repeated_index",
]

ZERO_AREA_RTOL = 1e-10
"""A face is of zero area when its doubled area is at most this times its longest edge
squared (collinear corners, up to rounding)."""


@dataclass(frozen=True)
class MeshCounts:
    """What ``fourdface inspect`` reports about a mesh (module conventions)."""

    vertices: int
    unique_positions: int
    duplicate_vertices: int
    faces: int
    components: int
    face_components: int
    isolated_vertices: int
    non_manifold_edges: int
    non_manifold_vertices: int
    boundary_loops: int
    degenerate_faces: int
    duplicate_faces: int

    def to_dict(self) -> dict[str, int]:
        """The counts by name."""
        return asdict(self)


def count_topology(mesh: CaptureMesh) -> MeshCounts:
    """Count vertices, faces, components and every mesh issue of a capture mesh.

    Parameters
    ----------
    mesh
        Any capture mesh; seam duplicates are welded by position first.

    Returns
    -------
    MeshCounts
    """
    kept_of_line, source = weld_positions(mesh.vertices)
    positions = mesh.vertices[source]
    faces = kept_of_line[mesh.faces]
    n = len(positions)
    repeated = repeated_index(faces)
    duplicate = duplicate_faces(faces, n) & ~repeated
    topology = MeshTopology(faces[~repeated & ~duplicate], n)
    used = np.zeros(n, dtype=bool)
    used[faces.ravel()] = True
    return MeshCounts(
        vertices=len(mesh.vertices),
        unique_positions=n,
        duplicate_vertices=len(mesh.vertices) - n,
        faces=len(mesh.faces),
        components=count_labels(topology.vertex_components()[topology.faces[:, 0]]),
        face_components=count_labels(topology.face_components()),
        isolated_vertices=int(np.count_nonzero(~used)),
        non_manifold_edges=int(np.count_nonzero(topology.edge_face_count > 2)),
        non_manifold_vertices=int(np.count_nonzero(topology.fan_count() > 1)),
        boundary_loops=boundary_loop_count(topology.edges[topology.edge_face_count == 1]),
        degenerate_faces=int(np.count_nonzero(degenerate_faces(positions, faces))),
        duplicate_faces=int(np.count_nonzero(duplicate)),
    )


def repeated_index(faces: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces using one vertex twice."""
    a, b, c = faces.T
    return (a == b) | (b == c) | (a == c)


def degenerate_faces(
    positions: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]
) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces with a repeated index or zero area (:data:`ZERO_AREA_RTOL`)."""
    corners = positions[faces]
    doubled_area = doubled_areas(positions, faces)
    longest = np.max(np.sum((corners - np.roll(corners, 1, axis=1)) ** 2, axis=2), axis=1)
    return repeated_index(faces) | (doubled_area <= ZERO_AREA_RTOL * longest)


def duplicate_faces(faces: npt.NDArray[np.int64], n: int) -> npt.NDArray[np.bool_]:
    """``(f,) bool``: faces with the vertex set of an earlier face (any orientation).

    ``n`` is the number of vertices (below 2**21, so that a vertex set is one int64).
    """
    corners = np.sort(faces, axis=1)
    keys = (corners[:, 0] * n + corners[:, 1]) * n + corners[:, 2]
    _, first = np.unique(keys, return_index=True)
    duplicate = np.ones(len(faces), dtype=bool)
    duplicate[first] = False
    return duplicate


def boundary_loop_count(boundary_edges: npt.NDArray[np.int64]) -> int:
    """Number of boundary loops: connected components of the boundary edges.

    Loops touching at a (pinched, non-manifold) vertex count as one.
    """
    if len(boundary_edges) == 0:
        return 0
    vertices, index = np.unique(boundary_edges, return_inverse=True)
    index = index.reshape(-1, 2)
    return count_labels(vertex_components(index, len(vertices)))


def count_labels(labels: npt.NDArray[np.int64]) -> int:
    """Number of distinct labels."""
    return int(np.unique(labels).size)
