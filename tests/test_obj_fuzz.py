"""Fuzzing the OBJ reader and the cleaning of what it reads (issue 26).

Random well-formed OBJ text, in the styles tools write (any spacing, relative indices,
empty trailing fields, line continuations, groups whose faces differ in corner layout,
``usemtl`` without ``mtllib``), must be read exactly; random corruptions of it must be
read or refused with a :class:`CaptureFormatError` naming the file; and cleaning any of
them must write a mesh or raise the project's error type, never another exception.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fourdface.config import Settings, load_settings
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.obj import read_obj, write_obj
from fourdface.mesh.capture import CaptureMesh
from fourdface.preprocess import UtmParams
from fourdface.stages.clean import preprocess_frame

FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
CLEAN_FUZZ = settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))

ARRAYS = (
    "vertices",
    "faces",
    "texcoords",
    "face_texcoords",
    "normals",
    "face_normals",
    "face_polygon",
    "face_missing_vt",
    "face_missing_vn",
)

LAYOUTS = ((False, False), (True, False), (False, True), (True, True))
"""Corner layouts (has vt, has vn)."""


@dataclass
class Expected:
    """What reading an OBJ text must give."""

    text: str
    vertices: np.ndarray
    faces: np.ndarray
    face_texcoords: np.ndarray | None
    face_normals: np.ndarray | None
    missing_vt: np.ndarray | None
    missing_vn: np.ndarray | None
    face_polygon: np.ndarray


coordinate = st.floats(-1e3, 1e3, allow_nan=False, width=64)


def corner_text(
    draw: st.DrawFn, indices: tuple[int, int, int], layout: tuple[bool, bool], counts: list[int]
) -> str:
    """One face corner: 1-based or relative indices, sometimes empty trailing fields."""

    def index(value: int, count: int) -> str:
        return str(value - count if draw(st.booleans()) else value + 1)

    v, vt, vn = indices
    text = index(v, counts[0])
    if layout == (False, False):
        return text + draw(st.sampled_from(["", "", "/", "//"]))
    if layout == (True, False):
        return text + "/" + index(vt, counts[1]) + draw(st.sampled_from(["", "", "/"]))
    return text + "/" + (index(vt, counts[1]) if layout[0] else "") + "/" + index(vn, counts[2])


@st.composite
def obj_files(draw: st.DrawFn) -> Expected:
    """A random well-formed OBJ text and the arrays it stands for."""
    n = draw(st.integers(3, 9))
    k = draw(st.integers(0, 4))
    j = draw(st.integers(0, 3))
    vertices = np.array(draw(st.lists(coordinate, min_size=3 * n, max_size=3 * n))).reshape(n, 3)
    texcoords = np.array(draw(st.lists(coordinate, min_size=2 * k, max_size=2 * k)))
    normals = np.array(draw(st.lists(coordinate, min_size=3 * j, max_size=3 * j)))
    lines = ["# fuzz", "o thing"] + [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines += [f"vt {u!r} {w!r}" for u, w in texcoords.reshape(-1, 2).tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in normals.reshape(-1, 3).tolist()]
    if draw(st.booleans()):
        lines.append("usemtl skin")  # no mtllib: a material without texture
    layouts = [layout for layout in LAYOUTS if (k or not layout[0]) and (j or not layout[1])]
    counts = [n, k, j]
    faces, face_vt, face_vn, has, polygon = [], [], [], [], []
    n_polygons = 0
    n_groups = draw(st.integers(1, 3))
    for group in range(n_groups):
        layout = draw(st.sampled_from(layouts))
        lines.append(f"g group{group}")
        for _ in range(draw(st.integers(1, 20 if group == 0 else 4))):
            size = draw(st.integers(3, 5))
            corners = [
                (
                    draw(st.integers(0, n - 1)),
                    draw(st.integers(0, max(k - 1, 0))),
                    draw(st.integers(0, max(j - 1, 0))),
                )
                for _ in range(size)
            ]
            tokens = [corner_text(draw, corner, layout, counts) for corner in corners]
            separators = [
                draw(st.sampled_from([" ", "  ", "\t", " \\\n ", "\\\n"])) for _ in tokens
            ]
            tail = draw(st.sampled_from(["", " ", " # note", " \\\n"]))
            lines.append(
                "f" + "".join(s + t for s, t in zip(separators, tokens, strict=True)) + tail
            )
            for i in range(1, size - 1):
                triangle = [corners[0], corners[i], corners[i + 1]]
                faces.append([c[0] for c in triangle])
                face_vt.append([c[1] if layout[0] else 0 for c in triangle])
                face_vn.append([c[2] if layout[1] else 0 for c in triangle])
                has.append(layout)
                polygon.append(n_polygons)
            n_polygons += 1
    newline = draw(st.sampled_from(["\n", "\r\n"]))
    has_array = np.array(has, dtype=bool)

    def optional(rows: list[list[int]], column: int) -> tuple[np.ndarray | None, np.ndarray | None]:
        if not has_array[:, column].any():
            return None, None
        missing = ~has_array[:, column]
        return np.array(rows, dtype=np.int64), missing if missing.any() else None

    face_texcoords, missing_vt = optional(face_vt, 0)
    face_normals, missing_vn = optional(face_vn, 1)
    return Expected(
        newline.join(lines) + newline,
        vertices,
        np.array(faces, dtype=np.int64),
        face_texcoords,
        face_normals,
        missing_vt,
        missing_vn,
        np.array(polygon, dtype=np.int64),
    )


def same(actual: np.ndarray | None, expected: np.ndarray | None) -> bool:
    """Exact equality of two optional arrays."""
    if expected is None or actual is None:
        return actual is None and expected is None
    return actual.shape == expected.shape and bool(np.array_equal(actual, expected))


@FUZZ
@given(obj=obj_files())
def test_well_formed_files_are_read_exactly(
    tmp_path_factory: pytest.TempPathFactory, obj: Expected
) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "f.obj"
    path.write_text(obj.text, encoding="utf-8", newline="")
    mesh = read_obj(path)
    assert mesh.vertices.tobytes() == obj.vertices.tobytes()
    assert same(mesh.faces, obj.faces)
    assert same(mesh.face_texcoords, obj.face_texcoords)
    assert same(mesh.face_normals, obj.face_normals)
    assert same(mesh.face_missing_vt, obj.missing_vt)
    assert same(mesh.face_missing_vn, obj.missing_vn)
    assert same(mesh.face_polygon, obj.face_polygon)
    assert mesh.texture is None
    again = read_obj(write_obj(mesh, path.with_name("written.obj")))  # and written back exactly
    for name in ARRAYS:
        assert same(getattr(again, name), getattr(mesh, name)), name


@st.composite
def corrupted(draw: st.DrawFn) -> str:
    """A well-formed OBJ text with a run changed, deleted or inserted, or cut short."""
    text = draw(obj_files()).text
    position = draw(st.integers(0, len(text)))
    kind = draw(st.sampled_from(["replace", "delete", "insert", "cut"]))
    junk = draw(
        st.one_of(
            st.text(alphabet="0123456789/-+ .\\\n#efgvtnx", min_size=1, max_size=6),
            st.text(alphabet=st.characters(codec="utf-8"), min_size=1, max_size=3),
            st.sampled_from(["mtllib a.mtl\n", "usemtl\n", "f 1/1/ 2// 3\n", "\0"]),
        )
    )
    if kind == "cut":
        return text[:position]
    if kind == "delete":
        return text[:position] + text[position + draw(st.integers(1, 6)) :]
    end = position + (len(junk) if kind == "replace" else 0)
    return text[:position] + junk + text[end:]


@FUZZ
@given(text=corrupted())
def test_malformed_files_are_read_or_refused_naming_the_file(
    tmp_path_factory: pytest.TempPathFactory, text: str
) -> None:
    path = tmp_path_factory.mktemp("bad") / "b.obj"
    path.write_text(text, encoding="utf-8", newline="")
    try:
        mesh = read_obj(path)
    except CaptureFormatError as error:
        assert str(error).startswith(f"{path}")
        assert error.path == path
    else:
        assert isinstance(mesh, CaptureMesh)
        mesh.validate()


@st.composite
def damaged_grids(draw: st.DrawFn) -> str:
    """A scan-like OBJ: a curved grid with faces deleted, flipped or added, seam duplicates
    (3dMD style, one vt per v) and, sometimes, a group of faces without vt."""
    n = draw(st.integers(3, 7))
    grid = [(i, j, 0.1 * (i - n / 2) ** 2) for i in range(n) for j in range(n)]
    vertices = list(grid)
    faces = []
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1
            faces += [[a, b, c], [a, c, d]]
    for face in draw(st.lists(st.sampled_from(range(len(faces))), max_size=len(faces) // 2)):
        faces[face] = None  # holes, pinches, dangling pieces
    faces = [face for face in faces if face is not None]
    for _ in range(draw(st.integers(0, 4))):  # a seam duplicate used by some faces
        original = draw(st.integers(0, len(grid) - 1))
        vertices.append(vertices[original])
        for face in faces:
            if original in face and draw(st.booleans()):
                face[face.index(original)] = len(vertices) - 1
    extra = st.lists(st.integers(0, len(vertices) - 1), min_size=3, max_size=3)
    faces += draw(st.lists(extra, max_size=3))  # flipped, duplicate or crossing faces
    if not faces:
        faces = [[0, 1, n]]
    bare = draw(st.integers(0, len(faces)))
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += [f"vt {x / n} {y / n}" for x, y, _ in vertices]
    lines += ["f " + " ".join(f"{v + 1}/{v + 1}" for v in face) for face in faces[:bare]]
    lines += ["g bare"] + ["f " + " ".join(f"{v + 1}" for v in face) for face in faces[bare:]]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def config() -> Settings:
    return replace(load_settings(preset="tiny"), utm=UtmParams(size=32))


@CLEAN_FUZZ
@given(
    text=st.one_of(obj_files().map(lambda obj: obj.text), corrupted(), damaged_grids()),
    flatten=st.booleans(),
)
def test_cleaning_writes_a_mesh_or_raises_the_projects_error(
    tmp_path_factory: pytest.TempPathFactory, config: Settings, text: str, flatten: bool
) -> None:
    folder = tmp_path_factory.mktemp("clean")
    raw = folder / "raw.obj"
    raw.write_text(text, encoding="utf-8", newline="")
    out = folder / "out" / "clean.obj"
    try:
        qc = preprocess_frame(raw, out, clean=config.clean, utm=config.utm, flatten=flatten)
    except FourDFaceError as error:
        assert str(raw) in str(error)
    else:
        assert out.is_file() and qc["faces"] == len(read_obj(out).faces) > 0
