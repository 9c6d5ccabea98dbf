"""Wavefront OBJ + MTL capture meshes: the 3dMD, Di4D and MeshLab styles.

A 4D capture frame is an OBJ file, an MTL file naming one material, and that material's
texture image (3dMD and Di4D: a multi-view atlas BMP). :func:`read_obj` turns it into a
:class:`CaptureMesh` and :func:`write_obj` writes one back; ``read_obj(write_obj(m, p))``
reproduces every array of ``m`` exactly.

Styles found in the wild, all read and written:

- **3dMD style**: ``f a/a b/b c/c``, one ``vt`` per ``v`` with equal indices. A vertex on a
  texture seam belongs to several camera views, so the file repeats its ``v`` line (same
  coordinates) once per view (thesis 4.1-4.2). :func:`read_obj` keeps one vertex per
  ``v`` line, in file order, and never merges or drops the duplicates.
- **MeshLab style**: ``f v/vt ...`` with ``vt`` indices independent of ``v`` indices.
- **Di4D**: quads. Polygons with more than three corners are fan-triangulated from their
  first corner: corners ``c0 .. c(N-1)`` give triangles ``(c0, ci, c(i+1))``, ``i = 1 .. N-2``,
  in that order, and :attr:`CaptureMesh.face_polygon` records the ``f`` line each triangle
  came from.
- Also ``f v``, ``f v//vn`` and ``f v/vt/vn``; negative indices count back from the last
  record of their kind above the ``f`` line (OBJ specification). Empty trailing fields are
  absent ones: ``f 2/2/ 4/4/ 1/1/`` is ``f 2/2 4/4 1/1`` and ``f 1// 2// 3//`` is ``f 1 2 3``.
- A line ending in a backslash continues on the next line (OBJ specification); errors
  name the line where the statement starts. Comment lines are never continued.

Policies a reader of this module should know:

- Every problem with an input file raises :class:`~fourdface.errors.CaptureFormatError`
  naming the file (OBJ, MTL or image), the 1-based line, and what is wrong.
- The corners of one face share one layout (``f 1/1 2 3`` is an error), but faces may
  differ: a file whose groups have ``f a/a b/b c/c`` and ``f a b c`` is read, and the
  triangles without ``vt`` (``vn``) are marked in :attr:`CaptureMesh.face_missing_vt`
  (``face_missing_vn``): they have no texture there.
- Positive indices may refer to records further down the file; index ``0`` is an error.
- ``v`` lines may carry ``w`` or ``r g b`` after ``x y z`` and ``vt`` lines a ``w``; those
  extras are validated and dropped. ``o``, ``g``, ``s``, ``l``, ``p`` and free-form geometry
  statements are ignored; an unknown statement is an error (it usually means corruption).
- ``#`` starts a comment, also at the end of ``v``/``vt``/``vn``/``f`` lines. Files must be
  UTF-8 (or ASCII) text; line ends may be ``\\n``, ``\\r\\n`` or ``\\r``.
- A file whose last line has no newline and fails to parse is reported as truncated.
  A cut that leaves a valid record (``f 1 2 3`` from ``f 1 2 34``) cannot be detected.
- Materials are optional to the geometry: ``usemtl`` without ``mtllib`` gives a material
  without texture, and ``read_obj(path, materials=False)`` reads the geometry only (no MTL
  or image is opened). A missing MTL file, undefined material or missing or undecodable
  image raises :class:`~fourdface.errors.MissingTextureError` (a ``CaptureFormatError``), so
  that a caller may fall back to the geometry.
- One texture per mesh: several used materials with different ``map_Kd`` images are an
  error. Of an MTL material, the name, ``map_Kd`` and the numeric statements (``Ka``, ``Kd``,
  ``Ks``, ``Ke``, ``Tf``, ``Ns``, ``Ni``, ``d``, ``Tr``, ``illum``, ``sharpness``) are kept;
  other maps and ``map_Kd`` options (``-s``, ``-o``, ...) are read past and not written back.

Parsing is vectorised per record kind (NumPy's C text parser on the joined lines), with a
line-by-line path only for faces whose corner layout or spacing is irregular and for
pinpointing the line of an error.
"""

from __future__ import annotations

import re
import shutil
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError, MissingTextureError
from fourdface.io.texture import TEXTURE_SUFFIXES, read_texture, write_texture

DEFAULT_MATERIAL = "material0"
"""Material name :func:`write_obj` uses for a textured mesh whose ``material`` is None."""

DEFAULT_TEXTURE_SUFFIX = ".png"
"""Texture suffix :func:`write_obj` uses for an in-memory texture without a source file."""

_RECORDS = ("v", "vt", "vn", "f", "mtllib", "usemtl")
_IGNORED = frozenset(
    "o g s mg l p vp lod usemap maplib shadow_obj trace_obj bevel c_interp d_interp "
    "cstype deg bmat step curv curv2 surf parm trim hole scrv sp end con ctech stech".split()
)
_COORDINATE_COUNTS = {"v": (3, 4, 6), "vt": (2, 3), "vn": (3,)}
_COORDINATE_HELP = {
    "v": "3 (x y z), optionally followed by w or by r g b",
    "vt": "2 (u v), optionally followed by w",
    "vn": "3 (x y z)",
}
_RUN_END = {key: re.compile(f"\n(?!{key} )") for key in ("v", "vt", "vn", "f")}
"""Where a run of lines starting with ``key `` ends (:func:`_split_records`)."""
_SKELETON = str.maketrans("", "", "0123456789+-")
_INTEGER = re.compile(r"[+-]?[0-9]+")
_INT64_MAX = int(np.iinfo(np.int64).max)
_EMPTY_TRAILING = re.compile(r"(?<=[0-9])/+(?=[ #]|$)", re.MULTILINE)
"""Empty trailing fields of face corners (``2/2/``, ``1//``), which mean absent ones."""
_MIN_BLOCK = 16
"""Face lines sharing a layout below this count are parsed line by line."""

_Layout = tuple[bool, bool]
"""Corner layout of a face: (has vt, has vn)."""
_LAYOUT_NAMES: dict[_Layout, str] = {
    (False, False): "v",
    (True, False): "v/vt",
    (False, True): "v//vn",
    (True, True): "v/vt/vn",
}
_MTL_NUMERIC = {
    key.lower(): key
    for key in ("Ka", "Kd", "Ks", "Ke", "Tf", "Ns", "Ni", "d", "Tr", "illum", "sharpness")
}
"""Numeric MTL statements kept in ``CaptureMesh.material_properties``, by lower-case name."""
_MAP_OPTIONS = {
    "-blendu": 1,
    "-blendv": 1,
    "-bm": 1,
    "-boost": 1,
    "-cc": 1,
    "-clamp": 1,
    "-imfchan": 1,
    "-mm": 2,
    "-texres": 1,
    "-type": 1,
    "-o": 3,
    "-s": 3,
    "-t": 3,
}
"""``map_Kd`` options and their argument counts (``-o``, ``-s``, ``-t`` take 1 to 3)."""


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
        :meth:`load_texture`).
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

    def load_texture(self) -> npt.NDArray[np.uint8] | None:
        """The texture, read from ``texture_path`` on first use and kept in ``texture``.

        Returns
        -------
        numpy.ndarray or None
            ``(H, W, 3) uint8`` RGB, or None for a mesh without a texture.

        Raises
        ------
        CaptureFormatError
            The image is missing or cannot be decoded.
        """
        if self.texture is None and self.texture_path is not None:
            self.texture = read_texture(self.texture_path)
        return self.texture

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


# --------------------------------------------------------------------------------------
# Reading


@dataclass
class _Lines:
    """Record bodies (the text after the keyword) of one kind and their line numbers."""

    bodies: list[str] = field(default_factory=list)
    numbers: list[int] = field(default_factory=list)


class _FaceBlock(NamedTuple):
    """Parsed ``f`` records of one corner layout."""

    rows: npt.NDArray[np.int64]
    """``(P,)`` positions of these records among all ``f`` records, ascending."""
    sizes: npt.NDArray[np.int64]
    """``(P,)`` corners per polygon."""
    corners: npt.NDArray[np.int64]
    """``(sizes.sum(), 3)`` raw OBJ indices (v, vt, vn) per corner; 0 where absent."""
    layout: _Layout


class _Polygons(NamedTuple):
    """All ``f`` records of a file, in file order."""

    corners: npt.NDArray[np.int64]
    """``(c, 3)`` raw OBJ indices (v, vt, vn) per corner; 0 where absent."""
    sizes: npt.NDArray[np.int64]
    """``(P,)`` corners per polygon."""
    lines: npt.NDArray[np.int64]
    """``(P,)`` 1-based line number of each polygon."""
    layouts: npt.NDArray[np.bool_]
    """``(P, 2)`` whether each polygon has vt and vn."""


@dataclass
class _Material:
    """One ``newmtl`` entry of an MTL file."""

    name: str
    path: Path
    line: int
    properties: dict[str, tuple[float, ...]] = field(default_factory=dict)
    texture: Path | None = None
    texture_line: int | None = None


def read_obj(
    path: str | Path,
    *,
    load_texture: bool = True,
    materials: bool = True,
    mm_per_unit: float = 1.0,
) -> CaptureMesh:
    """Read a capture frame: OBJ, its MTL and the material's texture image.

    Parameters
    ----------
    path
        The OBJ file. Its ``mtllib`` files are looked up relative to its folder, and
        ``map_Kd`` images relative to their MTL file's folder.
    load_texture
        Decode the texture now. If False, only check the image exists; it is decoded by
        :meth:`CaptureMesh.load_texture` on first use.
    materials
        Read the ``mtllib`` files and check the texture. If False, read the geometry (and
        the ``vt``/``vn`` records) only: the mesh has no material and no texture.
    mm_per_unit
        Millimetres per unit of the file's ``v`` coordinates (a data root's
        :attr:`~fourdface.io.manifest.Manifest.mm_per_unit`): the vertex positions are
        multiplied by it, so the mesh is in mm; texture coordinates and normals are kept.

    Returns
    -------
    CaptureMesh
        Vertices in file order (seam duplicates kept), in mm; fan-triangulated faces.

    Raises
    ------
    CaptureFormatError
        Any problem with the OBJ, MTL or texture file, naming the file and line; a
        missing MTL file, material or image raises its subclass
        :class:`~fourdface.errors.MissingTextureError`.
    """
    if not (np.isfinite(mm_per_unit) and mm_per_unit > 0):
        raise ValueError(f"mm_per_unit must be a positive number, got {mm_per_unit}")
    path = Path(path)
    text = _read_text(path)
    try:
        mesh = _parse_obj(text, path, load_texture, materials)
    except CaptureFormatError as error:
        if error.path != path or error.line is None or not _ends_mid_line(text, error.line):
            raise
        raise CaptureFormatError(
            path,
            f"{error.problem}; the file ends in the middle of this line, so it looks truncated",
            line=error.line,
        ) from error
    if mm_per_unit != 1.0:
        mesh.vertices = mesh.vertices * mm_per_unit
    return mesh


def _read_text(path: Path) -> str:
    """The text of an OBJ or MTL file, line ends normalised to ``\\n`` and tabs to spaces."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CaptureFormatError(path, "file not found") from None
    except OSError as error:
        raise CaptureFormatError(path, f"file cannot be read ({error})") from None
    nul = data.find(b"\0")
    if nul >= 0:
        raise CaptureFormatError(
            path,
            "binary data (a NUL byte) where text was expected; not an OBJ/MTL text file",
            line=data.count(b"\n", 0, nul) + 1,
        )
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise CaptureFormatError(
            path,
            f"not UTF-8 text (byte 0x{data[error.start]:02x}); binary or wrongly encoded file",
            line=data.count(b"\n", 0, error.start) + 1,
        ) from None
    return text.replace("\r\n", "\n").replace("\r", "\n").replace("\t", " ")


def _ends_mid_line(text: str, line: int) -> bool:
    """Whether ``line`` is the last line of ``text`` and has no newline."""
    return bool(text) and not text.endswith("\n") and line == text.count("\n") + 1


def _parse_obj(text: str, path: Path, load_texture: bool, materials: bool) -> CaptureMesh:
    """Build the mesh from the OBJ text (see :func:`read_obj`)."""
    records = _split_records(text, path)
    vertices = _parse_coordinates(records["v"], "v", path)
    texcoords = _parse_coordinates(records["vt"], "vt", path)
    normals = _parse_coordinates(records["vn"], "vn", path)
    if not len(vertices):
        raise CaptureFormatError(path, "empty mesh: the file has no v (vertex) records")
    if not records["f"].bodies:
        raise CaptureFormatError(path, "empty mesh: the file has no f (face) records")
    polygons = _parse_faces(records["f"], path)
    triangles, face_polygon = _fan(polygons.sizes)
    faces = _resolve(polygons, 0, "v", records["v"].numbers, path)[triangles]
    face_texcoords, missing_vt = _resolve_optional(polygons, 1, "vt", records, path, triangles)
    face_normals, missing_vn = _resolve_optional(polygons, 2, "vn", records, path, triangles)
    material = None
    if materials:
        material = _used_material(path, records["mtllib"], records["usemtl"])
    texture = _check_texture(material, load_texture) if material is not None else None
    return CaptureMesh(
        vertices=vertices,
        faces=faces,
        texcoords=texcoords,
        face_texcoords=face_texcoords,
        normals=normals,
        face_normals=face_normals,
        face_polygon=face_polygon,
        material=None if material is None else material.name,
        material_properties={} if material is None else material.properties,
        texture_path=None if material is None else material.texture,
        texture=texture,
        source=path,
        face_missing_vt=missing_vt,
        face_missing_vn=missing_vn,
    )


def _statements(text: str) -> tuple[list[str], list[int]]:
    """The statements of an OBJ text and their first lines.

    A line ending in a backslash continues on the next (the backslash becomes a space);
    comment lines are not continued.
    """
    lines = text.split("\n")
    statements: list[str] = []
    numbers: list[int] = []
    pending: str | None = None
    for number, line in enumerate(lines, 1):
        if pending is None:
            first = number
            if line.lstrip().startswith("#"):
                statements.append(line)
                numbers.append(number)
                continue
        else:
            line = pending + line
        stripped = line.rstrip()
        if stripped.endswith("\\"):
            pending = stripped[:-1] + " "
            continue
        pending = None
        statements.append(line)
        numbers.append(first)
    if pending is not None:
        statements.append(pending)
        numbers.append(first)
    return statements, numbers


def _split_records(text: str, path: Path) -> dict[str, _Lines]:
    """Sort the statements of an OBJ text by record kind, with the line each starts on;
    ignored statements are dropped.

    Without continued lines, a run of consecutive lines that all start with the same
    ``v ``, ``vt ``, ``vn `` or ``f `` (as every record of a file :func:`write_obj` wrote)
    is split off at once; each line's body is the one it would have alone.
    """
    records = {key: _Lines() for key in _RECORDS}
    if "\\" in text:
        statements, numbers = _statements(text)
        for number, line in zip(numbers, statements, strict=True):
            _add_statement(records, line, number, path)
        return records
    start, number, size = 0, 1, len(text)
    while start <= size:
        end = text.find("\n", start)
        end = size if end < 0 else end
        space = text.find(" ", start, end)
        key = text[start:space] if space > start else ""
        run_end = _RUN_END.get(key)
        if run_end is None:
            _add_statement(records, text[start:end], number, path)
            start, number = end + 1, number + 1
            continue
        found = run_end.search(text, end)
        stop = size if found is None else found.start()
        bodies = text[space + 1 : stop].split(f"\n{key} ")
        records[key].bodies.extend(bodies)
        records[key].numbers.extend(range(number, number + len(bodies)))
        start, number = stop + 1, number + len(bodies)
    return records


def _add_statement(records: dict[str, _Lines], line: str, number: int, path: Path) -> None:
    """File one statement (line ``number``) under its record kind, or drop an ignored one."""
    key, _, body = line.partition(" ")
    lines = records.get(key)
    if lines is None:
        key, _, body = line.strip().partition(" ")
        if not key or key.startswith("#") or key in _IGNORED:
            return
        lines = records.get(key)
        if lines is None:
            raise CaptureFormatError(path, f"unknown OBJ statement {key!r}", line=number)
    lines.bodies.append(body)
    lines.numbers.append(number)


def _parse_coordinates(lines: _Lines, kind: str, path: Path) -> npt.NDArray[np.float64]:
    """The ``(len(lines), w) float64`` rows of ``v`` (w = 3), ``vt`` (2) or ``vn`` (3) records."""
    counts = _COORDINATE_COUNTS[kind]
    if not lines.bodies:
        return np.zeros((0, counts[0]))
    table = _loadtxt(lines.bodies, np.float64, comments="#")
    if table is None or table.shape[0] != len(lines.bodies) or table.shape[1] not in counts:
        table = _parse_coordinates_by_line(lines, kind, path)
    table = np.ascontiguousarray(table[:, : counts[0]])
    finite = np.isfinite(table).all(axis=1)
    if not finite.all():
        row = int(np.argmin(finite))
        raise CaptureFormatError(
            path,
            f"{kind} record has a non-finite coordinate in {lines.bodies[row].strip()!r}; "
            "NaN and infinity are not allowed",
            line=lines.numbers[row],
        )
    return table


def _loadtxt(lines: list[str], dtype: type, comments: str | None) -> np.ndarray | None:
    """NumPy's C parser on whitespace-separated ``lines`` (2-D; blank lines skipped).

    Returns None where it fails, for the caller's line-by-line path to explain.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "input contained no data": the caller checks rows
        try:
            return np.loadtxt(lines, dtype=dtype, ndmin=2, comments=comments)
        except ValueError:
            return None


def _parse_coordinates_by_line(lines: _Lines, kind: str, path: Path) -> npt.NDArray[np.float64]:
    """Line-by-line version of :func:`_parse_coordinates` that names the first bad line."""
    counts = _COORDINATE_COUNTS[kind]
    rows = []
    for body, number in zip(lines.bodies, lines.numbers, strict=True):
        tokens = body.partition("#")[0].split()
        if len(tokens) not in counts:
            raise CaptureFormatError(
                path,
                f"{kind} record has {len(tokens)} value(s); expected {_COORDINATE_HELP[kind]}",
                line=number,
            )
        values = [_to_float(token, f"{kind} record", path, number) for token in tokens]
        rows.append(values[: counts[0]])
    return np.array(rows, dtype=np.float64)


def _to_float(token: str, where: str, path: Path, number: int) -> float:
    """``token`` as a float (ASCII decimal syntax, as NumPy's parser accepts)."""
    if token.isascii() and "_" not in token:
        try:
            return float(token)
        except ValueError:
            pass
    raise CaptureFormatError(path, f"non-numeric token {token!r} in {where}", line=number)


def _parse_faces(lines: _Lines, path: Path) -> _Polygons:
    """Parse all ``f`` records, vectorised where possible.

    Empty trailing corner fields are dropped first (``1/2/`` is ``1/2``). Records are
    grouped by skeleton (their text without digits and signs: ``"/ / /"`` for
    ``f 1/1 2/2 3/3``) and each group with a clean skeleton is parsed at NumPy speed.
    Records left over (odd spacing, comments) are tidied and grouped again; what still
    fails is parsed line by line, which names the first bad line.
    """
    text = "\n".join(lines.bodies)
    if "/ " in text or "/\n" in text or "/#" in text or text.endswith("/"):
        text = _EMPTY_TRAILING.sub("", text)
        lines = _Lines(text.split("\n"), lines.numbers)
    bodies = lines.bodies
    blocks, slow = _parse_face_blocks(bodies, list(range(len(bodies))), text)
    if slow:
        # ``slow`` is grouped by skeleton, not in file order; blocks need ascending rows.
        slow.sort()
        tidy = list(bodies)
        for row in slow:
            tidy[row] = " ".join(bodies[row].partition("#")[0].split())
        more, slow = _parse_face_blocks(tidy, slow)
        blocks += more
    if slow:
        blocks += _parse_face_lines(lines, sorted(slow), path)
    return _merge_face_blocks(blocks, lines.numbers)


def _parse_face_blocks(
    bodies: list[str], rows: list[int], text: str | None = None
) -> tuple[list[_FaceBlock], list[int]]:
    """Vectorised parse of the records ``bodies[rows]``, one block per clean skeleton.

    ``rows`` must be ascending: each block keeps them in the given order as its
    :attr:`_FaceBlock.rows`, and its corners in that order. ``text`` is
    ``"\\n".join(bodies[rows])`` where the caller has it.

    Returns
    -------
    blocks
        The parsed groups.
    slow
        The rows left for another try: small groups and groups that did not parse.
    """
    if text is None:
        text = "\n".join([bodies[row] for row in rows])
    skeletons = text.translate(_SKELETON)
    first = skeletons.partition("\n")[0]
    if skeletons == "\n".join([first] * len(rows)):  # one skeleton, as in most files
        groups = {first: list(range(len(rows)))}
    else:
        groups = _group_rows(skeletons.split("\n"))
        text = None
    blocks: list[_FaceBlock] = []
    slow: list[int] = []
    for skeleton, positions in groups.items():
        group = rows if text is not None else [rows[position] for position in positions]
        block = (
            _parse_face_block(bodies, group, skeleton, text) if len(group) >= _MIN_BLOCK else None
        )
        if block is None:
            slow += group
        else:
            blocks.append(block)
    return blocks, slow


def _group_rows(keys: list[str]) -> dict[str, list[int]]:
    """Positions of each distinct key, ascending, keys in order of first appearance."""
    if keys.count(keys[0]) == len(keys):
        return {keys[0]: list(range(len(keys)))}
    groups: dict[str, list[int]] = {}
    for row, key in enumerate(keys):
        groups.setdefault(key, []).append(row)
    return groups


def _parse_face_block(
    bodies: list[str], rows: list[int], skeleton: str, text: str | None = None
) -> _FaceBlock | None:
    """Parse ``f`` records sharing ``skeleton`` at once, or None if they need the slow path.

    ``text`` is ``"\\n".join(bodies[rows])`` where the caller has it.

    A clean skeleton is N >= 3 equal corner skeletons ``""``, ``"/"`` or ``"//"`` separated
    by single spaces; NumPy's parser then checks that every line has exactly N corners of
    the expected number of integers.
    """
    corner_skeletons = skeleton.split(" ")
    corner = corner_skeletons[0]
    n = len(corner_skeletons)
    if n < 3 or corner not in ("", "/", "//") or corner_skeletons.count(corner) != n:
        return None
    if text is None:
        text = "\n".join([bodies[row] for row in rows])
    layout = _block_layout(corner, text, len(rows) * n)
    if layout is None:
        return None
    columns = [0] + [column for column, has in zip((1, 2), layout, strict=True) if has]
    values = _loadtxt(text.replace("/", " ").split("\n"), np.int64, comments=None)
    if values is None or values.shape != (len(rows), n * len(columns)):
        return None
    corners = np.zeros((len(rows) * n, 3), dtype=np.int64)
    corners[:, columns] = values.reshape(-1, len(columns))
    return _FaceBlock(np.asarray(rows), np.full(len(rows), n), corners, layout)


def _block_layout(corner: str, text: str, n_corners: int) -> _Layout | None:
    """Layout of corners with skeleton ``corner``; None if ``"//"`` mixes v//vn and v/vt/vn."""
    if corner == "":
        return (False, False)
    if corner == "/":
        return (True, False)
    n_empty_vt = text.count("//")
    if n_empty_vt == n_corners:
        return (False, True)
    return (True, True) if n_empty_vt == 0 else None


def _parse_face_lines(lines: _Lines, rows: list[int], path: Path) -> list[_FaceBlock]:
    """Parse ``f`` records one by one (any spacing): one block per corner layout."""
    by_layout: dict[_Layout, tuple[list[int], list[int], list[tuple[int, int, int]]]] = {}
    for row in rows:
        corners, layout = _parse_face_line(lines.bodies[row], lines.numbers[row], path)
        block_rows, sizes, flat = by_layout.setdefault(layout, ([], [], []))
        block_rows.append(row)
        sizes.append(len(corners))
        flat.extend(corners)
    return [
        _FaceBlock(
            np.array(block_rows, dtype=np.int64),
            np.array(sizes, dtype=np.int64),
            np.array(flat, dtype=np.int64).reshape(-1, 3),
            layout,
        )
        for layout, (block_rows, sizes, flat) in by_layout.items()
    ]


def _parse_face_line(
    body: str, number: int, path: Path
) -> tuple[list[tuple[int, int, int]], _Layout]:
    """Corners (v, vt, vn; 0 where absent) and layout of one ``f`` record."""
    tokens = body.partition("#")[0].split()
    if len(tokens) < 3:
        raise CaptureFormatError(
            path, f"face has {len(tokens)} corner(s); at least 3 are needed", line=number
        )
    corners = [_parse_corner(token, path, number) for token in tokens]
    layout = corners[0][1]
    for token, (_, corner_layout) in zip(tokens, corners, strict=True):
        if corner_layout != layout:
            raise CaptureFormatError(
                path,
                f"face mixes corner layouts {_LAYOUT_NAMES[layout]} and "
                f"{_LAYOUT_NAMES[corner_layout]} ({token!r})",
                line=number,
            )
    return [indices for indices, _ in corners], layout


def _parse_corner(token: str, path: Path, number: int) -> tuple[tuple[int, int, int], _Layout]:
    """Raw (v, vt, vn) indices (0 where absent) and layout of one face corner."""
    parts = token.split("/")
    if len(parts) > 3 or "" in (parts[0], parts[-1]):
        raise CaptureFormatError(
            path, f"face corner {token!r} is not v, v/vt, v//vn or v/vt/vn", line=number
        )
    v, vt, vn = [*parts, "", ""][:3]
    indices = (
        _to_index(v, token, path, number),
        _to_index(vt, token, path, number),
        _to_index(vn, token, path, number),
    )
    return indices, (vt != "", vn != "")


def _to_index(part: str, token: str, path: Path, number: int) -> int:
    """One raw OBJ index of a face corner (0 for an absent component)."""
    if part == "":
        return 0
    if _INTEGER.fullmatch(part) is None:
        raise CaptureFormatError(
            path, f"non-numeric token {part!r} in face corner {token!r}", line=number
        )
    value = int(part)
    if abs(value) > _INT64_MAX:
        raise CaptureFormatError(
            path, f"index {part} in face corner {token!r} is out of any range", line=number
        )
    return value


def _merge_face_blocks(blocks: list[_FaceBlock], numbers: list[int]) -> _Polygons:
    """All blocks as one file-order polygon list, with each polygon's layout."""
    layouts = np.empty((len(numbers), 2), dtype=bool)
    if len(blocks) == 1:
        sizes, corners = blocks[0].sizes, blocks[0].corners
        layouts[:] = blocks[0].layout
    else:
        sizes = np.empty(len(numbers), dtype=np.int64)
        for block in blocks:
            sizes[block.rows] = block.sizes
            layouts[block.rows] = block.layout
        starts = np.cumsum(sizes) - sizes
        corners = np.empty((int(sizes.sum()), 3), dtype=np.int64)
        for block in blocks:
            corners[_ranges(starts[block.rows], block.sizes)] = block.corners
    return _Polygons(corners, sizes, np.asarray(numbers, dtype=np.int64), layouts)


def _ranges(starts: npt.NDArray[np.int64], lengths: npt.NDArray[np.int64]) -> np.ndarray:
    """``starts[i] + arange(lengths[i])`` for every i, concatenated: ``(lengths.sum(),)``."""
    ends = np.cumsum(lengths)
    total = int(ends[-1]) if len(ends) else 0
    return np.arange(total, dtype=np.int64) - np.repeat(ends - lengths - starts, lengths)


def _fan(sizes: npt.NDArray[np.int64]) -> tuple[np.ndarray, np.ndarray]:
    """Fan triangulation of polygons stored corner after corner.

    Parameters
    ----------
    sizes
        ``(P,)`` corners per polygon (each >= 3).

    Returns
    -------
    triangles
        ``(m, 3) int64`` corner positions: polygon corners ``c0 .. c(N-1)`` give
        ``(c0, ci, c(i+1))`` for ``i = 1 .. N-2``, in that order; ``m = (sizes - 2).sum()``.
    polygon
        ``(m,) int64`` polygon of each triangle.
    """
    n_triangles = sizes - 2
    polygon = np.repeat(np.arange(len(sizes), dtype=np.int64), n_triangles)
    first = (np.cumsum(sizes) - sizes)[polygon]
    i = _ranges(np.ones_like(sizes), n_triangles)
    return np.stack([first, first + i, first + i + 1], axis=1), polygon


def _resolve_optional(
    polygons: _Polygons,
    column: int,
    kind: str,
    records: dict[str, _Lines],
    path: Path,
    triangles: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64] | None, npt.NDArray[np.bool_] | None]:
    """``(m, 3)`` 0-based vt (column 1) or vn (2) indices of the triangles, or None when no
    face has them, and the ``(m,)`` mask of triangles without them (None if none lacks)."""
    has = polygons.layouts[:, column - 1]
    if not has.any():
        return None, None
    if has.all():
        return _resolve(polygons, column, kind, records[kind].numbers, path)[triangles], None
    present = np.repeat(has, polygons.sizes)
    indices = _resolve(polygons, column, kind, records[kind].numbers, path, present)
    polygon = np.repeat(np.arange(len(has)), polygons.sizes - 2)
    return indices[triangles], ~has[polygon]


def _resolve(
    polygons: _Polygons,
    column: int,
    kind: str,
    numbers: list[int],
    path: Path,
    present: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.int64]:
    """0-based ``kind`` indices of all corners from 1-based or negative (relative) ones.

    Parameters
    ----------
    polygons
        The faces; ``polygons.corners[:, column]`` holds the raw ``kind`` indices.
    numbers
        Line numbers of the file's ``kind`` records, ascending.
    present
        ``(c,) bool``: corners that have the index; the others get 0. None: all.
    """
    raw = polygons.corners[:, column]
    resolved = raw - 1
    negative = raw < 0
    before = None
    if negative.any():
        before = np.searchsorted(np.asarray(numbers), np.repeat(polygons.lines, polygons.sizes))
        resolved = np.where(negative, before + raw, resolved)
    bad = (resolved < 0) | (resolved >= len(numbers))
    if present is not None:
        bad &= present
        resolved = np.where(present, resolved, 0)
    if not bad.any():
        return resolved
    corner = int(np.argmax(bad))
    polygon = int(np.searchsorted(np.cumsum(polygons.sizes), corner, side="right"))
    n_before = None if before is None else int(before[corner])
    raise CaptureFormatError(
        path,
        _index_problem(int(raw[corner]), kind, len(numbers), n_before),
        line=int(polygons.lines[polygon]),
    )


def _index_problem(value: int, kind: str, count: int, n_before: int | None) -> str:
    """Why the raw ``kind`` index ``value`` is invalid, with the valid range."""
    if value == 0:
        return f"{kind} index 0 is invalid: OBJ indices start at 1 (negative ones count back)"
    if value > 0:
        valid = f"valid indices are 1..{count}" if count else "no index is valid"
        return f"{kind} index {value} out of range: the file has {count} {kind} records, so {valid}"
    valid = f"-1..-{n_before}" if n_before else "none"
    return (
        f"relative {kind} index {value} out of range: {n_before} {kind} records precede this "
        f"line, so valid relative indices are {valid}"
    )


def _used_material(obj_path: Path, mtllib: _Lines, usemtl: _Lines) -> _Material | None:
    """The one material the faces use (its texture decides), or None without any MTL.

    Used materials are those named by ``usemtl``, or all materials of the ``mtllib`` files
    when there is no ``usemtl``. They may differ in name but not in texture image. A
    ``usemtl`` without any ``mtllib`` names a material without texture.
    """
    if usemtl.bodies and not mtllib.bodies:
        name = usemtl.bodies[0].strip()
        return _Material(name, obj_path, usemtl.numbers[0]) if name else None
    materials = _read_materials(obj_path, mtllib)
    used = [(material, None) for material in materials.values()]
    if usemtl.bodies:
        used = [
            (_material_named(materials, body.strip(), obj_path, number), number)
            for body, number in zip(usemtl.bodies, usemtl.numbers, strict=True)
        ]
    textured = [(material, number) for material, number in used if material.texture is not None]
    for material, number in textured[1:]:
        first = textured[0][0]
        if material.texture != first.texture:
            raise CaptureFormatError(
                obj_path if number is not None else material.path,
                f"materials {first.name!r} and {material.name!r} use different textures "
                f"({first.texture} and {material.texture}): several textures per mesh are "
                "not supported",
                line=number if number is not None else material.line,
            )
    chosen = textured or used
    return chosen[0][0] if chosen else None


def _read_materials(obj_path: Path, mtllib: _Lines) -> dict[str, _Material]:
    """Materials of all ``mtllib`` files by name (the first definition of a name wins)."""
    materials: dict[str, _Material] = {}
    for body, number in zip(mtllib.bodies, mtllib.numbers, strict=True):
        for mtl_path in _mtllib_paths(obj_path, body.strip(), number):
            for material in _read_mtl(mtl_path):
                materials.setdefault(material.name, material)
    return materials


def _mtllib_paths(obj_path: Path, names: str, number: int) -> list[Path]:
    """MTL files of one ``mtllib`` line: one name with spaces, or several separated by spaces."""
    if not names:
        raise CaptureFormatError(obj_path, "mtllib without a file name", line=number)
    whole = obj_path.parent / names
    if _is_file(whole):
        return [whole]
    paths = [obj_path.parent / name for name in names.split()]
    for mtl_path in paths:
        if not _is_file(mtl_path):
            raise MissingTextureError(
                obj_path, f"mtllib file {mtl_path.name!r} not found ({mtl_path})", line=number
            )
    return paths


def _is_file(path: Path) -> bool:
    """Whether ``path`` is an existing file (False for unusable names)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def _material_named(
    materials: dict[str, _Material], name: str, obj_path: Path, number: int
) -> _Material:
    """The material ``usemtl`` names, or an error listing the defined ones."""
    if name in materials:
        return materials[name]
    defined = ", ".join(repr(key) for key in materials) or "none"
    raise MissingTextureError(
        obj_path,
        f"usemtl {name!r}: no such material in the mtllib files (defined: {defined})",
        line=number,
    )


def _read_mtl(path: Path) -> list[_Material]:
    """The materials of an MTL file, in file order."""
    materials: list[_Material] = []
    for number, line in enumerate(_read_text(path).split("\n"), 1):
        key, _, rest = line.strip().partition(" ")
        rest = rest.strip()
        lower = key.lower()
        if not key or key.startswith("#"):
            continue
        if lower == "newmtl":
            if not rest:
                raise CaptureFormatError(path, "newmtl without a material name", line=number)
            materials.append(_Material(rest, path, number))
        elif not materials:
            raise CaptureFormatError(path, f"{key!r} statement before any newmtl", line=number)
        elif lower == "map_kd":
            _set_texture(materials[-1], rest, number)
        elif lower in _MTL_NUMERIC:
            tokens = rest.partition("#")[0].split()
            if not tokens:
                raise CaptureFormatError(path, f"{key} statement without values", line=number)
            materials[-1].properties[_MTL_NUMERIC[lower]] = tuple(
                _to_float(token, f"{key} statement", path, number) for token in tokens
            )
    return materials


def _set_texture(material: _Material, rest: str, number: int) -> None:
    """Record the ``map_Kd`` image of ``material`` (relative to its MTL file)."""
    if material.texture is not None:
        raise CaptureFormatError(
            material.path,
            f"second map_Kd for material {material.name!r} (first at line "
            f"{material.texture_line}); one texture per material is supported",
            line=number,
        )
    material.texture = material.path.parent / _map_file_name(rest, material.path, number)
    material.texture_line = number


def _map_file_name(rest: str, path: Path, number: int) -> str:
    """The image name of a ``map_Kd`` statement after its options; it may contain spaces."""
    tokens = list(re.finditer(r"\S+", rest))
    i = 0
    while i < len(tokens) and tokens[i].group().lower() in _MAP_OPTIONS:
        option = tokens[i].group().lower()
        i += 1
        if option in ("-o", "-s", "-t"):
            end = min(i + 3, len(tokens))
            while i < end and _is_number(tokens[i].group()):
                i += 1
        else:
            i += _MAP_OPTIONS[option]
    if i >= len(tokens):
        raise CaptureFormatError(path, "map_Kd without an image file name", line=number)
    return rest[tokens[i].start() :]


def _is_number(token: str) -> bool:
    """Whether ``token`` is a decimal number."""
    try:
        float(token)
    except ValueError:
        return False
    return token.isascii()


def _check_texture(material: _Material, load: bool) -> npt.NDArray[np.uint8] | None:
    """The material's texture image (or None when not loaded); errors name the MTL line."""
    image = material.texture
    if image is None:
        return None
    if not _is_file(image):
        raise MissingTextureError(
            material.path,
            f"map_Kd image {image.name!r} not found ({image})",
            line=material.texture_line,
        )
    if not load:
        return None
    try:
        return read_texture(image)
    except CaptureFormatError as error:
        raise MissingTextureError(
            material.path,
            f"map_Kd image {image.name!r} is unusable: {error}",
            line=material.texture_line,
        ) from error


# --------------------------------------------------------------------------------------
# Writing


def write_obj(mesh: CaptureMesh, path: str | Path, *, texture_format: str | None = None) -> Path:
    """Write a mesh as OBJ + MTL + texture image, all in the folder of ``path``.

    Coordinates are written as the shortest decimal that reads back to the same float64
    (Python ``repr``), so reading the files gives back every array exactly. Consecutive
    triangles of one polygon (same ``face_polygon``) that continue its fan are written as
    that polygon (a quad read from a Di4D file is written as the quad); any other triangle
    is written on its own. Reading the result reproduces ``faces`` exactly, and
    ``face_polygon`` too when the polygons were left intact.

    Parameters
    ----------
    mesh
        The mesh; checked with :meth:`CaptureMesh.validate` first.
    path
        The OBJ file. The MTL is ``path`` with suffix ``.mtl``; it is written only for a
        mesh with a material or a texture.
    texture_format
        ``"bmp"``, ``"png"`` or ``"jpg"``/``"jpeg"``: re-encode the texture in that format.
        None keeps the source image's file name (copying its bytes when not loaded), or
        uses the OBJ's stem with :data:`DEFAULT_TEXTURE_SUFFIX` for an in-memory texture.
        With a format, the name is the source image's stem (else the OBJ's) plus suffix.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        The mesh breaks its contract, has no vertices or faces, or the texture format is
        not supported.
    """
    path = Path(path)
    mesh.validate()
    if not len(mesh.vertices) or not len(mesh.faces):
        raise ValueError("cannot write a mesh without vertices or faces (it could not be read)")
    texture_name = _texture_name(mesh, path, texture_format)
    mtl_name = None
    if mesh.material is not None or texture_name is not None:
        mtl_name = path.with_suffix(".mtl").name
        if texture_name is not None:
            _write_mesh_texture(mesh, path.parent / texture_name)
        (path.parent / mtl_name).write_text(
            _mtl_text(mesh, texture_name), encoding="utf-8", newline="\n"
        )
    path.write_text(_obj_text(mesh, mtl_name), encoding="utf-8", newline="\n")
    return path


def _texture_name(mesh: CaptureMesh, path: Path, texture_format: str | None) -> str | None:
    """File name of the texture next to the written OBJ, or None without a texture."""
    source = mesh.texture_path
    if mesh.texture is None and source is None:
        return None
    if texture_format is None:
        return source.name if source is not None else path.stem + DEFAULT_TEXTURE_SUFFIX
    suffix = "." + texture_format.lower().lstrip(".")
    if suffix not in TEXTURE_SUFFIXES:
        raise ValueError(
            f"texture_format {texture_format!r} is not one of "
            f"{', '.join(s.lstrip('.') for s in TEXTURE_SUFFIXES)}"
        )
    return (source.stem if source is not None else path.stem) + suffix


def _write_mesh_texture(mesh: CaptureMesh, destination: Path) -> None:
    """Write the mesh's texture to ``destination``, copying the source file when possible."""
    source = mesh.texture_path
    if mesh.texture is None and source is not None:
        if _same_file(source, destination):
            return
        if source.suffix.lower() == destination.suffix.lower():
            shutil.copyfile(source, destination)
            return
    write_texture(destination, mesh.texture if mesh.texture is not None else read_texture(source))


def _same_file(a: Path, b: Path) -> bool:
    """Whether two paths name one existing file."""
    try:
        return a.samefile(b)
    except OSError:
        return False


def _mtl_text(mesh: CaptureMesh, texture_name: str | None) -> str:
    """The MTL file: one material, its numeric statements and its ``map_Kd``."""
    lines = ["# written by fourdface", f"newmtl {mesh.material or DEFAULT_MATERIAL}"]
    lines += [
        f"{key} {' '.join(_format_number(value) for value in values)}"
        for key, values in mesh.material_properties.items()
    ]
    if texture_name is not None:
        lines.append(f"map_Kd {texture_name}")
    return "\n".join(lines) + "\n"


def _format_number(value: float) -> str:
    """Shortest exact decimal of ``value``; integers without a fraction (``illum 2``)."""
    return str(int(value)) if value.is_integer() and abs(value) < 2**53 else repr(value)


def _obj_text(mesh: CaptureMesh, mtl_name: str | None) -> str:
    """The OBJ file text."""
    parts = ["# written by fourdface\n"]
    if mtl_name is not None:
        parts.append(f"mtllib {mtl_name}\n")
    parts += [
        _rows_text("v", mesh.vertices),
        _rows_text("vt", mesh.texcoords),
        _rows_text("vn", mesh.normals),
    ]
    if mtl_name is not None:
        parts.append(f"usemtl {mesh.material or DEFAULT_MATERIAL}\n")
    parts.append(_faces_text(mesh))
    return "".join(parts)


def _rows_text(keyword: str, rows: npt.NDArray[np.float64]) -> str:
    """One ``keyword x y ...`` line per row, each value its shortest exact decimal."""
    line = keyword + " %r" * rows.shape[1] + "\n"
    return (line * len(rows)) % tuple(rows.ravel().tolist())


def _faces_text(mesh: CaptureMesh) -> str:
    """The ``f`` lines: fan runs of one polygon as that polygon, other triangles alone.

    Triangles in ``face_missing_vt`` (``face_missing_vn``) are written without ``vt`` (``vn``).
    """
    columns, missing = [mesh.faces], [np.zeros(len(mesh.faces), dtype=bool)]
    has = [True, mesh.face_texcoords is not None, mesh.face_normals is not None]
    for array, absent in (
        (mesh.face_texcoords, mesh.face_missing_vt),
        (mesh.face_normals, mesh.face_missing_vn),
    ):
        if array is not None:
            columns.append(array)
            missing.append(np.zeros(len(array), dtype=bool) if absent is None else absent)
    starts = _fan_starts(mesh.face_polygon, columns, missing)
    keep = np.ones(mesh.faces.shape, dtype=bool)
    keep[:, :2] = starts[:, None]
    corners = np.stack([array[keep] for array in columns], axis=1) + 1
    first = np.zeros(mesh.faces.shape, dtype=bool)
    first[:, 0] = starts
    first = first[keep]
    last = np.roll(first, -1)
    face = np.repeat(np.arange(len(mesh.faces)), keep.sum(axis=1))
    present = ~np.stack([absent[face] for absent in missing], axis=1)
    written = np.zeros((len(corners), 3), dtype=bool)
    written[:, np.flatnonzero(has)] = present
    if all(np.array_equal(array, mesh.faces) for array in columns[1:]) and np.all(
        written == written[:1]
    ):
        return _one_index_faces_text(corners[:, 0], written[0], first, last)
    patterns = []
    for layout in ((False, False), (False, True), (True, False), (True, True)):
        token = re.sub("v[tn]?", "%d", _LAYOUT_NAMES[layout])
        patterns += [token + " ", token + "\n", "f " + token + " ", "f " + token + "\n"]
    codes = (8 * written[:, 1] + 4 * written[:, 2] + 2 * first + last).tolist()
    return "".join([patterns[code] for code in codes]) % tuple(corners[present].tolist())


def _one_index_faces_text(
    index: npt.NDArray[np.int64],
    written: npt.NDArray[np.bool_],
    first: npt.NDArray[np.bool_],
    last: npt.NDArray[np.bool_],
) -> str:
    """The ``f`` lines of :func:`_faces_text` when every written corner repeats one index
    in one layout (3dMD style: ``f a/a/a b/b/b c/c/c``).

    Each index's corner token is formatted once, then the lines are joined from the tokens:
    the same text as formatting every corner, in a fraction of the time.

    Parameters
    ----------
    index
        ``(k,)`` 1-based index of each written corner, in file order.
    written
        ``(3,)`` bool: the layout, whether ``v``, ``vt``, ``vn`` are written.
    first, last
        ``(k,)`` bool: the corner starts (ends) its ``f`` line.
    """
    layout = _LAYOUT_NAMES[(bool(written[1]), bool(written[2]))]
    token = re.sub("v[tn]?", "%d", layout)
    count = int(written.sum())
    values = np.repeat(np.arange(int(index.max()) + 1), count)
    tokens = ((token + "\n") * (len(values) // count) % tuple(values.tolist())).split("\n")
    patterns = ("%s ", "%s\n", "f %s ", "f %s\n")
    codes = (2 * first + last).tolist()
    words = np.asarray(tokens, dtype=object)[index]
    return "".join([patterns[code] for code in codes]) % tuple(words.tolist())


def _fan_starts(
    face_polygon: np.ndarray, columns: list[np.ndarray], missing: list[np.ndarray]
) -> npt.NDArray[np.bool_]:
    """``(m,)`` bool: whether each triangle starts a polygon when written.

    Triangle t continues the polygon of triangle t-1 when both have the same
    ``face_polygon``, lack the same index kinds (``missing``: ``(m,)`` masks) and, in every
    index array, t = (c0, b, c) follows t-1 = (c0, a, b): the fan of :func:`_fan`, which
    reading the polygon back reproduces.
    """
    starts = np.ones(len(face_polygon), dtype=bool)
    same = face_polygon[1:] == face_polygon[:-1]
    for array in columns:
        same &= (array[1:, 0] == array[:-1, 0]) & (array[1:, 1] == array[:-1, 2])
    for absent in missing:
        same &= absent[1:] == absent[:-1]
    starts[1:] = ~same
    return starts
