"""Fully automatic cleaning of one raw 3dMD/Di4D frame (thesis 4.1, 4.6).

The order of 4.6: weld duplicates into the kept/duplicate structures; delete degenerate
and duplicate faces; then, until no issue remains, delete small components and isolated
vertices, repair non-manifold edges (filling the holes they leave) and, once there are
none, non-manifold vertices (filling again). Cleaning never adds a vertex and never moves
one: the result's vertices are a subset of the input positions, and new faces use them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.holes import HOLE_FILLING, uv_perimeter_threshold
from fourdface.mesh.repair import Repairer
from fourdface.mesh.structures import KeptDuplicateStructures

MAX_ITERATIONS = 200
"""Repair iterations before cleaning gives up (``qc["converged"]`` is then False)."""

_REMOVALS = {
    "degenerate_faces_removed": "degenerate faces",
    "duplicate_faces_removed": "duplicate faces",
    "small_component_faces_removed": "faces of small components (4.3.1)",
    "non_manifold_edges_repaired": "non-manifold edges repaired (4.3.2)",
    "non_manifold_vertices_repaired": "non-manifold vertices repaired (4.3.3)",
    "pinched_hole_vertices_removed": "pinched hole vertices (4.4.3)",
    "dangling_hole_vertices_removed": "dangling hole vertices",
    "hole_faces_removed": "faces on holes (4.4.2)",
}


class CleaningError(CaptureFormatError):
    """A frame cannot be cleaned: no face survives the repairs of thesis 4.3-4.4.

    A :class:`~fourdface.errors.CaptureFormatError` (so also a
    :class:`~fourdface.errors.FourDFaceError` and a ``ValueError``): the message names the
    file (:attr:`CaptureMesh.source`) and says what removed the faces. A pipeline records
    the frame as failed and replaces it (thesis 4.7).
    """


@dataclass(eq=False)
class CleanedFrame:
    """A cleaned frame: one edge- and vertex-manifold, consistently oriented component.

    Attributes
    ----------
    vertices
        ``(k, 3) float64`` mm, distinct rows, each an input position.
    faces
        ``(f, 3) int64``.
    source_vertex
        ``(k,) int64``: the input ``v`` line each vertex came from (its first instance).
    atlas_corner_uv
        ``(f, 3, 2) float64``: multi-view atlas uv of each face corner (original faces keep
        theirs; new faces get the choice of 4.4.6).
    corner_source_vertex
        ``(f, 3) int64``: the input ``v`` line (kept or duplicate) whose uv each corner uses.
    new_face
        ``(f,) bool``: faces created by hole filling.
    qc
        Counts of everything removed and filled, by kind, and ``converged``; the time
        budget of the frame: CPU seconds per phase (``weld_and_face_checks_s``,
        ``repairs_s`` of which ``hole_fill_s`` triangulating and testing hole fills,
        ``largest_component_and_orientation_s``) and the work of the fills'
        self-intersection tests (``fill_tests``, ``fill_test_new_faces``,
        ``fill_test_candidate_pairs``,
        ``fill_test_pairs_tested``; see :class:`~fourdface.mesh.repair.Repairer`), so
        a slow frame says why.
    iterations
        Repair iterations run.
    seconds
        Wall-clock time of the cleaning.
    """

    vertices: npt.NDArray[np.float64]
    faces: npt.NDArray[np.int64]
    source_vertex: npt.NDArray[np.int64]
    atlas_corner_uv: npt.NDArray[np.float64]
    corner_source_vertex: npt.NDArray[np.int64]
    new_face: npt.NDArray[np.bool_]
    qc: dict[str, Any] = field(default_factory=dict)
    iterations: int = 0
    seconds: float = 0.0

    def to_capture(self, texture: npt.ArrayLike | None = None) -> CaptureMesh:
        """The cleaned mesh with its atlas corner uv, as a MeshLab-style capture mesh."""
        return CaptureMesh.from_corner_uv(
            self.vertices, self.faces, self.atlas_corner_uv, texture=texture, material="material0"
        )


def clean_frame(
    mesh: CaptureMesh,
    *,
    small_component_fraction: float = 0.05,
    uv_perimeter_threshold_scale: float = 10.0,
    hole_filling: str = "anchor",
    reject_self_intersecting_fills: bool = True,
    max_iterations: int = MAX_ITERATIONS,
) -> CleanedFrame:
    """Clean a raw capture frame (thesis 4.6 steps i-iv).

    Parameters
    ----------
    mesh
        The raw frame (3dMD or MeshLab style; without texture coordinates all uv are 0).
    small_component_fraction
        Components with fewer faces than this share of the largest are deleted (4.3.1).
    uv_perimeter_threshold_scale
        ``sv`` of 4.6 step i: new faces' uv perimeters are held below ``sv`` times the
        input's mean uv-triangle perimeter (4.4.6).
    hole_filling
        ``"anchor"`` (the anchor-vertex fan of 4.4.5) or ``"min_area"`` (minimum-area
        triangulation); the other is tried when the first gives no valid fill.
    reject_self_intersecting_fills
        Reject fills whose new faces cross the mesh near the hole; such a hole is left
        open and counted in ``qc["holes_left_open"]`` when no method gives a valid fill.
    max_iterations
        Bound on the repair iterations.

    Returns
    -------
    CleanedFrame

    Notes
    -----
    The result is the largest component (components joined through shared vertices):
    the one with the most faces; on a tie, the one of larger surface area; on a tie of
    both (two copies of one object), the one whose first vertex comes first in the file.
    ``qc["largest_component_ties"]`` counts the other components tied on faces (present
    only when there is a tie).

    Raises
    ------
    CleaningError
        No face survives cleaning (for example two objects joined at one vertex only, or
        single triangles meeting at corners: every face is on a repaired non-manifold
        vertex or on the hole it leaves).
    ValueError
        Unknown ``hole_filling``.
    """
    if hole_filling not in HOLE_FILLING:
        raise ValueError(f"hole_filling must be one of {HOLE_FILLING}, got {hole_filling!r}")
    start = time.perf_counter()
    clock = _PhaseClock()
    structures = KeptDuplicateStructures.from_capture(mesh)
    repairer = Repairer(
        structures,
        uv_threshold=uv_perimeter_threshold(structures.corner_uv, uv_perimeter_threshold_scale),
        small_component_fraction=small_component_fraction,
        hole_filling=hole_filling,
        reject_self_intersecting_fills=reject_self_intersecting_fills,
    )
    repairer.qc["duplicate_vertices_welded"] = len(mesh.vertices) - structures.n_vertices
    repairer.remove_degenerate_and_duplicate_faces()
    repairer.protect_original_boundaries(structures.topology())
    seconds = {"weld_and_face_checks_s": clock.lap()}
    iterations, converged = _repair_until_clean(repairer, max_iterations)
    seconds["repairs_s"] = clock.lap()
    if len(structures.faces) == 0:
        raise CleaningError(mesh.source, _nothing_left(mesh, repairer.qc))
    repairer.keep_largest_component(structures.topology())
    orientable = repairer.orient_consistently(structures.topology())
    seconds["largest_component_and_orientation_s"] = clock.lap()
    qc = dict(repairer.qc)
    qc.update(seconds)
    qc.update(
        converged=converged,
        orientable=orientable,
        vertices_in=len(mesh.vertices),
        vertices_out=structures.n_vertices,
        faces_in=len(mesh.faces),
        faces_out=len(structures.faces),
    )
    return CleanedFrame(
        vertices=structures.vertices,
        faces=structures.faces,
        source_vertex=structures.source_vertex,
        atlas_corner_uv=structures.corner_uv,
        corner_source_vertex=structures.corner_line,
        new_face=structures.new_face,
        qc=qc,
        iterations=iterations,
        seconds=time.perf_counter() - start,
    )


class _PhaseClock:
    """CPU seconds of the process between laps."""

    def __init__(self) -> None:
        self.last = time.process_time()

    def lap(self) -> float:
        """Seconds since construction or the previous lap."""
        now = time.process_time()
        seconds, self.last = now - self.last, now
        return seconds


def _repair_until_clean(repairer: Repairer, max_iterations: int) -> tuple[int, bool]:
    """Iterate the repairs of 4.6 iii-iv until no issue remains.

    Returns
    -------
    iterations
        Iterations run.
    converged
        Whether the last iteration found nothing to repair.
    """
    s = repairer.s
    for iteration in range(1, max_iterations + 1):
        repairer.remove_small_components_and_isolated_vertices(s.topology())
        topology = s.topology()
        if (topology.edge_face_count > 2).any():
            repairer.repair_non_manifold_edges(topology)
            continue
        fans = topology.fan_count()
        if (fans > 1).any():
            repairer.repair_non_manifold_vertices(topology, fans)
        else:
            return iteration, True
    return max_iterations, False


def _nothing_left(mesh: CaptureMesh, qc: dict[str, Any]) -> str:
    """Why no face survived: the input's size and the removals that took its faces."""
    steps = [f"{qc[key]} {what}" for key, what in _REMOVALS.items() if qc.get(key)]
    return (
        f"no face survives cleaning: all {len(mesh.faces)} faces were removed "
        f"({', '.join(steps) or 'nothing repaired'}); a mesh whose pieces meet only at "
        "single vertices or whose faces all lie on repaired issues cannot be cleaned"
    )
