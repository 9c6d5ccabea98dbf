"""One raw 3dMD-style capture frame of a parametric face surface (thesis 3.2, 4.1-4.2).

:func:`capture_frame` turns a surface given over the canonical chart ``st`` in
``[-1, 1]^2`` (``s`` horizontal, ``t`` vertical: -1 upper chest, +1 forehead) into what a
3dMD system writes for one frame:

Geometry
    A fresh triangulation every frame: about ``n_vertices`` blue-noise points (a rotated,
    shifted, jittered lattice thinned by ordered dithering, so that no two frames share a
    vertex) spread evenly over the surface in 3D and somewhat denser on the face, Delaunay
    triangulated in the chart. Triangles in holes (``hole_fn``), too stretched in 3D, or
    seen by no camera (occluded or at a grazing angle, as stereo would lose them) are
    dropped; what is left is cleaned to one edge- and vertex-manifold component, so that
    every defect of the frame is one :mod:`fourdface.synth.defects` put there on purpose.
    Vertices get Gaussian measurement noise along the surface normal. Faces are oriented
    with outward normals (toward the cameras).

Texture
    ``views`` virtual colour cameras (3: left, centre, right, 40 degrees apart; 2: left and
    right pods, 70 degrees apart), 1 m from the subject, each lit by its own light. Each
    renders the mesh with moderngl (an offscreen float framebuffer holding the interpolated
    chart coordinate, normal and depth of every pixel); the colour of a pixel is
    ``albedo_fn(st) * shade_fn(normal, light_dir) * gain`` plus sensor noise, so texture
    detail is per pixel, independent of mesh resolution. ``st`` is interpolated linearly
    in the image (as texture mapping does), and ``normal`` is the noise-free surface normal
    at the triangle's corners interpolated across it (Phong shading: on coarse meshes,
    curved parts are shaded as the mesh, not as the exact surface). The cameras aim at the
    frame's bounding-box centre and frame it with random margins, so where the face sits
    in the atlas changes from frame to frame whether or not the head moves. Each triangle
    takes its texture from the camera that faces it best among those that see it,
    smoothed over neighbours so that each view is a few contiguous patches. The camera
    images are placed in the square atlas side by side or stacked, in random order with
    random blank margins, a layout that changes from frame to frame (thesis Fig. 4.5).

OBJ conventions (3dMD)
    One ``vt`` per ``v`` and one ``vn`` per ``v``: ``face_texcoords`` and ``face_normals``
    equal ``faces``. A vertex used by triangles of several views is repeated, one ``v``
    line per view, with identical coordinates and that view's ``vt``; ``v`` lines are
    grouped by view. ``vt`` is the vertex's projection into its view's image, in atlas
    coordinates with ``v`` up and the origin at the bottom left.

Atlas pixel ``(row r, column c)`` has its centre at ``uv = ((c + 0.5) / S, 1 - (r + 0.5) / S)``.
Rendering is deterministic for a given ``rng`` state on a given OpenGL driver (Mesa's
llvmpipe here and in CI); other drivers may differ in pixels along triangle edges.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import Delaunay

from fourdface.io.bayer import BAYER_PATTERNS
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import (
    doubled_areas,
    edge_adjacency,
    face_cross,
    triangle_edges,
    vertex_components,
    vertex_normals,
)
from fourdface.render.gl import (
    OffscreenTarget,
    PinholeCamera,
    gl_context,
    look_rotation,
    perspective_clip,
    program,
)
from fourdface.synth.defects import DEFECT_KINDS, DefectRates, inject_defects
from fourdface.synth.texture import shade

ChartFn = Callable[[npt.NDArray[np.float64]], npt.NDArray[Any]]
"""A function of chart points ``st (N, 2)``: surface ``(N, 3)`` mm, albedo ``(N, 3)`` in
[0, 1], or hole mask ``(N,)`` bool."""
ShadeFn = Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64]], npt.NDArray[np.float64]]
"""``shade(normals (N, 3), light_dir (3,)) -> (N,)`` shading factor."""

VIEW_NAMES: dict[int, tuple[str, ...]] = {3: ("left", "centre", "right"), 2: ("left", "right")}
"""Camera names per number of views; "left" is on the subject's left (+x)."""
VIEW_AZIMUTH_DEG: dict[int, tuple[float, ...]] = {3: (40.0, 0.0, -40.0), 2: (35.0, -35.0)}
"""Camera azimuths about the vertical axis, degrees from +z toward +x."""
CAMERA_GAIN: dict[str, tuple[float, float, float]] = {
    "left": (1.04, 1.0, 0.95),
    "centre": (1.0, 1.0, 1.0),
    "right": (0.96, 1.0, 1.05),
}
"""Each camera's RGB colour gain (before a per-frame flicker of :data:`GAIN_FLICKER`)."""
GAIN_FLICKER = 0.01
"""Standard deviation of the per-frame relative change of each camera gain."""
CAMERA_DISTANCE_MM = 1000.0
"""Distance from each camera to the centre of the surface's bounding box, mm."""
LAYOUTS: tuple[str, ...] = ("side_by_side", "stacked")
"""Atlas layouts: all views in one row, or in rows of two (Fig. 4.5 a and b)."""
PIXEL_NOISE = 0.006
"""Standard deviation of the camera sensor noise (uniform), in units of full scale."""
BACKDROP = 0.08
"""Grey level of the studio backdrop behind the subject, full scale; blank atlas space is 0."""
GRAZING_COS = 0.12
"""A triangle is textured only from cameras that see it at more than this cosine."""
DEPTH_TOLERANCE_MM = 2.0
"""A triangle this far behind the surface drawn at its centroid still counts as seen."""
STRETCH_LIMIT = 3.0
"""Triangles with an edge this many times longer than the chart predicts are dropped."""
MIN_QUALITY = (0.05, 0.1)
"""Triangles of radius-ratio quality (see :func:`_quality`) below these in 3D and in the
chart are dropped (the chart's triangles are all well shaped but the slivers along its
edge)."""
AREA_CAP_QUANTILE = 0.9
"""Sampling follows the surface's area element up to this quantile of it (see
:func:`sample_chart`)."""
VIEW_SMOOTHING = (4, 0.3)
"""View label smoothing: iterations, and the weight of the neighbours' vote against the
cosine of the angle between the triangle's normal and the direction to the camera."""

_LATTICE_JITTER = 0.3
_DENSITY_GRID = 49
_NORMAL_STEP = 1e-3
_BAYER_LEVELS = 3

_VERTEX_SHADER = """
#version 330
in vec4 in_clip;
in vec2 in_st;
in vec3 in_normal;
noperspective out vec2 v_st;
noperspective out float v_depth;
noperspective out vec3 v_normal;
void main() {
    gl_Position = in_clip;
    v_st = in_st;
    v_depth = in_clip.w;
    v_normal = in_normal;
}
"""
_FRAGMENT_SHADER = """
#version 330
noperspective in vec2 v_st;
noperspective in float v_depth;
noperspective in vec3 v_normal;
layout(location = 0) out vec4 out_st;
layout(location = 1) out vec4 out_normal;
void main() {
    out_st = vec4(v_st, v_depth, 1.0);
    out_normal = vec4(normalize(v_normal), 1.0);
}
"""


@dataclass(frozen=True)
class ViewCamera(PinholeCamera):
    """One colour camera of the rig, framed for one frame: a
    :class:`~fourdface.render.gl.PinholeCamera` (``position``, ``rotation``, ``focal_px``,
    ``principal_px``; ``project`` gives view-image pixels) with its place in the atlas.

    Attributes
    ----------
    name
        ``"left"``, ``"centre"`` or ``"right"`` (see :data:`VIEW_NAMES`).
    rect
        ``(x0, y0, w, h)``: the view image's place in the atlas, pixels from the top left.
    light_dir
        ``(3,)`` unit vector from the subject toward this camera's light.
    gain
        ``(3,)`` RGB gain of this frame.
    """

    name: str
    rect: tuple[int, int, int, int]
    light_dir: npt.NDArray[np.float64]
    gain: npt.NDArray[np.float64]

    def atlas_uv(self, pixels: npt.ArrayLike, atlas_size: int) -> npt.NDArray[np.float64]:
        """``(N, 2)`` view-image pixels to atlas ``uv`` (OBJ: v up, origin bottom left)."""
        pixels = np.asarray(pixels, dtype=np.float64)
        x0, y0 = self.rect[0], self.rect[1]
        return np.stack(
            [(x0 + pixels[:, 0]) / atlas_size, 1.0 - (y0 + pixels[:, 1]) / atlas_size], axis=1
        )


@dataclass(eq=False)
class RawFrame:
    """One synthetic raw capture frame and its ground truth.

    Attributes
    ----------
    mesh
        The 3dMD-style mesh: ``texcoords`` and ``normals`` have one row per ``v`` line,
        ``face_texcoords`` and ``face_normals`` equal ``faces``, ``texture`` is ``atlas``.
    canonical
        ``(n, 2) float64``: chart coordinate ``st`` of every ``v`` line (NaN for defect
        vertices that are not skin, see :mod:`fourdface.synth.defects`).
    atlas
        ``(S, S, 3) uint8`` RGB multi-view texture atlas, row 0 at the top.
    view_of_face
        ``(m,) int64``: index into ``cameras`` of the view each triangle is textured from.
    layout
        JSON-ready description of the atlas: ``kind`` (one of :data:`LAYOUTS`),
        ``atlas_size``, ``order`` (view names in placement order) and ``rects``
        (name -> ``[x0, y0, w, h]`` pixels from the top left).
    cameras
        The cameras, in :data:`VIEW_NAMES` order.
    defects
        Number of defects of each kind injected (:data:`~fourdface.synth.defects.DEFECT_KINDS`).
    """

    mesh: CaptureMesh
    canonical: npt.NDArray[np.float64]
    atlas: npt.NDArray[np.uint8]
    view_of_face: npt.NDArray[np.int64]
    layout: dict[str, Any]
    cameras: tuple[ViewCamera, ...]
    defects: dict[str, int] = field(default_factory=lambda: dict.fromkeys(DEFECT_KINDS, 0))

    def view_image(self, view: int) -> npt.NDArray[np.uint8]:
        """``(h, w, 3) uint8``: camera ``view``'s image, cut from the atlas."""
        x0, y0, w, h = self.cameras[view].rect
        return self.atlas[y0 : y0 + h, x0 : x0 + w]


def capture_frame(
    surface_fn: ChartFn,
    albedo_fn: ChartFn,
    hole_fn: ChartFn,
    rng: np.random.Generator,
    *,
    n_vertices: int,
    atlas_size: int,
    views: int = 3,
    noise_mm: float = 0.15,
    layout: str | None = None,
    shade_fn: ShadeFn = shade,
    defect_rates: DefectRates | None = None,
) -> RawFrame:
    """Simulate one raw 3dMD frame of a surface: mesh, multi-view atlas and ground truth.

    Parameters
    ----------
    surface_fn
        ``st (N, 2) -> (N, 3)`` head-centred mm (x to the subject's left, y up, z toward
        the centre camera).
    albedo_fn
        ``st (N, 2) -> (N, 3)`` RGB reflectance in [0, 1].
    hole_fn
        ``st (N, 2) -> (N,)`` bool, True where the surface has no skin to capture (an open
        mouth, the eyes' interior, beyond the capture's edge).
    rng
        The only source of randomness: the same state gives the same frame.
    n_vertices
        Expected number of surface points sampled outside holes; the mesh has somewhat
        fewer (triangles no camera sees are dropped) before seam duplication.
    atlas_size
        Side ``S`` of the square texture atlas, pixels.
    views
        Number of colour cameras: 3 or 2 (:data:`VIEW_NAMES`).
    noise_mm
        Standard deviation of the measurement noise along the surface normal, mm.
    layout
        One of :data:`LAYOUTS`, or None for a random one.
    shade_fn
        ``(normals (N, 3), light_dir (3,)) -> (N,)`` shading; by default
        :func:`fourdface.synth.texture.shade` (Lambert with an ambient term).
    defect_rates
        When given, :func:`~fourdface.synth.defects.inject_defects` adds defects at these
        rates and :attr:`RawFrame.defects` counts them.

    Returns
    -------
    RawFrame

    Raises
    ------
    ValueError
        ``views`` or ``layout`` is not supported, or too few points land on the surface.
    RenderContextError
        No headless OpenGL context can be created.
    """
    if views not in VIEW_NAMES:
        raise ValueError(f"views must be one of {sorted(VIEW_NAMES)}, got {views}")
    if layout is not None and layout not in LAYOUTS:
        raise ValueError(f"layout must be one of {LAYOUTS} or None, got {layout!r}")
    st = sample_chart(surface_fn, hole_fn, n_vertices, rng)
    faces = _triangulate(st, hole_fn)
    xyz, normals, scale = _surface_points(surface_fn, st)
    if np.sum(normals[:, 2]) < 0:
        normals, faces = -normals, faces[:, ::-1].copy()
    faces = faces[_well_shaped(xyz, st, scale, faces)]
    xyz = xyz + rng.normal(0.0, noise_mm, size=(len(xyz), 1)) * normals
    kind = layout if layout is not None else LAYOUTS[rng.integers(len(LAYOUTS))]
    layout_desc = _atlas_layout(kind, VIEW_NAMES[views], atlas_size, rng)
    cameras = _cameras(xyz, layout_desc, views, rng)
    atlas = np.zeros((atlas_size, atlas_size, 3), dtype=np.uint8)
    cosine, visible = _shoot(cameras, atlas, xyz, st, normals, faces, albedo_fn, shade_fn, rng)
    keep = visible.any(axis=1)
    faces, cosine, visible = faces[keep], cosine[keep], visible[keep]
    kept = _manifold_component(faces, len(xyz))
    faces, cosine, visible = faces[kept], cosine[kept], visible[kept]
    labels = _assign_views(faces, cosine, visible)
    mesh, canonical = _seam_mesh(xyz, st, faces, labels, cameras, atlas)
    report = dict.fromkeys(DEFECT_KINDS, 0)
    if defect_rates is not None:
        mesh, canonical, report = inject_defects(mesh, canonical, rng, defect_rates)
    return RawFrame(
        mesh=mesh,
        canonical=canonical,
        atlas=atlas,
        view_of_face=view_of_faces(mesh, cameras, atlas_size),
        layout=layout_desc,
        cameras=tuple(cameras),
        defects=report,
    )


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
        As for :func:`capture_frame`.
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


def bayer_mosaic(rgb: npt.ArrayLike, pattern: str = "RG") -> npt.NDArray[np.uint8]:
    """The raw Bayer-mosaic image a colour camera records before colourisation (3.2.1).

    Parameters
    ----------
    rgb
        ``(H, W, 3) uint8`` RGB image, e.g. :meth:`RawFrame.view_image`.
    pattern
        Sensor pattern, named by the first two pixels of the first row, one of
        :data:`fourdface.io.bayer.BAYER_PATTERNS` (``"RG"``: R G / G B).

    Returns
    -------
    numpy.ndarray
        ``(H, W) uint8``: each pixel's sample of its filter's colour;
        :func:`fourdface.io.bayer.demosaic` with the same pattern inverts it.
    """
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"pattern must be one of {BAYER_PATTERNS}, got {pattern!r}")
    image = np.asarray(rgb)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"rgb must be an (H, W, 3) uint8 image, got {image.dtype} {image.shape}")
    channel_of = {"R": 0, "G": 1, "B": 2}
    second_row = {"RG": "GB", "BG": "GR", "GR": "BG", "GB": "RG"}[pattern]
    raw = np.empty(image.shape[:2], dtype=np.uint8)
    for row, letters in enumerate((pattern, second_row)):
        for col, letter in enumerate(letters):
            raw[row::2, col::2] = image[row::2, col::2, channel_of[letter]]
    return raw


def view_of_faces(
    mesh: CaptureMesh, cameras: tuple[ViewCamera, ...] | list[ViewCamera], atlas_size: int
) -> npt.NDArray[np.int64]:
    """The camera whose atlas rectangle holds each triangle's ``uv`` centroid.

    Returns
    -------
    numpy.ndarray
        ``(m,) int64`` index into ``cameras``, -1 for a triangle outside every rectangle.
    """
    centroid = mesh.texcoords[mesh.face_texcoords].mean(axis=1)
    x, y = centroid[:, 0] * atlas_size, (1.0 - centroid[:, 1]) * atlas_size
    view = np.full(len(centroid), -1, dtype=np.int64)
    for k, camera in enumerate(cameras):
        x0, y0, w, h = camera.rect
        view[(x >= x0) & (x <= x0 + w) & (y >= y0) & (y <= y0 + h)] = k
    return view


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


def _surface_points(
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


def _triangulate(st: npt.NDArray[np.float64], hole_fn: ChartFn) -> npt.NDArray[np.int64]:
    """Delaunay triangles of ``st``, counter-clockwise in the chart, none across a hole.

    A triangle is dropped when its centroid or an edge midpoint is in a hole.
    """
    faces = Delaunay(st).simplices.astype(np.int64)
    a, b, c = st[faces[:, 0]], st[faces[:, 1]], st[faces[:, 2]]
    clockwise = _cross2(b - a, c - a) < 0
    faces[clockwise] = faces[clockwise][:, ::-1]
    probes = np.concatenate([(a + b + c) / 3.0, (a + b) / 2.0, (b + c) / 2.0, (c + a) / 2.0])
    in_hole = np.asarray(hole_fn(probes), dtype=bool).reshape(4, -1).any(axis=0)
    return faces[~in_hole]


def _cross2(u: npt.NDArray[np.float64], v: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(N,)`` z components of the cross products of 2D vectors ``u, v (N, 2)``."""
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def _well_shaped(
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
    area_chart = 0.5 * np.abs(_cross2(b - a, c - a))
    fat = (_quality(area_3d, length) >= MIN_QUALITY[0]) & (
        _quality(area_chart, chart) >= MIN_QUALITY[1]
    )
    return np.all(length <= STRETCH_LIMIT * expected, axis=1) & fat


def _quality(
    area: npt.NDArray[np.float64], length: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``(m,)`` radius-ratio quality ``4 sqrt(3) area / sum(edge^2)``: 1 for equilateral."""
    return 4.0 * np.sqrt(3.0) * area / np.maximum(np.sum(length**2, axis=1), 1e-300)


def _atlas_layout(
    kind: str, names: tuple[str, ...], atlas_size: int, rng: np.random.Generator
) -> dict[str, Any]:
    """Random placement of the views in the atlas (see :attr:`RawFrame.layout`).

    ``side_by_side``: one row of equal cells; ``stacked``: rows of two cells (three views:
    two above or below the third). Each view is a portrait rectangle of even size inside
    its cell, scaled and offset at random.
    """
    order = [names[k] for k in rng.permutation(len(names))]
    rows = (
        [order] if kind == "side_by_side" else [order[i : i + 2] for i in range(0, len(order), 2)]
    )
    rows = [rows[k] for k in rng.permutation(len(rows))]
    cell_h = atlas_size // len(rows)
    rects: dict[str, list[int]] = {}
    for r, row in enumerate(rows):
        cell_w = atlas_size // len(row)
        for c, name in enumerate(row):
            if kind == "side_by_side":
                w = cell_w * rng.uniform(0.86, 1.0)
                h = min(w * rng.uniform(1.25, 1.6), cell_h)
            else:
                h = cell_h * rng.uniform(0.86, 1.0)
                w = min(h * rng.uniform(0.65, 0.8), cell_w)
            w, h = 2 * int(w // 2), 2 * int(h // 2)
            x0 = c * cell_w + int(rng.integers(0, cell_w - w + 1))
            y0 = r * cell_h + int(rng.integers(0, cell_h - h + 1))
            rects[name] = [x0, y0, w, h]
    return {"kind": kind, "atlas_size": atlas_size, "order": order, "rects": rects}


def _cameras(
    xyz: npt.NDArray[np.float64], layout: dict[str, Any], views: int, rng: np.random.Generator
) -> list[ViewCamera]:
    """The rig's cameras aimed at the surface's bounding-box centre, each framing the
    surface inside its atlas rectangle with a random margin and offset."""
    centre = (xyz.min(axis=0) + xyz.max(axis=0)) / 2.0
    cameras = []
    for name, azimuth in zip(VIEW_NAMES[views], VIEW_AZIMUTH_DEG[views], strict=True):
        phi = np.deg2rad(azimuth)
        back = np.array([np.sin(phi), 0.0, np.cos(phi)])
        rotation = look_rotation(-back)
        position = centre + CAMERA_DISTANCE_MM * back
        q = (xyz - position) @ rotation.T
        x, y = q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]
        rect = tuple(layout["rects"][name])
        w, h = rect[2], rect[3]
        focal = (1.0 - rng.uniform(0.04, 0.12)) * min(w / np.ptp(x), h / np.ptp(y))
        slack = np.array([w - focal * np.ptp(x), h - focal * np.ptp(y)])
        shift = rng.uniform(-0.4, 0.4, 2) * slack
        principal = np.array(
            [
                w / 2 - focal * (x.max() + x.min()) / 2 + shift[0],
                h / 2 + focal * (y.max() + y.min()) / 2 + shift[1],
            ]
        )
        gain = np.asarray(CAMERA_GAIN[name]) * (1.0 + rng.normal(0.0, GAIN_FLICKER, 3))
        cameras.append(
            ViewCamera(
                position=position,
                rotation=rotation,
                focal_px=float(focal),
                principal_px=principal,
                name=name,
                rect=rect,
                light_dir=back,
                gain=gain,
            )
        )
    return cameras


def _shoot(
    cameras: list[ViewCamera],
    atlas: npt.NDArray[np.uint8],
    xyz: npt.NDArray[np.float64],
    st: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    albedo_fn: ChartFn,
    shade_fn: ShadeFn,
    rng: np.random.Generator,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Photograph the surface with every camera into its rectangle of ``atlas``.

    Returns
    -------
    cosine
        ``(m, V)``: how each triangle faces each camera (see :func:`_visibility`).
    visible
        ``(m, V) bool``: each camera sees each triangle, at more than :data:`GRAZING_COS`.
    """
    facing = _Facing.of(xyz, normals, faces)
    seen = []
    for camera in cameras:
        pixels, depth = camera.project(xyz), camera.camera_coordinates(xyz)[:, 2]
        st_buffer, normal_buffer = _render_view(camera.rect, pixels, depth, st, normals, faces)
        x0, y0, w, h = camera.rect
        atlas[y0 : y0 + h, x0 : x0 + w] = _photograph(
            st_buffer, normal_buffer, camera, albedo_fn, shade_fn, rng
        )
        seen.append(_visibility(camera, facing, faces, pixels, depth, st_buffer))
    cosine = np.stack([c for c, _ in seen], axis=1)
    return cosine, np.stack([v for _, v in seen], axis=1) & (cosine > GRAZING_COS)


def _render_view(
    rect: tuple[int, int, int, int],
    pixels: npt.NDArray[np.float64],
    depth: npt.NDArray[np.float64],
    st: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Rasterise the mesh as a camera sees it (back faces culled, depth tested).

    Parameters
    ----------
    rect
        The camera's atlas rectangle ``(x0, y0, w, h)``; the image is ``w x h``.
    pixels, depth
        ``(n, 2)`` image positions (pixels, y down) and ``(n,)`` depths (mm) of the
        vertices in the camera.
    st, normals
        ``(n, 2)`` chart coordinates and ``(n, 3)`` unit surface normals of the vertices.
    faces
        ``(m, 3)`` triangles.

    Returns
    -------
    st_buffer
        ``(h, w, 4) float32``, row 0 at the top: chart ``s``, ``t`` (interpolated linearly
        in the image, as texture mapping does), depth along the camera's axis (mm),
        coverage (1 or 0).
    normal_buffer
        ``(h, w, 4) float32``: the interpolated unit surface normal, coverage.
    """
    ctx = gl_context()
    w, h = rect[2], rect[3]
    clip = perspective_clip(pixels, depth, (w, h))
    attributes = np.concatenate([clip, st, normals], axis=1).astype("f4")
    with OffscreenTarget((w, h), ((4, "f4"), (4, "f4"))) as target:
        vbo = ctx.buffer(attributes.tobytes())
        ibo = ctx.buffer(faces.astype("i4").tobytes())
        vao = ctx.vertex_array(
            program(_VERTEX_SHADER, _FRAGMENT_SHADER),
            [(vbo, "4f 2f 3f", "in_clip", "in_st", "in_normal")],
            index_buffer=ibo,
        )
        try:
            target.draw(vao, cull=True)
            st_buffer, normal_buffer = (target.read(4, k, "f4") for k in (0, 1))
        finally:
            for resource in (vao, ibo, vbo):
                resource.release()
    return st_buffer, normal_buffer


def _photograph(
    st_buffer: npt.NDArray[np.float32],
    normal_buffer: npt.NDArray[np.float32],
    camera: ViewCamera,
    albedo_fn: ChartFn,
    shade_fn: ShadeFn,
    rng: np.random.Generator,
) -> npt.NDArray[np.uint8]:
    """The camera's 8-bit image: shaded albedo on the skin, backdrop elsewhere, noise.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3) uint8`` RGB, row 0 at the top.
    """
    h, w = st_buffer.shape[:2]
    texels = st_buffer.reshape(-1, 4)
    covered = np.flatnonzero(texels[:, 3] > 0.0)
    # take along axis 0 gathers the covered pixels' rows faster than fancy indexing
    st = texels.take(covered, axis=0)[:, :2].astype(np.float64)
    normals = normal_buffer.reshape(-1, 4).take(covered, axis=0)[:, :3].astype(np.float64)
    albedo = np.asarray(albedo_fn(st), dtype=np.float64)
    shade = np.asarray(shade_fn(normals, camera.light_dir), dtype=np.float64)
    image = np.full((h * w, 3), BACKDROP, dtype=np.float32)
    lit = albedo * shade[:, None]
    lit *= camera.gain
    image[covered] = lit
    # the same float32 operations as image += k * (noise - 0.5) and
    # clip(image * 255 + 0.5), in place
    noise = rng.random(image.shape, dtype=np.float32)
    noise -= np.float32(0.5)
    noise *= np.float32(np.sqrt(12.0) * PIXEL_NOISE)
    image += noise
    image *= np.float32(255.0)
    image += np.float32(0.5)
    np.clip(image, 0.0, 255.0, out=image)
    return image.astype(np.uint8).reshape(h, w, 3)


class _Facing(NamedTuple):
    """What :func:`_visibility` needs of the triangles whatever the camera, ``(m, 3)``
    or ``(m,)``: computed once per frame, not once per camera."""

    centroid: npt.NDArray[np.float64]
    """Corner mean, mm."""
    normal: npt.NDArray[np.float64]
    """Sum of the noise-free surface normals at the corners."""
    normal_length: npt.NDArray[np.float64]
    """Length of ``normal``."""
    measured: npt.NDArray[np.float64]
    """Normal of the measured (noisy) triangle, :func:`~fourdface.mesh.geometry.face_cross`."""

    @classmethod
    def of(
        cls,
        xyz: npt.NDArray[np.float64],
        normals: npt.NDArray[np.float64],
        faces: npt.NDArray[np.int64],
    ) -> _Facing:
        """The triangles ``faces (m, 3)`` of vertices ``xyz (n, 3)`` (mm) with unit
        normals ``normals (n, 3)`` of the noise-free surface there."""
        normal = normals[faces].sum(axis=1)
        return cls(
            centroid=xyz[faces].mean(axis=1),
            normal=normal,
            normal_length=np.linalg.norm(normal, axis=1),
            measured=face_cross(xyz, faces),
        )


def _visibility(
    camera: ViewCamera,
    facing: _Facing,
    faces: npt.NDArray[np.int64],
    pixels: npt.NDArray[np.float64],
    depth: npt.NDArray[np.float64],
    st_buffer: npt.NDArray[np.float32],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """How each triangle faces ``camera`` and whether the camera sees it.

    A triangle is seen when it faces the camera (both the surface and the measured
    triangle, which noise can flip when it is tiny) and its centroid is not behind the
    surface drawn at the centroid's pixel: its depth exceeds the drawn depth by less than
    :data:`DEPTH_TOLERANCE_MM` plus the change of its own depth over one pixel (the
    pixel centre may be up to 0.7 pixels from the centroid). This works for triangles of
    any size, also those smaller than a pixel.

    Parameters
    ----------
    camera
        The camera.
    facing
        The triangles' camera-independent geometry.
    faces
        ``(m, 3)`` triangles, as rendered into ``st_buffer``.
    pixels, depth
        ``(n, 2)`` image positions and ``(n,)`` depths of the vertices in the camera.
    st_buffer
        The first buffer of :func:`_render_view`.

    Returns
    -------
    cosine
        ``(m,)``: cosine between the surface normal at the triangle (the mean of its
        corners', so measurement noise does not fray the seams) and the direction to the
        camera.
    visible
        ``(m,) bool``.
    """
    toward = camera.position - facing.centroid
    cosine = np.sum(facing.normal * toward, axis=1) / np.maximum(
        facing.normal_length * np.linalg.norm(toward, axis=1), 1e-300
    )
    front = (np.sum(facing.measured * toward, axis=1) > 0.0) & (cosine > 0.0)
    pixel, depth = pixels[faces], depth[faces]
    h, w = st_buffer.shape[:2]
    column = np.clip(pixel[:, :, 0].mean(axis=1).astype(np.int64), 0, w - 1)
    row = np.clip(pixel[:, :, 1].mean(axis=1).astype(np.int64), 0, h - 1)
    drawn = np.where(st_buffer[row, column, 3] > 0.0, st_buffer[row, column, 2], np.inf)
    tolerance = DEPTH_TOLERANCE_MM + _depth_slope(pixel, depth)
    return cosine, front & (depth.mean(axis=1) <= drawn + tolerance)


def _depth_slope(
    pixel: npt.NDArray[np.float64], depth: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``(m,)`` change of depth per pixel across each triangle (mm per pixel).

    Parameters
    ----------
    pixel
        ``(m, 3, 2)`` image positions of the corners.
    depth
        ``(m, 3)`` depths of the corners, mm.
    """
    along = pixel[:, 1:] - pixel[:, :1]
    rise = depth[:, 1:] - depth[:, :1]
    gradient = np.stack(
        [
            rise[:, 0] * along[:, 1, 1] - rise[:, 1] * along[:, 0, 1],
            along[:, 0, 0] * rise[:, 1] - along[:, 1, 0] * rise[:, 0],
        ],
        axis=1,
    )
    area = np.maximum(np.abs(_cross2(along[:, 0], along[:, 1])), 1e-12)
    return np.linalg.norm(gradient, axis=1) / area


def _manifold_component(faces: npt.NDArray[np.int64], n_vertices: int) -> npt.NDArray[np.bool_]:
    """``(m,) bool``: the triangles kept to leave one vertex-manifold component.

    ``faces`` are a subset of a planar triangulation, so every edge has at most two
    triangles and the triangles around a vertex form paths or one closed fan; a vertex
    with more than two boundary edges has several fans (a bowtie). Triangles at bowties
    are dropped until there are none, then the component with most triangles is kept.
    """
    keep = np.ones(len(faces), dtype=bool)
    while True:
        edges, side = triangle_edges(faces[keep])
        count = np.bincount(side.ravel(), minlength=len(edges))
        boundary = edges[count == 1].ravel()
        bowtie = np.bincount(boundary, minlength=n_vertices) > 2
        at_bowtie = bowtie[faces[keep]].any(axis=1)
        if not at_bowtie.any():
            break
        keep[np.flatnonzero(keep)[at_bowtie]] = False
    kept = np.flatnonzero(keep)
    face_label = vertex_components(edges, n_vertices)[faces[kept, 0]]
    largest = np.argmax(np.bincount(face_label))
    keep[kept[face_label != largest]] = False
    return keep


def _assign_views(
    faces: npt.NDArray[np.int64],
    cosine: npt.NDArray[np.float64],
    visible: npt.NDArray[np.bool_],
) -> npt.NDArray[np.int64]:
    """``(m,)`` the view each triangle takes its texture from.

    Each triangle starts with the camera that faces it best among those that see it; then,
    :data:`VIEW_SMOOTHING` times, it takes the visible camera maximising the cosine plus a
    weighted share of its edge neighbours already on that camera, which removes speckle
    and leaves contiguous patches.
    """
    iterations, weight = VIEW_SMOOTHING
    score = np.where(visible, cosine, -np.inf)
    labels = np.argmax(score, axis=1)
    adjacency = edge_adjacency(faces)
    degree = np.maximum(np.asarray(adjacency.sum(axis=1)), 1.0)
    rows = np.arange(len(faces))
    for _ in range(iterations):
        onehot = np.zeros_like(score)
        onehot[rows, labels] = 1.0
        labels = np.argmax(score + weight * (adjacency @ onehot) / degree, axis=1)
    return labels


def _seam_mesh(
    xyz: npt.NDArray[np.float64],
    st: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    labels: npt.NDArray[np.int64],
    cameras: list[ViewCamera],
    atlas: npt.NDArray[np.uint8],
) -> tuple[CaptureMesh, npt.NDArray[np.float64]]:
    """The 3dMD-style mesh: one ``v`` line per (vertex, view) pair in use.

    Returns
    -------
    mesh
        :class:`CaptureMesh`, ``v`` lines grouped by view, triangles grouped by view.
    canonical
        ``(n, 2)`` chart coordinate of every ``v`` line.
    """
    n = len(xyz)
    order = np.argsort(labels, kind="stable")
    faces, labels = faces[order], labels[order]
    keys, inverse = np.unique(labels[:, None] * n + faces, return_inverse=True)
    view, vertex = keys // n, keys % n
    lines = inverse.reshape(-1, 3)
    uv = np.empty((len(keys), 2))
    for k, camera in enumerate(cameras):
        mine = view == k
        uv[mine] = camera.atlas_uv(camera.project(xyz[vertex[mine]]), atlas.shape[0])
    normals = vertex_normals(xyz, faces)[vertex]
    mesh = CaptureMesh(
        vertices=xyz[vertex],
        faces=lines,
        texcoords=uv,
        face_texcoords=lines.copy(),
        normals=normals,
        face_normals=lines.copy(),
        material="material0",
        texture=atlas,
    )
    return mesh, st[vertex]
