"""3D AAM (thesis 6.3): Procrustes, PCAs, streaming, b-vectors, save/load."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.aam import read_aam, write_aam
from fourdface.io.bvectors import read_bvectors, write_bvectors
from fourdface.io.registered import RegisteredFrames
from fourdface.io.rows import RowFiles
from fourdface.model.aam import AAM, ArrayFrames
from fourdface.model.pca import streamed_pca
from fourdface.model.procrustes import generalised_procrustes, similarity_to
from fourdface.register.texture import mask_coverage
from fourdface.stages.model import build_smile_aam


def low_rank_frames(n_frames=40, n_vertices=150, side=24, seed=0, pose=True):
    """Shapes and texture maps driven by 3 latent factors, in random poses."""
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(n_vertices, 3)) * 30.0
    modes = rng.normal(size=(3, n_vertices, 3))
    weights = rng.normal(size=(n_frames, 3)) * np.array([3.0, 2.0, 1.0])
    shapes = base + np.einsum("fk,knd->fnd", weights, modes)
    if pose:
        rotations = Rotation.random(n_frames, random_state=seed).as_matrix()
        scales = rng.uniform(0.9, 1.1, n_frames)
        shift = rng.normal(size=(n_frames, 1, 3)) * 10.0
        shapes = np.einsum("fij,fnj->fni", rotations, shapes) * scales[:, None, None] + shift
    texture_base = rng.uniform(90.0, 160.0, size=(side, side, 3))
    texture_modes = rng.normal(size=(2, side, side, 3)) * 12.0
    maps = texture_base + np.einsum("fk,khwc->fhwc", weights[:, :2], texture_modes)
    return shapes.astype(np.float32), np.clip(np.rint(maps), 0, 255).astype(np.uint8)


def test_procrustes_recovers_a_known_similarity():
    rng = np.random.default_rng(1)
    source = rng.normal(size=(50, 3)) * 20.0
    rotation = Rotation.from_euler("xyz", [20, -35, 50], degrees=True).as_matrix()
    target = 1.7 * source @ rotation.T + np.array([3.0, -4.0, 12.0])
    t = similarity_to(source, target)
    assert np.allclose(t.rotation, rotation, atol=1e-9)
    assert t.scale == pytest.approx(1.7)
    assert np.allclose(t.translation, [3.0, -4.0, 12.0])
    assert np.allclose(t.inverse().apply(target), source)


def test_procrustes_never_reflects():
    rng = np.random.default_rng(2)
    source = rng.normal(size=(30, 3))
    mirrored = source * np.array([-1.0, 1.0, 1.0])
    t = similarity_to(source, mirrored)
    assert np.linalg.det(t.rotation) == pytest.approx(1.0)


def test_generalised_procrustes_removes_pose():
    shape = np.random.default_rng(3).normal(size=(40, 3)) * 25.0
    rotations = Rotation.random(6, random_state=4).as_matrix()
    posed = np.stack([1.1 * shape @ r.T + i for i, r in enumerate(rotations)])
    alignment = generalised_procrustes(lambda: iter([posed[:4], posed[4:]]))
    aligned = np.stack([t.apply(s) for t, s in zip(alignment.transforms, posed, strict=False)])
    assert np.abs(aligned - aligned[0]).max() < 1e-6
    assert np.abs(aligned.mean(axis=(0, 1))).max() < 1e-9


def test_streamed_pca_matches_full_svd():
    rng = np.random.default_rng(5)
    data = (rng.normal(size=(120, 6)) * [10, 5, 3, 2, 1, 0.5]) @ rng.normal(size=(6, 400))
    data = (data + rng.normal(size=(120, 400)) * 0.3).astype(np.float32)
    pca, scores = streamed_pca(data, 0.95, rank=2, block=50)
    centred = data.astype(np.float64) - data.mean(axis=0)
    s = np.linalg.svd(centred, compute_uv=False)
    variances = s**2 / (len(data) - 1)
    k = int(np.searchsorted(np.cumsum(variances) / variances.sum(), 0.95) + 1)
    assert len(pca.variances) == k
    assert np.allclose(pca.variances, variances[:k], rtol=1e-3)
    assert pca.energy >= 0.95
    assert np.allclose(scores, centred @ pca.modes.T.astype(np.float64), atol=1e-2)
    assert np.allclose(pca.modes @ pca.modes.T, np.eye(k), atol=1e-4)
    # many modes needed: the exact Gram-matrix path gives the same as the full SVD
    exact, exact_scores = streamed_pca(data, 0.99999, rank=2, block=50)
    k = len(exact.variances)
    assert k > 100 and exact.energy >= 0.99999
    assert np.allclose(exact.variances, variances[:k], rtol=1e-3, atol=1e-3)
    assert np.abs(exact_scores @ exact.modes - centred).max() < 0.5  # 7 modes of noise left
    # the Gram path's scores (U sqrt(L), no pass over the data) are the projections, to the
    # float32 precision of the Gram matrix
    projected = centred @ exact.modes.T.astype(np.float64)
    assert np.allclose(exact_scores, projected, atol=1e-4 * np.abs(projected).max())


def test_flat_spectrum_skips_the_larger_randomized_range(caplog):
    """Noise needs most of its modes for 95 %: the first randomized range shows that the
    larger one cannot reach it, so the PCA goes straight to the exact decomposition."""
    data = np.random.default_rng(2).normal(size=(300, 2000)).astype(np.float32)
    with caplog.at_level("INFO", logger="fourdface.model.pca"):
        pca, scores = streamed_pca(data, 0.95, rank=4)
    assert sum("do not reach" in r.message for r in caplog.records) == 1
    centred = data.astype(np.float64) - data.mean(axis=0)
    variances = np.linalg.svd(centred, compute_uv=False) ** 2 / 299
    k = int(np.searchsorted(np.cumsum(variances) / variances.sum(), 0.95) + 1)
    assert len(pca.variances) == k and np.allclose(pca.variances, variances[:k], rtol=1e-3)
    assert np.allclose(scores, centred @ pca.modes.T.astype(np.float64), atol=1e-2)


@pytest.fixture(scope="module")
def trained():
    shapes, maps = low_rank_frames()
    model, b = AAM.build(ArrayFrames(shapes, maps), energy=0.95)
    return shapes, maps, model, b


def test_energy_kept_and_training_frames_reconstruct(trained):
    shapes, maps, model, b = trained
    for pca in (model.shape, model.texture, model.combined):
        assert pca.energy >= 0.95
    assert b.shape == (len(shapes), model.n_params)
    vertices, textures = model.unproject(b)
    size = np.sqrt(((model.reference - model.reference.mean(0)) ** 2).sum(1)).mean()
    errors = []
    for v, shape in zip(vertices, shapes, strict=False):
        aligned = similarity_to(shape, model.reference).apply(shape)
        errors.append(np.linalg.norm(aligned - v, axis=1).mean())
    # 95 % energy of 3 factors: residual a small share of the face's size
    assert np.mean(errors) < 0.05 * size
    texel_error = np.abs(textures.astype(float) - maps).mean()
    assert texel_error < 0.25 * maps.std()
    # all the energy: exact up to float32 and the colour rounding
    full, b_full = AAM.build(ArrayFrames(shapes, maps), energy=1.0)
    alpha, beta = full.intensity(maps[7])
    v_full, t_full = full.unproject(b_full[7], alpha=alpha, beta=beta)
    aligned = similarity_to(shapes[7], full.reference).apply(shapes[7])
    assert np.linalg.norm(aligned - v_full, axis=1).max() < 1e-2
    assert np.abs(t_full.astype(int) - maps[7]).max() <= 1


def test_reconstruction_error_falls_with_more_modes():
    shapes, maps = low_rank_frames()
    model, _ = AAM.build(ArrayFrames(shapes[:35], maps[:35]))
    errors = model.reconstruction_errors(shapes[35:], maps[35:], [0, 1, model.n_params])
    assert list(errors["modes"]) == [0, 1, model.n_params]
    assert errors["vertex_mm"].is_monotonic_decreasing
    assert errors["vertex_mm"].iloc[-1] < 0.5 * errors["vertex_mm"].iloc[0]


def test_projection_of_training_frames_is_their_b_vector(trained):
    shapes, maps, model, b = trained
    assert np.allclose(model.project(shapes[:5], maps[:5]), b[:5], atol=1e-3 * np.abs(b).max())
    assert np.allclose(model.project(shapes[3], maps[3]), b[3], atol=1e-3 * np.abs(b).max())


def test_streaming_from_disk_equals_in_memory(trained, tmp_path):
    shapes, maps, model, b = trained
    paths = []
    for i, (v, t) in enumerate(zip(shapes, maps, strict=False)):
        npz, png = tmp_path / f"frame_{i:05d}.npz", tmp_path / f"frame_{i:05d}.png"
        np.savez(npz, vertices=v)
        cv2.imwrite(str(png), t[..., ::-1])
        paths.append((npz, png))
    (tmp_path / "rows").mkdir()
    cache = RowFiles(tmp_path / "rows")
    disk, b_disk = AAM.build(RegisteredFrames(paths), energy=0.95, block=7, cache=cache)
    assert sorted(p.name for p in (tmp_path / "rows").iterdir()) == [
        "aligned.f4",
        "shapes.f4",
        "textures.f4",
    ]
    assert disk.n_params == model.n_params
    assert np.allclose(disk.combined.variances, model.combined.variances, rtol=1e-4)
    signs = np.sign((b_disk * b).sum(axis=0))  # a mode's sign is arbitrary
    assert np.allclose(b_disk * signs, b, atol=1e-3 * np.abs(b).max())
    assert np.allclose(disk.project_frames(RegisteredFrames(paths), block=5), b_disk, atol=1e-3)


def test_save_load_round_trip(trained, tmp_path):
    _, _, model, b = trained
    loaded = read_aam(write_aam(tmp_path / "aam.npz", model))
    for got, want in zip(loaded.unproject(b[:3]), model.unproject(b[:3]), strict=False):
        assert np.array_equal(got, want)
    (tmp_path / "bad.npz").write_bytes(b"not a model")
    with pytest.raises(CaptureFormatError, match=r"bad.npz"):
        read_aam(tmp_path / "bad.npz")


def test_coverage_mask_limits_the_texture_vector():
    shapes, maps = low_rank_frames(n_frames=12, side=16)
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    valid = mask_coverage(uv, [[0, 1, 2]], 16)
    assert 0.4 < valid.mean() < 0.65 and valid[-1, 0] and not valid[0, -1]
    model, _ = AAM.build(ArrayFrames(shapes, maps), valid=valid)
    assert model.texture.mean.shape == (3 * valid.sum(),)
    _, texture = model.unproject(np.zeros(model.n_params))
    assert (texture[~valid] == 0).all() and texture[valid].any()


def test_bad_inputs_are_clear_errors(tmp_path):
    with pytest.raises(FourDFaceError, match="at least 2 frames"):
        AAM.build(ArrayFrames(np.zeros((1, 5, 3)), np.zeros((1, 4, 4, 3), np.uint8)))
    np.savez(tmp_path / "frame_00000.npz", other=np.zeros(3))
    with pytest.raises(CaptureFormatError, match=r"frame_00000.npz"):
        next(RegisteredFrames([(tmp_path / "frame_00000.npz", tmp_path / "x.png")]).shapes())


def test_bvectors_csv_round_trip(tmp_path):
    table = {
        ("psych", "A_01"): (np.array([3, 4, 5]), np.arange(6.0).reshape(3, 2)),
        ("convo", "c1_C2"): (np.array([10]), np.array([[0.5, -1.25]])),
    }
    back = read_bvectors(write_bvectors(tmp_path / "b.csv", table))
    assert set(back) == set(table)
    for key, (frames, b) in table.items():
        assert np.array_equal(back[key][0], frames)
        assert np.allclose(back[key][1], b)
    (tmp_path / "bad.csv").write_text("dataset,frame,x\npsych,1,2\n")
    with pytest.raises(CaptureFormatError, match=r"bad.csv"):
        read_bvectors(tmp_path / "bad.csv")


def test_smile_aam_b_vectors_of_training_and_held_out_frames(tmp_path):
    """build_smile_aam takes the training frames' b-vectors from the build and projects
    only the held-out subject's: both must equal the model's projection of the frames."""
    import pandas as pd

    from fourdface.io.manifest import frame_name

    shapes, maps = low_rank_frames(n_frames=36, seed=3)
    chunks, rows = [], []
    for s, (subject, sequence) in enumerate([("A", "A_01"), ("A", "A_02"), ("B", "B_01")]):
        folder = tmp_path / "register" / "psych" / sequence / "0000"
        folder.mkdir(parents=True)
        for f in range(12):
            i = 12 * s + f
            np.savez(folder / f"{frame_name(f)}.npz", vertices=shapes[i])
            cv2.imwrite(str(folder / f"{frame_name(f)}.png"), maps[i][..., ::-1])
        pd.DataFrame({"frame": range(12), "ok": True}).to_csv(folder / "qc.csv", index=False)
        chunks.append(folder)
        rows.append(
            {"dataset": "psych", "sequence": sequence, "subject": subject, "start": 2, "stop": 10}
        )
    n = len(shapes[0])
    mask = tmp_path / "mask.obj"
    mask.write_text(
        "".join(
            f"v {x} {y} {z}\nvt {(i % 10) / 10} {(i // 10) / 15}\n"
            for i, (x, y, z) in enumerate(shapes[0])
        )
        + "".join(f"f {i + 1}/{i + 1} {i + 2}/{i + 2} {i + 11}/{i + 11}\n" for i in range(n - 11))
    )
    cv2.imwrite(str(tmp_path / "mask_coverage.png"), np.full(maps.shape[1:3], 255, np.uint8))
    model, table, n_train = build_smile_aam(
        chunks, pd.DataFrame(rows), mask, train=lambda s: s["subject"] != "B", energy=0.95
    )
    assert n_train == 16 and set(table) == {("psych", "A_01"), ("psych", "A_02"), ("psych", "B_01")}
    scale = 1e-3 * max(np.abs(b).max() for _, b in table.values())
    for s, key in enumerate(sorted(table)):
        frames, b = table[key]
        assert list(frames) == list(range(2, 10)) and b.shape == (8, model.n_params)
        expected = model.project(shapes[12 * s + 2 : 12 * s + 10], maps[12 * s + 2 : 12 * s + 10])
        assert np.allclose(b, expected, atol=scale)


def test_smile_model_names_what_an_aam_of_rule_aam_is_built_from():
    """``{model}``/``{scope}`` of rule aam: all, without a subject, or one sequence's own."""
    import pandas as pd

    from fourdface.stages.model import SmileModel

    smiles = pd.DataFrame(
        {
            "dataset": ["psych", "psych", "psych", "convo"],
            "sequence": ["A_01", "A_02", "B_01", "AB_1_C1"],
            "subject": ["A", "A", "B", "A"],
        }
    )
    every = SmileModel.from_name("psych", "all")
    assert every.smiles(smiles)["sequence"].tolist() == ["A_01", "A_02", "B_01"]
    assert every.trains(every.smiles(smiles)).all()
    held = SmileModel.from_name("psych", "without_A")
    assert held.held_out == "A" and held.trains(held.smiles(smiles)).tolist() == [
        False,
        False,
        True,
    ]
    own = SmileModel.from_name("psych", "A_02", "per_sequence/")
    assert own.smiles(smiles)["sequence"].tolist() == ["A_02"]
    for model, scope in (("A_02", ""), ("without_", ""), ("all", "elsewhere/")):
        with pytest.raises(FourDFaceError, match="AAM"):
            SmileModel.from_name("psych", model, scope)
