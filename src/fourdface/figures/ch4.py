"""Figures of chapter 4: raw 3dMD frames, their defects and repairs, and the UTM.

Drawing functions take arrays (meshes as positions and faces, atlases and UTMs as images)
and return a :class:`matplotlib.figure.Figure`; what a figure shows is found in a raw frame
and its cleaned frame by :mod:`fourdface.figures.ch4_analysis` (the views of an atlas, the
defects of a raw frame, the faces a repair removed and added). Meshes are rendered with
:func:`fourdface.render.render_textured_mesh`; small patches around a defect are drawn
with matplotlib (flat-shaded polygons in depth order, seen obliquely).

Conventions: ``positions (n, 3)`` mm, ``faces (m, 3)`` int indices, ``corner_uv (m, 3, 2)``
atlas coordinates (OBJ: v up, origin bottom left), images ``(H, W, 3) uint8`` with row 0 at
the top.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from fourdface.figures.ch4_analysis import (
    RepairCase,
    WeldedFrame,
    atlas_layout,
    cross_view_faces,
    face_views,
    near_faces,
    repair_difference,
    stretch_ratio,
)
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import triangle_cross, uv_to_pixel
from fourdface.mesh.holes import uv_perimeter
from fourdface.mesh.structures import weld_positions
from fourdface.render import render_textured_mesh
from fourdface.utm.flatten import mean_normal

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

RENDER_SIZE = (360, 420)
"""``(width, height)`` of each mesh render, pixels."""
VIEW_COLOURS = np.array(
    [[230, 97, 1], [94, 60, 153], [27, 158, 119], [253, 184, 99], [178, 171, 210]],
    dtype=np.uint8,
)
"""RGB of the atlas's camera images in the order of
:func:`~fourdface.figures.ch4_analysis.atlas_views`."""
NO_VIEW = np.array([150, 150, 150], dtype=np.uint8)
"""RGB of faces whose uv falls in no camera image."""
BEFORE, REMOVED, ADDED, SURFACE = "#d7301f", "#fdbb84", "#31a354", "#c6dbef"
"""Patch colours: a defect's faces, faces a repair removed, faces it added, the rest."""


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
    normal = triangle_cross(corners)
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
        What to show (:func:`~fourdface.figures.ch4_analysis.find_repair_cases`).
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
        near_raw = near_faces(frame.positions, frame.faces, case.centre, case.radius)
        near_clean = near_faces(frame.positions, clean, case.centre, case.radius)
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
        The raw frame's atlas and its camera images
        (:func:`~fourdface.figures.ch4_analysis.atlas_views`).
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


def checker_texture(size: int = 256, squares: int = 16) -> npt.NDArray[np.uint8]:
    """A ``(size, size, 3)`` checkerboard of ``squares`` per side (shows a map's stretch)."""
    k = (np.arange(size) * squares // size) % 2
    board = (k[:, None] ^ k[None, :]).astype(bool)
    return np.where(board[..., None], [40, 70, 160], [235, 235, 235]).astype(np.uint8)


def flattening_failure_figure(
    cleaned: CaptureMesh, loops: pd.DataFrame, failed_uv: FloatArray, failed_utm: npt.ArrayLike
) -> tuple[Figure, pd.DataFrame]:
    """Fig. 4.25: a cleaned frame flattened with the outline of largest vector area pinned
    (the pipeline's choice, top row) and with an inner loop pinned (the thesis's failure:
    texture pouring out of the loop, bottom row): each map with its loops, the UTM it
    gives, and the frame rendered with a checkerboard through it.

    ``loops`` is :func:`~fourdface.figures.ch4_analysis.loop_table` with a ``pinned``
    column marking the wrong loop; ``failed_uv (k, 2)`` and ``failed_utm`` the map and UTM
    with it pinned. Returns the figure and ``loops`` with both maps'
    :func:`~fourdface.figures.ch4_analysis.stretch_ratio` in its ``attrs``.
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
