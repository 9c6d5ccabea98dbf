"""The repair steps of the cleaning pipeline (thesis 4.3, 4.6 steps iii-iv).

:class:`Repairer` holds the kept/duplicate structures of one frame and applies the steps;
every deletion is one updating and shifting process over all structures. Holes are filled
only where a repair made them: boundary components that reach the neighbour list of the
repair and share no edge with a *protected* boundary. Protected are the boundary
components present before any repair (after degenerate and duplicate faces are gone) that
are regular (every vertex on two boundary edges: eyes, mouth, nostrils, the capture's
edge), and the longest one in any case. Holes that were in the input but irregular
(pinched, or with an island of faces attached at one vertex) are filled once the repair of
their non-manifold vertex reaches them.
"""

from __future__ import annotations

import time
from collections import Counter

import numpy as np
import numpy.typing as npt
from scipy import sparse

from fourdface.mesh import _graph_kernel
from fourdface.mesh.geometry import MeshTopology, doubled_areas
from fourdface.mesh.holes import (
    boundary_components,
    choose_new_face_uv,
    dangling_vertices,
    faces_on_hole,
    fill_holes,
    pinch_vertices,
    trace_loop,
)
from fourdface.mesh.intersect import FaceIndex, loop_regions
from fourdface.mesh.structures import KeptDuplicateStructures
from fourdface.mesh.topology import degenerate_faces, duplicate_faces

MAX_FILL_ROUNDS = 20
"""Rounds of hole-issue fixing (4.4.2, 4.4.3) before the holes of one repair are filled."""


class Repairer:
    """Repair steps on one frame's kept/duplicate structures, counting what they do.

    Parameters
    ----------
    structures
        The frame's structures; modified in place.
    uv_threshold
        uv perimeter threshold for new faces (4.4.6).
    small_component_fraction
        Components with fewer faces than this share of the largest are removed.
    hole_filling
        ``"anchor"`` or ``"min_area"``: the method tried first.
    reject_self_intersecting_fills
        Reject fills whose faces cross the mesh near the hole.

    Attributes
    ----------
    qc
        Counts of everything removed and filled, by kind, and the work of the hole fills'
        self-intersection tests: ``fill_tests`` (fills tested), ``fill_test_new_faces``
        (their faces),
        ``fill_test_candidate_pairs`` (box pairs the face trees or scans compared, see
        :class:`~fourdface.mesh.intersect.FaceIndex`), ``fill_test_pairs_tested``
        (triangle pairs given to the exact test) and ``hole_fill_s`` (CPU seconds
        triangulating holes and testing the fills).
    """

    def __init__(
        self,
        structures: KeptDuplicateStructures,
        *,
        uv_threshold: float,
        small_component_fraction: float,
        hole_filling: str,
        reject_self_intersecting_fills: bool,
    ) -> None:
        self.s = structures
        self.uv_threshold = uv_threshold
        self.small_component_fraction = small_component_fraction
        self.hole_filling = hole_filling
        self.reject_self_intersecting = reject_self_intersecting_fills
        self.qc: Counter[str] = Counter()
        self.protected = np.zeros(0, dtype=np.int64)
        """Sorted keys of protected boundary edges, in input ``v`` line numbers."""
        self.n_lines = np.int64(structures.source_vertex.max(initial=0) + 1)
        """The base of the edge keys: more than any ``v`` line the structures hold, now or
        after any deletion (a base from the lines left would change every key once the
        last line's vertex is deleted, and unprotect every boundary: issue #36)."""

    # --- simple removals (4.3.1 and the face checks) --------------------------------------

    def remove_degenerate_and_duplicate_faces(self) -> None:
        """Delete faces with a repeated vertex or zero area, then repeated vertex sets."""
        s = self.s
        degenerate = degenerate_faces(s.vertices, s.faces)
        self.qc["degenerate_faces_removed"] += int(degenerate.sum())
        s.remove(faces=degenerate)
        duplicate = duplicate_faces(s.faces, s.n_vertices)
        self.qc["duplicate_faces_removed"] += int(duplicate.sum())
        s.remove(faces=duplicate)

    def remove_small_components_and_isolated_vertices(self, topology: MeshTopology) -> bool:
        """Delete components smaller than the fraction of the largest, then unused vertices.

        Components are joined through shared vertices, as with the thesis's vertex-face
        adjacency (4.3.1): pieces touching the mesh at one vertex are non-manifold-vertex
        issues, repaired (and their holes filled) by 4.3.3.

        Parameters
        ----------
        topology
            The current mesh's topology.

        Returns
        -------
        bool
            Whether anything was deleted (``topology`` is then out of date).
        """
        s = self.s
        label = topology.vertex_components()[s.faces[:, 0]]
        size = np.bincount(label)
        small = (size > 0) & (size < self.small_component_fraction * size.max(initial=0))
        if small.any():
            self.qc["small_components_removed"] += int(small.sum())
            self.qc["small_component_faces_removed"] += int(size[small].sum())
            s.remove(faces=small[label])
        used = np.zeros(s.n_vertices, dtype=bool)
        used[s.faces.ravel()] = True
        self.qc["isolated_vertices_removed"] += int(np.count_nonzero(~used))
        s.remove(vertices=~used)
        return bool(small.any() or not used.all())

    def keep_largest_component(self, topology: MeshTopology) -> bool:
        """Delete every component but the largest (those the fraction left are counted).

        The largest has the most faces; on a tie, the larger surface area; on a tie of
        both, the smallest input ``v`` line (it comes first in the file). Ties on faces
        are counted in ``qc["largest_component_ties"]``.

        Returns
        -------
        bool
            Whether anything was deleted (``topology`` is then out of date).
        """
        s = self.s
        label = topology.vertex_components()[s.faces[:, 0]]
        size = np.bincount(label)
        if np.count_nonzero(size) < 2:
            return False
        largest = int(np.argmax(size))
        tied = np.flatnonzero(size == size[largest])
        if len(tied) > 1:
            self.qc["largest_component_ties"] += len(tied) - 1
            doubled = doubled_areas(s.vertices, s.faces)
            area = np.bincount(label, weights=doubled, minlength=len(size))[tied]
            first = np.full(len(size), np.iinfo(np.int64).max)
            np.minimum.at(first, label, s.source_vertex[s.faces].min(axis=1))
            # most area first, then the earliest v line (lexsort: last key is primary)
            largest = int(tied[np.lexsort((first[tied], -area))[0]])
        other = (size > 0) & (np.arange(len(size)) != largest)
        self.qc["large_components_removed"] += int(other.sum())
        s.remove(faces=other[label])
        used = np.zeros(s.n_vertices, dtype=bool)
        used[s.faces.ravel()] = True
        s.remove(vertices=~used)
        return True

    # --- protected boundaries -------------------------------------------------------------

    def protect_original_boundaries(self, topology: MeshTopology) -> None:
        """Record the regular boundary components before repairs, and the longest one.

        ``topology`` is the current mesh's.
        """
        s = self.s
        half_edges = topology.boundary_half_edges()
        if len(half_edges) == 0:
            return
        component = boundary_components(half_edges, s.n_vertices)
        degree = np.bincount(half_edges.ravel(), minlength=s.n_vertices)
        irregular = np.zeros(component.max() + 1, dtype=bool)
        np.logical_or.at(irregular, component, (degree[half_edges] != 2).any(axis=1))
        longest = np.argmax(np.bincount(component))
        keep = ~irregular[component] | (component == longest)
        self.protected = np.unique(self._line_keys(half_edges[keep]))
        self.qc["boundary_loops_protected"] = int(np.unique(component[keep]).size)

    def _line_keys(self, edges: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
        """Keys of undirected edges in input ``v`` line numbers (stable under shifting)."""
        lines = np.sort(self.s.source_vertex[edges], axis=1)
        return lines[:, 0] * self.n_lines + lines[:, 1]

    # --- non-manifold repairs (4.3.2-4.3.4) -----------------------------------------------

    def repair_non_manifold_edges(self, topology: MeshTopology) -> int:
        """Delete the vertices of non-manifold edges (and their faces), fill the holes.

        Issues whose neighbourhoods are apart are repaired together: that is the same as
        one at a time (4.3.4), as their holes cannot meet.

        Returns
        -------
        int
            Number of non-manifold edges repaired.
        """
        edges = topology.edges[topology.edge_face_count > 2]
        chosen = self._independent(edges.tolist(), topology)
        self.qc["non_manifold_edges_repaired"] += len(chosen)
        self._remove_and_fill(np.unique(np.array(chosen, dtype=np.int64)))
        return len(chosen)

    def repair_non_manifold_vertices(
        self, topology: MeshTopology, fans: npt.NDArray[np.int64]
    ) -> int:
        """Delete non-manifold vertices (with their faces), fill the holes (4.3.3).

        Parameters
        ----------
        topology
            The current mesh's topology.
        fans
            ``(k,)`` its :meth:`~fourdface.mesh.topology.MeshTopology.fan_count`.

        Returns
        -------
        int
            Number of non-manifold vertices repaired.
        """
        vertices = np.flatnonzero(fans > 1)
        chosen = self._independent([[v] for v in vertices.tolist()], topology)
        self.qc["non_manifold_vertices_repaired"] += len(chosen)
        self._remove_and_fill(np.array([v for (v,) in chosen], dtype=np.int64))
        return len(chosen)

    def _independent(self, issues: list[list[int]], topology: MeshTopology) -> list[list[int]]:
        """A subset of issues (vertex lists) whose two-ring neighbourhoods are disjoint:
        each in turn, taken when its neighbourhood meets none taken before (a compiled
        pass: :func:`fourdface.mesh._graph_kernel.independent_issues`)."""
        if not issues:
            return []
        taken = _graph_kernel.independent_issues(
            np.ascontiguousarray(topology.edges, dtype=np.int64),
            self.s.n_vertices,
            np.array(issues, dtype=np.int64).reshape(len(issues), -1),
        )
        return [issue for issue, take in zip(issues, taken.tolist(), strict=True) if take]

    def _remove_and_fill(self, vertices: npt.NDArray[np.int64]) -> None:
        """Delete vertices and their faces; fill the holes reached by the neighbour list."""
        touched = self._neighbour_list(vertices)
        remap = self.s.remove(vertices=vertices)
        self.fill_created_holes(_shift_mask(touched, remap, self.s.n_vertices))

    def _neighbour_list(self, vertices: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
        """``(k,) bool``: vertices of the faces at ``vertices`` (the neighbour list)."""
        s = self.s
        at = np.zeros(s.n_vertices, dtype=bool)
        at[vertices] = True
        touched = np.zeros(s.n_vertices, dtype=bool)
        faces = s.faces
        touched[faces[at[faces[:, 0]] | at[faces[:, 1]] | at[faces[:, 2]]].ravel()] = True
        return touched

    # --- holes (4.4) ----------------------------------------------------------------------

    def fill_created_holes(self, touched: npt.NDArray[np.bool_]) -> None:
        """Fix the hole issues of 4.4.2-4.4.3 around ``touched`` vertices, then fill.

        Vertices with more than two boundary edges (pinches) and with an odd number
        (dangling: on a non-manifold edge not repaired yet) are removed with their faces;
        faces with every vertex on the hole are deleted; what remains is closed loops.

        Parameters
        ----------
        touched
            ``(k,) bool``: the neighbour list of the removal that made the holes.
        """
        s = self.s
        for _ in range(MAX_FILL_ROUNDS):
            topology = s.topology()
            half_edges, component = self._created_holes(topology, touched)
            if len(half_edges) == 0:
                return
            pinch = pinch_vertices(half_edges, s.n_vertices)
            dangling = dangling_vertices(half_edges, s.n_vertices)
            on_hole = np.zeros(s.n_vertices, dtype=bool)
            on_hole[half_edges.ravel()] = True
            with_faces = faces_on_hole(s.faces, on_hole)
            if len(pinch):
                self.qc["pinched_hole_vertices_removed"] += len(pinch)
                touched |= self._neighbour_list(pinch)
                touched = _shift_mask(touched, s.remove(vertices=pinch), s.n_vertices)
            elif len(dangling):
                self.qc["dangling_hole_vertices_removed"] += len(dangling)
                touched |= self._neighbour_list(dangling)
                touched = _shift_mask(touched, s.remove(vertices=dangling), s.n_vertices)
            elif with_faces.any():
                self.qc["hole_faces_removed"] += int(with_faces.sum())
                s.remove(faces=with_faces)
                touched = self._drop_isolated(touched)
            else:
                self._fill_loops(topology, half_edges, component)
                return
        self.qc["holes_left_open"] += 1

    def _created_holes(
        self, topology: MeshTopology, touched: npt.NDArray[np.bool_]
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
        """Boundary half-edges ``(b, 2)`` of holes reached by ``touched`` and unprotected,
        and their component labels ``(b,)``."""
        half_edges = topology.boundary_half_edges()
        if len(half_edges) == 0 or not touched.any():
            return half_edges[:0], np.zeros(0, dtype=np.int64)
        component = boundary_components(half_edges, self.s.n_vertices)
        size = component.max() + 1
        reached = np.zeros(size, dtype=bool)
        np.logical_or.at(reached, component, touched[half_edges].any(axis=1))
        guarded = np.zeros(size, dtype=bool)
        protected = np.isin(self._line_keys(half_edges), self.protected)
        np.logical_or.at(guarded, component, protected)
        fillable = (reached & ~guarded)[component]
        return half_edges[fillable], component[fillable]

    def _drop_isolated(self, touched: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
        """Delete unused vertices; the shifted ``touched`` mask."""
        s = self.s
        used = np.zeros(s.n_vertices, dtype=bool)
        used[s.faces.ravel()] = True
        self.qc["isolated_vertices_removed"] += int(np.count_nonzero(~used))
        return _shift_mask(touched, s.remove(vertices=~used), s.n_vertices)

    def _fill_loops(
        self,
        topology: MeshTopology,
        half_edges: npt.NDArray[np.int64],
        component: npt.NDArray[np.int64],
    ) -> None:
        """Fill every traced loop (4.4.5) and give the new faces their uv (4.4.6).

        The loops belong to repairs apart from each other, so each fill is tested for
        self-intersection against the mesh without the other loops' new faces: the mesh
        does not change until every loop is filled, so one spatial index of its faces
        (built at the first test that needs it) serves the whole round, and the loops
        are tested together (:func:`~fourdface.mesh.holes.fill_holes`).
        """
        s = self.s
        edge_keys = topology.edges[:, 0] * np.int64(s.n_vertices) + topology.edges[:, 1]
        start = time.process_time()
        order = np.argsort(component, kind="stable")
        labels, first = np.unique(component[order], return_index=True)
        loops = []
        for sides in np.split(half_edges[order], first[1:]) if len(labels) else []:
            loop = trace_loop(sides)
            if loop is None:  # not one closed loop: left for a later round to reach
                self.qc["holes_left_open"] += 1
            else:
                loops.append(loop)
        index = None
        if self.reject_self_intersecting and loops:
            index = FaceIndex(s.vertices, s.faces, regions=loop_regions(s.vertices, loops))
        new = []
        for faces, method in fill_holes(
            loops,
            s.vertices,
            s.faces,
            edge_keys,
            method=self.hole_filling,
            reject_self_intersecting=self.reject_self_intersecting,
            index=index,
        ):
            if faces is None:
                self.qc["holes_left_open"] += 1
                continue
            self.qc["holes_filled"] += 1
            self.qc[f"holes_filled_{method}"] += 1
            new.append(faces)
        self.qc["hole_fill_s"] += time.process_time() - start
        if index is not None and index.tests:
            self.qc["fill_tests"] += index.tests
            self.qc["fill_test_new_faces"] += index.new_faces
            self.qc["fill_test_candidate_pairs"] += index.candidates
            self.qc["fill_test_pairs_tested"] += index.tested
        if new:
            faces = np.concatenate(new)
            corner_uv, corner_line, scaled = choose_new_face_uv(s, faces, self.uv_threshold)
            s.add_faces(faces, corner_uv, corner_line)
            self.qc["faces_added"] += len(faces)
            self.qc["new_face_uv_scaled"] += int(scaled.sum())

    # --- orientation ----------------------------------------------------------------------

    def orient_consistently(self, topology: MeshTopology) -> bool:
        """Flip faces so that every interior edge is used once in each direction.

        Each component keeps the orientation most of its faces already have.

        Parameters
        ----------
        topology
            The current (edge-manifold) mesh's topology.

        Returns
        -------
        bool
            False when a component is not orientable (nothing is flipped there).
        """
        s = self.s
        a, b = topology.pair_sides
        f1, k1 = np.divmod(a, 3)
        f2, k2 = np.divmod(b, 3)
        agree = s.faces[f1, k1] != s.faces[f2, k2]
        m = len(s.faces)
        rows = np.r_[f1, f1 + m]
        cols = np.r_[np.where(agree, f2, f2 + m), np.where(agree, f2 + m, f2)]
        graph = sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
        label = sparse.csgraph.connected_components(graph, directed=False)[1]
        kept, flipped = label[:m], label[m:]
        orientable = kept != flipped
        votes = np.bincount(kept, minlength=label.max() + 1)
        flip = orientable & (votes[flipped] > votes[kept])
        self.qc["faces_flipped"] += int(flip.sum())
        s.flip(flip)
        return bool(orientable.all())


def _shift_mask(
    mask: npt.NDArray[np.bool_], remap: npt.NDArray[np.int64], n: int
) -> npt.NDArray[np.bool_]:
    """A vertex mask carried through a removal's remap (deleted vertices dropped)."""
    shifted = np.zeros(n, dtype=bool)
    alive = remap >= 0
    shifted[remap[alive & mask]] = True
    return shifted
