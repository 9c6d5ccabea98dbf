"""Drawing functions of the chapter 5 figures (fourdface.figures.ch5) on small made data."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.patches import Rectangle

from fourdface.figures.ch5 import (
    Panel,
    SnapExample,
    concave_delaunay,
    edge_segments,
    face_camera,
    landmark_colours,
    local_search_figure,
    panel_grid,
    ring_colours,
    snapping_cases_figure,
    tracked_smile_figure,
)
from fourdface.stages.figures_ch5 import snap_example


def _grid(n: int) -> np.ndarray:
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    return np.stack([x.ravel(), y.ravel()], axis=1)


def _covers(uv: np.ndarray, tri: np.ndarray, point: np.ndarray) -> bool:
    a, b, c = uv[tri[:, 0]], uv[tri[:, 1]], uv[tri[:, 2]]

    def side(p, q):
        return (q[:, 0] - p[:, 0]) * (point[1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (
            point[0] - p[:, 0]
        )

    return bool(((side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)).any())


def test_concave_delaunay_fills_a_grid_counter_clockwise():
    uv = _grid(6)
    tri = concave_delaunay(uv)
    assert len(tri) == 2 * 5 * 5  # a regular grid: two triangles per cell
    a, b, c = uv[tri[:, 0]], uv[tri[:, 1]], uv[tri[:, 2]]
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert (cross > 0).all()


def test_concave_delaunay_leaves_a_concavity_open():
    """A U of points (a mouth): the convex hull would bridge the gap, the concave one not."""
    uv = _grid(11)
    gap = (uv[:, 0] > 0.35) & (uv[:, 0] < 0.65) & (uv[:, 1] > 0.25)
    uv = uv[~gap]
    tri = concave_delaunay(uv)
    assert not _covers(uv, tri, np.array([0.5, 0.7]))
    assert _covers(uv, tri, np.array([0.5, 0.1]))  # the U's bottom stays filled
    assert _covers(uv, tri, np.array([0.15, 0.8]))  # and its arms


def test_edge_segments_once_per_edge():
    faces = np.array([[0, 1, 2], [2, 1, 3]])
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    segments = edge_segments(xy, faces)
    assert segments.shape == (5, 2, 2)
    assert segments[2].tolist() == [[1.0, 0.0], [0.0, 1.0]]


def test_face_camera_frames_the_points_with_a_margin():
    rng = np.random.default_rng(0)
    points = rng.uniform([-40, -50, 0], [40, 30, 20], size=(28, 3))
    camera = face_camera(points, (200, 240), margin=0.45)
    xy = camera.project(points)
    assert (xy[:, 0] > 20).all() and (xy[:, 0] < 180).all()
    assert (xy[:, 1] > 20).all() and (xy[:, 1] < 220).all()


def test_landmark_and_ring_colours():
    colours = landmark_colours()
    assert len(colours) == 28 and len(set(colours)) == 5
    rgba = ring_colours(np.array([0, 1, 4, 4]), 4)
    assert rgba[0].tolist() == [0.9, 0.1, 0.1, 0.9]
    assert rgba[1, 2] > rgba[2, 2] or rgba[1, 0] > rgba[2, 0]  # outer rings darker
    assert (rgba[1:, 3] == 0.55).all()


def test_panel_grid_draws_what_each_panel_holds():
    image = np.zeros((30, 40, 3), dtype=np.uint8)
    segments = np.array([[[0.0, 0.0], [10.0, 10.0]], [[5.0, 0.0], [5.0, 20.0]]])
    polygons = np.array([[[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]]])
    fig = panel_grid(
        [
            [
                Panel(image, "a", points=[[3.0, 4.0]], segments=segments),
                Panel(image, "b", polygons=polygons, polygon_colours=[(1, 0, 0, 1)]),
            ],
            [Panel(np.ones((5, 5)), "c", boxes=[(1, 1, 2, 2)], cmap="viridis"), None],
        ]
    )
    axes = fig.axes[:4]
    assert [ax.get_title() for ax in axes] == ["a", "b", "c", ""]
    lines = [c for c in axes[0].collections if isinstance(c, LineCollection)]
    assert len(lines) == 1 and len(lines[0].get_segments()) == 2
    assert any(isinstance(c, PolyCollection) for c in axes[1].collections)
    assert sum(isinstance(p, Rectangle) for p in axes[2].patches) == 1
    assert axes[0].get_xlim() == (-0.5, 39.5)
    assert len(fig.axes) == 5  # the colour bar of the 2D panel


def test_tracked_smile_figure_plots_each_method():
    images = [np.zeros((20, 20, 3), dtype=np.uint8)] * 2
    points = [np.full((28, 2), 10.0)] * 2
    errors = {
        name: pd.DataFrame({"frame": [0, 0, 1, 1], "error_pct_iod": [1.0, 3.0, 2.0, 4.0]})
        for name in ("tracker", "flow")
    }
    fig = tracked_smile_figure(images, points, ["frame 0", "frame 1"], errors, fps=2.0)
    plot = fig.axes[-1]
    assert [line.get_label() for line in plot.get_lines()] == ["tracker", "flow"]
    assert plot.get_lines()[0].get_xydata().tolist() == [[0.0, 2.0], [0.5, 3.0]]


def test_local_search_figure_marks_the_best_window():
    r = 5
    pattern = np.random.default_rng(1).uniform(size=(r, r, 3))
    space = np.full((13, 13, 3), np.nan)
    space[4:9, 2:7] = pattern
    scores = np.full((9, 9), 1.0)
    scores[4, 2] = 0.0
    frame = Panel(np.zeros((10, 10, 3)), "frame")
    fig = local_search_figure(frame, pattern, frame, space, scores, (4, 2))
    box = next(p for p in fig.axes[3].patches if isinstance(p, Rectangle))
    assert box.get_xy() == (1.5, 3.5) and box.get_width() == r


def test_snap_example_keeps_the_faces_around_the_closest_vertex():
    x, y = np.meshgrid(np.arange(5.0), np.arange(5.0))
    vertices = np.stack([x.ravel(), y.ravel(), np.zeros(25)], axis=1)
    quads = [(i * 5 + j, i * 5 + j + 1, (i + 1) * 5 + j) for i in range(4) for j in range(4)]
    quads += [
        (i * 5 + j + 1, (i + 1) * 5 + j + 1, (i + 1) * 5 + j) for i in range(4) for j in range(4)
    ]
    faces = np.array(quads)
    example = snap_example(vertices, faces, [2.1, 1.9, 1.0], [2.1, 1.9, 0.0], "face")
    assert example.v_c.tolist() == [2.0, 2.0, 0.0]
    attached = example.triangles[example.attached]
    assert len(attached) == 6  # an interior vertex of this grid has six faces
    assert all((np.abs(t - example.v_c).sum(axis=1) == 0).any() for t in attached)
    assert len(example.triangles) > len(attached)


@pytest.mark.parametrize("missing", [None, "vertex"])
def test_snapping_cases_figure_has_a_panel_per_case(missing):
    tri = np.array([[[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]])
    ex = SnapExample(
        "face",
        tri,
        np.array([True]),
        np.array([0.2, 0.2, 0.5]),
        np.array([0.2, 0.2, 0.0]),
        np.zeros(3),
    )
    examples = {case: (None if case == missing else ex) for case in ("face", "edge", "vertex")}
    fig = snapping_cases_figure(examples, {"face": 10, "edge": 2, "vertex": 0})
    assert len(fig.axes) == 3
    assert "10 vertices" in fig.axes[0].get_title()
    texts = [t.get_text() for t in fig.axes[2].texts]
    assert ("no example in this frame" in texts) == (missing == "vertex")
