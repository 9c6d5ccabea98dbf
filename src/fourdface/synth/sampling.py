"""A frame's fresh triangulation of the canonical chart: blue-noise points and Delaunay.

:func:`sample_chart` spreads about ``n_vertices`` points over the chart, even over the
surface in 3D and denser on the face (a rotated, shifted, jittered lattice thinned by
ordered dithering, so that no two frames share a vertex); :func:`triangulate` joins them
(none across a hole) and :func:`well_shaped` drops the triangles stretched across a crease
or thin. Part of :func:`fourdface.synth.capture.capture_frame`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import Delaunay

from fourdface.mesh.geometry import doubled_areas

ChartFn = Callable[[npt.NDArray[np.float64]], npt.NDArray[Any]]
"""A function of chart points ``st (N, 2)``: surface ``(N, 3)`` mm, albedo ``(N, 3)`` in
[0, 1], or hole mask ``(N,)`` bool."""
STRETCH_LIMIT = 3.0
"""Triangles with an edge this many times longer than the chart predicts are dropped."""
MIN_QUALITY = (0.05, 0.1)
"""Triangles of radius-ratio quality (see :func:`_quality`) below these in 3D and in the
chart are dropped (the chart's triangles are all well shaped but the slivers along its
edge)."""
AREA_CAP_QUANTILE = 0.9
"""Sampling follows the surface's area element up to this quantile of it (see
:func:`sample_chart`)."""
_LATTICE_JITTER = 0.3
_DENSITY_GRID = 49
_NORMAL_STEP = 1e-3
_BAYER_LEVELS = 3


def sample_chart(
    surface_fn: ChartFn, hole_fn: ChartFn, n_vertices: int, rng: np.random.Generator
) -> npt.NDArray[np.float64]:
    """Blue-noise chart points, even over the surface in 3D and denser on the face.

    A jittered square lattice, rotated and shifted at random, is thinned by ordered
    (Bayer) dithering against the target density: the surface's area element times a face
    emphasis (1 on the face, 0.5 on chest and ears). The area element is capped at its
    :data:`AREA_CAP_QUANTILE` quantile over the skin, so that broad shoulders and creases
    do not take the bulk of the points (their 3D density is lower). Points in holes are
    dropped.

    Parameters
    ----------
    surface_fn, hole_fn
        As for :func:`~fourdface.synth.capture.capture_frame`.
    n_vertices
        Expected number of points outside holes.
    rng
        Random source (lattice rotation, offset, jitter, dither phase).

    Returns
    -------
    numpy.ndarray
        ``(N, 2) float64`` chart points in ``[-1, 1]^2``, N close to ``n_vertices``.
    """
    axis = np.linspace(-1.0, 1.0, _DENSITY_GRID)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    _, _, area = _surface_frame(surface_fn, grid)
    skin = ~np.asarray(hole_fn(grid), dtype=bool)
    if not skin.any():
        raise ValueError("the surface has no area outside its holes")
    area = np.minimum(area, np.quantile(area[skin], AREA_CAP_QUANTILE))
    density = (area * _face_emphasis(grid)).reshape(_DENSITY_GRID, _DENSITY_GRID)
    mean_density = float(np.mean(np.where(skin.reshape(density.shape), density, 0.0)))
    peak = float(density.max())
    spacing = np.sqrt(4.0 * mean_density / (peak * n_vertices))
    points, rank = _dithered_lattice(spacing, rng)
    cell = (points + 1.0) / 2.0 * (_DENSITY_GRID - 1)
    local = ndimage.map_coordinates(density, cell.T, order=1, mode="nearest") / peak
    points = points[local > rank]
    points = points[~np.asarray(hole_fn(points), dtype=bool)]
    if len(points) < 3:
        raise ValueError(f"only {len(points)} points landed on the surface")
    return points


def _face_emphasis(st: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(N,)`` relative sampling density: 1 on the face, falling to 0.5 on chest and ears."""
    s, t = st[:, 0], st[:, 1]
    return 0.5 + 0.5 * np.exp(-((s / 0.6) ** 4) - ((t - 0.35) / 0.7) ** 4)


def _bayer_thresholds(levels: int) -> npt.NDArray[np.float64]:
    """``(2^levels, 2^levels)`` ordered-dither thresholds in (0, 1)."""
    matrix = np.zeros((1, 1))
    for _ in range(levels):
        matrix = np.block([[4 * matrix, 4 * matrix + 2], [4 * matrix + 3, 4 * matrix + 1]])
    return (matrix + 0.5) / matrix.size


def _dithered_lattice(
    spacing: float, rng: np.random.Generator
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """A jittered lattice over ``[-1, 1]^2``, randomly rotated and shifted.

    Returns
    -------
    points
        ``(L, 2)`` chart points.
    rank
        ``(L,)`` dither threshold of each point: keeping the points whose relative target
        density exceeds it gives evenly spread points at any density.
    """
    half = int(np.ceil(np.sqrt(2.0) / spacing)) + 1
    i, j = np.meshgrid(np.arange(-half, half + 1), np.arange(-half, half + 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    lattice = np.stack([i, j], axis=1) + rng.uniform(-_LATTICE_JITTER, _LATTICE_JITTER, (i.size, 2))
    angle = rng.uniform(0.0, np.pi / 2)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    points = (lattice + rng.uniform(0.0, 1.0, 2)) * spacing @ rotation.T
    thresholds = _bayer_thresholds(_BAYER_LEVELS)
    size = thresholds.shape[0]
    phase = rng.integers(size, size=2)
    rank = thresholds[(i + phase[0]) % size, (j + phase[1]) % size]
    inside = np.all(np.abs(points) <= 1.0, axis=1)
    return points[inside], rank[inside]


def _surface_frame(
    surface_fn: ChartFn, st: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Points, unnormalised normals ``dp/ds x dp/dt`` and area elements at ``st``.

    Derivatives are forward differences of step :data:`_NORMAL_STEP` (backward where the
    step would leave the chart), so ``surface_fn`` is evaluated three times per point and
    only inside ``[-1, 1]^2``.

    Returns
    -------
    tuple
        ``(N, 3)`` mm, ``(N, 3)`` mm^2, ``(N,)`` mm^2 per unit chart area.
    """
    n = len(st)
    step = np.where(st + _NORMAL_STEP <= 1.0, _NORMAL_STEP, -_NORMAL_STEP)
    probes = [st, st + step * [1.0, 0.0], st + step * [0.0, 1.0]]
    values = np.asarray(surface_fn(np.concatenate(probes)), dtype=np.float64).reshape(3, n, 3)
    ds = (values[1] - values[0]) / step[:, :1]
    dt = (values[2] - values[0]) / step[:, 1:]
    cross = np.cross(ds, dt)
    return values[0], cross, np.linalg.norm(cross, axis=1)


def surface_points(
    surface_fn: ChartFn, st: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Surface points, unit normals ``dp/ds x dp/dt`` and chart scales at ``st``.

    Returns
    -------
    tuple
        ``(N, 3)`` mm, ``(N, 3)``, ``(N,)`` mm per chart unit (the square root of the
        area element).
    """
    points, cross, area = _surface_frame(surface_fn, st)
    return points, cross / np.maximum(area, 1e-12)[:, None], np.sqrt(area)


def triangulate(st: npt.NDArray[np.float64], hole_fn: ChartFn) -> npt.NDArray[np.int64]:
    """Delaunay triangles of ``st``, counter-clockwise in the chart, none across a hole.

    A triangle is dropped when its centroid or an edge midpoint is in a hole.
    """
    faces = Delaunay(st).simplices.astype(np.int64)
    a, b, c = st[faces[:, 0]], st[faces[:, 1]], st[faces[:, 2]]
    clockwise = cross2(b - a, c - a) < 0
    faces[clockwise] = faces[clockwise][:, ::-1]
    probes = np.concatenate([(a + b + c) / 3.0, (a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0])
    in_hole = np.asarray(hole_fn(probes), dtype=bool).reshape(4, -1).any(axis=0)
    return faces[~in_hole]


def cross2(u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(N,)`` z components of the cross products of 2D vectors ``u, v (N, 2)``."""
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def well_shaped(
    xyz: npt.NDArray[np.float64],
    st: npt.NDArray[np.float64],
    scale: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
) -> npt.NDArray[np.bool_]:
    """``(m,) bool``: triangles neither stretched across a fold of the chart nor thin.

    An edge is stretched when its 3D length exceeds :data:`STRETCH_LIMIT` times its chart
    length times the mean chart scale of its ends (it spans a crease such as the lips' or
    the eyelids' borders); a triangle is thin when its radius-ratio quality in 3D or in
    the chart is below :data:`MIN_QUALITY`.
    """
    corners, chart_corners, corner_scale = xyz[faces], st[faces], scale[faces]
    length = np.linalg.norm(corners[:, [1, 2, 0]] - corners, axis=2)
    chart = np.linalg.norm(chart_corners[:, [1, 2, 0]] - chart_corners, axis=2)
    expected = chart * 0.5 * (corner_scale + corner_scale[:, [1, 2, 0]])
    area_3d = 0.5 * doubled_areas(xyz, faces)
    a, b, c = chart_corners[:, 0], chart_corners[:, 1], chart_corners[:, 2]
    area_chart = 0.5 * np.abs(cross2(b - a, c - a))
    fat = (_quality(area_3d, length) >= MIN_QUALITY[0]) & (
        _quality(area_chart, chart) >= MIN_QUALITY[1]
    )
    return np.all(length <= STRETCH_LIMIT * expected, axis=1) & fat


def _quality(
    area: npt.NDArray[np.float64], length: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``(m,)`` radius-ratio quality ``4 sqrt(3) area / sum(edge^2)``: 1 for equilateral."""
    return 4.0 * np.sqrt(3.0) * area / np.maximum(np.sum(length**2, axis=1), 1e-300)
