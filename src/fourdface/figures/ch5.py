"""Figures of chapter 5: tracking and dense registration (thesis Figs. 5.3-5.23).

Drawing functions take images (renders, texture maps), pixel positions and tables and
return a :class:`matplotlib.figure.Figure`; the file-to-file entry points that read the
workflow's outputs and render the meshes are in :mod:`fourdface.stages.figures_ch5`.

Most figures are grids of :class:`Panel`: an image with, drawn over it, points (tracked
landmarks, dense points), line segments (a wireframe), filled triangles (an n-ring
neighbourhood) and boxes (a descriptor's square, a search window).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection
from scipy.spatial import Delaunay

from fourdface.io.landmarks import landmark_groups
from fourdface.mesh.geometry import triangle_cross, triangle_edges
from fourdface.render.offscreen import OrthoCamera

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

GROUP_COLOURS = {
    "eyes": "#4fc3f7",
    "nose": "#ffd54f",
    "lips_outer": "#ef5350",
    "lips_inner": "#ab47bc",
    "chin": "#66bb6a",
}
"""Colour of each landmark group (:func:`fourdface.io.landmarks.landmark_groups`)."""


def landmark_colours() -> list[str]:
    """The colour of each of the 28 landmarks, scheme order, by its group."""
    return [GROUP_COLOURS[g] for g, names in landmark_groups().items() for _ in names]


def face_camera(points: npt.ArrayLike, size: tuple[int, int], margin: float = 0.45) -> OrthoCamera:
    """A frontal orthographic camera framing ``points (n, 3)`` (mm) with ``margin`` times
    their extent added on every side (0.45 around the 28 landmarks shows the face)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    low, high = p.min(axis=0), p.max(axis=0)
    pad = margin * (high - low)
    return OrthoCamera.framing(np.stack([low - pad, high + pad]), size)


def edge_segments(xy: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """``(e, 2, 2)`` the edges of ``faces`` as segments between points ``xy (n, 2)``."""
    return np.asarray(xy, dtype=np.float64)[triangle_edges(faces)[0]]


def concave_delaunay(uv: npt.ArrayLike, max_edge_factor: float = 3.0) -> IntArray:
    """A 2D Delaunay triangulation of ``uv (n, 2)`` trimmed to a concave hull (5.2.2).

    The thesis triangulated its tracked points' uv coordinates in the Unified Texture Map
    (a concave-hull Delaunay triangulation, Fig. 5.7) to give the point cloud faces.
    Here the concave hull is that of an alpha shape: triangles with an edge longer than
    ``max_edge_factor`` times the median edge of the triangulation are dropped (they
    bridge concavities, such as the mouth, or run along the convex hull).

    Returns
    -------
    IntArray
        ``(m, 3)`` triangles indexing ``uv``, counter-clockwise in uv.
    """
    p = np.asarray(uv, dtype=np.float64)
    tri = Delaunay(p).simplices.astype(np.int64)
    corners = p[tri]
    lengths = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)
    keep = lengths.max(axis=1) <= max_edge_factor * np.median(lengths)
    tri = tri[keep]
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    tri[cross < 0] = tri[cross < 0][:, [0, 2, 1]]
    return tri


@dataclass(frozen=True)
class Panel:
    """One image of a figure and what is drawn over it (pixel coordinates: column, row).

    Attributes
    ----------
    image
        ``(H, W, 3)`` RGB (uint8 or float in [0, 1]) or ``(H, W)`` values (``cmap``).
    title
        The panel's title.
    points, point_colours, point_size
        ``(n, 2)`` markers, their colour(s) and size.
    segments, segment_colour
        ``(e, 2, 2)`` line segments (a wireframe) and their colour.
    polygons, polygon_colours
        ``(k, c, 2)`` filled polygons (triangles, squares) and their ``(k, 4)`` RGBA colours.
    boxes
        ``(column, row, width, height)`` rectangles outlined in yellow.
    cmap
        Colour map of a 2D ``image`` (with a colour bar), None for RGB.
    """

    image: npt.ArrayLike
    title: str = ""
    points: npt.ArrayLike | None = None
    point_colours: str | Sequence[str] = "red"
    point_size: float = 9.0
    segments: npt.ArrayLike | None = None
    segment_colour: str | tuple[float, ...] = "white"
    polygons: npt.ArrayLike | None = None
    polygon_colours: npt.ArrayLike | None = None
    boxes: Sequence[tuple[float, float, float, float]] = ()
    cmap: str | None = None


def draw_panel(ax, panel: Panel) -> None:
    """Draw ``panel`` into the matplotlib axes ``ax`` (no axis ticks)."""
    shown = ax.imshow(panel.image, cmap=panel.cmap, interpolation="nearest")
    if panel.cmap is not None:
        ax.figure.colorbar(shown, ax=ax, fraction=0.046, pad=0.02)
    if panel.polygons is not None and len(panel.polygons):
        ax.add_collection(
            PolyCollection(
                np.asarray(panel.polygons),
                facecolors=panel.polygon_colours,
                edgecolors="black",
                linewidths=0.3,
            )
        )
    if panel.segments is not None and len(panel.segments):
        ax.add_collection(
            LineCollection(np.asarray(panel.segments), colors=panel.segment_colour, linewidths=0.3)
        )
    if panel.points is not None and len(panel.points):
        xy = np.asarray(panel.points, dtype=np.float64).reshape(-1, 2)
        ax.scatter(
            xy[:, 0],
            xy[:, 1],
            s=panel.point_size,
            c=panel.point_colours,
            edgecolors="black",
            linewidths=0.3,
            zorder=3,
        )
    for box in panel.boxes:
        ax.add_patch(Rectangle(box[:2], box[2], box[3], fill=False, ec="yellow", lw=1.2))
    h, w = np.asarray(panel.image).shape[:2]
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_title(panel.title, fontsize=8)
    ax.set_axis_off()


def panel_grid(
    rows: Sequence[Sequence[Panel | None]], *, panel_inches: float = 2.6, title: str = ""
) -> Figure:
    """A figure of panels, row by row (``None`` leaves a cell empty)."""
    n_rows, n_cols = len(rows), max(len(r) for r in rows)
    fig = Figure(figsize=(panel_inches * n_cols, panel_inches * n_rows + (0.3 if title else 0)))
    axes = fig.subplots(n_rows, n_cols, squeeze=False)
    for i in range(n_rows):
        for j in range(n_cols):
            panel = rows[i][j] if j < len(rows[i]) else None
            if panel is None:
                axes[i, j].set_axis_off()
            else:
                draw_panel(axes[i, j], panel)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def ring_colours(ring: npt.ArrayLike, rings: int, alpha: float = 0.55) -> FloatArray:
    """``(k, 4)`` RGBA of faces by ring (0 = f_0 in red, then light to dark blue)."""
    from matplotlib import colormaps

    r = np.asarray(ring, dtype=np.int64)
    colours = colormaps["Blues"](0.35 + 0.6 * r / max(rings, 1))
    colours[r == 0] = (0.9, 0.1, 0.1, 1.0)
    colours[:, 3] = np.where(r == 0, 0.9, alpha)
    return colours


def tracked_smile_figure(
    images: Sequence[npt.ArrayLike],
    points: Sequence[npt.ArrayLike],
    labels: Sequence[str],
    errors: Mapping[str, pd.DataFrame],
    fps: float,
) -> Figure:
    """Fig. 5.17: frames of a smile with their tracked landmarks, and error over time.

    Parameters
    ----------
    images
        Renders of the frames shown (e.g. first, middle and last of a smile).
    points
        Per frame, ``(28, 2)`` pixel positions of its tracked landmarks.
    labels
        A title per frame.
    errors
        Method name -> :func:`fourdface.track.evaluate.tracking_errors` of one long
        sequence (the tracker and the optical-flow baseline), plotted over time.
    fps
        Capture rate, frames per second.
    """
    colours = landmark_colours()
    n = len(images)
    fig = Figure(figsize=(3.2 * n, 6.4), dpi=110)
    grid = fig.add_gridspec(2, n)
    for i, (image, xy, label) in enumerate(zip(images, points, labels, strict=True)):
        panel = Panel(image, label, points=xy, point_colours=colours)
        draw_panel(fig.add_subplot(grid[0, i]), panel)
    ax = fig.add_subplot(grid[1, :])
    for name, e in errors.items():
        per_frame = e.groupby("frame")["error_pct_iod"].mean()
        ax.plot(per_frame.index / fps, per_frame.to_numpy(), label=name, lw=1.2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mean landmark error (% IOD)")
    ax.legend(frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def local_search_figure(
    frame_k: Panel,
    pattern: npt.ArrayLike,
    frame_k1: Panel,
    space: npt.ArrayLike,
    scores: npt.ArrayLike,
    best: tuple[int, int],
) -> Figure:
    """Fig. 5.16: the local similarity search of one tracked point from frame k to k+1.

    Parameters
    ----------
    frame_k, frame_k1
        The two frames around the point (P_k on frame k; the initial estimate and the
        tracked P_{k+1} on frame k+1).
    pattern
        ``(r, r, 3)`` the search pattern D(P_k), RGB in [0, 1], NaN where uncovered.
    space
        ``(R, R, 3)`` the search space X_S around the initial estimate (NaN: white).
    scores
        ``(R - r + 1, R - r + 1)`` mean SSD of the pattern against each window X_i.
    best
        ``(row, column)`` of the best window in ``scores``.
    """
    r = np.asarray(pattern).shape[0]
    s = np.asarray(scores, dtype=np.float64)
    shown = np.where(np.isfinite(s), s, np.nan)
    panels = [
        frame_k,
        Panel(np.nan_to_num(pattern, nan=1.0), f"search pattern D(P_k), {r}x{r}"),
        frame_k1,
        Panel(
            np.nan_to_num(space, nan=1.0),
            "search space X_S, best window X_i",
            boxes=[(best[1] - 0.5, best[0] - 0.5, r, r)],
        ),
        Panel(
            shown,
            "SSD(D(P_k), X_i) per window",
            points=[(best[1], best[0])],
            point_colours="yellow",
            cmap="viridis",
        ),
    ]
    return panel_grid([panels], panel_inches=2.5)


@dataclass(frozen=True)
class SnapExample:
    """One mask vertex snapped onto a frame (Fig. 5.20), with the frame's faces around it.

    Attributes
    ----------
    case
        ``"face"``, ``"edge"`` or ``"vertex"``.
    triangles
        ``(k, 3, 3)`` frame faces near the closest vertex V_c, mm.
    attached
        ``(k,)`` True for the faces attached to V_c (the ones the snapping considers).
    v_i, v_r, v_c
        ``(3,)`` the warped vertex, its snapped position and the closest frame vertex, mm.
    """

    case: str
    triangles: FloatArray
    attached: npt.NDArray[np.bool_]
    v_i: FloatArray
    v_r: FloatArray
    v_c: FloatArray


def _local_frame(triangles: FloatArray) -> FloatArray:
    """Rows (e1, e2, n): ``n`` the area-weighted mean normal of ``triangles (k, 3, 3)``,
    ``e1`` the global x axis projected off it, ``e2 = n x e1``."""
    n = triangle_cross(triangles).sum(axis=0)
    n /= max(np.linalg.norm(n), 1e-300)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1), n])


def snapping_cases_figure(
    examples: Mapping[str, SnapExample | None], counts: Mapping[str, int]
) -> Figure:
    """Fig. 5.20: the three cases of snapping a warped mask vertex v_i onto a frame.

    Parameters
    ----------
    examples
        ``face``, ``edge``, ``vertex`` -> an example of the case, None where none occurred.
    counts
        Vertices snapped by each case.
    """
    captions = {
        "face": "(a) face: the normal line through v_i\nmeets a face attached to V_c",
        "edge": "(b) edge: no face; the line meets\nan edge attached to V_c",
        "vertex": "(c) vertex: neither; v_i goes\nto the closest vertex V_c",
    }
    fig = Figure(figsize=(10.5, 4.2))
    for j, case in enumerate(("face", "edge", "vertex")):
        ax = fig.add_subplot(1, 3, j + 1, projection="3d")
        ex = examples.get(case)
        title = f"{captions[case]}\n{counts.get(case, 0)} vertices"
        ax.set_title(title, fontsize=8)
        if ex is None:
            ax.text2D(0.5, 0.5, "no example in this frame", ha="center", transform=ax.transAxes)
            ax.set_axis_off()
            continue
        frame = _local_frame(ex.triangles[ex.attached])
        tri = (ex.triangles - ex.v_c) @ frame.T
        v_i, v_r = (np.stack([ex.v_i, ex.v_r]) - ex.v_c) @ frame.T
        extent = 1.15 * max(np.abs(tri[ex.attached][..., :2]).max(), np.abs(v_i[:2]).max())
        depth = 1.3 * max(np.abs(tri[ex.attached][..., 2]).max(), abs(v_i[2]), 0.1)
        near = (np.abs(tri[..., :2]) <= extent).all(axis=(1, 2)) & (
            np.abs(tri[..., 2]) <= depth
        ).all(axis=1)
        near |= ex.attached
        colours = np.where(ex.attached[:, None], [[1.0, 0.75, 0.3, 0.5]], [[0.8, 0.8, 0.8, 0.2]])
        ax.computed_zorder = False
        ax.add_collection3d(
            Poly3DCollection(tri[near], facecolors=colours[near], edgecolors="0.3", linewidths=0.5)
        )
        ax.add_collection3d(
            Line3DCollection([[v_i, v_r]], colors="black", linewidths=1.2, linestyles="--")
        )
        v_r_name = "v_r = V_c" if case == "vertex" else "v_r"
        marks = ((v_i, "red", "v_i"), (v_r, "green", v_r_name), (0.0 * v_i, "blue", "V_c"))
        for p, colour, name in marks[: 2 if case == "vertex" else 3]:
            ax.scatter(*p, color=colour, s=24, depthshade=False, zorder=5)
            ax.text(*p, f" {name}", fontsize=8, color=colour, zorder=6)
        ax.set_xlim(-extent, extent)
        ax.set_ylim(-extent, extent)
        ax.set_zlim(-depth, depth)
        ax.set_box_aspect(None, zoom=0.85)
        ax.view_init(elev=18, azim=-65)
        ax.set_xlabel("tangent (mm)", fontsize=7)
        ax.set_ylabel("tangent (mm)", fontsize=7)
        ax.set_zlabel("along the normal (mm)", fontsize=7)
        ax.tick_params(labelsize=6)
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.0, top=0.86, wspace=0.1)
    return fig
