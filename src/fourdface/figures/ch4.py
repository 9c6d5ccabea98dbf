"""Figures of chapter 4: raw 3dMD frames, their defects and repairs, and the UTM.

Drawing functions take arrays (meshes as positions and faces, atlases and UTMs as images)
and return a :class:`matplotlib.figure.Figure`; the helpers before them find what a figure
shows in a raw frame and its cleaned frame (the views of an atlas, the defects of a raw
frame, the faces a repair removed and added). Meshes are rendered with
:func:`fourdface.render.render_textured_mesh`; small patches around a defect are drawn
with matplotlib (flat-shaded polygons in depth order, seen obliquely).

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
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from scipy import ndimage
from scipy.sparse.csgraph import connected_components

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import MeshTopology, vertex_components, vertex_sharing
from fourdface.mesh.holes import uv_perimeter
from fourdface.mesh.structures import weld_positions
from fourdface.mesh.topology import duplicate_faces, repeated_index
from fourdface.render import render_textured_mesh
from fourdface.utm.boundary import boundary_loops, cap_holes, vector_area
from fourdface.utm.flatten import mean_normal

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

RENDER_SIZE = (360, 420)
"""``(width, height)`` of each mesh render, pixels."""
VIEW_COLOURS = np.array(
    [[230, 97, 1], [94, 60, 153], [27, 158, 119], [253, 184, 99], [178, 171, 210]],
    dtype=np.uint8,
)
"""RGB of the atlas's camera images in the order of :func:`atlas_views`."""
NO_VIEW = np.array([150, 150, 150], dtype=np.uint8)
"""RGB of faces whose uv falls in no camera image."""
BEFORE, REMOVED, ADDED, SURFACE = "#d7301f", "#fdbb84", "#31a354", "#c6dbef"
"""Patch colours: a defect's faces, faces a repair removed, faces it added, the rest."""


# --- the raw frame: welding, atlas views ----------------------------------------------------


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


def uv_to_pixel(uv: npt.ArrayLike, shape: tuple[int, ...]) -> FloatArray:
    """``(..., 2)`` atlas uv (v up) to ``(..., 2)`` pixel ``(column, row)`` positions."""
    uv = np.asarray(uv, dtype=np.float64)
    height, width = shape[:2]
    return np.stack([uv[..., 0] * width - 0.5, (1.0 - uv[..., 1]) * height - 0.5], axis=-1)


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


def label_texture(
    labels: npt.ArrayLike, colours: npt.ArrayLike
) -> tuple[npt.NDArray[np.uint8], FloatArray]:
    """A texture and ``(m, 3, 2)`` corner uv that paint face ``i`` flat in colour
    ``colours[labels[i]]`` (label -1: :data:`NO_VIEW`), for :func:`render_textured_mesh`."""
    palette = np.vstack([np.asarray(colours, dtype=np.uint8), NO_VIEW])
    index = np.asarray(labels, dtype=np.int64) % len(palette)  # -1: the last colour
    texture = np.repeat(palette[None], 4, axis=0)  # 4 rows, one column per colour
    u = (index + 0.5) / len(palette)
    corner_uv = np.stack([u, np.full_like(u, 0.5)], axis=1)[:, None, :].repeat(3, axis=1)
    return texture, corner_uv


def _render(
    positions: FloatArray,
    faces: IntArray,
    corner_uv: FloatArray,
    texture: npt.NDArray[np.uint8],
    yaw: float = 0.0,
) -> npt.NDArray[np.uint8]:
    return render_textured_mesh(
        positions, faces, corner_uv, texture, size=RENDER_SIZE, yaw_deg=yaw, background=(255,) * 3
    )


def _image(ax: Axes, image: npt.ArrayLike, title: str) -> None:
    ax.imshow(image)
    ax.set_title(title, fontsize=9)
    ax.axis("off")


def _boxes(ax: Axes, boxes: npt.ArrayLike) -> None:
    for i, (r0, r1, c0, c1) in enumerate(np.asarray(boxes)):
        colour = VIEW_COLOURS[i % len(VIEW_COLOURS)] / 255.0
        ax.add_patch(
            Rectangle((c0 - 0.5, r0 - 0.5), c1 - c0, r1 - r0, fill=False, ec=colour, lw=1.5)
        )
        ax.text(c0 + 3, r0 + 3, f"view {i + 1}", color=colour, fontsize=7, va="top")


# --- Figs. 4.2, 4.5, 4.6, 4.7, 4.20: atlases, seams, duplicates, the UTM --------------------


def texture_seams_figure(mesh: CaptureMesh, boxes: npt.ArrayLike) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.2: a raw frame rendered with its atlas, and coloured by the camera view each
    face takes its texture from; the seams are where the colours meet.

    Returns the figure and one row per view: faces, ``v`` lines and seam ``v`` lines (those
    sharing their position with a ``v`` line of another view).
    """
    welded = WeldedFrame.of(mesh)
    corner_uv = mesh.corner_uv
    shape = mesh.texture.shape
    views = face_views(corner_uv, boxes, shape)
    line_view = np.full(len(mesh.vertices), -1)
    line_view[mesh.faces.ravel()] = np.repeat(views, 3)
    seam_line = np.zeros(len(mesh.vertices), dtype=bool)
    for i in range(len(boxes)):
        other = np.zeros(len(welded.positions), dtype=bool)
        other[welded.kept_of_line[(line_view != i) & (line_view >= 0)]] = True
        seam_line |= (line_view == i) & other[welded.kept_of_line]
    table = pd.DataFrame(
        {
            "view": [f"view {i + 1}" for i in range(len(boxes))],
            "faces": [int(np.count_nonzero(views == i)) for i in range(len(boxes))],
            "v_lines": [int(np.count_nonzero(line_view == i)) for i in range(len(boxes))],
            "seam_v_lines": [
                int(np.count_nonzero(seam_line & (line_view == i))) for i in range(len(boxes))
            ],
        }
    )
    texture, flat_uv = label_texture(views, VIEW_COLOURS)
    fig = Figure(figsize=(11, 4.4))
    axes = fig.subplots(1, 3)
    _image(axes[0], _render(mesh.vertices, mesh.faces, corner_uv, mesh.texture), "raw frame")
    _image(axes[1], _render(mesh.vertices, mesh.faces, flat_uv, texture), "faces by camera view")
    _image(
        axes[2],
        _render(mesh.vertices, mesh.faces, flat_uv, texture, yaw=40.0),
        "the same, turned 40 degrees",
    )
    fig.suptitle(
        f"texture seams: {len(boxes)} camera views, {int(seam_line.sum())} of "
        f"{len(mesh.vertices)} v lines on a seam",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return fig, table


def atlas_layouts_figure(
    atlases: Sequence[npt.ArrayLike], boxes: Sequence[npt.ArrayLike], names: Sequence[str]
) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.5: multi-view atlases of different layouts, each camera image boxed.

    Returns the figure and one row per camera image: frame, layout, box (pixels).
    """
    rows = []
    fig = Figure(figsize=(4.2 * len(atlases), 4.6))
    axes = np.atleast_1d(fig.subplots(1, len(atlases)))
    for ax, atlas, box, name in zip(axes, atlases, boxes, names, strict=True):
        layout = atlas_layout(box)
        _image(ax, atlas, f"{name}: {layout.replace('_', ' ')}")
        _boxes(ax, box)
        rows += [
            {"frame": name, "layout": layout, "view": i + 1, "row0": r0, "row1": r1}
            | {"col0": c0, "col1": c1}
            for i, (r0, r1, c0, c1) in enumerate(np.asarray(box).tolist())
        ]
    fig.suptitle("3dMD texture map layouts: the camera images move from frame to frame")
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return fig, pd.DataFrame(rows)


def duplicate_vertices_figure(
    mesh: CaptureMesh, boxes: npt.ArrayLike
) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.6: a raw frame with its seam duplicates and without them.

    Welding the duplicates leaves each position one texture coordinate (its first ``v``
    line's); faces along the seams then take corners from another camera image and show
    the texture smeared across the atlas (Figs. 4.3-4.4). Panels: the frame as captured,
    welded, and the atlas with the welded faces that span camera images drawn on it.

    Returns the figure and a one-row table of the counts.
    """
    welded = WeldedFrame.of(mesh)
    _, first_line = weld_positions(mesh.vertices)
    welded_uv = mesh.vertex_uv()[first_line][welded.faces]
    shape = mesh.texture.shape
    crossing = cross_view_faces(welded_uv, boxes, shape) & ~cross_view_faces(
        mesh.corner_uv, boxes, shape
    )
    table = pd.DataFrame(
        [
            {
                "v_lines": len(mesh.vertices),
                "positions": len(welded.positions),
                "duplicate_v_lines": len(mesh.vertices) - len(welded.positions),
                "faces": len(mesh.faces),
                "faces_spanning_views_when_welded": int(crossing.sum()),
            }
        ]
    )
    fig = Figure(figsize=(12, 4.4))
    axes = fig.subplots(1, 3)
    _image(axes[0], _render(mesh.vertices, mesh.faces, mesh.corner_uv, mesh.texture), "raw")
    _image(
        axes[1],
        _render(welded.positions, welded.faces, welded_uv, mesh.texture),
        f"duplicates welded: {len(mesh.vertices) - len(welded.positions)} v lines fewer",
    )
    axes[2].imshow(mesh.texture)
    pixels = uv_to_pixel(welded_uv[crossing], shape)
    axes[2].add_collection(PolyCollection(pixels, facecolors="none", edgecolors="red", lw=0.6))
    _boxes(axes[2], boxes)
    axes[2].set_title(f"{int(crossing.sum())} welded faces span camera images", fontsize=9)
    axes[2].axis("off")
    fig.suptitle("duplicate vertices: why the seams need them", fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return fig, table


def atlas_and_utm_figure(
    atlas: npt.ArrayLike, boxes: npt.ArrayLike, utm: npt.ArrayLike
) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.7: a three-view atlas (a) beside the frame's Unified Texture Map (b).

    Returns the figure and a table of both images' sizes and texel coverage.
    """
    atlas, utm = np.asarray(atlas), np.asarray(utm)
    fig = Figure(figsize=(9, 4.6))
    axes = fig.subplots(1, 2)
    _image(axes[0], atlas, f"(a) multi-view texture map, {len(boxes)} camera images")
    _boxes(axes[0], boxes)
    _image(axes[1], utm, "(b) single-view Unified Texture Map")
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    table = pd.DataFrame(
        [
            {"image": name, "height": im.shape[0], "width": im.shape[1]}
            | {"covered_share": float(np.mean(im.astype(np.int64).sum(axis=2) > 6))}
            for name, im in (("atlas", atlas), ("utm", utm))
        ]
    )
    return fig, table


def utm_figure(raw: CaptureMesh, cleaned: CaptureMesh, counts: pd.DataFrame) -> Figure:
    """Fig. 4.20 (and 4.7): one frame before and after pre-processing.

    Panels: the raw multi-view atlas, the flattened cleaned mesh (its uv triangulation in
    the unit square), the Unified Texture Map, and the cleaned mesh rendered with it.
    ``counts`` has one row per mesh (``raw``, ``cleaned``) of
    :func:`fourdface.mesh.count_topology` counts, indexed by ``mesh``.
    """
    fig = Figure(figsize=(16, 4.4))
    axes = fig.subplots(1, 4)
    axes[0].imshow(raw.texture)
    axes[0].set_title("raw multi-view atlas", fontsize=9)
    uv = cleaned.texcoords
    axes[1].triplot(uv[:, 0], uv[:, 1], cleaned.faces, linewidth=0.2, color="0.2")
    axes[1].set_aspect("equal")
    axes[1].set_title(f"flattened cleaned mesh ({len(cleaned.faces)} faces)", fontsize=9)
    axes[2].imshow(cleaned.texture)
    axes[2].set_title(f"unified texture map ({cleaned.texture.shape[0]} px)", fontsize=9)
    axes[3].imshow(
        render_textured_mesh(
            cleaned.vertices, cleaned.faces, cleaned.corner_uv, cleaned.texture, size=(400, 440)
        )
    )
    axes[3].set_title("cleaned mesh with its UTM", fontsize=9)
    for ax in axes:
        ax.axis("off")
    fig.suptitle(
        f"{raw.source.name if raw.source else 'raw frame'}: {counts.loc['raw', 'vertices']} "
        f"v lines, {counts.loc['raw', 'components']} components, "
        f"{counts.loc['raw', 'non_manifold_edges']} non-manifold edges and "
        f"{counts.loc['raw', 'non_manifold_vertices']} vertices before; "
        f"{counts.loc['cleaned', 'vertices']} vertices, one manifold component after",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return fig


# --- Figs. 4.10, 4.11, 4.14-4.16: defects of a raw frame and their repair -------------------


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


def vertex_fans(faces: IntArray, vertex: int) -> list[IntArray]:
    """The fans of faces around ``vertex``: faces at it joined through edges at it."""
    around = np.flatnonzero((faces == vertex).any(axis=1))
    parent = list(range(len(around)))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    others = [set(faces[f].tolist()) - {vertex} for f in around]
    for i in range(len(around)):
        for j in range(i):
            if others[i] & others[j]:
                parent[root(i)] = root(j)
    roots = np.array([root(i) for i in range(len(around))])
    return [around[roots == r] for r in np.unique(roots)]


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
    for v in non_manifold:
        fans = vertex_fans(faces, int(v))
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
    near = _near(welded.positions, cleaned_faces, case.centre, case.radius)
    return int(np.count_nonzero(added & near))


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
    raise ValueError(f"no cut patch for {kind!r}; kinds: {', '.join(CASE_TITLES)}")


def _view_basis(normal: FloatArray, tilt_deg: float) -> FloatArray:
    """``(3, 3)`` rows right, up, towards the viewer: looking down ``normal`` tilted."""
    n = normal / max(np.linalg.norm(normal), 1e-12)
    up = np.array([0.0, 1.0, 0.0]) - n[1] * n
    if np.linalg.norm(up) < 1e-6:
        up = np.array([0.0, 0.0, 1.0]) - n[2] * n
    up /= np.linalg.norm(up)
    t = np.deg2rad(tilt_deg)
    towards = np.cos(t) * n - np.sin(t) * up
    up = np.cross(towards, np.cross(up, towards))
    up /= np.linalg.norm(up)
    return np.stack([np.cross(up, towards), up, towards])


def draw_patch(
    ax: Axes,
    positions: FloatArray,
    faces: IntArray,
    colours: Sequence[str],
    basis: FloatArray,
    centre: FloatArray,
) -> None:
    """Draw triangles flat-shaded in depth order, seen through ``basis`` (see
    :func:`_view_basis`), ``centre`` at the origin of the axes."""
    if len(faces) == 0:
        return
    p = (positions - centre) @ basis.T
    corners = p[faces]
    order = np.argsort(corners[:, :, 2].mean(axis=1))
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    light = np.abs(normal[:, 2]) / np.maximum(np.linalg.norm(normal, axis=1), 1e-12)
    rgb = np.array([to_rgb(c) for c in colours]) * (0.55 + 0.45 * light)[:, None]
    ax.add_collection(
        PolyCollection(
            corners[order, :, :2],
            facecolors=rgb[order],
            edgecolors="0.25",
            linewidths=0.5,
        )
    )


CASE_TITLES = {
    "non_manifold_edge": "non-manifold edge",
    "non_manifold_vertex": "non-manifold vertex",
    "regular_hole": "regular hole",
    "hole_with_faces": "hole with faces",
    "pinched_hole": "pinched holes",
}


def repair_cases_figure(
    welded: WeldedFrame,
    cleaned_faces: IntArray,
    cases: Sequence[RepairCase],
    names: Sequence[str],
    *,
    tilt_deg: float = 35.0,
) -> tuple[Figure, pd.DataFrame]:
    """Defects of raw frames before, opened and after repair, one row per case.

    Parameters
    ----------
    welded, cleaned_faces
        Per case: the raw frame and its cleaned faces in raw position indices (sequences
        of the same length as ``cases``).
    cases
        What to show (:func:`find_repair_cases`).
    names
        Per case: the frame's name for the titles and the table.

    Returns
    -------
    Figure and a table: per case its frame, kind, centre and the faces drawn, removed
    and added.
    """
    rows = []
    fig = Figure(figsize=(10.5, 3.5 * len(cases)))
    axes = np.atleast_2d(fig.subplots(len(cases), 3))
    for row, case, frame, clean, name in zip(
        axes, cases, welded, cleaned_faces, names, strict=True
    ):
        removed, added = repair_difference(frame, clean)
        near_raw = _near(frame.positions, frame.faces, case.centre, case.radius)
        near_clean = _near(frame.positions, clean, case.centre, case.radius)
        kept = near_raw & ~removed
        defect = np.zeros(len(frame.faces), dtype=bool)
        defect[case.defect_faces] = True
        normal = mean_normal(frame.positions, frame.faces[kept & ~defect])
        basis = _view_basis(normal, tilt_deg)
        before = np.flatnonzero(near_raw)
        colour = np.where(removed[before], REMOVED, SURFACE).astype(object)
        colour[np.isin(before, case.defect_faces)] = BEFORE
        draw_patch(row[0], frame.positions, frame.faces[before], colour, basis, case.centre)
        opened = np.flatnonzero(kept)
        draw_patch(
            row[1],
            frame.positions,
            frame.faces[opened],
            [SURFACE] * len(opened),
            basis,
            case.centre,
        )
        after = np.flatnonzero(near_clean)
        colour = np.where(added[after], ADDED, SURFACE)
        draw_patch(row[2], frame.positions, clean[after], colour, basis, case.centre)
        title = CASE_TITLES[case.kind]
        for ax, what in zip(row, ("before", "removed", "repaired"), strict=True):
            ax.set_xlim(-case.radius, case.radius)
            ax.set_ylim(-case.radius, case.radius)
            ax.set_aspect("equal")
            ax.axis("off")
            ax.set_title(f"{title}: {what}", fontsize=9)
        row[0].text(-case.radius, -case.radius, name, fontsize=7, va="bottom")
        rows.append(
            {"frame": name, "kind": case.kind}
            | dict(zip(("x", "y", "z"), case.centre.round(3).tolist(), strict=True))
            | {
                "defect_faces": len(case.defect_faces),
                "faces_before": len(before),
                "faces_removed": int(np.count_nonzero(removed[before])),
                "faces_added": int(np.count_nonzero(added[after])),
                "faces_after": len(after),
            }
        )
    fig.tight_layout()
    return fig, pd.DataFrame(rows)


def _near(
    positions: FloatArray, faces: IntArray, centre: FloatArray, radius: float
) -> npt.NDArray[np.bool_]:
    """``(m,) bool``: faces whose centroid lies within ``radius`` of ``centre`` (a cube)."""
    return np.all(np.abs(positions[faces].mean(axis=1) - centre) < 1.2 * radius, axis=1)


# --- Fig. 4.19: a new face's uv triangle scaled under the perimeter threshold ---------------


def scaled_uv_figure(
    atlas: npt.ArrayLike,
    boxes: npt.ArrayLike,
    before: FloatArray,
    after: FloatArray,
    threshold: float,
) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.19: uv triangles of new faces before and after scaling (4.4.6).

    Parameters
    ----------
    atlas, boxes
        The raw frame's atlas and its camera images (:func:`atlas_views`).
    before, after
        ``(q, 3, 2)`` atlas uv of the new faces whose smallest-perimeter choice exceeded
        the threshold, and as scaled; the first is drawn enlarged.
    threshold
        The perimeter threshold, uv units.

    Returns
    -------
    Figure and one row per face: perimeters before and after, the views of its corners.
    """
    atlas = np.asarray(atlas)
    shape = atlas.shape
    fig = Figure(figsize=(10, 4.8))
    axes = fig.subplots(1, 2)
    _image(axes[0], atlas, f"{len(before)} new faces scaled, atlas")
    _boxes(axes[0], boxes)
    for uv, colour, style in ((before, "red", "--"), (after, "lime", "-")):
        pixels = uv_to_pixel(uv, shape)
        axes[0].add_collection(
            PolyCollection(pixels, facecolors="none", edgecolors=colour, lw=0.8, linestyles=style)
        )
    b, a = uv_to_pixel(before[0], shape), uv_to_pixel(after[0], shape)
    low, high = np.minimum(b.min(0), a.min(0)), np.maximum(b.max(0), a.max(0))
    margin = 0.15 * (high - low).max() + 4
    axes[1].imshow(atlas)
    axes[1].add_patch(
        _outline(b, "red", "--", f"smallest-perimeter uv ({uv_perimeter(before[0]):.3f})")
    )
    axes[1].add_patch(_outline(a, "lime", "-", f"scaled ({uv_perimeter(after[0]):.3f})"))
    axes[1].set_xlim(low[0] - margin, high[0] + margin)
    axes[1].set_ylim(high[1] + margin, low[1] - margin)
    axes[1].legend(loc="lower left", fontsize=7)
    axes[1].set_title(f"one of them enlarged; threshold {threshold:.3f}", fontsize=9)
    axes[1].axis("off")
    fig.tight_layout()
    views = [cross_view_faces(uv, boxes, shape) for uv in (before, after)]
    table = pd.DataFrame(
        {
            "face": np.arange(len(before)),
            "perimeter_before": uv_perimeter(before),
            "perimeter_after": uv_perimeter(after),
            "threshold": threshold,
            "spans_views_before": views[0],
            "spans_views_after": views[1],
        }
    )
    return fig, table


def _outline(points: FloatArray, colour: str, style: str, label: str) -> Polygon:
    """An unfilled matplotlib polygon of ``(3, 2)`` pixel positions."""
    return Polygon(points, closed=True, fill=False, ec=colour, lw=2, ls=style, label=label)


# --- Fig. 4.25: the flattening failure and the outline that avoids it -----------------------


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


def checker_texture(size: int = 256, squares: int = 16) -> npt.NDArray[np.uint8]:
    """A ``(size, size, 3)`` checkerboard of ``squares`` per side (shows a map's stretch)."""
    k = (np.arange(size) * squares // size) % 2
    board = (k[:, None] ^ k[None, :]).astype(bool)
    return np.where(board[..., None], [40, 70, 160], [235, 235, 235]).astype(np.uint8)


def stretch_ratio(positions: FloatArray, faces: IntArray, uv: FloatArray) -> float:
    """Spread of a map's area scale: the 95th over the 5th percentile of per-face uv area
    over surface area (1 for a map that scales every face alike)."""
    corners, flat = positions[faces], uv[faces]
    area = np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    )
    d1, d2 = flat[:, 1] - flat[:, 0], flat[:, 2] - flat[:, 0]
    scale = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(area, 1e-12)
    low, high = np.percentile(scale, [5, 95])
    return float(high / max(low, 1e-300))


def flattening_failure_figure(
    cleaned: CaptureMesh, loops: pd.DataFrame, failed_uv: FloatArray, failed_utm: npt.ArrayLike
) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.25: a cleaned frame flattened with the outline of largest vector area pinned
    (the pipeline's choice, top row) and with an inner loop pinned (the thesis's failure:
    texture pouring out of the loop, bottom row): each map with its loops, the UTM it
    gives, and the frame rendered with a checkerboard through it.

    ``loops`` is :func:`loop_table` with a ``pinned`` column marking the wrong loop;
    ``failed_uv (k, 2)`` and ``failed_utm`` the map and UTM with it pinned. Returns the
    figure and ``loops`` with both maps' :func:`stretch_ratio` in its ``attrs``.
    """
    wrong = int(loops.index[loops["pinned"]][0])
    outline = int(loops.index[loops["outline"]][0])
    checker = checker_texture()
    fig = Figure(figsize=(11, 7.6))
    axes = fig.subplots(2, 3)
    stretch = {}
    for row, uv, utm, what in (
        (axes[0], cleaned.texcoords, cleaned.texture, f"outline (loop {outline}) pinned"),
        (axes[1], failed_uv, np.asarray(failed_utm), f"loop {wrong} pinned"),
    ):
        row[0].triplot(uv[:, 0], uv[:, 1], cleaned.faces, linewidth=0.15, color="0.6")
        for index, colour in ((outline, "tab:blue"), (wrong, "red")):
            loop = loops.attrs["loops"][index]
            closed = np.r_[loop, loop[:1]]
            row[0].plot(uv[closed, 0], uv[closed, 1], color=colour, lw=1.5)
        row[0].set_aspect("equal")
        row[0].axis("off")
        row[0].set_title(f"{what}: outline blue, loop {wrong} red", fontsize=9)
        _image(row[1], utm, "its UTM")
        stretch[what] = stretch_ratio(cleaned.vertices, cleaned.faces, uv)
        _image(
            row[2],
            _render(cleaned.vertices, cleaned.faces, uv[cleaned.faces], checker),
            f"checkerboard through it (area stretch x{stretch[what]:.0f})",
        )
    row = loops.loc[wrong]
    fig.suptitle(
        f"flattening failure: loop {wrong} ({row['vertices']} vertices, "
        f"{row['perimeter_mm']:.0f} mm) pinned instead of the outline "
        f"({loops.loc[outline, 'perimeter_mm']:.0f} mm, "
        f"{loops.loc[outline, 'vector_area_mm2']:.0f} mm^2 vector area)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    table = loops.copy()
    table["area_stretch_when_pinned"] = np.where(
        table["pinned"], stretch[f"loop {wrong} pinned"], np.nan
    )
    table.loc[table["outline"], "area_stretch_when_pinned"] = stretch[
        f"outline (loop {outline}) pinned"
    ]
    return fig, table
