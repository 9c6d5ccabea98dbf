"""The dense within-sequence map and registration through it, against the synthetic truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial import cKDTree
from synthetic_config import default_size_micro

from fourdface.config import Settings, synth_config
from fourdface.io.cleaned import CleanedFrames, read_frame_surface
from fourdface.io.landmarks import LANDMARK_NAMES, write_landmark_track
from fourdface.io.obj import read_obj
from fourdface.io.registered import read_registered_frame
from fourdface.io.truth import read_canonical
from fourdface.model.procrustes import similarity_to
from fourdface.register import auto_mask
from fourdface.register.dense import DenseParams, DenseReference, rigid_icp
from fourdface.register.evaluate import ChartPositions, canonical_of
from fourdface.stages.clean import preprocess_chunk, sequence_qc
from fourdface.stages.register import register_frames
from fourdface.stages.synth import synth_frame
from fourdface.synth import face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest
from fourdface.track.sequence import track_sequence_dense

pytestmark = pytest.mark.slow  # one synthetic smile of 5 frames, cleaned: ~20 s

SEQUENCE = "A_D_open_01"


@pytest.fixture(scope="module")
def smile(tmp_path_factory) -> dict:
    """A cleaned synthetic smile (onset to apex) with its truth and true landmarks."""
    config = default_size_micro([0, 1, 0, 0])
    seq = plan_manifest(synth_config(config)).get("psych", SEQUENCE)
    identity = identity_for(seq.subject, config["seed"])
    track = expression_track(synth_config(config), sequence_scenario(synth_config(config), seq))
    frames = [0, 3, 6, 9, 12]
    out = tmp_path_factory.mktemp("smile")
    raw_dir, truth_dir, clean_dir = out / "raw", out / "truth", out / "clean"
    raw_dir.mkdir()
    truth_dir.mkdir()
    for k in frames:
        synth_frame(synth_config(config), seq, identity, track.at(k), k, raw_dir, truth_dir)
    chunk = clean_dir / "0000"
    raw = [raw_dir / f"frame_{k:05d}.obj" for k in frames]
    # cleaned as consecutive frames 0..4 of a sequence
    settings = Settings.from_mapping(config)
    preprocess_chunk(raw, 0, chunk, clean=settings.clean, utm=settings.utm)
    sequence_qc([chunk]).to_csv(clean_dir / "qc.csv", index=False)
    landmarks = np.stack([face.landmarks(identity, track.at(k)) for k in frames])
    return {
        "frames": frames,
        "clean": [chunk / f"frame_{i:05d}.obj" for i in range(len(frames))],
        "qc": clean_dir / "qc.csv",
        "raw": [read_obj(p, load_texture=False) for p in raw],
        "canonical": [read_canonical(truth_dir / f"frame_{k:05d}.npz") for k in frames],
        "landmarks": landmarks,
    }


def _face_points(smile: dict, radius: float = 25.0):
    """The annotated frame's vertices near its landmarks, their uv and canonical st."""
    mesh = read_obj(smile["clean"][0], load_texture=False)
    st = canonical_of(mesh.vertices, smile["raw"][0].vertices, smile["canonical"][0])
    distance, _ = cKDTree(smile["landmarks"][0]).query(mesh.vertices)
    chosen = np.flatnonzero((distance <= radius) & np.isfinite(st).all(axis=1))
    return chosen, st[chosen]


def _truth(smile: dict, i: int, st: np.ndarray) -> np.ndarray:
    return ChartPositions(smile["raw"][i].vertices, smile["canonical"][i])(st)


def test_dense_map_follows_the_skin(smile) -> None:
    chosen, st = _face_points(smile)
    annotated = read_frame_surface(smile["clean"][0])
    reference = DenseReference(annotated, smile["landmarks"][0])
    prior_only = DenseReference(annotated, smile["landmarks"][0], DenseParams(flow="none"))
    dense_means, prior_means = [], []
    for i in range(1, len(smile["frames"])):
        target = read_frame_surface(smile["clean"][i])
        truth = _truth(smile, i, st)
        ok = np.isfinite(truth).all(axis=1)
        found, distance = reference.map_to(target).surface_points(annotated.uv[chosen])
        error = np.linalg.norm(found.xyz(target.vertices, target.faces) - truth, axis=1)[ok]
        prior, _ = prior_only.map_to(target).surface_points(annotated.uv[chosen])
        prior_error = np.linalg.norm(prior.xyz(target.vertices, target.faces) - truth, axis=1)
        still = np.linalg.norm(annotated.vertices[chosen] - truth, axis=1)[ok]
        # against 1.5-4.0 mm of not moving; the flows may add a little where the prior is
        # already within a few tenths (0.38 against 0.22 mm at frame 4: the lip-corner
        # flow's weaker smoothness adds 0.5 mm at the corners where nothing is left to
        # find), and take more off where it is not (measured 0.47 / 1.40 / 1.24 / 0.38
        # against the prior's 0.51 / 1.87 / 1.71 / 0.22 mm)
        assert error.mean() < 2.0, i
        assert error.mean() < 0.5 * still.mean(), i
        assert error.mean() <= prior_error[ok].mean() + 0.2, i
        assert distance.max() < 1e-6 or np.median(distance) < 0.5
        dense_means.append(error.mean())
        prior_means.append(prior_error[ok].mean())
    assert np.mean(dense_means) < 0.9 * np.mean(prior_means)


def test_each_frame_is_mapped_on_its_own(smile) -> None:
    annotated = read_frame_surface(smile["clean"][0])
    uv = annotated.uv[::7]
    busy = DenseReference(annotated, smile["landmarks"][0])
    for i in (1, 2, 4):
        busy.map_to(read_frame_surface(smile["clean"][i]))
    fresh = DenseReference(read_frame_surface(smile["clean"][0]), smile["landmarks"][0])
    target = read_frame_surface(smile["clean"][3])
    a, _ = busy.map_to(target).surface_points(uv)
    b, _ = fresh.map_to(read_frame_surface(smile["clean"][3])).surface_points(uv)
    assert np.array_equal(a.face, b.face) and np.array_equal(a.bary, b.bary)
    # the annotated frame onto itself: the identity
    found, _ = fresh.map_to(annotated).surface_points(uv)
    moved = found.xyz(annotated.vertices, annotated.faces)
    assert np.abs(moved - annotated.vertices[::7]).max() < 0.1


def test_icp_recovers_a_rigid_motion(smile) -> None:
    frame = read_frame_surface(smile["clean"][0])
    angle = np.radians(6.0)
    turn = np.array(
        [[np.cos(angle), 0.0, np.sin(angle)], [0.0, 1.0, 0.0], [-np.sin(angle), 0.0, np.cos(angle)]]
    )
    moved = frame.vertices @ turn.T + np.array([3.0, -2.0, 1.5])
    target = read_frame_surface(smile["clean"][0])
    target.vertices = moved
    distance, _ = cKDTree(smile["landmarks"][0]).query(frame.vertices)
    source = frame.vertices[distance < 40.0][::3]
    rotation, translation, residual = rigid_icp(source, target, 30)
    assert np.abs(rotation - turn).max() < 1e-3
    assert np.abs(translation - [3.0, -2.0, 1.5]).max() < 0.05
    assert residual < 0.05


def test_register_chunk_dense_against_tps(smile, tmp_path: Path) -> None:
    annotated = read_obj(smile["clean"][0], load_texture=False)
    mask = auto_mask(annotated.vertices, annotated.faces, smile["landmarks"][0], 0.35)
    st = canonical_of(annotated.vertices, smile["raw"][0].vertices, smile["canonical"][0])
    mask_st = st[mask.source_vertices]
    track = tmp_path / "truth.csv"
    n = len(smile["frames"])
    write_landmark_track(track, range(n), smile["landmarks"])
    tables = {}
    for method in ("tps", "dense"):
        tables[method] = register_frames(
            mask,
            smile["qc"],
            track,
            range(n),
            tmp_path / method,
            texture_size=64,
            method=method,
            annotated_frame=0,
        )
        assert tables[method]["ok"].all()
    # the annotated frame is registered the same way by both
    for name in ("frame_00000.npz", "frame_00000.png"):
        assert (tmp_path / "tps" / name).read_bytes() == (tmp_path / "dense" / name).read_bytes()
    errors = {"tps": [], "dense": []}
    for i in range(1, n):
        truth = _truth(smile, i, mask_st)
        for method in errors:
            vertices, texture = read_registered_frame(tmp_path / method, i)
            assert texture.shape == (64, 64, 3)
            errors[method].append(np.nanmean(np.linalg.norm(vertices - truth, axis=1)))
    # from the annotation alone the dense map does about as well as TPS from the true
    # landmarks of every frame (measured 1.00 against 1.04 mm over the mask)
    assert np.mean(errors["dense"]) < np.mean(errors["tps"]) + 0.2
    assert isinstance(tables["dense"], pd.DataFrame)


def test_landmarks_through_the_dense_map(smile) -> None:
    truth = smile["landmarks"]
    frames = CleanedFrames(smile["clean"])
    tracks = track_sequence_dense(frames, 0, truth[0], source_frame=frames.source_frames)
    assert tracks.points.shape == (len(smile["frames"]), 28, 3)
    error = np.linalg.norm(tracks.points - truth, axis=2)
    # the annotated frame: the true points put on its (noisy) cleaned surface
    assert error[0].mean() < 0.5  # measured 0.32 mm
    lids = [LANDMARK_NAMES.index(n) for n in ("eye_r_lower", "eye_l_lower")]
    # measured 0.6-1.3 mm at the lower lids; 0.3-3.4 mm over all 28 (the inner lips of
    # the opened mouth lie over its hole, off any surface)
    assert error[:, lids].max() < 2.0
    assert error.mean() < 2.5
    assert (tracks.source_frame == np.arange(len(smile["frames"]))).all()


def _expression(points: np.ndarray) -> np.ndarray:
    """``(F, 28, 3)`` each frame's displacement from frame 0 once its similarity onto frame
    0 is applied: the expression without the head's motion, mm."""
    return np.stack([similarity_to(p, points[0]).apply(p) for p in points]) - points[0]


def test_lip_corners_follow_the_smile(smile) -> None:
    truth = smile["landmarks"]
    corners = [LANDMARK_NAMES.index(n) for n in ("lip_corner_r", "lip_corner_l")]
    true = _expression(truth)[:, corners]
    frames = CleanedFrames(smile["clean"])
    results = {}
    for name, params in (
        ("corner flow", DenseParams()),
        ("face flow", DenseParams(corner_alpha=0)),
    ):
        got = _expression(track_sequence_dense(frames, 0, truth[0], params).points)
        got = got[:, corners]
        gain = float((got * true).sum() / (true * true).sum())
        r2 = 1.0 - float(((got - true) ** 2).sum() / (true * true).sum())
        results[name] = gain, r2
    assert np.linalg.norm(true, axis=2).max() > 3.0  # the smile moves them
    # measured: gain 0.61, r^2 0.58 with the lip-corner flow; 0.02, -0.11 with the face's
    # flow alone, whose smoothness holds the corners to the still cheeks
    gain, r2 = results["corner flow"]
    assert gain > 0.5 and r2 > 0.45
    assert gain > results["face flow"][0] + 0.3 and r2 > results["face flow"][1] + 0.3
