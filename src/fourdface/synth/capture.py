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

The steps live beside this module: the chart's sampling and triangulation in
:mod:`fourdface.synth.sampling`, the cameras, atlas and images in :mod:`fourdface.synth.rig`,
what each camera sees in :mod:`fourdface.synth.visibility`; this module composes them,
gives each triangle its view and builds the seam mesh.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import (
    edge_adjacency,
    triangle_edges,
    vertex_components,
    vertex_normals,
)
from fourdface.synth.defects import DEFECT_KINDS, DefectRates, inject_defects
from fourdface.synth.rig import (
    LAYOUTS,
    VIEW_NAMES,
    ShadeFn,
    ViewCamera,
    atlas_layout,
    photograph,
    render_view,
    rig_cameras,
)
from fourdface.synth.sampling import ChartFn, sample_chart, surface_points, triangulate, well_shaped
from fourdface.synth.texture import shade
from fourdface.synth.visibility import GRAZING_COS, Facing, visibility

VIEW_SMOOTHING = (4, 0.3)
"""View label smoothing: iterations, and the weight of the neighbours' vote against the
cosine of the angle between the triangle's normal and the direction to the camera."""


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
        JSON-ready description of the atlas: ``kind`` (one of :data:`~fourdface.synth.rig.LAYOUTS`),
        ``atlas_size``, ``order`` (view names in placement order) and ``rects``
        (name -> ``[x0, y0, w, h]`` pixels from the top left).
    cameras
        The cameras, in :data:`~fourdface.synth.rig.VIEW_NAMES` order.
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
        Number of colour cameras: 3 or 2 (:data:`~fourdface.synth.rig.VIEW_NAMES`).
    noise_mm
        Standard deviation of the measurement noise along the surface normal, mm.
    layout
        One of :data:`~fourdface.synth.rig.LAYOUTS`, or None for a random one.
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
    faces = triangulate(st, hole_fn)
    xyz, normals, scale = surface_points(surface_fn, st)
    if np.sum(normals[:, 2]) < 0:
        normals, faces = -normals, faces[:, ::-1].copy()
    faces = faces[well_shaped(xyz, st, scale, faces)]
    xyz = xyz + rng.normal(0.0, noise_mm, size=(len(xyz), 1)) * normals
    kind = layout if layout is not None else LAYOUTS[rng.integers(len(LAYOUTS))]
    layout_desc = atlas_layout(kind, VIEW_NAMES[views], atlas_size, rng)
    cameras = rig_cameras(xyz, layout_desc, views, rng)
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
        ``(m, V)``: how each triangle faces each camera (see
        :func:`~fourdface.synth.visibility.visibility`).
    visible
        ``(m, V) bool``: each camera sees each triangle, at more than
        :data:`~fourdface.synth.visibility.GRAZING_COS`.
    """
    facing = Facing.of(xyz, normals, faces)
    seen = []
    for camera in cameras:
        pixels, depth = camera.project(xyz), camera.camera_coordinates(xyz)[:, 2]
        st_buffer, normal_buffer = render_view(camera.rect, pixels, depth, st, normals, faces)
        x0, y0, w, h = camera.rect
        atlas[y0 : y0 + h, x0 : x0 + w] = photograph(
            st_buffer, normal_buffer, camera, albedo_fn, shade_fn, rng
        )
        seen.append(visibility(camera, facing, faces, pixels, depth, st_buffer))
    cosine = np.stack([c for c, _ in seen], axis=1)
    return cosine, np.stack([v for _, v in seen], axis=1) & (cosine > GRAZING_COS)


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
        :class:`~fourdface.mesh.capture.CaptureMesh`, ``v`` lines grouped by view, triangles
        grouped by view.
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
