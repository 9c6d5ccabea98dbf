"""What chapter 4's figures show, found in a raw frame and its cleaned frame.

Arrays in, arrays and tables out, no drawing (:mod:`fourdface.figures.ch4` draws): a raw
frame with its seam duplicates welded (:class:`WeldedFrame`), the camera images of its
atlas and the view of each face, the defects of a raw frame and what the repairs removed
and added (:func:`find_repair_cases`), small test patches with one defect each
(:func:`cut_patch`), and a cleaned frame's boundary loops and the stretch of a map
(:func:`loop_table`, :func:`pinned_map`, :func:`stretch_ratio`).

Conventions: ``positions (n, 3)`` mm, ``faces (m, 3)`` int indices, ``corner_uv (m, 3, 2)``
atlas coordinates (OBJ: v up, origin bottom left), images ``(H, W, 3) uint8`` with row 0 at
the top.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import igl
import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy import ndimage
from scipy.sparse.csgraph import connected_components

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import (
    MeshTopology,
    triangle_doubled_areas,
    uv_to_pixel,
    vertex_components,
    vertex_sharing,
)
from fourdface.mesh.structures import weld_positions
from fourdface.mesh.topology import duplicate_faces, repeated_index
from fourdface.utm.boundary import boundary_loops, cap_holes, vector_area

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

REPAIR_KINDS = (
    "non_manifold_edge",
    "non_manifold_vertex",
    "regular_hole",
    "hole_with_faces",
    "pinched_hole",
)
"""The kinds of :class:`RepairCase`, in the order the figures show them."""


# --- the raw frame: welding, atlas views --------------------------------------------------


@dataclass(frozen=True)
class WeldedFrame:
    """A raw frame with its seam duplicates welded (the mesh as a shape, 4.2).

    Attributes
    ----------
    positions
        ``(k, 3)`` distinct positions, mm, in the order of their first ``v`` line.
    faces
        ``(m, 3)`` the raw faces in position indices.
    kept_of_line
        ``(n,)`` position index of each ``v`` line.
    """

    positions: FloatArray
    faces: IntArray
    kept_of_line: IntArray

    @classmethod
    def of(cls, mesh: CaptureMesh) -> WeldedFrame:
        """Weld the ``v`` lines of ``mesh`` with identical coordinates."""
        kept, source = weld_positions(mesh.vertices)
        return cls(mesh.vertices[source], kept[mesh.faces], kept)

    def proper_faces(self) -> npt.NDArray[np.bool_]:
        """``(m,) bool``: faces with three distinct vertices that repeat no earlier face."""
        repeated = repeated_index(self.faces)
        return ~repeated & ~(duplicate_faces(self.faces, len(self.positions)) & ~repeated)


def atlas_views(atlas: npt.ArrayLike, *, level: int = 6, min_share: float = 0.01) -> IntArray:
    """The camera images of a multi-view atlas: ``(v, 4)`` boxes ``row0, row1, col0, col1``.

    A camera image is a connected region of pixels whose channel sum exceeds ``level``
    (the atlas's blank margins are black) covering at least ``min_share`` of the atlas;
    boxes are half-open pixel ranges, in rows of images (boxes overlapping in rows,
    chained) from the top, each row from the left.
    """
    image = np.asarray(atlas)
    labels, _ = ndimage.label(image.astype(np.int64).sum(axis=2) > level)
    boxes = []
    for i, found in enumerate(ndimage.find_objects(labels), start=1):
        if found is None or np.count_nonzero(labels[found] == i) < min_share * labels.size:
            continue
        rows, cols = found
        boxes.append((rows.start, rows.stop, cols.start, cols.stop))
    bands, bottom = [], -1
    for box in sorted(boxes):  # rows of images: boxes that overlap in rows, chained
        if box[0] >= bottom:
            bands.append([])
        bands[-1].append(box)
        bottom = max(bottom, box[1])
    ordered = [box for band in bands for box in sorted(band, key=lambda b: b[2])]
    return np.array(ordered, dtype=np.int64).reshape(-1, 4)


def atlas_layout(boxes: npt.ArrayLike) -> str:
    """``"side_by_side"`` when every camera image shares rows with every other, else
    ``"stacked"`` (thesis Fig. 4.5 a and b)."""
    b = np.asarray(boxes)
    overlap = np.minimum(b[:, None, 1], b[None, :, 1]) > np.maximum(b[:, None, 0], b[None, :, 0])
    return "side_by_side" if bool(overlap.all()) else "stacked"


def face_views(corner_uv: npt.ArrayLike, boxes: npt.ArrayLike, shape: tuple[int, ...]) -> IntArray:
    """``(m,)`` the camera image each face's uv centroid falls in (index into ``boxes``),
    -1 where it falls in none."""
    col, row = uv_to_pixel(np.asarray(corner_uv).mean(axis=1), shape).T
    b = np.asarray(boxes)
    inside = (
        (row[:, None] >= b[None, :, 0] - 0.5)
        & (row[:, None] < b[None, :, 1] - 0.5)
        & (col[:, None] >= b[None, :, 2] - 0.5)
        & (col[:, None] < b[None, :, 3] - 0.5)
    )
    return np.where(inside.any(axis=1), inside.argmax(axis=1), -1)


def cross_view_faces(
    corner_uv: npt.ArrayLike, boxes: npt.ArrayLike, shape: tuple[int, ...]
) -> npt.NDArray[np.bool_]:
    """``(m,) bool``: faces whose three uv corners are not in one camera image (Fig. 4.3)."""
    uv = np.asarray(corner_uv)
    corner = np.stack([face_views(uv[:, [k, k, k]], boxes, shape) for k in range(3)], axis=1)
    return (corner[:, 0] != corner[:, 1]) | (corner[:, 1] != corner[:, 2]) | (corner[:, 0] < 0)


# --- defects of a raw frame and their repair ----------------------------------------------


@dataclass(frozen=True)
class RepairCase:
    """A defect of a raw frame, where to look at it, and what the repair did there.

    Attributes
    ----------
    kind
        ``non_manifold_edge`` (4.10), ``non_manifold_vertex`` (4.11), ``regular_hole``
        (4.14), ``hole_with_faces`` (4.15) or ``pinched_hole`` (4.16).
    centre
        ``(3,)`` the defect's place, mm.
    radius
        Half the side of the region drawn, mm.
    defect_faces
        Raw faces (welded indices) that make the defect (drawn red).
    """

    kind: str
    centre: FloatArray
    radius: float
    defect_faces: IntArray


def _face_keys(faces: IntArray, n: int) -> npt.NDArray[np.int64]:
    f = np.sort(faces, axis=1)
    return (f[:, 0] * n + f[:, 1]) * n + f[:, 2]


def cleaned_in_raw(welded: WeldedFrame, cleaned_positions: npt.ArrayLike) -> IntArray:
    """``(k,)`` the raw position of each cleaned vertex (cleaning never moves a vertex).

    Raises ValueError where a cleaned vertex is no raw position (not this raw frame).
    """
    index = {row.tobytes(): i for i, row in enumerate(welded.positions + 0.0)}
    rows = np.asarray(cleaned_positions, dtype=np.float64) + 0.0
    found = np.array([index.get(row.tobytes(), -1) for row in rows], dtype=np.int64)
    if np.any(found < 0):
        raise ValueError(
            f"{int(np.sum(found < 0))} cleaned vertices are not positions of the raw frame"
        )
    return found


def repair_difference(
    welded: WeldedFrame, cleaned_faces: IntArray
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
    """Raw faces the cleaning removed ``(m,) bool`` and cleaned faces it added ``(c,)
    bool``; ``cleaned_faces`` in raw position indices (:func:`cleaned_in_raw`)."""
    n = len(welded.positions)
    raw_keys, clean_keys = _face_keys(welded.faces, n), _face_keys(cleaned_faces, n)
    return ~np.isin(raw_keys, clean_keys), ~np.isin(clean_keys, raw_keys)


def _median_edge(positions: FloatArray, faces: IntArray) -> float:
    corners = positions[faces]
    return float(np.median(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)))


def _boundary_reach(
    positions: FloatArray, faces: IntArray, boundary_edges: IntArray, vertex: int
) -> float:
    """How far the boundary loops through ``vertex`` reach from it, mm: the loops of
    ``boundary_edges (b, 2)`` cut at the vertex, each followed to its farthest point."""
    edges = boundary_edges[(boundary_edges != vertex).all(axis=1)]
    if len(edges) == 0:
        return 0.0
    labels = vertex_components(edges, len(positions))
    ring = np.unique(faces[(faces == vertex).any(axis=1)])
    ring = ring[np.isin(ring, edges)]
    on = np.isin(labels, labels[ring]) & np.isin(np.arange(len(positions)), edges)
    return float(np.max(np.linalg.norm(positions[on] - positions[vertex], axis=1), initial=0.0))


def find_repair_cases(
    welded: WeldedFrame, cleaned_faces: IntArray, *, reach: float = 3.0
) -> list[RepairCase]:
    """Every defect of a raw frame that Figs. 4.10-4.16 show, and the regular holes.

    Parameters
    ----------
    welded
        The raw frame.
    cleaned_faces
        Its cleaned frame's faces in raw position indices (:func:`cleaned_in_raw`).
    reach
        Half the side of the region drawn around a defect, in median edge lengths.

    Returns
    -------
    list of RepairCase
        Non-manifold edges (faces on an edge > 2); non-manifold vertices (several fans),
        told apart as a *hole with faces* (one fan is part of an island of at most four
        faces that touches the rest only there, 4.15 a), a *pinched hole* (the holes through the
        vertex reach beyond 1.6 edge lengths: they are holes of their own, 4.16) or a
        bowtie (*non-manifold vertex*, 4.11); and *regular holes*: patches of faces the
        cleaning added whose vertices were neither on the raw boundary nor non-manifold
        (holes the repairs opened, 4.14).
    """
    positions = welded.positions
    faces = welded.faces[welded.proper_faces()]
    all_faces = welded.faces
    edge = _median_edge(positions, faces)
    topology = MeshTopology(faces, len(positions))
    boundary_edges = topology.edges[topology.edge_face_count == 1]
    cases = []

    def region_faces(vertices: IntArray) -> IntArray:
        return np.flatnonzero(np.isin(all_faces, vertices).any(axis=1))

    for a, b in topology.edges[topology.edge_face_count > 2]:
        on = np.flatnonzero((all_faces == a).any(axis=1) & (all_faces == b).any(axis=1))
        centre = 0.5 * (positions[a] + positions[b])
        cases.append(RepairCase("non_manifold_edge", centre, reach * edge, on))
    component = topology.face_components()
    component_size = np.bincount(component)
    non_manifold = np.flatnonzero(topology.fan_count() > 1)
    _, corner_fan = topology.corner_fans()
    for v in non_manifold:
        corners = np.flatnonzero(faces.ravel() == v)
        fans = [corners[corner_fan[corners] == fan] // 3 for fan in np.unique(corner_fan[corners])]
        island = [fan for fan in fans if component_size[component[fan[0]]] <= 4]
        if island:
            chosen = faces[component == component[island[0][0]]]
            kind, defect = "hole_with_faces", faces_index(all_faces, chosen)
        elif _boundary_reach(positions, faces, boundary_edges, int(v)) > 1.6 * edge:
            kind, defect = "pinched_hole", region_faces(np.array([v]))
        else:
            kind, defect = "non_manifold_vertex", region_faces(np.array([v]))
        cases.append(RepairCase(kind, positions[v], reach * edge, defect))
    _, added = repair_difference(welded, cleaned_faces)
    boundary = np.zeros(len(positions), dtype=bool)
    boundary[boundary_edges.ravel()] = True
    boundary[non_manifold] = True
    new = cleaned_faces[added]
    if len(new):
        patch = connected_components(vertex_sharing(new, len(positions)), directed=False)[1]
        for p in np.unique(patch):
            vertices = np.unique(new[patch == p])
            if boundary[vertices].any():
                continue
            centre = positions[vertices].mean(axis=0)
            cases.append(RepairCase("regular_hole", centre, reach * edge, np.zeros(0, int)))
    return cases


def added_near(welded: WeldedFrame, cleaned_faces: IntArray, case: RepairCase) -> int:
    """Number of faces the cleaning added in the region drawn around ``case``."""
    _, added = repair_difference(welded, cleaned_faces)
    near = near_faces(welded.positions, cleaned_faces, case.centre, case.radius)
    return int(np.count_nonzero(added & near))


def near_faces(
    positions: FloatArray, faces: IntArray, centre: FloatArray, radius: float
) -> npt.NDArray[np.bool_]:
    """``(m,) bool``: faces whose centroid lies within ``radius`` of ``centre`` (a cube)."""
    return np.all(np.abs(positions[faces].mean(axis=1) - centre) < 1.2 * radius, axis=1)


def faces_index(faces: IntArray, chosen: IntArray) -> IntArray:
    """Indices in ``faces`` of the rows of ``chosen`` (same vertex order)."""
    keys = {tuple(f): i for i, f in enumerate(faces.tolist())}
    return np.array([keys[tuple(f)] for f in np.asarray(chosen).tolist()], dtype=np.int64)


def sheet(n: int = 12) -> tuple[FloatArray, IntArray]:
    """An ``n x n`` grid of 1 mm squares, each split in two triangles facing +z, gently
    waved: ``(n * n, 3)`` positions (vertex ``j * n + i`` at ``x = i, y = j``) and faces."""
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    positions = np.c_[x.ravel(), y.ravel(), 0.05 * np.sin(x.ravel())]
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    b, c, d = a + 1, a + n + 1, a + n
    faces = np.stack([np.c_[a, b, c], np.c_[a, c, d]], axis=1).reshape(-1, 3)
    return positions, faces


def cut_patch(kind: str, n: int = 12) -> tuple[FloatArray, IntArray]:
    """A small :func:`sheet` with one defect of ``kind`` (see :class:`RepairCase`) at its
    centre vertex ``c``, for a figure whose run has no instance of it.

    ``non_manifold_edge`` and ``regular_hole``: a fin on the edge from ``c`` to its right
    neighbour (its repair opens a regular hole); ``non_manifold_vertex``: of ``c``'s six
    faces two opposite ones kept (a bowtie); ``pinched_hole``: ``c``'s left and right
    neighbours deleted; ``hole_with_faces``: ``c`` deleted and an island of two faces
    attached to its left neighbour.
    """
    positions, faces = sheet(n)
    c = (n // 2) * n + n // 2
    left, right = c - 1, c + 1
    if kind in ("non_manifold_edge", "regular_hole"):
        tip = positions[[c, right]].mean(axis=0) + np.array([0.0, 0.2, 1.5])
        return np.vstack([positions, tip]), np.vstack([faces, [[c, right, len(positions)]]])
    if kind == "non_manifold_vertex":
        around = np.flatnonzero((faces == c).any(axis=1))
        return positions, np.delete(faces, around[[1, 2, 4, 5]], axis=0)
    if kind == "pinched_hole":
        return positions, faces[~np.isin(faces, [left, right]).any(axis=1)]
    if kind == "hole_with_faces":
        k = len(positions)
        island = positions[c] + np.array([[0.3, 0.2, 0.1], [0.5, -0.3, 0.1], [0.0, -0.4, 0.1]])
        kept = faces[~(faces == c).any(axis=1)]
        return np.vstack([positions, island]), np.vstack(
            [kept, [[left, k, k + 2], [k, k + 1, k + 2]]]
        )
    raise ValueError(f"no cut patch for {kind!r}; kinds: {', '.join(REPAIR_KINDS)}")


# --- boundary loops and the stretch of a map ----------------------------------------------


def loop_table(positions: FloatArray, faces: IntArray) -> pd.DataFrame:
    """The boundary loops of a cleaned frame: vertices, perimeter (mm) and vector area
    (mm^2, :func:`fourdface.utm.boundary.vector_area`), with the loop each rule takes for
    the outline: the longest (``by_perimeter``) and the largest vector area (``outline``,
    the one :func:`fourdface.utm.boundary.split_loops` takes)."""
    loops = boundary_loops(faces, len(positions))
    p = [positions[loop] for loop in loops]
    table = pd.DataFrame(
        {
            "loop": np.arange(len(loops)),
            "vertices": [len(loop) for loop in loops],
            "perimeter_mm": [np.linalg.norm(q - np.roll(q, -1, axis=0), axis=1).sum() for q in p],
            "vector_area_mm2": [np.linalg.norm(vector_area(q)) for q in p],
        }
    )
    table["outline"] = table.index == table["vector_area_mm2"].idxmax()
    table["by_perimeter"] = table.index == table["perimeter_mm"].idxmax()
    table.attrs["loops"] = loops
    return table


def pinned_map(
    positions: FloatArray, faces: IntArray, loops: Sequence[IntArray], pinned: int
) -> FloatArray:
    """``(k, 2)`` harmonic map (libigl, cotangent weights) in ``[0, 1]^2`` with loop
    ``pinned`` on the circle inscribed in the square and every other loop capped: what
    flattening does with the loop it takes for the outline."""
    others = tuple(loop for i, loop in enumerate(loops) if i != pinned)
    v, f = cap_holes(positions, faces, others)
    boundary = np.asarray(loops[pinned], dtype=np.int64)
    circle = igl.map_vertices_to_circle(v, boundary.astype(np.int32))
    uv = igl.harmonic(v, f, boundary, circle, 1)[: len(positions)]
    return np.clip(0.5 * (uv + 1.0), 0.0, 1.0)


def stretch_ratio(positions: FloatArray, faces: IntArray, uv: FloatArray) -> float:
    """Spread of a map's area scale: the 95th over the 5th percentile of per-face uv area
    over surface area (1 for a map that scales every face alike)."""
    corners, flat = positions[faces], uv[faces]
    area = triangle_doubled_areas(corners)
    d1, d2 = flat[:, 1] - flat[:, 0], flat[:, 2] - flat[:, 0]
    scale = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(area, 1e-12)
    low, high = np.percentile(scale, [5, 95])
    return float(high / max(low, 1e-300))
