"""Local neighbourhood descriptors on a cleaned frame (thesis 5.5.5).

A surface point P of a cleaned frame (a triangle mesh whose vertices carry one uv each in
its Unified Texture Map) is described by the texture around it *on the surface*, not in
the UTM (whose orientation changes from frame to frame):

1. the n-ring face neighbourhood of P's face (rings of faces added by shared vertices,
   Fig. 5.14);
2. the tangent plane at P, approximated by the area-weighted average normal of those
   faces, with in-plane axes fixed from the global x axis (the thesis's descriptors are
   not rotation invariant: head rotation between frames at capture rate is negligible);
3. the faces orthogonally projected onto that plane and the texture transferred by
   piecewise-affine warping: every pixel of an r x r grid centred on P is located in a
   projected triangle (front-most along the normal where the projection folds over), its
   uv interpolated barycentrically and the UTM sampled bilinearly (Fig. 5.15).

The result is an ``(r, r, 3)`` float array of RGB in [0, 1], NaN where no face of the
neighbourhood covers a pixel (holes, the mesh boundary, beyond the n rings).

The same rasterisation (:func:`rasterize_many`) gives, per pixel, the surface point under it
(face and barycentric coordinates), which the similarity search (:mod:`.search`) uses to
turn the best-matching pixel back into a point on the surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.sparse import csgraph

from fourdface.mesh.frame import FrameSurface, SurfacePoint
from fourdface.mesh.geometry import uv_to_pixel
from fourdface.mesh.surface import scan_triangles

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def ring_faces(frame: FrameSurface, seed_faces: npt.ArrayLike, rings: int) -> list[IntArray]:
    """The n-ring face neighbourhood of each of ``seed_faces`` (Fig. 5.14): ring i+1 adds
    every face sharing a vertex with rings 0..i; ``rings=0`` is the seed face itself.

    That is every face at most ``rings`` steps from the seed in the graph of faces that
    share a vertex (:attr:`fourdface.mesh.frame.FrameSurface.face_adjacency`), found by
    one breadth-first search per seed that stops at ``rings`` steps.

    Returns
    -------
    list of IntArray
        Per seed, its neighbourhood's face indices, ascending.
    """
    seeds = np.atleast_1d(np.asarray(seed_faces, dtype=np.int64))
    steps = csgraph.dijkstra(
        frame.face_adjacency, unweighted=True, indices=seeds, limit=rings + 0.5
    )
    return [np.flatnonzero(row <= rings) for row in steps.reshape(len(seeds), -1)]


def tangent_axes(frame: FrameSurface, faces: npt.ArrayLike) -> FloatArray:
    """Rows (e1, e2, n): the tangent plane of a neighbourhood (area-weighted mean face
    normal ``n``) with ``e1`` the global x axis projected into it and ``e2 = n x e1``."""
    f = np.asarray(faces, dtype=np.int64)
    n = (frame.face_normals[f] * frame.face_areas[f, None]).sum(axis=0)
    n /= max(np.linalg.norm(n), 1e-300)
    ref = np.array([1.0, 0.0, 0.0])
    if abs(ref @ n) > 0.9:  # the plane is nearly perpendicular to x: use y instead
        ref = np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return np.stack([e1, e2, n])


@dataclass(frozen=True)
class Raster:
    """Faces of a neighbourhood projected onto a plane and rasterised on a square grid.

    ``face[i, j]`` is the face under pixel (row i, column j), -1 where none; ``bary`` its
    barycentric coordinates there. Pixel (i, j) is centred at
    ``origin + (j - c) * pixel * e1 - (i - c) * pixel * e2`` (projected), c = (size-1)/2.
    """

    face: IntArray
    bary: FloatArray
    origin: FloatArray
    axes: FloatArray
    pixel: float

    @property
    def size(self) -> int:
        return int(self.face.shape[0])

    def plane_coords(self, rows: FloatArray, cols: FloatArray) -> FloatArray:
        """In-plane (e1, e2) coordinates, mm, of (possibly fractional) pixel positions."""
        c = (self.size - 1) / 2.0
        return np.stack([(cols - c) * self.pixel, -(rows - c) * self.pixel], axis=-1)


def rasterize_many(
    frame: FrameSurface,
    face_sets: list[IntArray],
    origins: npt.ArrayLike,
    axes: npt.ArrayLike,
    pixel: float,
    size: int,
) -> list[Raster]:
    """Rasterise several neighbourhoods at once (one vectorised pass over all of them).

    Neighbourhood l, the faces ``face_sets[l]``, is projected orthogonally onto the plane
    through ``origins[l]`` with rows ``axes[l]`` = (e1, e2, n); the face and barycentric
    coordinates under every pixel centre of a ``size`` x ``size`` grid of ``pixel`` mm
    centred on the origin are found over the triangles' bounding boxes, the front-most
    face along n winning where the projection folds over.
    """
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3, 3)
    n_sets = len(face_sets)
    f = np.concatenate([np.asarray(s, dtype=np.int64) for s in face_sets])
    lid = np.repeat(np.arange(n_sets), [len(s) for s in face_sets])
    tri = frame.triangles[f] - origins[lid][:, None, :]  # (m, 3, 3)
    c = (size - 1) / 2.0
    col = np.einsum("mkd,md->mk", tri, axes[lid, 0]) / pixel + c  # fractional columns
    row = c - np.einsum("mkd,md->mk", tri, axes[lid, 1]) / pixel
    depth = np.einsum("mkd,md->mk", tri, axes[lid, 2])
    out_face = np.full((n_sets, size, size), -1, dtype=np.int64)
    out_bary = np.zeros((n_sets, size, size, 3))
    t, pr, pc, bary = scan_triangles(col, row, size, 1e-12)
    if len(t):
        pid = (lid[t] * size + pr) * size + pc
        # a pixel under several triangles (on a shared edge, where the projection folds
        # over) takes the front-most (largest height along n), the first listed on a tie
        shared = np.flatnonzero(np.bincount(pid, minlength=out_face.size)[pid] > 1)
        z = (bary[shared] * depth[t[shared]]).sum(axis=1)
        order = shared[np.lexsort((-z, pid[shared]))]
        first = np.ones(len(order), dtype=bool)
        first[1:] = pid[order[1:]] != pid[order[:-1]]
        single = np.ones(len(pid), dtype=bool)
        single[shared] = False
        pick = np.concatenate([np.flatnonzero(single), order[first]])
        bary = np.clip(bary[pick], 0.0, 1.0)
        out_face.reshape(-1)[pid[pick]] = f[t[pick]]
        out_bary.reshape(-1, 3)[pid[pick]] = bary / bary.sum(axis=1, keepdims=True)
    return [Raster(out_face[i], out_bary[i], origins[i], axes[i], pixel) for i in range(n_sets)]


def sample_texture(texture: npt.NDArray[np.float32], uv: FloatArray) -> FloatArray:
    """Bilinear samples of an ``(H, W, 3)`` image at OBJ-convention uv (v up), (..., 3)."""
    h, w = texture.shape[:2]
    pixel = uv_to_pixel(uv, texture.shape)
    x = np.clip(pixel[..., 0], 0.0, w - 1.0)
    y = np.clip(pixel[..., 1], 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), w - 2)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 2)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    texels = texture.reshape(h * w, -1)
    corner = y0 * w + x0  # flat index of the top-left texel
    top = texels[corner] * (1 - fx) + texels[corner + 1] * fx
    bottom = texels[corner + w] * (1 - fx) + texels[corner + w + 1] * fx
    return np.asarray(top * (1 - fy) + bottom * fy, dtype=np.float64)


def raster_feature(frame: FrameSurface, raster: Raster, feature: str) -> FloatArray:
    """The ``texture`` (r, r, 3) or ``curvature`` (r, r, 1) under a raster's pixels."""
    return raster_features(frame, [raster], feature)[0]


def raster_features(frame: FrameSurface, rasters: list[Raster], feature: str) -> list[FloatArray]:
    """:func:`raster_feature` of several rasters of one frame in one pass."""
    if feature not in ("texture", "curvature"):
        raise ValueError(f"unknown feature {feature!r}; expected 'texture' or 'curvature'")
    faces = np.stack([r.face for r in rasters])
    bary = np.stack([r.bary for r in rasters])
    covered = faces >= 0
    corners = frame.faces[faces[covered]]
    if feature == "texture":
        out = np.full((*faces.shape, 3), np.nan)
        uv = np.einsum("kj,kjd->kd", bary[covered], frame.uv[corners])
        out[covered] = sample_texture(frame.texture, uv)
    else:
        out = np.full((*faces.shape, 1), np.nan)
        out[covered, 0] = np.einsum("kj,kj->k", bary[covered], frame.gaussian_curvature[corners])
    return list(out)


@dataclass(frozen=True)
class DescriptorParams:
    """Parameters of the texture descriptor (thesis 7.2: 8 rings).

    ``resolution`` is r (pixels a side); ``half_width_mm`` the half side of the square on
    the tangent plane, None for ``half_width_rings`` x rings x the frame's median edge
    (the square then lies inside the projected n-ring disk).
    """

    rings: int = 8
    resolution: int = 16
    half_width_mm: float | None = None
    half_width_rings: float = 0.45

    def half_width(self, frame: FrameSurface) -> float:
        if self.half_width_mm is not None:
            return float(self.half_width_mm)
        return self.half_width_rings * self.rings * frame.median_edge

    def pixel(self, frame: FrameSurface) -> float:
        return 2.0 * self.half_width(frame) / self.resolution

    def fixed(self, frame: FrameSurface) -> DescriptorParams:
        """The same parameters with the square's size resolved on ``frame`` (fixed for a
        whole track, so every descriptor of a point has the same pixel size)."""
        return DescriptorParams(self.rings, self.resolution, self.half_width(frame))


def descriptor_rasters(
    frame: FrameSurface,
    points: list[SurfacePoint],
    rings: int,
    pixel: float,
    size: int,
    axes: list[FloatArray] | None = None,
) -> list[Raster]:
    """The rasterised n-ring neighbourhoods of ``points`` on their tangent planes (or on
    the planes ``axes`` given per point)."""
    face_sets = ring_faces(frame, [p.face for p in points], rings)
    if axes is None:
        axes = [tangent_axes(frame, faces) for faces in face_sets]
    return rasterize_many(frame, face_sets, [p.xyz for p in points], axes, pixel, size)


def descriptor_raster(
    frame: FrameSurface,
    point: SurfacePoint,
    rings: int,
    pixel: float,
    size: int,
    axes: FloatArray | None = None,
) -> Raster:
    """The rasterised n-ring neighbourhood of ``point`` on its tangent plane."""
    return descriptor_rasters(frame, [point], rings, pixel, size, None if axes is None else [axes])[
        0
    ]
