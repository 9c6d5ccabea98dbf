"""Dense registration on hand-made meshes: TPS, snapping cases, texture warp, files, errors."""

from __future__ import annotations

import igl
import numpy as np
import pandas as pd
import pytest
from scipy.interpolate import LinearNDInterpolator

from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import LANDMARK_NAMES, write_landmark_track, write_landmarks
from fourdface.io.mask import mask_from_obj, read_mask, write_mask
from fourdface.io.obj import write_obj
from fourdface.io.registered import read_registered_frame, registered_frame_paths
from fourdface.mesh import count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.register import (
    auto_mask,
    fit_tps,
    mask_coverage,
    register_frame,
    snap_to_surface,
    warp_texture,
)
from fourdface.register.snap import CASE_EDGE, CASE_FACE, CASE_VERTEX, vertex_face_table
from fourdface.register.texture import psnr
from fourdface.stages.register import register_frames
from fourdface.utm.flatten import count_bad_triangles


def grid_face(n: int = 41, size: float = 200.0) -> tuple[np.ndarray, np.ndarray]:
    """A bumpy frontal height field ``z(x, y)`` (mm), triangulated, facing +z."""
    xs = np.linspace(-size / 2, size / 2, n)
    x, y = np.meshgrid(xs, xs)
    z = 80.0 * np.exp(-(x**2 + y**2) / (2 * 70.0**2)) + 3.0 * np.sin(x / 9.0) * np.cos(y / 13.0)
    vertices = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    faces = np.concatenate(
        [np.stack([a, b, d], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
    )
    return vertices, faces


def grid_landmarks(vertices: np.ndarray) -> np.ndarray:
    """28 landmarks laid out like a face (eyes, nose, lips, chin) on :func:`grid_face`."""
    xy = {
        "eye_r_outer": (-45, 10),
        "eye_r_inner": (-15, 10),
        "eye_r_upper": (-30, 25),
        "eye_r_lower": (-30, -2),
        "eye_l_outer": (45, 10),
        "eye_l_inner": (15, 10),
        "eye_l_upper": (30, 25),
        "eye_l_lower": (30, -2),
        "nose_tip": (0, -25),
        "nose_alar_r": (-14, -30),
        "nose_alar_l": (14, -30),
        "chin": (0, -85),
    }
    lips = [n for n in LANDMARK_NAMES if n.startswith("lip_")]
    for i, name in enumerate(lips):
        angle = 2 * np.pi * i / len(lips)
        radius = 1.0 if "inner" not in name else 0.6
        xy[name] = (28 * radius * np.cos(angle), -55 + 10 * radius * np.sin(angle))
    points = np.array([xy[n] for n in LANDMARK_NAMES], dtype=float)
    z = LinearNDInterpolator(vertices[:, :2], vertices[:, 2])(points)  # onto the surface
    return np.column_stack([points, z])


def _uv_texture(size: int = 128) -> np.ndarray:
    """A smooth, varied RGB test image."""
    r, c = np.mgrid[0:size, 0:size] / size
    image = np.stack(
        [
            128 + 100 * np.sin(6 * c),
            128 + 100 * np.cos(5 * r),
            128 + 100 * np.sin(4 * (r + c)),
        ],
        axis=-1,
    )
    return image.astype(np.uint8)


# --------------------------------------------------------------------------------------
# TPS
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("spline", ["thin_plate", "biharmonic"])
def test_tps_interpolates_the_landmarks_exactly(spline) -> None:
    rng = np.random.default_rng(1)
    source = rng.normal(0, 40, size=(28, 3))
    target = source * 1.1 + 5.0 * np.sin(source / 20.0) + [3, -2, 7]
    warp = fit_tps(source, target, spline)
    np.testing.assert_allclose(warp(source), target, atol=1e-6)
    # an affine map is reproduced everywhere, not only at the landmarks
    matrix = np.array([[1.1, 0.1, 0], [0, 0.9, 0.05], [0.02, 0, 1.0]])
    affine = fit_tps(source, source @ matrix.T + [1, 2, 3], spline)
    points = rng.normal(0, 50, size=(100, 3))
    np.testing.assert_allclose(affine(points), points @ matrix.T + [1, 2, 3], atol=1e-6)


def test_tps_merges_coincident_mask_landmarks() -> None:
    rng = np.random.default_rng(2)
    source = rng.normal(0, 40, size=(28, 3))
    source[5] = source[4]  # a closed mouth: two lip points on one spot
    target = source + rng.normal(0, 2, size=(28, 3))
    warp = fit_tps(source, target)
    np.testing.assert_allclose(warp(source[[0, 1, 2]]), target[[0, 1, 2]], atol=1e-6)
    np.testing.assert_allclose(warp(source[4:5]), (target[4:5] + target[5:6]) / 2, atol=1e-6)


def test_tps_default_is_the_thesis_kernel() -> None:
    rng = np.random.default_rng(3)
    source = rng.normal(0, 40, size=(28, 3))
    target = source + rng.normal(0, 3, size=(28, 3))
    points = rng.normal(0, 50, size=(50, 3))
    default = fit_tps(source, target)(points)
    np.testing.assert_array_equal(default, fit_tps(source, target, "thin_plate")(points))
    assert np.abs(default - fit_tps(source, target, "biharmonic")(points)).max() > 0.1
    with pytest.raises(ValueError, match="spline"):
        fit_tps(source, target, "cubic")


@pytest.mark.parametrize("shape", [(27, 3), (28, 2)])
def test_tps_rejects_a_wrong_landmark_count(shape) -> None:
    with pytest.raises(CaptureFormatError, match="28"):
        fit_tps(np.zeros(shape), np.zeros(shape))


# --------------------------------------------------------------------------------------
# snapping (5.6.2)
# --------------------------------------------------------------------------------------


def test_the_three_snap_cases_of_fig_5_20() -> None:
    # a tent: two faces meeting at a ridge along x = 1, plus a flat square
    vertices = np.array(
        [[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0], [2, 0, 0], [2, 1, 0]], dtype=float
    )
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]])
    points = np.array(
        [
            [0.4, 0.3, 0.9],  # above the left slope: a face (a)
            [1.0, 0.5, 1.6],  # above the ridge, outside both slopes' feet: an edge (b)
            [1.0, -0.6, 1.8],  # beyond the ridge's end: only the vertex (c)
        ]
    )
    snapped = snap_to_surface(points, vertices, faces)
    assert snapped.case.tolist() == [CASE_FACE, CASE_EDGE, CASE_VERTEX]
    assert snapped.case_counts() == {"face": 1, "edge": 1, "vertex": 1}
    xyz = snapped.surface.xyz(vertices, faces)
    np.testing.assert_allclose(xyz[1], [1.0, 0.5, 1.0], atol=1e-12)  # foot on the ridge
    np.testing.assert_allclose(xyz[2], [1.0, 0.0, 1.0], atol=1e-12)  # the closest vertex
    # (a) is the orthogonal foot on the left slope's plane (normal (-1, 0, 1)/sqrt 2)
    normal = np.array([-1.0, 0.0, 1.0]) / np.sqrt(2.0)
    foot = points[0] - ((points[0] - vertices[0]) @ normal) * normal
    np.testing.assert_allclose(xyz[0], foot, atol=1e-12)
    np.testing.assert_allclose(snapped.distance, np.linalg.norm(points - xyz, axis=1))


def test_snapped_points_lie_on_the_surface() -> None:
    vertices, faces = grid_face()
    rng = np.random.default_rng(3)
    points = vertices[rng.choice(len(vertices), 500)] + rng.normal(0, 3, size=(500, 3))
    snapped = snap_to_surface(points, vertices, faces)
    xyz = snapped.surface.xyz(vertices, faces)
    sq, _, _ = igl.point_mesh_squared_distance(xyz, vertices, faces)
    assert np.sqrt(sq).max() < 1e-9
    assert np.all(snapped.surface.bary >= 0) and np.allclose(snapped.surface.bary.sum(1), 1)
    assert snapped.case_counts()["face"] > 400  # most points have a face below them
    # the snapped point is never farther than the closest vertex
    nearest = np.min(np.linalg.norm(points[:, None] - vertices[None], axis=2), axis=1)
    assert np.all(snapped.distance <= nearest + 1e-9)


def test_vertex_face_table_lists_every_attached_face() -> None:
    vertices, faces = grid_face(5)
    table = vertex_face_table(faces, len(vertices))
    for v in range(len(vertices)):
        expected = set(np.flatnonzero((faces == v).any(axis=1)))
        assert set(table[v][table[v] >= 0]) == expected


# --------------------------------------------------------------------------------------
# the mask
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def grid_mask():
    vertices, faces = grid_face()
    landmarks = grid_landmarks(vertices)
    return vertices, faces, landmarks, auto_mask(vertices, faces, landmarks, 0.35)


def test_auto_mask_is_one_manifold_disk_round_the_landmarks(grid_mask) -> None:
    vertices, _, landmarks, mask = grid_mask
    counts = count_topology(CaptureMesh(mask.vertices, mask.faces))
    assert counts.components == 1 and counts.face_components == 1
    assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
    assert counts.boundary_loops == 1
    assert 0 < len(mask) < len(vertices)
    # every landmark is inside; the far corners of the grid are out
    assert np.linalg.norm(mask.landmarks - landmarks, axis=1).max() < 1.0
    assert mask.vertices[:, :2].max() < 90 and mask.vertices[:, 1].min() > -120
    np.testing.assert_array_equal(vertices[mask.source_vertices], mask.vertices)
    assert count_bad_triangles(mask.uv, mask.faces) == (0, 0)
    assert mask.uv.min() >= 0 and mask.uv.max() <= 1


def test_the_margin_grows_the_mask(grid_mask) -> None:
    vertices, faces, landmarks, mask = grid_mask
    small = auto_mask(vertices, faces, landmarks, 0.1)
    assert len(small) < len(mask)
    assert set(small.source_vertices) <= set(mask.source_vertices)


def test_mask_files_round_trip_and_a_hand_made_mask(grid_mask, tmp_path) -> None:
    _, _, landmarks, mask = grid_mask
    write_mask(mask, tmp_path / "mask.obj", tmp_path / "mask_landmarks.csv")
    back = read_mask(tmp_path / "mask.obj", tmp_path / "mask_landmarks.csv")
    np.testing.assert_array_equal(back.vertices, mask.vertices)
    np.testing.assert_array_equal(back.faces, mask.faces)
    np.testing.assert_array_equal(back.uv, mask.uv)
    np.testing.assert_allclose(back.landmarks, mask.landmarks)
    np.testing.assert_array_equal(back.source_vertices, mask.source_vertices)
    # a hand-made mask without uv is flattened, and the reference landmarks snapped onto it
    write_obj(CaptureMesh(mask.vertices, mask.faces), tmp_path / "hand.obj")
    write_landmarks(tmp_path / "reference.csv", landmarks)
    hand = mask_from_obj(tmp_path / "hand.obj", tmp_path / "reference.csv")
    assert hand.source_vertices is None
    assert count_bad_triangles(hand.uv, hand.faces) == (0, 0)
    sq, _, _ = igl.point_mesh_squared_distance(hand.landmarks, hand.vertices, hand.faces)
    assert np.sqrt(sq).max() < 1e-9


def test_a_hand_made_mask_in_metres_is_read_in_mm(grid_mask, tmp_path) -> None:
    """A hand-made mask and its own landmarks, cut from captures stored in metres, read
    with the data root's mm_per_unit give the mask of the same files in mm."""
    _, _, _, mask = grid_mask
    write_obj(CaptureMesh(mask.vertices, mask.faces), tmp_path / "mm.obj")
    write_landmarks(tmp_path / "mm_landmarks.csv", mask.landmarks)
    write_obj(CaptureMesh(mask.vertices / 1000.0, mask.faces), tmp_path / "m.obj")
    write_landmarks(tmp_path / "m_landmarks.csv", mask.landmarks / 1000.0)
    in_mm = mask_from_obj(tmp_path / "mm.obj", tmp_path / "mm_landmarks.csv")
    in_m = mask_from_obj(
        tmp_path / "m.obj",
        tmp_path / "m_landmarks.csv",
        mm_per_unit=1000.0,
        landmarks_mm_per_unit=1000.0,
    )
    np.testing.assert_allclose(in_m.vertices, in_mm.vertices, rtol=1e-12)
    np.testing.assert_allclose(in_m.landmarks, in_mm.landmarks, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(in_m.uv, in_mm.uv, atol=1e-9)


def test_missing_mask_files_are_named(tmp_path) -> None:
    with pytest.raises(CaptureFormatError, match=r"absent\.obj"):
        mask_from_obj(tmp_path / "absent.obj", tmp_path / "absent.csv")


# --------------------------------------------------------------------------------------
# registering frames, texture maps and files
# --------------------------------------------------------------------------------------


def _frame_files(tmp_path, vertices, faces, uv, utm, frames, failed=()):
    """A cleaned sequence folder (chunk 0000 + qc.csv) of copies of one frame."""
    chunk = tmp_path / "clean" / "0000"
    chunk.mkdir(parents=True)
    mesh = CaptureMesh(
        vertices, faces, texcoords=uv, face_texcoords=faces, texture=utm, material="utm"
    )
    rows = []
    for k in frames:
        if k not in failed:
            write_obj(mesh, chunk / f"frame_{k:05d}.obj", texture_format="png")
        source = min((f for f in frames if f not in failed), key=lambda f: abs(f - k))
        rows.append({"frame": k, "ok": k not in failed, "source_frame": source, "source_chunk": 0})
    pd.DataFrame(rows).to_csv(tmp_path / "clean" / "qc.csv", index=False)
    return tmp_path / "clean" / "qc.csv"


def test_a_frame_registered_to_itself_keeps_shape_and_texture(grid_mask) -> None:
    vertices, faces, _, mask = grid_mask
    uv = np.column_stack([(vertices[:, 0] + 100) / 200, (vertices[:, 1] + 100) / 200])
    utm = _uv_texture(256)
    registered = register_frame(
        mask, vertices, faces, mask.landmarks, uv=uv, utm=utm, texture_size=128
    )
    np.testing.assert_allclose(registered.vertices, mask.vertices, atol=1e-6)
    np.testing.assert_allclose(registered.uv, uv[mask.source_vertices], atol=1e-6)
    # the registered texture, looked up at the mask's uv, is the frame's UTM at its uv
    covered = mask_coverage(mask.uv, mask.faces, 128)
    rows, cols = np.nonzero(covered)
    at = np.column_stack([(cols + 0.5) / 128, 1 - (rows + 0.5) / 128])
    frame_uv = LinearNDInterpolator(mask.uv, uv[mask.source_vertices])(at)
    good = np.isfinite(frame_uv).all(axis=1)
    r = np.clip(((1 - frame_uv[good, 1]) * 256).astype(int), 0, 255)
    c = np.clip((frame_uv[good, 0] * 256).astype(int), 0, 255)
    expected = utm[r, c]
    assert psnr(registered.texture[rows[good], cols[good]], expected) > 28
    assert np.all(registered.texture[~covered] == 0)


def test_warp_texture_of_the_identity_layout_reproduces_the_image() -> None:
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    image = _uv_texture(64)
    out, covered = warp_texture(uv, faces, uv, image, 64)
    assert covered.all()
    assert psnr(out, image) > 40


def test_register_chunk_writes_frames_and_records_failures(grid_mask, tmp_path) -> None:
    vertices, faces, landmarks, mask = grid_mask
    uv = np.column_stack([(vertices[:, 0] + 100) / 200, (vertices[:, 1] + 100) / 200])
    qc = _frame_files(tmp_path, vertices, faces, uv, _uv_texture(), range(4), failed=(2,))
    track = tmp_path / "track.csv"
    # frame 3 has no landmarks
    points = np.stack([landmarks + np.array([k, 0, 0]) for k in range(3)])
    write_landmark_track(track, [0, 1, 2], points)
    out = tmp_path / "register" / "0000"
    table = register_frames(mask, qc, track, range(4), out, texture_size=64)
    assert table["ok"].tolist() == [True, True, True, False]
    assert "no tracked landmarks" in table.loc[3, "error"]
    assert table.loc[2, "replaced"] and table.loc[2, "source_frame"] in (1, 3)
    assert (out / "qc.csv").is_file()
    listed = registered_frame_paths([out])
    assert [k for k, _, _ in listed] == [0, 1, 2]
    v, tex = read_registered_frame(out, 1)
    assert v.dtype == np.float32 and v.shape == (len(mask), 3)
    assert tex.shape == (64, 64, 3) and tex.dtype == np.uint8
    sq, _, _ = igl.point_mesh_squared_distance(v.astype(float), vertices, faces)
    assert np.sqrt(sq).max() < 1e-3  # on the surface, up to float32 rounding
    counts = table.loc[0, ["snap_face", "snap_edge", "snap_vertex"]].sum()
    assert counts == len(mask)
    with pytest.raises(CaptureFormatError, match="frame_00003"):
        read_registered_frame(out, 3)


def test_register_chunk_registers_only_the_smiles_frames(grid_mask, tmp_path) -> None:
    from fourdface.config import RegisterSettings
    from fourdface.io.manifest import Sequence
    from fourdface.io.smiles import write_smile_table
    from fourdface.register.dense import DenseParams
    from fourdface.stages.register import register_chunk

    vertices, faces, landmarks, mask = grid_mask
    uv = np.column_stack([(vertices[:, 0] + 100) / 200, (vertices[:, 1] + 100) / 200])
    qc = _frame_files(tmp_path, vertices, faces, uv, _uv_texture(), range(6))
    write_mask(mask, tmp_path / "mask.obj", tmp_path / "mask_landmarks.csv")
    track = tmp_path / "track.csv"
    write_landmark_track(track, range(6), np.stack([landmarks] * 6))
    seq = Sequence("convo", "c_01_C1", "A", 6, "convo/c_01_C1")
    row = dict(subject="A", duchenne="", role="FC", validated=True)
    smiles = pd.DataFrame(
        [
            {"dataset": "convo", "sequence": "c_01_C1", "smile": 1, "start": 1, "stop": 3, **row},
            {"dataset": "convo", "sequence": "c_01_C1", "smile": 2, "start": 2, "stop": 4, **row},
            {"dataset": "convo", "sequence": "c_01_C2", "smile": 1, "start": 0, "stop": 2, **row},
        ]
    )
    table = write_smile_table(tmp_path / "smiles.csv", smiles)
    args = (tmp_path / "mask.obj", tmp_path / "mask_landmarks.csv", qc, track)
    settings = dict(register=RegisterSettings(method="tps", texture_size=32), dense=DenseParams())

    def registered(chunk: str, out: str, sequence: Sequence = seq) -> list[int]:
        register_chunk(*args, sequence, chunk, 3, tmp_path / out, smiles=table, **settings)
        return [k for k, _, _ in registered_frame_paths([tmp_path / out])]

    # overlapping smiles [1, 3) and [2, 4), in chunks of 3 frames: 1, 2 | 3
    assert registered("0000", "a") == [1, 2]
    assert registered("0001", "b") == [3]
    # a chunk outside every smile: an empty QC table, no frame
    side_2 = Sequence("convo", "c_01_C2", "A", 6, "convo/c_01_C2")
    assert registered("0001", "d", side_2) == []
    # a sequence the table does not list is registered whole
    other = Sequence("convo", "c_02_C1", "A", 6, "convo/c_02_C1")
    assert registered("0001", "c", other) == [3, 4, 5]


def test_register_chunk_names_a_missing_qc_table(grid_mask, tmp_path) -> None:
    *_, mask = grid_mask
    with pytest.raises(CaptureFormatError, match=r"qc\.csv"):
        register_frames(
            mask, tmp_path / "qc.csv", tmp_path / "t.csv", [0], tmp_path / "o", texture_size=32
        )


def test_the_register_command(grid_mask, tmp_path, capsys) -> None:
    from fourdface.cli import main

    vertices, faces, landmarks, mask = grid_mask
    uv = np.column_stack([(vertices[:, 0] + 100) / 200, (vertices[:, 1] + 100) / 200])
    _frame_files(tmp_path, vertices, faces, uv, _uv_texture(), range(2))
    write_mask(mask, tmp_path / "mask.obj", tmp_path / "mask_landmarks.csv")
    write_landmark_track(tmp_path / "track.csv", [0, 1], np.stack([landmarks, landmarks]))
    argv = ["register", str(tmp_path / "clean"), "--landmarks", str(tmp_path / "track.csv")]
    argv += ["--mask", str(tmp_path / "mask.obj"), "-o", str(tmp_path / "out")]
    assert main([*argv, "--texture-size", "32", "--method", "tps"]) == 0
    assert "2 of 2 frames registered" in capsys.readouterr().out
    # every frame: the workflow's chunk folders of the sequence
    assert [k for k, _, _ in registered_frame_paths([tmp_path / "out" / "0000"])] == [0, 1]
    dense = [*argv[:-1], str(tmp_path / "dense"), "--method", "dense", "--annotated-frame", "0"]
    assert main([*dense, "--texture-size", "32", "--frames", "1:2"]) == 0
    assert "1 of 1 frames registered" in capsys.readouterr().out
    v, _ = read_registered_frame(tmp_path / "dense", 1)  # --frames: one chunk folder
    # the same surface twice: the two methods agree up to the flow's noise on a plain grid
    # (largest difference 0.09 mm at dense stride 4 and 20 refinement iterations, 0.27 at
    # the defaults' 5 and 15)
    assert np.abs(v - read_registered_frame(tmp_path / "out" / "0000", 1)[0]).max() < 0.3
    assert main([*argv[:-4], "--mask", str(tmp_path / "none.obj"), "-o", "x"]) == 2
    assert "give --annotation" in capsys.readouterr().err
