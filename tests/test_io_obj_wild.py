"""OBJ files as real tools write them (issue 26): read what the format allows, clean or
refuse it naming the file, and never end in a traceback."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest

from fourdface.cli import main
from fourdface.config import Settings, load_settings
from fourdface.errors import CaptureFormatError, MissingTextureError
from fourdface.io.obj import read_obj, write_obj
from fourdface.io.texture import write_texture
from fourdface.mesh.capture import CaptureMesh
from fourdface.stages.clean import preprocess_frame

TRIANGLE = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
SQUARE = TRIANGLE + "v 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"


def write(folder: Path, name: str, text: str) -> Path:
    """Write ``text`` as-is (no newline translation) into ``folder``."""
    path = folder / name
    path.write_text(text, encoding="utf-8", newline="")
    return path


def grid_obj(n: int = 6, *, faces: str = "f {a}/{a} {b}/{b} {c}/{c}", head: str = "") -> str:
    """An ``n`` x ``n`` vertex grid (a gently curved disk) with one vt per v, 3dMD style."""
    lines = [head] if head else []
    for i in range(n):
        for j in range(n):
            lines.append(f"v {i} {j} {0.05 * (i - 2.5) ** 2}")
    lines += [f"vt {i / (n - 1)} {j / (n - 1)}" for i in range(n) for j in range(n)]
    for i in range(n - 1):
        for j in range(n - 1):
            a, b, c, d = i * n + j + 1, (i + 1) * n + j + 1, (i + 1) * n + j + 2, i * n + j + 2
            lines.append(faces.format(a=a, b=b, c=c))
            lines.append(faces.format(a=a, b=c, c=d))
    return "\n".join(lines) + "\n"


CUBE = (
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
    "f 1 3 2\nf 1 4 3\nf 5 6 7\nf 5 7 8\nf 1 2 6\nf 1 6 5\n"
    "f 2 3 7\nf 2 7 6\nf 3 4 8\nf 3 8 7\nf 4 1 5\nf 4 5 8\n"
)


# --------------------------------------------------------------------------------------
# Valid files that used to be refused


def test_line_continuation_joins_statements_and_keeps_line_numbers(tmp_path: Path) -> None:
    text = (
        "# a comment ending in a backslash is not continued \\\n"
        "v 0 0 0\nv 1 \\\n 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\n"
        "f 1/1/1 2/1/1 \\\n  3/1/1 \\\n4/1/1\n"
        "f 1/1/1 \\\n 3/1/1 9/1/1\n"
    )
    path = write(tmp_path, "c.obj", text)
    with pytest.raises(CaptureFormatError, match=rf"^{path}:12: v index 9 out of range"):
        read_obj(path)
    mesh = read_obj(write(tmp_path, "ok.obj", text.replace("9/1/1", "4/1/1")))
    assert mesh.vertices.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]
    assert mesh.faces.tolist() == [[0, 1, 2], [0, 2, 3], [0, 2, 3]]
    assert mesh.face_polygon.tolist() == [0, 0, 1]
    # the backslash on the last line of a file continues into nothing
    assert len(read_obj(write(tmp_path, "end.obj", TRIANGLE + "f 1 2 3 \\")).faces) == 1


@pytest.mark.parametrize("repeat", [1, 40])  # line by line, and the vectorised blocks
def test_empty_trailing_fields_are_absent_ones(tmp_path: Path, repeat: int) -> None:
    with_vt = read_obj(write(tmp_path, "a.obj", SQUARE + "f 2/2/ 4/4/ 1/1/\n" * repeat))
    assert with_vt.faces.tolist() == [[1, 3, 0]] * repeat
    assert with_vt.face_texcoords.tolist() == [[1, 3, 0]] * repeat
    assert with_vt.face_normals is None
    plain = read_obj(write(tmp_path, "b.obj", TRIANGLE + "f 1// 2// 3//\n" * repeat))
    assert plain.faces.tolist() == [[0, 1, 2]] * repeat
    assert plain.face_texcoords is None and plain.face_normals is None
    single = read_obj(write(tmp_path, "c.obj", TRIANGLE + "f 1/ 2/ 3/ # note\n" * repeat))
    assert single.faces.tolist() == [[0, 1, 2]] * repeat
    with pytest.raises(CaptureFormatError, match=r"b\.obj:4: .*'//'"):
        read_obj(write(tmp_path, "b.obj", TRIANGLE + "f // 2// 3//\n"))


@pytest.mark.parametrize("repeat", [1, 20])
def test_groups_with_and_without_vt_are_read_and_marked(tmp_path: Path, repeat: int) -> None:
    text = SQUARE + (
        "g textured\n" + "f 1/1 2/2 3/3\n" * repeat + "g bare\n" + "f 2 4 3\n" * repeat
    )
    mesh = read_obj(write(tmp_path, "mixed.obj", text))
    assert mesh.faces.tolist() == [[0, 1, 2]] * repeat + [[1, 3, 2]] * repeat
    assert mesh.face_texcoords.tolist() == [[0, 1, 2]] * repeat + [[0, 0, 0]] * repeat
    assert mesh.face_missing_vt.tolist() == [False] * repeat + [True] * repeat
    assert mesh.face_missing_vn is None
    uv = mesh.vertex_uv()  # only the faces with vt decide, vertex 3 has none
    assert uv[:3].tolist() == [[0, 0], [1, 0], [0, 1]] and np.isnan(uv[3]).all()
    again = read_obj(write_obj(mesh, tmp_path / "m.obj"))
    for name in ("faces", "face_texcoords", "face_missing_vt", "face_polygon", "texcoords"):
        assert np.array_equal(getattr(again, name), getattr(mesh, name)), name
    assert "f 2 4 3\n" in (tmp_path / "m.obj").read_text()


def test_faces_without_vn_and_quads_of_both_kinds_round_trip(tmp_path: Path) -> None:
    text = SQUARE + "vn 0 0 1\nf 1/1/1 2/2/1 4/4/1 3/3/1\nf 1/1 2/2 4/4 3/3\nf 1//1 2//1 3//1\n"
    mesh = read_obj(write(tmp_path, "n.obj", text))
    assert mesh.face_missing_vt.tolist() == [False, False, False, False, True]
    assert mesh.face_missing_vn.tolist() == [False, False, True, True, False]
    assert mesh.face_polygon.tolist() == [0, 0, 1, 1, 2]
    again = read_obj(write_obj(mesh, tmp_path / "w.obj"))
    for name in ("faces", "face_texcoords", "face_normals", "face_polygon"):
        assert np.array_equal(getattr(again, name), getattr(mesh, name)), name
    assert again.face_missing_vt.tolist() == mesh.face_missing_vt.tolist()
    assert again.face_missing_vn.tolist() == mesh.face_missing_vn.tolist()


def test_one_face_still_may_not_mix_corner_layouts(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.obj", SQUARE + "f 1/1 2/2 3/3\nf 1/1 2 3\n")
    with pytest.raises(CaptureFormatError, match=rf"^{path}:10: face mixes corner layouts"):
        read_obj(path)


def test_capture_mesh_checks_the_missing_masks() -> None:
    vertices = np.eye(3)
    faces = np.array([[0, 1, 2], [2, 1, 0]])
    mesh = CaptureMesh(
        vertices, faces, np.zeros((2, 2)), [[1, 1, 1], [1, 0, 1]], face_missing_vt=[0, 1]
    )
    assert mesh.face_texcoords.tolist() == [[1, 1, 1], [0, 0, 0]]  # what a read file gives
    assert CaptureMesh(vertices, faces, face_missing_vt=[False, False]).face_missing_vt is None
    nothing = CaptureMesh(vertices, faces, np.zeros((1, 2)), faces * 0, face_missing_vt=[1, 1])
    assert nothing.face_texcoords is None and nothing.face_missing_vt is None
    with pytest.raises(ValueError, match="face_missing_vt must be"):
        CaptureMesh(vertices, faces, face_missing_vt=[True, False])
    with pytest.raises(ValueError, match="face_missing_vn must be"):
        CaptureMesh(vertices, faces, np.zeros((0, 2)), None, np.eye(3), faces, face_missing_vn=[1])


def test_usemtl_without_mtllib_is_a_material_without_texture(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, "u.obj", SQUARE + "usemtl skin\nf 1/1 2/2 3/3\n")
    mesh = read_obj(path)
    assert (mesh.material, mesh.texture_path, mesh.texture) == ("skin", None, None)
    assert len(mesh.faces) == 1
    assert main(["inspect", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["boundary_loops"] == 1


def test_missing_mtl_is_named_and_inspect_reads_the_geometry(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, "m.obj", "mtllib gone.mtl\n" + SQUARE + "usemtl a\nf 1/1 2/2 3/3\n")
    with pytest.raises(MissingTextureError, match=rf"^{path}:1: mtllib file 'gone.mtl' not found"):
        read_obj(path)
    assert len(read_obj(path, materials=False).faces) == 1
    assert main(["inspect", str(path)]) == 0
    assert "boundary loops" in capsys.readouterr().out
    write(tmp_path, "broken.mtl", "Kd 1 1 1\n")  # not even a valid MTL: inspect does not care
    write(tmp_path, "b.obj", "mtllib broken.mtl\n" + TRIANGLE + "f 1 2 3\n")
    assert main(["inspect", str(tmp_path / "b.obj")]) == 0


# --------------------------------------------------------------------------------------
# Cleaning what the reader now accepts


@pytest.fixture(scope="module")
def config() -> Settings:
    return load_settings(preset="tiny")


def textured_frame(folder: Path, obj: str, image: bool = True) -> Path:
    """A grid frame with ``obj`` as its OBJ text and an MTL naming ``t.bmp``."""
    folder.mkdir(parents=True, exist_ok=True)
    write(folder, "frame.mtl", "newmtl skin\nmap_Kd t.bmp\n")
    if image:
        write_texture(folder / "t.bmp", np.full((16, 16, 3), 200, dtype=np.uint8))
    return write(folder, "frame.obj", obj)


def test_clean_of_a_frame_whose_texture_is_missing_warns_once(
    tmp_path: Path, config: Settings, caplog
) -> None:
    raw = textured_frame(tmp_path / "raw", grid_obj(head="mtllib frame.mtl\nusemtl skin"), False)
    with caplog.at_level(logging.WARNING, logger="fourdface"):
        qc = preprocess_frame(raw, tmp_path / "out.obj", clean=config.clean, utm=config.utm)
    warnings = [r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1
    assert warnings[0].startswith(f"{raw}: no UTM was made: its texture is missing")
    assert "t.bmp" in warnings[0]
    assert qc["utm_px"] == 0 and qc["faces"] == 50
    out = read_obj(tmp_path / "out.obj")
    assert out.texture_path is None and out.vertex_uv() is not None  # flattened
    with pytest.raises(CaptureFormatError, match=rf"^{raw}: a UTM was asked for.*t\.bmp"):
        preprocess_frame(
            raw, tmp_path / "x.obj", clean=config.clean, utm=config.utm, require_utm=True
        )


def test_cli_clean_missing_texture_and_explicit_utm_size(tmp_path: Path, capsys) -> None:
    raw = textured_frame(tmp_path / "raw", grid_obj(head="mtllib frame.mtl"), False)
    out = tmp_path / "out.obj"
    assert main(["clean", str(raw), "-o", str(out), "--preset", "tiny"]) == 0
    captured = capsys.readouterr()
    assert "no texture (flattened only)" in captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"fourdface clean: warning: {raw}: no UTM")
    assert main(["clean", str(raw), "-o", str(out), "--utm-size", "32"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"error: {raw}: a UTM was asked for" in err


def test_faces_without_uv_are_counted_and_have_no_texture(tmp_path: Path, config: Settings) -> None:
    lines = grid_obj(head="mtllib frame.mtl").splitlines()
    first_face = next(i for i, line in enumerate(lines) if line.startswith("f "))
    for i in range(first_face, first_face + 10):  # one group of ten faces without vt
        lines[i] = " ".join(token.split("/")[0] for token in lines[i].split())
    raw = textured_frame(tmp_path / "raw", "\n".join(lines) + "\n")
    raw_mesh = read_obj(raw)
    assert raw_mesh.face_missing_vt.sum() == 10
    qc = preprocess_frame(raw, tmp_path / "out.obj", clean=config.clean, utm=config.utm)
    assert qc["faces_without_uv"] == 10
    assert qc["utm_px"] == config.utm.size
    cleaned = read_obj(tmp_path / "out.obj")
    assert cleaned.texture.shape[:2] == (qc["utm_px"],) * 2
    bare = {centroid(raw_mesh, f) for f in np.flatnonzero(raw_mesh.face_missing_vt)}
    is_bare = np.array([centroid(cleaned, f) in bare for f in range(len(cleaned.faces))])
    assert is_bare.sum() == 10
    size = qc["utm_px"]
    uv = cleaned.corner_uv.mean(axis=1)
    colour = cleaned.texture[((1 - uv[:, 1]) * size).astype(int), (uv[:, 0] * size).astype(int)]
    assert (colour[is_bare] < 30).all() and (np.abs(colour[~is_bare] - 200.0) < 30).all()
    # without flattening, the cleaned file keeps them without vt
    out = tmp_path / "plain" / "frame.obj"
    preprocess_frame(raw, out, clean=config.clean, utm=config.utm, flatten=False)
    plain = read_obj(out)
    bare = np.array(
        [
            centroid(plain, f) in {centroid(cleaned, g) for g in np.flatnonzero(is_bare)}
            for f in range(len(plain.faces))
        ]
    )
    assert np.array_equal(plain.face_missing_vt, bare)
    textured_uv = raw_mesh.corner_uv[~raw_mesh.face_missing_vt].reshape(-1, 2)
    assert np.array_equal(plain.texcoords, np.unique(textured_uv, axis=0))  # no mark left


def centroid(mesh: CaptureMesh, face: int) -> tuple[float, ...]:
    """The rounded 3D centroid of one face, to match faces across cleaning."""
    return tuple(np.round(mesh.vertices[mesh.faces[face]].mean(axis=0), 9).tolist())


def test_a_closed_surface_is_refused_by_name_or_cleaned_without_utm(
    tmp_path: Path, config: Settings, capsys
) -> None:
    raw = write(tmp_path, "head.obj", CUBE)
    with pytest.raises(CaptureFormatError, match=rf"^{raw}: .*closed surface.*--no-utm"):
        preprocess_frame(raw, tmp_path / "o.obj", clean=config.clean, utm=config.utm)
    assert main(["clean", str(raw), "-o", str(tmp_path / "o.obj")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(raw) in err and "behind the ears" in err
    out = tmp_path / "closed" / "o.obj"
    assert main(["clean", str(raw), "-o", str(out), "--no-utm", "--preset", "tiny"]) == 0
    assert "not flattened (--no-utm)" in capsys.readouterr().out
    with pytest.raises(SystemExit):  # a UTM size and no UTM contradict each other
        main(["clean", str(raw), "-o", str(out), "--no-utm", "--utm-size", "32"])
    assert "not allowed with argument" in capsys.readouterr().err
    cleaned = read_obj(out)
    assert len(cleaned.vertices) == 8 and len(cleaned.faces) == 12
    assert cleaned.face_texcoords is None


def test_no_utm_keeps_the_raw_texture_and_its_uv(tmp_path: Path, config: Settings) -> None:
    raw = textured_frame(tmp_path / "raw", grid_obj(head="mtllib frame.mtl"))
    out = tmp_path / "out" / "frame.obj"
    qc = preprocess_frame(
        raw, out, clean=config.clean, utm=config.utm, flatten=False, require_utm=True
    )
    assert qc["utm_px"] == 0
    cleaned = read_obj(out)
    assert cleaned.texture_path.name == "t.bmp" and cleaned.texture.shape == (16, 16, 3)
    raw_mesh = read_obj(raw)
    assert np.array_equal(np.unique(cleaned.corner_uv.reshape(-1, 2), axis=0), raw_mesh.texcoords)


def test_cli_errors_are_one_line_naming_the_file(tmp_path: Path, capsys, monkeypatch) -> None:
    bad = write(tmp_path, "bad.obj", TRIANGLE + "f 1 2 x\n")
    for command in (["inspect", str(bad)], ["clean", str(bad), "-o", str(tmp_path / "o.obj")]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert (
            err == f"fourdface {command[0]}: error: {bad}:4: non-numeric token 'x' in "
            "face corner 'x'\n"
        )
    import fourdface.preprocess

    def crash(*args: object, **kwargs: object) -> None:
        raise RuntimeError("boom\nsecond line")

    monkeypatch.setattr(fourdface.preprocess, "clean_frame", crash)
    good = write(tmp_path, "good.obj", TRIANGLE + "f 1 2 3\n")
    assert main(["clean", str(good), "-o", str(tmp_path / "o.obj")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(good) in err and "RuntimeError: boom second line" in err

    def refuse(*args: object, **kwargs: object) -> None:
        raise ValueError("a stage's own check")

    monkeypatch.setattr(fourdface.preprocess, "clean_frame", refuse)
    assert main(["clean", str(good), "-o", str(tmp_path / "o.obj")]) == 2
    assert capsys.readouterr().err == f"fourdface clean: error: {good}: a stage's own check\n"
    monkeypatch.setattr(fourdface.preprocess, "clean_frame", crash)
    monkeypatch.setenv("FOURDFACE_TRACEBACK", "1")
    with pytest.raises(RuntimeError):
        main(["clean", str(good), "-o", str(tmp_path / "o.obj")])


def test_cleaning_errors_are_renamed_with_the_frame(
    tmp_path: Path, config: Settings, monkeypatch
) -> None:
    import fourdface.preprocess
    from fourdface.errors import FourDFaceError

    def fail(*args: object, **kwargs: object) -> None:
        raise FourDFaceError("no single main component")

    monkeypatch.setattr(fourdface.preprocess, "clean_frame", fail)
    raw = write(tmp_path, "two.obj", TRIANGLE + "f 1 2 3\n")
    with pytest.raises(CaptureFormatError, match=rf"^{raw}: cleaning failed: no single main"):
        preprocess_frame(raw, tmp_path / "o.obj", clean=config.clean, utm=config.utm)
