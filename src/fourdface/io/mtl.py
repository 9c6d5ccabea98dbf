"""MTL materials, both ways: the one material a capture mesh uses and its texture image.

:func:`used_material` finds the material an OBJ's faces use among its ``mtllib`` files
(:func:`read_mtl` reads one) and :func:`check_texture` checks and decodes its ``map_Kd``
image; :func:`mtl_text` writes a mesh's material back. The policies (one texture per mesh,
which statements are kept) are those of :mod:`fourdface.io.obj`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError, MissingTextureError
from fourdface.io.obj_records import Lines, read_text, to_float
from fourdface.io.texture import read_texture
from fourdface.mesh.capture import CaptureMesh

DEFAULT_MATERIAL = "material0"
"""Material name :func:`~fourdface.io.obj.write_obj` uses for a textured mesh whose
``material`` is None."""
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


@dataclass
class Material:
    """One ``newmtl`` entry of an MTL file."""

    name: str
    path: Path
    line: int
    properties: dict[str, tuple[float, ...]] = field(default_factory=dict)
    texture: Path | None = None
    texture_line: int | None = None


def used_material(obj_path: Path, mtllib: Lines, usemtl: Lines) -> Material | None:
    """The one material the faces use (its texture decides), or None without any MTL.

    Used materials are those named by ``usemtl``, or all materials of the ``mtllib`` files
    when there is no ``usemtl``. They may differ in name but not in texture image. A
    ``usemtl`` without any ``mtllib`` names a material without texture.
    """
    if usemtl.bodies and not mtllib.bodies:
        name = usemtl.bodies[0].strip()
        return Material(name, obj_path, usemtl.numbers[0]) if name else None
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


def _read_materials(obj_path: Path, mtllib: Lines) -> dict[str, Material]:
    """Materials of all ``mtllib`` files by name (the first definition of a name wins)."""
    materials: dict[str, Material] = {}
    for body, number in zip(mtllib.bodies, mtllib.numbers, strict=True):
        for mtl_path in _mtllib_paths(obj_path, body.strip(), number):
            for material in read_mtl(mtl_path):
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
    materials: dict[str, Material], name: str, obj_path: Path, number: int
) -> Material:
    """The material ``usemtl`` names, or an error listing the defined ones."""
    if name in materials:
        return materials[name]
    defined = ", ".join(repr(key) for key in materials) or "none"
    raise MissingTextureError(
        obj_path,
        f"usemtl {name!r}: no such material in the mtllib files (defined: {defined})",
        line=number,
    )


def read_mtl(path: Path) -> list[Material]:
    """The materials of an MTL file, in file order."""
    materials: list[Material] = []
    for number, line in enumerate(read_text(path).split("\n"), 1):
        key, _, rest = line.strip().partition(" ")
        rest = rest.strip()
        lower = key.lower()
        if not key or key.startswith("#"):
            continue
        if lower == "newmtl":
            if not rest:
                raise CaptureFormatError(path, "newmtl without a material name", line=number)
            materials.append(Material(rest, path, number))
        elif not materials:
            raise CaptureFormatError(path, f"{key!r} statement before any newmtl", line=number)
        elif lower == "map_kd":
            _set_texture(materials[-1], rest, number)
        elif lower in _MTL_NUMERIC:
            tokens = rest.partition("#")[0].split()
            if not tokens:
                raise CaptureFormatError(path, f"{key} statement without values", line=number)
            materials[-1].properties[_MTL_NUMERIC[lower]] = tuple(
                to_float(token, f"{key} statement", path, number) for token in tokens
            )
    return materials


def _set_texture(material: Material, rest: str, number: int) -> None:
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


def check_texture(material: Material, load: bool) -> npt.NDArray[np.uint8] | None:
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


def mtl_text(mesh: CaptureMesh, texture_name: str | None) -> str:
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
