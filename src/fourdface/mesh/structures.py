"""The kept and duplicate structures of the cleaning pipeline (thesis 4.2).

A 3dMD frame repeats a seam vertex's ``v`` line once per camera view. Cleaning works on
one vertex per position: the first ``v`` line of each position is the *kept vertex*, the
others are *duplicate vertices* pointing to it. Every face corner remembers which ``v``
line (kept or duplicate) and which atlas uv it used, so that nothing about the multi-view
texture is lost while vertices and faces are removed.

Layout, numpy arrays throughout (thesis names on the left):

=============================  ===============================================================
kept vertices                  ``vertices (k, 3)``; ``source_vertex (k,)`` their ``v`` lines
kept faces                     ``faces (f, 3)`` indices into the kept vertices
duplicate faces                ``corner_line (f, 3)``: the ``v`` line each corner used, and
                               ``corner_uv (f, 3, 2)``: the atlas uv it used
duplicate vertices             ``duplicate_vertex (d,)``: kept vertex of each duplicate ``v``
                               line; ``duplicate_line (d,)``: the line itself
duplicate texture coordinates  ``uv_owner (p,)``, ``uv_options (p, 2)``, ``uv_line (p,)``:
                               every distinct atlas uv a kept vertex had in the input (one
                               row per kept or duplicate (vertex, uv) pair), for 4.4.6
=============================  ===============================================================

Removing vertices and faces is one vectorised *updating and shifting process*
(:meth:`KeptDuplicateStructures.remove`): boolean masks, then a cumulative-sum remap of
every structure that holds kept-vertex indices.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import MeshTopology


@dataclass(eq=False)
class KeptDuplicateStructures:
    """Kept and duplicate structures of one frame (see the module table for the fields).

    Attributes
    ----------
    vertices
        ``(k, 3) float64`` kept vertex positions, mm (unique rows).
    source_vertex
        ``(k,) int64`` input ``v`` line of each kept vertex.
    faces
        ``(f, 3) int64`` kept faces.
    corner_line
        ``(f, 3) int64`` input ``v`` line used by each face corner (-1: none).
    corner_uv
        ``(f, 3, 2) float64`` atlas uv of each face corner.
    new_face
        ``(f,) bool``: created by hole filling.
    duplicate_vertex, duplicate_line
        ``(d,) int64``: kept vertex and input ``v`` line of each duplicate vertex.
    uv_owner, uv_options, uv_line
        ``(p,)``, ``(p, 2)``, ``(p,)``: the atlas uv options of each kept vertex, sorted
        by owner, with the ``v`` line each came from.
    """

    vertices: npt.NDArray[np.float64]
    source_vertex: npt.NDArray[np.int64]
    faces: npt.NDArray[np.int64]
    corner_line: npt.NDArray[np.int64]
    corner_uv: npt.NDArray[np.float64]
    new_face: npt.NDArray[np.bool_]
    duplicate_vertex: npt.NDArray[np.int64]
    duplicate_line: npt.NDArray[np.int64]
    uv_owner: npt.NDArray[np.int64]
    uv_options: npt.NDArray[np.float64]
    uv_line: npt.NDArray[np.int64]
    _topology: MeshTopology | None = field(default=None, init=False, repr=False)
    """The topology built last (None: not built, or out of date after :meth:`flip`)."""
    _deleted: tuple[npt.NDArray[np.bool_], npt.NDArray[np.int64] | None] | None = field(
        default=None, init=False, repr=False
    )
    """Deletions since ``_topology``: its faces kept, and the remap of its vertices
    (None: none deleted); None when there were none."""

    @classmethod
    def from_capture(cls, mesh: CaptureMesh) -> KeptDuplicateStructures:
        """Weld a capture mesh's duplicate ``v`` lines (4.2.1, step ii of 4.6).

        Parameters
        ----------
        mesh
            Any capture mesh; without texture coordinates every corner uv is (0, 0).

        Returns
        -------
        KeptDuplicateStructures
            Kept vertices in order of their first ``v`` line.
        """
        kept_of_line, source_vertex = weld_positions(mesh.vertices)
        corner_uv = mesh.corner_uv
        if corner_uv is None:
            corner_uv = np.zeros((*mesh.faces.shape, 2))
        is_duplicate = np.ones(len(mesh.vertices), dtype=bool)
        is_duplicate[source_vertex] = False
        faces = kept_of_line[mesh.faces]
        uv_owner, uv_options, uv_line = _uv_options(faces, mesh, len(source_vertex))
        return cls(
            vertices=mesh.vertices[source_vertex],
            source_vertex=source_vertex,
            faces=faces,
            corner_line=mesh.faces.copy(),
            corner_uv=np.array(corner_uv, dtype=np.float64),
            new_face=np.zeros(len(faces), dtype=bool),
            duplicate_vertex=kept_of_line[is_duplicate],
            duplicate_line=np.flatnonzero(is_duplicate),
            uv_owner=uv_owner,
            uv_options=uv_options,
            uv_line=uv_line,
        )

    @property
    def n_vertices(self) -> int:
        """Number of kept vertices."""
        return len(self.vertices)

    def topology(self) -> MeshTopology:
        """The :class:`~fourdface.mesh.geometry.MeshTopology` of the kept faces as they are.

        Built on the first call, then carried through :meth:`remove` (the deletions since
        the last call at once) and :meth:`add_faces` (see :meth:`MeshTopology.without` and
        :meth:`MeshTopology.with_faces`: the same arrays as a new build), and rebuilt after
        :meth:`flip`.
        """
        if self._topology is None:
            self._topology = MeshTopology(self.faces, self.n_vertices)
        elif self._deleted is not None:
            keep_face, remap = self._deleted
            self._topology = self._topology.without(self.faces, self.n_vertices, keep_face, remap)
        self._deleted = None
        return self._topology

    def _record_deletion(
        self, keep_face: npt.NDArray[np.bool_], remap: npt.NDArray[np.int64] | None
    ) -> None:
        """Compose a deletion (faces kept, vertex remap or None) with the pending ones."""
        if self._topology is None:
            return
        if self._deleted is not None:
            kept, earlier = self._deleted
            composed = kept.copy()
            composed[np.flatnonzero(kept)] = keep_face
            keep_face = composed
            if earlier is not None:
                remap = earlier if remap is None else np.where(earlier >= 0, remap[earlier], -1)
        self._deleted = (keep_face, remap)

    def remove(
        self,
        vertices: npt.ArrayLike | None = None,
        faces: npt.ArrayLike | None = None,
    ) -> npt.NDArray[np.int64]:
        """Delete kept vertices (with every face using them) and faces: update and shift.

        Parameters
        ----------
        vertices
            ``(k,) bool`` mask or indices of kept vertices to delete, or None.
        faces
            ``(f,) bool`` mask or indices of faces to delete, or None.

        Returns
        -------
        numpy.ndarray
            ``(k,) int64`` new index of every old kept vertex, -1 where deleted.
        """
        drop_vertex = _as_mask(vertices, self.n_vertices)
        drop_face = _as_mask(faces, len(self.faces))
        any_vertex = bool(drop_vertex.any())
        if any_vertex:
            faces = self.faces  # column by column: the reduction over 3 is what costs
            drop_face |= drop_vertex[faces[:, 0]] | drop_vertex[faces[:, 1]]
            drop_face |= drop_vertex[faces[:, 2]]
        if drop_face.any():  # nothing to copy when nothing goes
            keep_face = np.flatnonzero(~drop_face)  # take by index: faster than a mask
            self.faces = self.faces.take(keep_face, axis=0)
            self.corner_line = self.corner_line.take(keep_face, axis=0)
            self.corner_uv = self.corner_uv.take(keep_face, axis=0)
            self.new_face = self.new_face.take(keep_face)
        if not any_vertex:
            if drop_face.any():
                self._record_deletion(~drop_face, None)
            return np.arange(self.n_vertices)
        keep_vertex = ~drop_vertex
        remap = np.where(keep_vertex, np.cumsum(keep_vertex) - 1, -1)
        kept = np.flatnonzero(keep_vertex)
        self.vertices = self.vertices.take(kept, axis=0)
        self.source_vertex = self.source_vertex.take(kept)
        self.faces = remap[self.faces]
        kept_duplicate = np.flatnonzero(keep_vertex[self.duplicate_vertex])
        self.duplicate_vertex = remap[self.duplicate_vertex.take(kept_duplicate)]
        self.duplicate_line = self.duplicate_line.take(kept_duplicate)
        kept_option = np.flatnonzero(keep_vertex[self.uv_owner])
        self.uv_owner = remap[self.uv_owner.take(kept_option)]
        self.uv_options = self.uv_options.take(kept_option, axis=0)
        self.uv_line = self.uv_line.take(kept_option)
        self._record_deletion(~drop_face, remap)
        return remap

    def add_faces(
        self,
        faces: npt.ArrayLike,
        corner_uv: npt.ArrayLike,
        corner_line: npt.ArrayLike,
    ) -> None:
        """Append new (hole-filling) faces with their chosen corner uv and ``v`` lines.

        Parameters
        ----------
        faces
            ``(q, 3)`` kept-vertex indices.
        corner_uv
            ``(q, 3, 2)`` atlas uv of each corner.
        corner_line
            ``(q, 3)`` input ``v`` line each corner's uv came from.
        """
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        old = None if self._topology is None else self.topology()
        self.faces = np.concatenate([self.faces, faces])
        self.corner_uv = np.concatenate([self.corner_uv, np.reshape(corner_uv, (-1, 3, 2))])
        self.corner_line = np.concatenate(
            [self.corner_line, np.asarray(corner_line, dtype=np.int64).reshape(-1, 3)]
        )
        self.new_face = np.concatenate([self.new_face, np.ones(len(faces), dtype=bool)])
        if old is not None:
            self._topology = old.with_faces(self.faces)

    def flip(self, faces: npt.NDArray[np.bool_]) -> None:
        """Reverse the orientation of the masked faces ``(f,) bool`` (corner data too)."""
        for array in (self.faces, self.corner_line, self.corner_uv):
            array[faces] = array[faces][:, ::-1]
        self._topology, self._deleted = None, None

    def uv_options_of(self, vertex: int) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
        """``(c, 2)`` atlas uv options of one kept vertex and their ``(c,)`` ``v`` lines."""
        lo, hi = np.searchsorted(self.uv_owner, [vertex, vertex + 1])
        if hi == lo:
            return np.zeros((1, 2)), self.source_vertex[[vertex]]
        return self.uv_options[lo:hi], self.uv_line[lo:hi]

    def to_capture(self, texture: npt.ArrayLike | None = None) -> CaptureMesh:
        """The kept mesh as a MeshLab-style :class:`CaptureMesh` with the corner uvs."""
        return CaptureMesh.from_corner_uv(
            self.vertices, self.faces, self.corner_uv, texture=texture, material="material0"
        )


def weld_positions(
    positions: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Weld rows with identical xyz, the first instance kept (file order preserved).

    Parameters
    ----------
    positions
        ``(n, 3) float64``.

    Returns
    -------
    kept_of_line
        ``(n,) int64``: kept-vertex index of each row.
    source_vertex
        ``(k,) int64``: the first row of each distinct position, increasing.
    """
    if len(positions) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    rows = np.ascontiguousarray(positions + 0.0)  # -0.0 and 0.0 are the same place
    keys = rows.view(np.dtype((np.void, rows.dtype.itemsize * 3))).ravel()
    _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return rank[inverse.ravel()], first[order]


def _uv_options(
    faces: npt.NDArray[np.int64], mesh: CaptureMesh, n: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The duplicate texture coordinates: distinct (kept vertex, ``vt``) pairs of the
    corners, sorted by kept vertex, with their uv and the ``v`` line of their first corner.

    Parameters
    ----------
    faces
        ``(m, 3)`` kept faces of ``mesh``'s faces.
    mesh
        The input mesh; without ``vt`` every kept vertex gets one option, uv (0, 0).
    n
        Number of kept vertices.
    """
    if mesh.face_texcoords is None:
        lines = np.full(n, -1, dtype=np.int64)
        lines[faces.ravel()] = mesh.faces.ravel()
        return np.arange(n), np.zeros((n, 2)), lines
    owner = faces.ravel()
    texcoord = mesh.face_texcoords.ravel()
    _, first = np.unique(owner * np.int64(len(mesh.texcoords)) + texcoord, return_index=True)
    return owner[first], mesh.texcoords[texcoord[first]], mesh.faces.ravel()[first]


def _as_mask(selection: npt.ArrayLike | None, size: int) -> npt.NDArray[np.bool_]:
    """``(size,) bool`` from a mask, an index array or None."""
    if selection is None:
        return np.zeros(size, dtype=bool)
    selection = np.asarray(selection)
    if selection.dtype == bool:
        return selection.copy()
    mask = np.zeros(size, dtype=bool)
    mask[selection.astype(np.int64)] = True
    return mask
