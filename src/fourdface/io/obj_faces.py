"""OBJ ``f`` records, both ways: corners, layouts, fan triangulation and index resolution.

:func:`parse_faces` reads every ``f`` record of a file (vectorised per corner layout, line by
line where a layout or spacing is irregular), :func:`fan` triangulates the polygons from
their first corner and :func:`resolve` turns 1-based or negative OBJ indices into 0-based
ones; :func:`faces_text` writes a mesh's triangles back as ``f`` lines, whole polygons where
the fans allow. The policies are those of :mod:`fourdface.io.obj`.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError
from fourdface.io.obj_records import Lines, loadtxt
from fourdface.mesh.capture import CaptureMesh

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


class _FaceBlock(NamedTuple):
    """Parsed ``f`` records of one corner layout."""

    rows: npt.NDArray[np.int64]
    """``(P,)`` positions of these records among all ``f`` records, ascending."""
    sizes: npt.NDArray[np.int64]
    """``(P,)`` corners per polygon."""
    corners: npt.NDArray[np.int64]
    """``(sizes.sum(), 3)`` raw OBJ indices (v, vt, vn) per corner; 0 where absent."""
    layout: _Layout


class Polygons(NamedTuple):
    """All ``f`` records of a file, in file order."""

    corners: npt.NDArray[np.int64]
    """``(c, 3)`` raw OBJ indices (v, vt, vn) per corner; 0 where absent."""
    sizes: npt.NDArray[np.int64]
    """``(P,)`` corners per polygon."""
    lines: npt.NDArray[np.int64]
    """``(P,)`` 1-based line number of each polygon."""
    layouts: npt.NDArray[np.bool_]
    """``(P, 2)`` whether each polygon has vt and vn."""


def parse_faces(lines: Lines, path: Path) -> Polygons:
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
        lines = Lines(text.split("\n"), lines.numbers)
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
    values = loadtxt(text.replace("/", " ").split("\n"), np.int64, comments=None)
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


def _parse_face_lines(lines: Lines, rows: list[int], path: Path) -> list[_FaceBlock]:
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


def _merge_face_blocks(blocks: list[_FaceBlock], numbers: list[int]) -> Polygons:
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
    return Polygons(corners, sizes, np.asarray(numbers, dtype=np.int64), layouts)


def _ranges(starts: npt.NDArray[np.int64], lengths: npt.NDArray[np.int64]) -> np.ndarray:
    """``starts[i] + arange(lengths[i])`` for every i, concatenated: ``(lengths.sum(),)``."""
    ends = np.cumsum(lengths)
    total = int(ends[-1]) if len(ends) else 0
    return np.arange(total, dtype=np.int64) - np.repeat(ends - lengths - starts, lengths)


def fan(sizes: npt.NDArray[np.int64]) -> tuple[np.ndarray, np.ndarray]:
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


def resolve_optional(
    polygons: Polygons,
    column: int,
    kind: str,
    records: dict[str, Lines],
    path: Path,
    triangles: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64] | None, npt.NDArray[np.bool_] | None]:
    """``(m, 3)`` 0-based vt (column 1) or vn (2) indices of the triangles, or None when no
    face has them, and the ``(m,)`` mask of triangles without them (None if none lacks)."""
    has = polygons.layouts[:, column - 1]
    if not has.any():
        return None, None
    if has.all():
        return resolve(polygons, column, kind, records[kind].numbers, path)[triangles], None
    present = np.repeat(has, polygons.sizes)
    indices = resolve(polygons, column, kind, records[kind].numbers, path, present)
    polygon = np.repeat(np.arange(len(has)), polygons.sizes - 2)
    return indices[triangles], ~has[polygon]


def resolve(
    polygons: Polygons,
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


def faces_text(mesh: CaptureMesh) -> str:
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
    """The ``f`` lines of :func:`faces_text` when every written corner repeats one index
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
    index array, t = (c0, b, c) follows t-1 = (c0, a, b): the fan of :func:`fan`, which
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
