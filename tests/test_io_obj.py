"""OBJ/MTL/texture reading and writing (fourdface.io.obj, fourdface.io.texture)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fourdface.errors import CaptureFormatError
from fourdface.io.obj import read_mesh_texture, read_obj, write_obj
from fourdface.io.texture import read_texture, write_texture
from fourdface.mesh.capture import CaptureMesh

DEMO_FACE = Path(__file__).parents[2] / "shared/data/meshmonk/DemoFace_10K.obj"

HYPOTHESIS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def write(folder: Path, name: str, content: str | bytes) -> Path:
    """Write a text or bytes file into ``folder`` and return its path."""
    path = folder / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8", newline="")
    return path


def image(height: int = 4, width: int = 6, seed: int = 0) -> np.ndarray:
    """A random ``(height, width, 3) uint8`` RGB image."""
    return np.random.default_rng(seed).integers(0, 256, (height, width, 3), dtype=np.uint8)


def assert_same(actual: np.ndarray | None, expected: np.ndarray | None) -> None:
    """Bit-exact equality of two optional arrays, dtype and shape included."""
    if expected is None:
        assert actual is None
        return
    assert actual is not None
    assert actual.dtype == expected.dtype
    assert actual.shape == expected.shape
    assert actual.tobytes() == expected.tobytes()


def assert_same_mesh(actual: CaptureMesh, expected: CaptureMesh) -> None:
    """Every array and the material of two meshes are identical."""
    for name in (
        "vertices",
        "faces",
        "texcoords",
        "face_texcoords",
        "normals",
        "face_normals",
        "face_polygon",
    ):
        assert_same(getattr(actual, name), getattr(expected, name))
    assert actual.material == expected.material
    assert actual.material_properties == expected.material_properties


def error_pattern(path: Path, line: int | None, problem: str) -> str:
    """Regex for a CaptureFormatError message: ``<path>[:<line>]: ...<problem>``."""
    where = re.escape(str(path)) + (f":{line}" if line is not None else "")
    return f"^{where}: .*{problem}"


def round_trip(mesh: CaptureMesh, folder: Path, **kwargs: str) -> CaptureMesh:
    """Write ``mesh`` into ``folder`` and read it back."""
    folder.mkdir(parents=True, exist_ok=True)
    return read_obj(write_obj(mesh, folder / "frame.obj", **kwargs))


# --------------------------------------------------------------------------------------
# Styles and round trips

THREE_DMD = """\
# 3dMD style: the seam vertex 2 is repeated as vertex 5, with the uv of another view
mtllib frame.mtl
o face
g face
v 0.0 0.0 0.0
v 1.0 0.0 0.0
v 0.0 1.0 0.0
v 1.0 1.0 0.0
v 1.0 0.0 0.0
vt 0.1 0.1
vt 0.2 0.1
vt 0.1 0.2
vt 0.8 0.8
vt 0.6 0.7
vn 0 0 1
vn 0 0.6 0.8
usemtl skin
s 1
f 1/1/1 2/2/1 3/3/1
f 5/5/2 4/4/2 3/3/2
"""

THREE_DMD_MTL = "newmtl skin\nKa 0.2 0.2 0.2\nKd 1 1 1\nillum 2\nmap_Kd frame.bmp\n"


def test_3dmd_style_keeps_seam_duplicates_and_round_trips(tmp_path: Path) -> None:
    write(tmp_path, "frame.obj", THREE_DMD)
    write(tmp_path, "frame.mtl", THREE_DMD_MTL)
    write_texture(tmp_path / "frame.bmp", image())
    mesh = read_obj(tmp_path / "frame.obj")

    assert mesh.vertices.shape == (5, 3)
    assert_same(mesh.vertices[4], mesh.vertices[1])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [4, 3, 2]])
    np.testing.assert_array_equal(mesh.face_texcoords, mesh.faces)
    np.testing.assert_array_equal(mesh.face_normals, [[0, 0, 0], [1, 1, 1]])
    assert_same(mesh.vertex_uv(), mesh.texcoords)
    assert_same(mesh.corner_uv, mesh.texcoords[mesh.faces])
    assert mesh.material == "skin"
    assert mesh.material_properties == {"Ka": (0.2, 0.2, 0.2), "Kd": (1, 1, 1), "illum": (2,)}
    assert mesh.texture_path == tmp_path / "frame.bmp"
    assert_same(mesh.texture, image())
    assert mesh.source == tmp_path / "frame.obj"

    again = round_trip(mesh, tmp_path / "out")
    assert_same_mesh(again, mesh)
    assert_same(again.texture, image())
    assert again.texture_path == tmp_path / "out" / "frame.bmp"
    assert (tmp_path / "out" / "frame.mtl").is_file()


MESHLAB = """\
mtllib frame.mtl
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
vt 0.5 0.5
vt 0.1 0.1
vt 0.9 0.1
vt 0.3 0.3
usemtl material_0
f 1/2 2/3 3/1
f 2/4 4/3 3/1
"""


def test_meshlab_style_independent_vt_indices(tmp_path: Path) -> None:
    write(tmp_path, "frame.obj", MESHLAB)
    write(tmp_path, "frame.mtl", "newmtl material_0\nmap_Kd tex.png\n")
    write_texture(tmp_path / "tex.png", image(seed=3))
    mesh = read_obj(tmp_path / "frame.obj")

    np.testing.assert_array_equal(mesh.face_texcoords, [[1, 2, 0], [3, 2, 0]])
    assert_same(mesh.corner_uv[1, 0], np.array([0.3, 0.3]))
    assert mesh.vertex_uv() is None  # vertex 2 (index 1) has two uv
    with pytest.raises(ValueError, match="several"):
        mesh.to_vertex_uv_style()

    again = round_trip(mesh, tmp_path / "out")
    assert_same_mesh(again, mesh)
    assert again.texture_path == tmp_path / "out" / "tex.png"
    assert_same(again.texture, image(seed=3))


def test_vertex_uv_style_view_of_a_consistent_meshlab_mesh(tmp_path: Path) -> None:
    text = TRIANGLE + "v 9 9 9\nvt 0.1 0.2\nvt 0.3 0.4\nvt 0.5 0.6\nf 1/3 2/1 3/2\n"
    mesh = read_obj(write(tmp_path, "a.obj", text))
    uv = mesh.vertex_uv()
    assert_same(uv[:3], np.array([[0.5, 0.6], [0.1, 0.2], [0.3, 0.4]]))
    assert np.isnan(uv[3]).all()  # vertex 4 is in no face
    styled = mesh.to_vertex_uv_style()
    np.testing.assert_array_equal(styled.face_texcoords, styled.faces)
    assert_same(styled.corner_uv, mesh.corner_uv)
    assert_same(round_trip(styled, tmp_path / "out").texcoords, styled.texcoords)


POLYGONS = """\
v 0 0 0
v 1 0 0
v 2 0 0
v 2 1 0
v 1 1 0
v 0 1 0
v 0 2 0
vt 0 0
vt 1 1
f 1/1 2/1 5/2 6/2
f 2/1 3/1 4/2
f 3/1 4/1 5/2 6/1 7/2
f 1/1 2/2 3/1 4/2 5/1 6/2
"""


def test_quads_and_ngons_fan_triangulate_and_are_written_back_as_polygons(
    tmp_path: Path,
) -> None:
    mesh = read_obj(write(tmp_path, "poly.obj", POLYGONS))
    np.testing.assert_array_equal(
        mesh.faces,
        [
            [0, 1, 4],
            [0, 4, 5],  # quad 1 2 5 6
            [1, 2, 3],  # triangle
            [2, 3, 4],
            [2, 4, 5],
            [2, 5, 6],  # pentagon
            [0, 1, 2],
            [0, 2, 3],
            [0, 3, 4],
            [0, 4, 5],  # hexagon
        ],
    )
    np.testing.assert_array_equal(mesh.face_polygon, [0, 0, 1, 2, 2, 2, 3, 3, 3, 3])
    assert mesh.n_polygons == 4
    np.testing.assert_array_equal(mesh.face_texcoords[:2], [[0, 0, 1], [0, 1, 1]])

    written = write_obj(mesh, tmp_path / "out.obj")
    corner_counts = [
        len(line.split()) - 1 for line in written.read_text().splitlines() if line[:2] == "f "
    ]
    assert corner_counts == [4, 3, 5, 6]
    assert_same_mesh(read_obj(written), mesh)


def test_triangles_that_no_longer_form_a_fan_are_written_as_triangles(tmp_path: Path) -> None:
    quad = TRIANGLE + "v 1 1 0\nf 1 2 4 3\n"
    mesh = read_obj(write(tmp_path, "quad.obj", quad))
    mesh.faces = mesh.faces[::-1].copy()  # same triangles, other order: not the fan any more
    written = write_obj(mesh, tmp_path / "out.obj")
    assert written.read_text().count("\nf ") == 2
    again = read_obj(written)
    assert_same(again.faces, mesh.faces)
    np.testing.assert_array_equal(again.face_polygon, [0, 1])


@pytest.mark.parametrize(
    ("faces", "face_texcoords", "face_normals"),
    [
        ("f 1 2 3\nf 3 2 4\n", None, None),
        ("f 1//2 2//1 3//2\nf 3//1 2//2 4//1\n", None, [[1, 0, 1], [0, 1, 0]]),
        ("f 1/2/1 2/1/2 3/2/1\nf 3/1/1 2/2/2 4/1/1\n", [[1, 0, 1], [0, 1, 0]], [[0, 1, 0]] * 2),
    ],
)
def test_corner_layouts_round_trip(
    tmp_path: Path, faces: str, face_texcoords: list | None, face_normals: list | None
) -> None:
    text = TRIANGLE + "v 1 1 0\nvt 0 0\nvt 1 1\nvn 0 0 1\nvn 0 1 0\n" + faces
    mesh = read_obj(write(tmp_path, "a.obj", text))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [2, 1, 3]])
    for actual, expected in (
        (mesh.face_texcoords, face_texcoords),
        (mesh.face_normals, face_normals),
    ):
        assert_same(actual, None if expected is None else np.array(expected))
    assert mesh.texcoords.shape == (2, 2)
    assert mesh.normals.shape == (2, 3)
    assert_same_mesh(round_trip(mesh, tmp_path / "out"), mesh)


@pytest.mark.parametrize(
    ("texcoords", "normals", "token"),
    [
        (False, False, "{0}"),
        (True, False, "{0}/{0}"),
        (False, True, "{0}//{0}"),
        (True, True, "{0}/{0}/{0}"),
    ],
)
def test_faces_sharing_one_index_per_corner_are_written_like_others(
    tmp_path: Path, texcoords: bool, normals: bool, token: str
) -> None:
    """3dMD style (``vt`` and ``vn`` indices equal the ``v`` indices) takes the writer's
    per-index path; its ``f`` lines are those of the general one: a quad's fan, a triangle
    that continues no fan, an unused vertex."""
    faces = np.array([[0, 1, 2], [0, 2, 3], [5, 1, 3], [3, 1, 5]])
    rows = np.arange(6, dtype=np.float64)
    mesh = CaptureMesh(
        vertices=np.column_stack([rows, rows**2, -rows]),
        faces=faces,
        texcoords=np.column_stack([rows / 8, rows / 9]) if texcoords else np.zeros((0, 2)),
        face_texcoords=faces.copy() if texcoords else None,
        normals=np.tile([0.0, 0.0, 1.0], (6, 1)) if normals else np.zeros((0, 3)),
        face_normals=faces.copy() if normals else None,
        face_polygon=[0, 0, 1, 1],
    )
    written = write_obj(mesh, tmp_path / "out.obj").read_text()
    lines = [line for line in written.splitlines() if line[:2] == "f "]
    corners = [[1, 2, 3, 4], [6, 2, 4], [4, 2, 6]]
    assert lines == ["f " + " ".join(token.format(i) for i in line) for line in corners]
    again = read_obj(tmp_path / "out.obj")
    assert_same(again.faces, mesh.faces)
    np.testing.assert_array_equal(again.face_polygon, [0, 0, 1, 2])


def test_negative_indices_count_back_from_the_line(tmp_path: Path) -> None:
    relative = """\
v 0 0 0
v 1 0 0
v 0 1 0
vt 0 0
vt 1 0
vt 0 1
f -3/-3 -2/-2 -1/-1
v 1 1 0
vt 1 1
f -3/-3 -1/-1 -2/-2
f 2/-3 4/-1 -2/3
"""
    absolute = """\
v 0 0 0
v 1 0 0
v 0 1 0
vt 0 0
vt 1 0
vt 0 1
f 1/1 2/2 3/3
v 1 1 0
vt 1 1
f 2/2 4/4 3/3
f 2/2 4/4 3/3
"""
    mesh = read_obj(write(tmp_path, "relative.obj", relative))
    expected = read_obj(write(tmp_path, "absolute.obj", absolute))
    expected.source = mesh.source
    assert_same_mesh(mesh, expected)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [1, 3, 2], [1, 3, 2]])


@pytest.mark.parametrize("corner", ["{v}", "{v}/{t}", "{v}//{n}", "{v}/{t}/{n}"])
def test_irregular_spacing_comments_and_line_ends_parse_like_clean_text(
    tmp_path: Path, corner: str
) -> None:
    """Blocks of clean faces take the vectorised path, messy ones the line-by-line one."""
    points = TRIANGLE + "v 1 1 0\nvt 0 0\nvt 1 1\nvn 0 0 1\nvn 0 1 0\n"
    polygons = [(1, 2, 3), (3, 2, 4), (1, 2, 4, 3)] * 20
    tokens = [[corner.format(v=v, t=v % 2 + 1, n=2 - v % 2) for v in p] for p in polygons]
    clean = points + "".join("f " + " ".join(t) + "\n" for t in tokens)
    messy = (
        "\ufeff  v 0 0 0  \r\nv\t1 0 0 # comment\r\n v 0 1 0\rv 1 1  0\n\n"
        "vt 0 0\nvt  1 1 # c\nvn 0 0 1\r\nvn 0 1 0\n"
        + "".join("  f " + "  ".join(t) + "\t# tail\n" for t in tokens)
    )
    assert_same_mesh(
        read_obj(write(tmp_path, "messy.obj", messy.rstrip("\n"))),
        read_obj(write(tmp_path, "clean.obj", clean)),
    )


def test_vertex_extras_w_and_colour_are_dropped(tmp_path: Path) -> None:
    text = "v 0 0 0 1\nv 1 0 0 0.5 0.5 0.5\nv 0 1 0\nvt 0.5 0.5 0\nf 1/1 2/1 3/1\n"
    mesh = read_obj(write(tmp_path, "a.obj", text))
    assert_same(mesh.vertices, np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]))
    assert_same(mesh.texcoords, np.array([[0.5, 0.5]]))


def test_from_corner_uv_reproduces_corner_uv_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    vertices = rng.normal(size=(6, 3)) * 100
    faces = np.array([[0, 1, 2], [2, 1, 3], [3, 4, 5], [5, 4, 0]])
    corner_uv = rng.random((4, 3, 2))
    corner_uv[1, 0] = corner_uv[0, 2]  # a shared uv becomes one texcoords row
    mesh = CaptureMesh.from_corner_uv(vertices, faces, corner_uv, texture=image(seed=5))
    assert len(mesh.texcoords) == 11
    assert_same(mesh.corner_uv, corner_uv)

    again = round_trip(mesh, tmp_path)
    assert_same(again.corner_uv, corner_uv)
    assert_same(again.vertices, vertices)
    assert again.material == "material0"
    assert again.texture_path == tmp_path / "frame.png"
    assert_same(again.texture, image(seed=5))


def test_texture_is_loaded_lazily_and_copied_unchanged(tmp_path: Path) -> None:
    write(tmp_path, "frame.obj", THREE_DMD)
    write(tmp_path, "frame.mtl", THREE_DMD_MTL)
    write_texture(tmp_path / "frame.bmp", image())
    mesh = read_obj(tmp_path / "frame.obj", load_texture=False)
    assert mesh.texture is None
    assert mesh.texture_path == tmp_path / "frame.bmp"

    out = tmp_path / "out"
    round_trip(mesh, out)
    assert (out / "frame.bmp").read_bytes() == (tmp_path / "frame.bmp").read_bytes()
    assert mesh.texture is None
    assert_same(read_mesh_texture(mesh), image())


def test_texture_format_reencodes_the_texture(tmp_path: Path) -> None:
    write(tmp_path, "frame.obj", THREE_DMD)
    write(tmp_path, "frame.mtl", THREE_DMD_MTL)
    write_texture(tmp_path / "frame.bmp", image())
    mesh = read_obj(tmp_path / "frame.obj", load_texture=False)
    again = round_trip(mesh, tmp_path / "out", texture_format="png")
    assert again.texture_path == tmp_path / "out" / "frame.png"
    assert "map_Kd frame.png" in (tmp_path / "out" / "frame.mtl").read_text()
    assert_same(again.texture, image())
    with pytest.raises(ValueError, match="texture_format 'tiff'"):
        write_obj(mesh, tmp_path / "x.obj", texture_format="tiff")


def test_mtl_map_options_spaces_and_shared_textures(tmp_path: Path) -> None:
    text = "mtllib my frame.mtl\n" + TRIANGLE + "vt 0 0\nusemtl a\nf 1/1 2/1 3/1\nusemtl b\n"
    write(tmp_path, "frame.obj", text)
    mtl = (
        "# two materials, one image\nnewmtl a\nKd 0.5 0.5 0.5\n"
        "map_Kd -s 1 1 1 -o 0 0 -clamp on my texture.bmp\n"
        "newmtl b\nmap_Kd my texture.bmp\n"
    )
    write(tmp_path, "my frame.mtl", mtl)
    write_texture(tmp_path / "my texture.bmp", image(seed=2))
    mesh = read_obj(tmp_path / "frame.obj")
    assert mesh.material == "a"
    assert mesh.material_properties == {"Kd": (0.5, 0.5, 0.5)}
    assert mesh.texture_path == tmp_path / "my texture.bmp"
    assert_same(mesh.texture, image(seed=2))


def test_mtl_without_usemtl_uses_its_material_and_plain_obj_has_no_texture(
    tmp_path: Path,
) -> None:
    write(tmp_path, "a.mtl", "newmtl only\nmap_Kd t.bmp\n")
    write_texture(tmp_path / "t.bmp", image())
    mesh = read_obj(write(tmp_path, "a.obj", "mtllib a.mtl\n" + TRIANGLE + "f 1 2 3\n"))
    assert mesh.material == "only"
    assert_same(mesh.texture, image())

    plain = read_obj(write(tmp_path, "b.obj", TRIANGLE + "f 1 2 3\n"))
    assert (plain.material, plain.texture_path, plain.texture) == (None, None, None)
    out = write_obj(plain, tmp_path / "c.obj")
    assert not (tmp_path / "c.mtl").exists()
    assert "mtllib" not in out.read_text()


def test_mtllib_may_list_several_files(tmp_path: Path) -> None:
    write(tmp_path, "a.mtl", "newmtl a\nKd 1 0 0\n")
    write(tmp_path, "b.mtl", "newmtl b\nKd 0 1 0\n")
    text = "mtllib a.mtl b.mtl\n" + TRIANGLE + "usemtl b\nf 1 2 3\n"
    mesh = read_obj(write(tmp_path, "m.obj", text))
    assert (mesh.material, mesh.material_properties) == ("b", {"Kd": (0, 1, 0)})


def test_writing_over_the_source_keeps_its_texture(tmp_path: Path) -> None:
    write(tmp_path, "frame.obj", THREE_DMD)
    write(tmp_path, "frame.mtl", THREE_DMD_MTL)
    write_texture(tmp_path / "frame.bmp", image())
    mesh = read_obj(tmp_path / "frame.obj", load_texture=False)
    assert_same_mesh(read_obj(write_obj(mesh, tmp_path / "frame.obj")), mesh)
    assert_same(read_texture(tmp_path / "frame.bmp"), image())


def test_real_scan_demo_face(tmp_path: Path) -> None:
    if not DEMO_FACE.is_file():
        pytest.skip(f"real scan not available ({DEMO_FACE} is absent, e.g. a fresh clone)")
    mesh = read_obj(DEMO_FACE)
    assert mesh.vertices.shape == (10_000, 3)
    assert mesh.faces.shape == (18_324, 3)
    assert mesh.texture is None
    assert mesh.face_texcoords is None
    assert_same_mesh(round_trip(mesh, tmp_path), mesh)


# --------------------------------------------------------------------------------------
# Bad files

BAD_OBJ = [
    (TRIANGLE + "f 1 2 4\n", 4, r"v index 4 out of range: the file has 3 v records, .*1\.\.3"),
    (TRIANGLE + "vt 0 0\nf 1/1 2/1 3/2\n", 5, r"vt index 2 out of range: .* 1 vt records"),
    (TRIANGLE + "f 1//1 2//1 3//1\n", 4, "vn index 1 out of range: the file has 0 vn records"),
    (TRIANGLE + "f -1 -2 -4\n", 4, r"relative v index -4 out of range: 3 v records precede"),
    (TRIANGLE + "f 0 1 2\n", 4, "v index 0 is invalid: OBJ indices start at 1"),
    ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", 2, "non-finite coordinate"),
    ("v 0 0 0\nv 1 0 0\nv 0 1e999 0\nf 1 2 3\n", 3, "non-finite coordinate"),
    (TRIANGLE + "vn 0 0 inf\nf 1//1 2//1 3//1\n", 4, "vn record has a non-finite coordinate"),
    (TRIANGLE + "f 1 2\n", 4, r"face has 2 corner\(s\); at least 3"),
    (TRIANGLE + "f\n", 4, r"face has 0 corner\(s\)"),
    ("v 0 abc 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1, "non-numeric token 'abc' in v record"),
    (TRIANGLE + "f 1 2 x\n", 4, "non-numeric token 'x' in face corner 'x'"),
    (TRIANGLE + "f 1 2 3.0\n", 4, "non-numeric token '3.0'"),
    (TRIANGLE + "vt 0.5\nf 1 2 3\n", 4, r"vt record has 1 value\(s\); expected 2 \(u v\)"),
    ("v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 1, r"v record has 2 value\(s\); expected 3"),
    (TRIANGLE + "vt 0 0\nf 1/1 2 3\n", 5, "face mixes corner layouts v/vt and v"),
    (TRIANGLE + "f 1/ 2/ /3\n", 4, "face corner '/3' is not v, v/vt, v//vn or v/vt/vn"),
    (TRIANGLE + "f 1/1/1/1 2 3\n", 4, "is not v, v/vt, v//vn or v/vt/vn"),
    (TRIANGLE + "vx 1 2 3\nf 1 2 3\n", 4, "unknown OBJ statement 'vx'"),
    (TRIANGLE + "vt 0 0\nf 1/1 2/1 3/1\nf 1/1 2/1 3/", 6, "looks truncated"),
    (TRIANGLE + "f 1 2 3\nv 1.5 2", 5, r"v record has 2 value\(s\).*looks truncated"),
    ("", None, r"empty mesh: the file has no v \(vertex\) records"),
    ("# only a comment\n" + TRIANGLE, None, r"empty mesh: the file has no f \(face\) records"),
    ("mtllib gone.mtl\n" + TRIANGLE + "f 1 2 3\n", 1, "mtllib file 'gone.mtl' not found"),
]


@pytest.mark.parametrize(("text", "line", "problem"), BAD_OBJ)
def test_bad_obj_names_file_line_and_problem(
    tmp_path: Path, text: str, line: int | None, problem: str
) -> None:
    path = write(tmp_path, "bad.obj", text)
    with pytest.raises(CaptureFormatError, match=error_pattern(path, line, problem)) as info:
        read_obj(path)
    assert (info.value.path, info.value.line) == (path, line)


@pytest.mark.parametrize(
    ("bad", "problem"),
    [
        ("f 1/1/1 2/1/1 3/9/1", "vt index 9 out of range"),
        ("f 1/1/1 2/1/1 /1/1", "face corner '/1/1' is not v, v/vt, v//vn or v/vt/vn"),
        ("f 1/1/1 2/1/1 3/1/1.5", "non-numeric token '1.5'"),
        ("f 1/1/1 2//1 3/1/1", "face mixes corner layouts v/vt/vn and v//vn"),
    ],
)
def test_many_faces_with_bad_lines_are_pinpointed(tmp_path: Path, bad: str, problem: str) -> None:
    """The first bad line is named, also when a whole block of lines shares the defect."""
    faces = ["f 1/1/1 2/1/1 3/1/1"] * 20 + [bad] * 30 + ["f 1/1/1 2/1/1 3/1/1"] * 10
    path = write(tmp_path, "bad.obj", TRIANGLE + "vt 0 0\nvn 0 0 1\n" + "\n".join(faces))
    with pytest.raises(CaptureFormatError, match=error_pattern(path, 26, problem)):
        read_obj(path)


@pytest.mark.parametrize(
    ("content", "line", "problem"),
    [
        (b"v 0 0 0\nv 1 0\x00\x01\x02", 2, "binary data"),
        (b"v 0 0 0\n\xff\xfe\x00\x00", 2, "binary data"),
        (b"v 0 0 0\nv 1 \xe9 0\n", 2, "not UTF-8 text"),
    ],
)
def test_binary_and_undecodable_files(
    tmp_path: Path, content: bytes, line: int, problem: str
) -> None:
    path = write(tmp_path, "bad.obj", content)
    with pytest.raises(CaptureFormatError, match=error_pattern(path, line, problem)):
        read_obj(path)


def test_missing_and_unreadable_obj(tmp_path: Path) -> None:
    with pytest.raises(
        CaptureFormatError, match=error_pattern(tmp_path / "no.obj", None, "not found")
    ):
        read_obj(tmp_path / "no.obj")
    with pytest.raises(CaptureFormatError, match="cannot be read"):
        read_obj(tmp_path)


OBJ_WITH_MATERIALS = "mtllib frame.mtl\n" + TRIANGLE + "vt 0 0\nusemtl a\nf 1/1 2/1 3/1\n"


@pytest.mark.parametrize(
    ("obj", "mtl", "bad_file", "line", "problem"),
    [
        (OBJ_WITH_MATERIALS, "newmtl b\n", "frame.obj", 6, r"usemtl 'a': no such material.*'b'"),
        (OBJ_WITH_MATERIALS, "Kd 1 1 1\nnewmtl a\n", "frame.mtl", 1, "'Kd' statement before"),
        (OBJ_WITH_MATERIALS, "newmtl a\nKd 1 x 1\n", "frame.mtl", 2, "non-numeric token 'x'"),
        (OBJ_WITH_MATERIALS, "newmtl a\nmap_Kd -s 1 1\n", "frame.mtl", 2, "without an image"),
        (OBJ_WITH_MATERIALS, "newmtl a\n\nmap_Kd gone.bmp\n", "frame.mtl", 3, "'gone.bmp' not"),
        (OBJ_WITH_MATERIALS, "newmtl a\nmap_Kd bad.bmp\n", "frame.mtl", 2, "unusable.*decodable"),
        (
            OBJ_WITH_MATERIALS + "usemtl b\nf 3/1 2/1 1/1\n",
            "newmtl a\nmap_Kd t.bmp\nnewmtl b\nmap_Kd bad.bmp\n",
            "frame.obj",
            8,
            "different textures.*several textures per mesh are not supported",
        ),
        (OBJ_WITH_MATERIALS, "newmtl a\nmap_Kd t.bmp\nmap_Kd t.bmp\n", "frame.mtl", 3, "second"),
        (OBJ_WITH_MATERIALS, b"newmtl a\n\x00", "frame.mtl", 2, "binary data"),
    ],
)
def test_bad_material_names_file_line_and_problem(
    tmp_path: Path, obj: str, mtl: str | bytes, bad_file: str, line: int, problem: str
) -> None:
    write(tmp_path, "frame.obj", obj)
    write(tmp_path, "frame.mtl", mtl)
    write(tmp_path, "bad.bmp", b"BM this is not an image")
    write_texture(tmp_path / "t.bmp", image())
    with pytest.raises(CaptureFormatError, match=error_pattern(tmp_path / bad_file, line, problem)):
        read_obj(tmp_path / "frame.obj")


def test_unreadable_texture_is_reported_when_loaded_lazily(tmp_path: Path) -> None:
    write(tmp_path, "frame.obj", OBJ_WITH_MATERIALS)
    write(tmp_path, "frame.mtl", "newmtl a\nmap_Kd bad.bmp\n")
    write(tmp_path, "bad.bmp", b"not an image")
    mesh = read_obj(tmp_path / "frame.obj", load_texture=False)
    with pytest.raises(CaptureFormatError, match=error_pattern(tmp_path / "bad.bmp", None, "")):
        read_mesh_texture(mesh)


# --------------------------------------------------------------------------------------
# Texture images and in-memory contracts


@pytest.mark.parametrize("suffix", [".bmp", ".png", ".BMP"])
def test_texture_round_trip_is_lossless(tmp_path: Path, suffix: str) -> None:
    rgb = image(5, 7, seed=9)
    assert_same(read_texture(write_texture(tmp_path / f"t{suffix}", rgb)), rgb)


def test_texture_jpeg_round_trip_is_close_and_channels_stay_rgb(tmp_path: Path) -> None:
    red = np.zeros((16, 16, 3), dtype=np.uint8)
    red[..., 0] = 200
    back = read_texture(write_texture(tmp_path / "t.jpg", red))
    assert back.shape == red.shape
    assert np.abs(back.astype(int) - red).max() <= 3


def test_texture_errors(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match=error_pattern(tmp_path / "no.png", None, "not")):
        read_texture(tmp_path / "no.png")
    bad = write(tmp_path, "bad.png", b"\x89PNG broken")
    with pytest.raises(CaptureFormatError, match=error_pattern(bad, None, "not a decodable")):
        read_texture(bad)
    with pytest.raises(ValueError, match="suffix"):
        write_texture(tmp_path / "t.gif", image())
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        write_texture(tmp_path / "t.png", image().astype(np.float32))


def test_capture_mesh_contract() -> None:
    vertices = np.zeros((3, 3))
    with pytest.raises(ValueError, match=r"faces must lie in 0\.\.2"):
        CaptureMesh(vertices, [[0, 1, 3]])
    with pytest.raises(ValueError, match="faces must hold integers"):
        CaptureMesh(vertices, [[0.0, 1.0, 2.0]])
    with pytest.raises(ValueError, match="vertices must be finite"):
        CaptureMesh(np.full((3, 3), np.nan), [[0, 1, 2]])
    with pytest.raises(ValueError, match="face_texcoords must be"):
        CaptureMesh(vertices, [[0, 1, 2]], np.zeros((1, 2)), [[0, 0]])
    mesh = CaptureMesh(vertices, [[0, 1, 2]])
    assert mesh.face_polygon.tolist() == [0]
    assert mesh.corner_uv is None
    assert mesh.vertex_uv() is None
    assert "3 vertices, 1 triangles" in repr(mesh)
    with pytest.raises(ValueError, match="without vertices or faces"):
        write_obj(CaptureMesh(vertices, np.zeros((0, 3), dtype=np.int64)), "unused.obj")


# --------------------------------------------------------------------------------------
# Properties

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def rows(draw: st.DrawFn, count: int, width: int) -> np.ndarray:
    """``(count, width) float64`` of any finite values (signed zeros, subnormals, huge)."""
    values = draw(st.lists(finite, min_size=count * width, max_size=count * width))
    return np.array(values, dtype=np.float64).reshape(count, width)


def indices(draw: st.DrawFn, count: int, bound: int) -> np.ndarray:
    """``(count,) int64`` in ``0..bound-1``."""
    return np.array(draw(st.lists(st.integers(0, bound - 1), min_size=count, max_size=count)))


def fan(sizes: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (corner positions) and polygon of each, fanned from each first corner."""
    starts = np.cumsum([0, *sizes])[:-1]
    triangles = [
        (s, s + i, s + i + 1) for s, n in zip(starts, sizes, strict=True) for i in range(1, n - 1)
    ]
    return np.array(triangles), np.repeat(np.arange(len(sizes)), np.array(sizes) - 2)


@st.composite
def meshes(draw: st.DrawFn) -> CaptureMesh:
    """Random valid meshes: up to 24 polygons of 3-6 corners, any corner layout and style.

    Polygons often share one size, so that files have blocks of equal faces (the
    vectorised parser's case) as well as mixed sizes (its line-by-line case).
    """
    n = draw(st.integers(1, 8))
    size = st.integers(3, 6)
    each = st.just(draw(size)) if draw(st.booleans()) else size
    sizes = draw(st.lists(each, min_size=1, max_size=24))
    corners = indices(draw, sum(sizes), n)
    triangles, face_polygon = fan(sizes)
    style = draw(st.sampled_from(["none", "3dmd", "meshlab"]))
    texcoords, face_texcoords = np.zeros((0, 2)), None
    if style == "3dmd":
        texcoords, face_texcoords = rows(draw, n, 2), corners[triangles]
    elif style == "meshlab":
        k = draw(st.integers(1, 5))
        texcoords, face_texcoords = rows(draw, k, 2), indices(draw, len(corners), k)[triangles]
    normals, face_normals = np.zeros((0, 3)), None
    if draw(st.booleans()):
        j = draw(st.integers(1, 3))
        normals, face_normals = rows(draw, j, 3), indices(draw, len(corners), j)[triangles]
    return CaptureMesh(
        rows(draw, n, 3),
        corners[triangles],
        texcoords,
        face_texcoords,
        normals,
        face_normals,
        face_polygon,
        material=draw(st.sampled_from([None, "skin"])),
    )


@HYPOTHESIS
@given(mesh=meshes())
def test_random_meshes_round_trip_exactly(
    tmp_path_factory: pytest.TempPathFactory, mesh: CaptureMesh
) -> None:
    folder = tmp_path_factory.mktemp("round")
    once = round_trip(mesh, folder / "once")
    assert_same_mesh(once, mesh)
    assert_same_mesh(round_trip(once, folder / "twice"), mesh)


def relative(token: str, count: dict[str, int], data: st.DataObject) -> str:
    """A face corner with some indices made relative to ``count`` records above."""
    parts = token.split("/")
    kinds = ("v", "vt", "vn")[: len(parts)]
    return "/".join(
        str(int(part) - count[kind] - 1) if part and data.draw(st.booleans()) else part
        for part, kind in zip(parts, kinds, strict=True)
    )


def reformat(line: str, count: dict[str, int], data: st.DataObject) -> str:
    """One line of a written OBJ with random spacing, tail comment and relative indices."""
    key, *tokens = line.split()
    if key in count:
        count[key] += 1
    if key == "f":
        tokens = [relative(token, count, data) for token in tokens]
    gaps = st.sampled_from([" ", "  ", "\t", " \t "])
    text = key + "".join(data.draw(gaps) + token for token in tokens)
    tails = ["", " ", " # note"] if key in (*count, "f") else ["", " "]
    return text + data.draw(st.sampled_from(tails))


@HYPOTHESIS
@given(mesh=meshes(), data=st.data())
def test_spacing_comments_and_relative_indices_do_not_change_the_mesh(
    tmp_path_factory: pytest.TempPathFactory, mesh: CaptureMesh, data: st.DataObject
) -> None:
    clean = write_obj(mesh, tmp_path_factory.mktemp("clean") / "a.obj")
    count = {"v": 0, "vt": 0, "vn": 0}
    lines = [reformat(line, count, data) for line in clean.read_text().splitlines()[1:]]
    newline = data.draw(st.sampled_from(["\n", "\r\n"]))
    folder = tmp_path_factory.mktemp("messy")
    for mtl in clean.parent.glob("*.mtl"):
        write(folder, mtl.name, mtl.read_text())
    messy = write(folder, "a.obj", newline.join(lines) + data.draw(st.sampled_from(["", newline])))
    assert_same_mesh(read_obj(messy), read_obj(clean))


def test_faces_parsed_on_a_second_pass_keep_their_file_order(tmp_path: Path) -> None:
    """Hypothesis's find: 15 clean quads (too few for a block) and one with a trailing space.

    Both groups are retried together after tidying; that retry used to see the rows grouped
    by skeleton (line 15 last), so the quads of lines 15 and 16 swapped places.
    """
    head = "v 0 0 0\nvt 0 0\nvn 0 0 0\nvn 0 0 0\n"
    quads = ["f 1/1/1 1/1/1 1/1/1 1/1/1"] * 15 + ["f 1/1/1 1/1/1 1/1/1 1/1/2"]
    clean = read_obj(write(tmp_path, "clean.obj", head + "\n".join(quads) + "\n"))
    quads[14] += " "
    messy = read_obj(write(tmp_path, "messy.obj", head + "\n".join(quads) + "\n"))
    expected = np.zeros((32, 3), dtype=np.int64)
    expected[-1, 2] = 1
    assert_same(clean.face_normals, expected)
    assert_same_mesh(messy, clean)


@st.composite
def corruptions(draw: st.DrawFn, text: str) -> str:
    """A random corruption of ``text``: a changed, deleted or inserted run, or a cut."""
    position = draw(st.integers(0, len(text)))
    kind = draw(st.sampled_from(["replace", "delete", "insert", "cut"]))
    junk = draw(st.text(alphabet=st.characters(codec="utf-8"), min_size=1, max_size=4))
    if kind == "cut":
        return text[:position]
    if kind == "delete":
        return text[:position] + text[position + draw(st.integers(1, 5)) :]
    end = position + (len(junk) if kind == "replace" else 0)
    return text[:position] + junk + text[end:]


VALID = TRIANGLE + "v 1 1 0\nvt 0.25 0.5\nvt 1 1\nvn 0 0 1\n" + "f 1/1/1 2/2/1 3/1/1 4/2/1\n" * 20


@HYPOTHESIS
@given(text=corruptions(VALID))
def test_corrupted_files_raise_only_capture_format_errors(
    tmp_path_factory: pytest.TempPathFactory, text: str
) -> None:
    path = write(tmp_path_factory.mktemp("corrupt"), "c.obj", text)
    try:
        mesh = read_obj(path)
    except CaptureFormatError as error:
        assert str(error).startswith(f"{path}:")
    else:
        assert isinstance(mesh, CaptureMesh)


@HYPOTHESIS
@given(
    line=st.integers(5, 24),
    corner=st.integers(0, 3),
    part=st.integers(0, 2),
    value=st.sampled_from(["0", "5", "-9", "x", "1.5", ""]),
)
def test_broken_face_index_is_reported_at_its_line(
    tmp_path_factory: pytest.TempPathFactory, line: int, corner: int, part: int, value: str
) -> None:
    lines = (TRIANGLE + "v 1 1 0\nvt 0 0\n" + "f 1/1/1 2/1/1 3/1/1 4/1/1\n" * 20).splitlines()
    tokens = lines[line].split()
    pieces = tokens[corner + 1].split("/")
    pieces[part] = value
    tokens[corner + 1] = "/".join(pieces)
    lines[line] = " ".join(tokens)
    path = write(tmp_path_factory.mktemp("index"), "i.obj", "vn 0 0 1\n" + "\n".join(lines) + "\n")
    with pytest.raises(CaptureFormatError, match=error_pattern(path, line + 2, "")):
        read_obj(path)


RUN_LINES = [
    "v 0 0 0",
    "v 1 0 0",
    "v  0 1 0",
    " v 1 1 0",
    "vt 0 0",
    "vt 1 0.5",
    "vn 0 0 1",
    "f 1 2 3",
    "f 1/1 2/2 3/1",
    "f 1//1 2//1 4//1",
    "f 2 3 4 1",
    "# a comment",
    "",
    "g part",
    "  ",
    "v 0 0",
    "f 1 2 x",
    "vx 1",
]


@HYPOTHESIS
@given(st.lists(st.sampled_from(RUN_LINES), min_size=1, max_size=40), st.booleans())
def test_runs_of_records_read_as_line_by_line(
    tmp_path_factory: pytest.TempPathFactory, lines: list[str], newline: bool
) -> None:
    """The reader's runs of ``v``/``vt``/``vn``/``f`` lines give the mesh, or the error and
    line, of the line-by-line path (which a continued comment line above them forces)."""
    text = "\n".join(["v 0 0 0", "v 1 0 0", "v 0 1 0", "v 1 1 0", *lines]) + "\n" * newline
    folder = tmp_path_factory.mktemp("runs")
    results = []
    for name, content, first in (("runs.obj", text, 1), ("lines.obj", "# a \\\n" + text, 2)):
        path = write(folder, name, content)
        try:
            results.append(read_obj(path))
        except CaptureFormatError as error:
            line = None if error.line is None else error.line - first
            results.append((error.problem, line))
    runs, by_line = results
    if isinstance(by_line, CaptureMesh):
        assert isinstance(runs, CaptureMesh)
        assert_same_mesh(runs, by_line)
    else:
        assert runs == by_line


def test_read_obj_scales_positions_only_to_mm(tmp_path) -> None:
    """``mm_per_unit``: the ``v`` positions of a file in metres come back in mm; the uv and
    normals are as stored; a scale that is not a positive number is refused."""
    path = tmp_path / "m.obj"
    path.write_text(
        "v 0.1 0 0\nv 0 0.2 0\nv 0 0 0.003\nvt 0.5 0.25\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
        "f 1/1/1 2/2/1 3/3/1\n"
    )
    stored, scaled = read_obj(path), read_obj(path, mm_per_unit=1000.0)
    np.testing.assert_allclose(scaled.vertices, [[100, 0, 0], [0, 200, 0], [0, 0, 3]])
    np.testing.assert_array_equal(scaled.texcoords, stored.texcoords)
    np.testing.assert_array_equal(scaled.normals, stored.normals)
    np.testing.assert_array_equal(scaled.faces, stored.faces)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="mm_per_unit"):
            read_obj(path, mm_per_unit=bad)
