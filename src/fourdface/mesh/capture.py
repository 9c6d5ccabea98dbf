"""The capture mesh: one frame's triangles, texture coordinates and texture, as arrays.

:class:`CaptureMesh` is what every stage passes around for a frame, whatever its file
style: :func:`fourdface.io.obj.read_obj` reads one from OBJ + MTL + texture and
:func:`fourdface.io.obj.write_obj` writes one back. This module holds the type and its
contract (dtypes, shapes, index ranges) and opens no file; a texture not decoded yet
(``texture`` None beside a ``texture_path``) is read by
:func:`fourdface.io.obj.read_mesh_texture`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

_INT64_MAX = int(np.iinfo(np.int64).max)


@dataclass(eq=False, repr=False)
class CaptureMesh:
    """One capture frame: a triangle mesh, its texture coordinates and one texture.

    Arrays are coerced to the dtypes below on construction and checked by
    :meth:`validate`. Index arrays are 0-based.

    Attributes
    ----------
    vertices
        ``(n, 3) float64``, mm: one row per OBJ ``v`` line, in file order. Seam duplicates
        (equal rows) are kept as separate vertices.
    faces
        ``(m, 3) int64``: vertex indices of each triangle (after fan triangulation).
    texcoords
        ``(k, 2) float64``: the ``vt`` rows (u, v) as stored, unitless texture coordinates
        with v = 0 at the bottom of the image; ``(0, 2)`` when there are none.
    face_texcoords
        ``(m, 3) int64``: ``texcoords`` indices of each triangle's corners, or None when the
        faces carry no ``vt``.
    normals
        ``(j, 3) float64``: the ``vn`` rows as stored; ``(0, 3)`` when there are none.
    face_normals
        ``(m, 3) int64``: ``normals`` indices of each triangle's corners, or None.
    face_polygon
        ``(m,) int64``: index of the source polygon (``f`` line, 0-based) of each triangle;
        None on construction means one polygon per triangle.
    material
        Material name (``newmtl``/``usemtl``), or None for a mesh without a material.
    material_properties
        Numeric MTL statements of the material, e.g. ``{"Kd": (1.0, 1.0, 1.0)}``.
    texture_path
        The texture image file (``map_Kd``, relative to the MTL's folder), or None.
    texture
        ``(H, W, 3) uint8`` RGB texture, or None when absent or not loaded yet (see
        :func:`fourdface.io.obj.read_mesh_texture`).
    source
        The OBJ file the mesh was read from, or None.
    face_missing_vt
        ``(m,) bool``: triangles whose ``f`` line has no ``vt`` in a file where others do
        (no texture there; their ``face_texcoords`` rows are 0 and mean nothing), or None
        when no triangle lacks one. Needs ``face_texcoords``.
    face_missing_vn
        ``(m,) bool``: the same for ``vn`` and ``face_normals``.
    """

    vertices: npt.NDArray[np.float64]
    faces: npt.NDArray[np.int64]
    texcoords: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    face_texcoords: npt.NDArray[np.int64] | None = None
    normals: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    face_normals: npt.NDArray[np.int64] | None = None
    face_polygon: npt.NDArray[np.int64] | None = None
    material: str | None = None
    material_properties: dict[str, tuple[float, ...]] = field(default_factory=dict)
    texture_path: Path | None = None
    texture: npt.NDArray[np.uint8] | None = None
    source: Path | None = None
    face_missing_vt: npt.NDArray[np.bool_] | None = None
    face_missing_vn: npt.NDArray[np.bool_] | None = None

    def __post_init__(self) -> None:
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        self.texcoords = np.ascontiguousarray(self.texcoords, dtype=np.float64)
        self.normals = np.ascontiguousarray(self.normals, dtype=np.float64)
        self.faces = _as_index_array(self.faces, "faces")
        if self.face_polygon is None:
            self.face_polygon = np.arange(len(self.faces), dtype=np.int64)
        self.face_polygon = _as_index_array(self.face_polygon, "face_polygon")
        if self.face_texcoords is not None:
            self.face_texcoords = _as_index_array(self.face_texcoords, "face_texcoords")
        if self.face_normals is not None:
            self.face_normals = _as_index_array(self.face_normals, "face_normals")
        self.face_missing_vt, self.face_texcoords = _missing(
            self.face_missing_vt, self.face_texcoords
        )
        self.face_missing_vn, self.face_normals = _missing(self.face_missing_vn, self.face_normals)
        if self.texture is not None:
            self.texture = np.asarray(self.texture)
        if self.texture_path is not None:
            self.texture_path = Path(self.texture_path)
        if self.source is not None:
            self.source = Path(self.source)
        self.validate()

    @classmethod
    def from_corner_uv(
        cls,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        corner_uv: npt.ArrayLike | None = None,
        *,
        texture: npt.ArrayLike | None = None,
        material: str | None = None,
    ) -> CaptureMesh:
        """A MeshLab-style mesh from per-face-corner texture coordinates.

        Parameters
        ----------
        vertices
            ``(n, 3)``, mm.
        faces
            ``(m, 3)`` 0-based vertex indices.
        corner_uv
            ``(m, 3, 2)`` texture coordinates of each triangle corner, or None. Equal
            (u, v) pairs share one ``texcoords`` row.
        texture
            ``(H, W, 3) uint8`` RGB texture, or None.
        material
            Material name, or None.

        Returns
        -------
        CaptureMesh
            One polygon per triangle; ``corner_uv`` is reproduced exactly.
        """
        faces = np.asarray(faces)
        texcoords, face_texcoords = np.zeros((0, 2)), None
        if corner_uv is not None:
            uv = np.asarray(corner_uv, dtype=np.float64)
            if uv.shape != (*faces.shape, 2):
                raise ValueError(f"corner_uv must have shape {(*faces.shape, 2)}, got {uv.shape}")
            texcoords, inverse = np.unique(uv.reshape(-1, 2), axis=0, return_inverse=True)
            face_texcoords = inverse.reshape(faces.shape)
        return cls(
            vertices,
            faces,
            texcoords,
            face_texcoords,
            material=material,
            texture=texture,
        )

    def __repr__(self) -> str:
        return (
            f"CaptureMesh({len(self.vertices)} vertices, {len(self.faces)} triangles from "
            f"{self.n_polygons} polygons, {len(self.texcoords)} texcoords, "
            f"{len(self.normals)} normals, material={self.material!r}, "
            f"texture_path={self.texture_path}, source={self.source})"
        )

    @property
    def n_polygons(self) -> int:
        """Number of distinct source polygons (values of ``face_polygon``)."""
        return int(np.unique(self.face_polygon).size)

    @property
    def corner_uv(self) -> npt.NDArray[np.float64] | None:
        """``(m, 3, 2) float64`` texture coordinates of each triangle corner, or None.

        Rows of :attr:`face_missing_vt` triangles are ``texcoords[0]`` (no meaning).
        """
        if self.face_texcoords is None:
            return None
        return self.texcoords[self.face_texcoords]

    def vertex_uv(self) -> npt.NDArray[np.float64] | None:
        """The 3dMD-style view: one texture coordinate per vertex, if the mesh has one.

        Returns
        -------
        numpy.ndarray or None
            ``(n, 2) float64``: the (u, v) of every vertex; NaN for vertices no face with
            ``vt`` uses,
            except in a 3dMD-style mesh (``face_texcoords == faces``, one ``vt`` per ``v``),
            where it is ``texcoords`` itself. None when the faces carry no ``vt``, or when
            some vertex has different (u, v) in different faces (then it needs seam
            duplicates first).
        """
        if self.face_texcoords is None:
            return None
        if len(self.texcoords) == len(self.vertices) and np.array_equal(
            self.face_texcoords, self.faces
        ):
            return self.texcoords.copy()
        textured = slice(None) if self.face_missing_vt is None else ~self.face_missing_vt
        faces = self.faces[textured]
        corner_uv = self.texcoords[self.face_texcoords[textured]]
        uv = np.full((len(self.vertices), 2), np.nan)
        uv[faces.ravel()] = corner_uv.reshape(-1, 2)
        return uv if np.array_equal(uv[faces], corner_uv) else None

    def to_vertex_uv_style(self) -> CaptureMesh:
        """A 3dMD-style copy: ``texcoords`` has one row per vertex, ``face_texcoords == faces``.

        Vertices no face with ``vt`` uses get (u, v) = (0, 0); every face then has a ``vt``.
        Vertices are never split here.

        Raises
        ------
        ValueError
            The faces carry no ``vt``, or some vertex has several (u, v) (see
            :meth:`vertex_uv`).
        """
        uv = self.vertex_uv()
        if uv is None:
            raise ValueError(
                "the mesh has no texture coordinates or some vertex has several (u, v); "
                "it cannot be written with one vt per v"
            )
        return replace(
            self,
            texcoords=np.nan_to_num(uv, nan=0.0),
            face_texcoords=self.faces.copy(),
            face_missing_vt=None,
        )

    def validate(self) -> None:
        """Check dtypes, shapes, finiteness and index ranges of every field.

        Raises
        ------
        ValueError
            Naming the first field that breaks its contract.
        """
        m = len(self.faces)
        _check_rows(self.vertices, "vertices", np.float64, 3)
        _check_rows(self.texcoords, "texcoords", np.float64, 2)
        _check_rows(self.normals, "normals", np.float64, 3)
        _check_indices(self.faces, "faces", (m, 3), len(self.vertices))
        if self.face_texcoords is not None:
            _check_indices(self.face_texcoords, "face_texcoords", (m, 3), len(self.texcoords))
        if self.face_normals is not None:
            _check_indices(self.face_normals, "face_normals", (m, 3), len(self.normals))
        for name, faces in (("vt", self.face_texcoords), ("vn", self.face_normals)):
            missing = getattr(self, f"face_missing_{name}")
            if missing is not None and (faces is None or missing.shape != (m,)):
                raise ValueError(
                    f"face_missing_{name} must be ({m},) bool beside face index arrays, "
                    f"got {missing.shape}" + (" without them" if faces is None else "")
                )
        if self.face_polygon is None:
            raise ValueError("face_polygon must be an (m,) int64 array, got None")
        _check_indices(self.face_polygon, "face_polygon", (m,), _INT64_MAX)
        texture = self.texture
        if texture is not None and (
            texture.dtype != np.uint8 or texture.ndim != 3 or texture.shape[2] != 3
        ):
            raise ValueError(
                f"texture must be (H, W, 3) uint8 RGB, got {texture.dtype} {texture.shape}"
            )


def _missing(
    missing: npt.ArrayLike | None, faces: npt.NDArray[np.int64] | None
) -> tuple[npt.NDArray[np.bool_] | None, npt.NDArray[np.int64] | None]:
    """``(m,) bool`` mask of triangles without the ``faces`` index (None if none lacks it)
    and ``faces`` with 0 in their rows, the value a read file gives them (None where every
    triangle lacks it, as a read file has no index then)."""
    if missing is None:
        return None, faces
    mask = np.ascontiguousarray(missing, dtype=bool)
    if not mask.any():
        return None, faces
    if faces is not None and mask.shape == faces.shape[:1] and mask.all():
        return None, None
    if faces is not None and mask.shape == faces.shape[:1] and faces[mask].any():
        faces = faces.copy()
        faces[mask] = 0
    return mask, faces


def _as_index_array(values: npt.ArrayLike, name: str) -> npt.NDArray[np.int64]:
    """``values`` as a contiguous int64 array; refuses non-integer data."""
    array = np.asarray(values)
    if array.size and not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"{name} must hold integers, got {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.int64)


def _check_rows(array: np.ndarray, name: str, dtype: type, width: int) -> None:
    """Raise ValueError unless ``array`` is a finite ``(rows, width)`` array of ``dtype``."""
    if array.dtype != dtype or array.ndim != 2 or array.shape[1] != width:
        raise ValueError(
            f"{name} must be (rows, {width}) {np.dtype(dtype)}, got {array.dtype} {array.shape}"
        )
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite (no NaN or infinity)")


def _check_indices(array: np.ndarray, name: str, shape: tuple[int, ...], count: int) -> None:
    """Raise ValueError unless ``array`` is int64 of ``shape`` with values in ``[0, count)``."""
    if array.dtype != np.int64 or array.shape != shape:
        raise ValueError(f"{name} must be {shape} int64, got {array.dtype} {array.shape}")
    if array.size and (array.min() < 0 or array.max() >= count):
        raise ValueError(f"{name} must lie in 0..{count - 1}, got {array.min()}..{array.max()}")
