"""Wavefront OBJ + MTL capture meshes: the 3dMD, Di4D and MeshLab styles.

A 4D capture frame is an OBJ file, an MTL file naming one material, and that material's
texture image (3dMD and Di4D: a multi-view atlas BMP). :func:`read_obj` turns it into a
:class:`~fourdface.mesh.capture.CaptureMesh` and :func:`write_obj` writes one back;
``read_obj(write_obj(m, p))`` reproduces every array of ``m`` exactly.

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

import shutil
from pathlib import Path

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError
from fourdface.io.mtl import DEFAULT_MATERIAL, check_texture, mtl_text, used_material
from fourdface.io.obj_faces import faces_text, fan, parse_faces, resolve, resolve_optional
from fourdface.io.obj_records import (
    Lines,
    ends_mid_line,
    loadtxt,
    read_text,
    split_records,
    to_float,
)
from fourdface.io.texture import TEXTURE_SUFFIXES, read_texture, write_texture
from fourdface.mesh.capture import CaptureMesh

DEFAULT_TEXTURE_SUFFIX = ".png"
"""Texture suffix :func:`write_obj` uses for an in-memory texture without a source file."""
_COORDINATE_COUNTS = {"v": (3, 4, 6), "vt": (2, 3), "vn": (3,)}
_COORDINATE_HELP = {
    "v": "3 (x y z), optionally followed by w or by r g b",
    "vt": "2 (u v), optionally followed by w",
    "vn": "3 (x y z)",
}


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
        :func:`read_mesh_texture` on first use.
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
    text = read_text(path)
    try:
        mesh = _parse_obj(text, path, load_texture, materials)
    except CaptureFormatError as error:
        if error.path != path or error.line is None or not ends_mid_line(text, error.line):
            raise
        raise CaptureFormatError(
            path,
            f"{error.problem}; the file ends in the middle of this line, so it looks truncated",
            line=error.line,
        ) from error
    if mm_per_unit != 1.0:
        mesh.vertices = mesh.vertices * mm_per_unit
    return mesh


def read_mesh_texture(mesh: CaptureMesh) -> npt.NDArray[np.uint8] | None:
    """The mesh's texture, read from ``texture_path`` on first use and kept in ``texture``.

    Returns
    -------
    numpy.ndarray or None
        ``(H, W, 3) uint8`` RGB, or None for a mesh without a texture.

    Raises
    ------
    CaptureFormatError
        The image is missing or cannot be decoded.
    """
    if mesh.texture is None and mesh.texture_path is not None:
        mesh.texture = read_texture(mesh.texture_path)
    return mesh.texture


def _parse_obj(text: str, path: Path, load_texture: bool, materials: bool) -> CaptureMesh:
    """Build the mesh from the OBJ text (see :func:`read_obj`)."""
    records = split_records(text, path)
    vertices = _parse_coordinates(records["v"], "v", path)
    texcoords = _parse_coordinates(records["vt"], "vt", path)
    normals = _parse_coordinates(records["vn"], "vn", path)
    if not len(vertices):
        raise CaptureFormatError(path, "empty mesh: the file has no v (vertex) records")
    if not records["f"].bodies:
        raise CaptureFormatError(path, "empty mesh: the file has no f (face) records")
    polygons = parse_faces(records["f"], path)
    triangles, face_polygon = fan(polygons.sizes)
    faces = resolve(polygons, 0, "v", records["v"].numbers, path)[triangles]
    face_texcoords, missing_vt = resolve_optional(polygons, 1, "vt", records, path, triangles)
    face_normals, missing_vn = resolve_optional(polygons, 2, "vn", records, path, triangles)
    material = None
    if materials:
        material = used_material(path, records["mtllib"], records["usemtl"])
    texture = check_texture(material, load_texture) if material is not None else None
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


def _parse_coordinates(lines: Lines, kind: str, path: Path) -> npt.NDArray[np.float64]:
    """The ``(len(lines), w) float64`` rows of ``v`` (w = 3), ``vt`` (2) or ``vn`` (3) records."""
    counts = _COORDINATE_COUNTS[kind]
    if not lines.bodies:
        return np.zeros((0, counts[0]))
    table = loadtxt(lines.bodies, np.float64, comments="#")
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


def _parse_coordinates_by_line(lines: Lines, kind: str, path: Path) -> npt.NDArray[np.float64]:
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
        values = [to_float(token, f"{kind} record", path, number) for token in tokens]
        rows.append(values[: counts[0]])
    return np.array(rows, dtype=np.float64)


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
            mtl_text(mesh, texture_name), encoding="utf-8", newline="\n"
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
    parts.append(faces_text(mesh))
    return "".join(parts)


def _rows_text(keyword: str, rows: npt.NDArray[np.float64]) -> str:
    """One ``keyword x y ...`` line per row, each value its shortest exact decimal."""
    line = keyword + " %r" * rows.shape[1] + "\n"
    return (line * len(rows)) % tuple(rows.ravel().tolist())
