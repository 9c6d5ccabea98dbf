"""One frame's surface with what the queries on it need, computed once: the class that
tracking (5.5), the dense map and registration (5.6) and the automatic landmarks share.

A :class:`FrameSurface` holds a triangle mesh (mm) and, for a cleaned frame, its
per-vertex uv and its Unified Texture Map; everything derived from them (face normals and
areas, the AABB tree of closest-point queries, the face adjacency of the descriptors'
rings, the UTM as float RGB and as gray) is computed on first use and kept. It takes
arrays only: :func:`fourdface.io.cleaned.read_frame_surface` builds one from a cleaned
OBJ.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import igl
import numpy as np
import numpy.typing as npt
from scipy import sparse

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import doubled_areas, face_normals, vertex_sharing
from fourdface.mesh.surface import (
    SurfacePoints,
    aabb_tree,
    cleaned_frame_maps,
    closest_surface_points,
)

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class SurfacePoint:
    """A point on a frame's surface: its face, barycentric coordinates, position and uv."""

    face: int
    bary: FloatArray
    xyz: FloatArray
    uv: FloatArray


class FrameSurface:
    """A frame's mesh, its uv and UTM, and the cached structures of queries on it.

    Parameters
    ----------
    vertices, faces
        ``(V, 3)`` mm and ``(F, 3)`` 0-based triangles.
    uv
        ``(V, 2)`` per-vertex UTM coordinates in ``[0, 1]^2`` (OBJ convention, v up), or
        None for a mesh without one (closest-point queries only).
    utm
        ``(S, S, 3)`` Unified Texture Map, row 0 at the top: uint8, or float in [0, 1];
        None without one.

    Raises
    ------
    ValueError
        ``uv`` is not one row per vertex, or ``utm`` is not a square RGB image.
    """

    def __init__(
        self,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        uv: npt.ArrayLike | None = None,
        utm: npt.ArrayLike | None = None,
    ) -> None:
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.uv = None if uv is None else np.ascontiguousarray(uv, dtype=np.float64)
        if self.uv is not None and self.uv.shape != (len(self.vertices), 2):
            raise ValueError(f"uv must have shape ({len(self.vertices)}, 2), got {self.uv.shape}")
        self.utm = None if utm is None else np.asarray(utm)
        if self.utm is not None and (self.utm.ndim != 3 or self.utm.shape[0] != self.utm.shape[1]):
            raise ValueError(f"the UTM must be a square (S, S, 3) image, got {self.utm.shape}")

    @classmethod
    def from_mesh(cls, mesh: CaptureMesh) -> FrameSurface:
        """From a cleaned mesh (one uv per vertex, texture = its UTM).

        Raises
        ------
        CaptureFormatError
            The mesh is no cleaned frame (:func:`~fourdface.mesh.surface.cleaned_frame_maps`).
        """
        return cls(mesh.vertices, mesh.faces, *cleaned_frame_maps(mesh))

    def moved(self, vertices: npt.ArrayLike) -> FrameSurface:
        """The same surface with its vertices at ``vertices (V, 3)`` (mm): faces, uv and
        UTM kept, everything derived computed again."""
        return FrameSurface(vertices, self.faces, self.uv, self.utm)

    # ------------------------------------------------------------------ geometry
    @cached_property
    def triangles(self) -> FloatArray:
        """``(F, 3, 3)`` corner positions of each face, mm."""
        return self.vertices[self.faces]

    @cached_property
    def face_normals(self) -> FloatArray:
        """``(F, 3)`` unit face normals."""
        return face_normals(self.vertices, self.faces)

    @cached_property
    def face_areas(self) -> FloatArray:
        """``(F,)`` face areas, mm²."""
        return 0.5 * doubled_areas(self.vertices, self.faces)

    @cached_property
    def median_edge(self) -> float:
        """Median edge length, mm (sets the descriptors' default size)."""
        tri = self.triangles
        return float(np.median(np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2)))

    @cached_property
    def face_adjacency(self) -> sparse.csr_matrix:
        """``(F, F)`` graph of faces that share at least one vertex (entries: how many;
        the diagonal is each face itself)."""
        return vertex_sharing(self.faces, len(self.vertices))

    @cached_property
    def gaussian_curvature(self) -> FloatArray:
        """``(V,)`` Gaussian curvature κ_min κ_max per vertex, 1/mm² (5.5.5, eq. 5.3), from
        libigl's quadric-fitting principal curvature estimate."""
        _, _, k1, k2 = igl.principal_curvature(self.vertices, self.faces)[:4]
        return np.nan_to_num(np.asarray(k1) * np.asarray(k2))

    # ------------------------------------------------------------------ the UTM
    @cached_property
    def texture(self) -> npt.NDArray[np.float32]:
        """``(S, S, 3) float32`` RGB UTM in [0, 1]."""
        image = self._image()
        rgb = np.asarray(image, dtype=np.float32)[..., :3]
        return rgb / 255.0 if image.dtype == np.uint8 else rgb

    @cached_property
    def gray(self) -> npt.NDArray[np.float32]:
        """``(S, S) float32`` gray UTM, 0..255."""
        image = self._image()
        scale = 255.0 if image.dtype != np.uint8 and image.max(initial=0) <= 1.0 else 1.0
        rgb = np.asarray(image[..., :3], dtype=np.float32) * np.float32(scale)
        return cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)

    @property
    def size(self) -> int:
        """Side of the UTM, texels."""
        return int(self._image().shape[0])

    def _image(self) -> npt.NDArray:
        if self.utm is None:
            raise ValueError("this frame surface has no UTM")
        return self.utm

    # ------------------------------------------------------- closest points
    @cached_property
    def tree(self) -> igl.AABB:
        """libigl's AABB tree of the mesh."""
        return aabb_tree(self.vertices, self.faces)

    def closest(self, points: npt.ArrayLike) -> tuple[SurfacePoints, FloatArray]:
        """Closest surface points of ``points (n, 3)`` and their distances (mm)."""
        return closest_surface_points(points, self.vertices, self.faces, self.tree)

    def nearest(self, points: npt.ArrayLike) -> tuple[IntArray, FloatArray, FloatArray]:
        """:meth:`closest` without the barycentric coordinates: for ``points (n, 3)`` the
        ``(n,)`` face, ``(n, 3)`` position (mm) and ``(n,)`` distance (mm) of the closest
        surface point."""
        p = np.ascontiguousarray(np.atleast_2d(points), dtype=np.float64)
        squared, face, xyz = self.tree.squared_distance(self.vertices, self.faces, p)
        return (
            np.asarray(face, dtype=np.int64),
            np.asarray(xyz, dtype=np.float64),
            np.sqrt(np.asarray(squared, dtype=np.float64)),
        )

    def distance(self, points: npt.ArrayLike) -> FloatArray:
        """``(n,)`` distances of ``points (n, 3)`` to the surface, mm (:meth:`nearest`'s)."""
        return self.nearest(points)[2]

    def surface_point(self, face: int, bary: npt.ArrayLike) -> SurfacePoint:
        """The point of ``face`` at barycentric coordinates ``bary``, with its uv (5.2.1)."""
        b = np.asarray(bary, dtype=np.float64)
        corners = self.faces[face]
        return SurfacePoint(
            face=int(face), bary=b, xyz=b @ self.vertices[corners], uv=b @ self._uv()[corners]
        )

    def closest_points(self, points: npt.ArrayLike) -> list[SurfacePoint]:
        """The closest surface point to each of ``points (k, 3)``."""
        found, _ = self.closest(points)
        return [self.surface_point(int(f), b) for f, b in zip(found.face, found.bary, strict=True)]

    def closest_point(self, point: npt.ArrayLike) -> SurfacePoint:
        """The closest surface point to ``point (3,)``."""
        return self.closest_points(np.asarray(point, dtype=np.float64)[None])[0]

    def _uv(self) -> FloatArray:
        if self.uv is None:
            raise ValueError("this frame surface has no uv")
        return self.uv
