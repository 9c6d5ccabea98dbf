"""Landmark tracking (thesis 5.5) on a short synthetic smile, against its ground truth."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from synthetic_config import micro_raw

from fourdface.cli import main
from fourdface.config import Settings, TrackSettings, resolve_config, synth_config
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.cleaned import CleanedFrames, cleaned_frame_paths, read_frame_surface
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    read_annotation,
    read_landmark_track,
    write_landmarks,
)
from fourdface.io.tracks import write_tracks
from fourdface.mesh.frame import FrameSurface
from fourdface.stages.clean import preprocess_frame
from fourdface.stages.synth import synth_frame
from fourdface.synth import face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest
from fourdface.track import DescriptorParams, LandmarkTracker, SearchParams
from fourdface.track.descriptor import rasterize_many, ring_faces
from fourdface.track.evaluate import summarise, tracking_errors
from fourdface.track.flow import track_sequence_flow
from fourdface.track.search import combine, lincomb_weights, ssd_map
from fourdface.track.sequence import track_sequence

N_FRAMES = 7
MIDDLE = 3


@pytest.fixture(scope="module")
def smile(tmp_path_factory):
    """Seven consecutive cleaned frames of a synthetic smile (3000 vertices, 15 fps, UTM
    512 px: the `default` preset's resolution) and their true landmarks."""
    raw_config = micro_raw()
    raw_config["presets"]["micro"]["synth"].update(
        vertices=3000,
        atlas_size=512,
        fps=15,
        psych_duration_s={"mean": 2, "sd": 0.1, "min": 1.8, "max": 2.2},
    )
    raw_config["presets"]["micro"]["utm"] = {"size": 512}
    config = resolve_config(raw_config, "micro")
    settings = Settings.from_mapping(config)
    raw = tmp_path_factory.mktemp("raw")
    clean = tmp_path_factory.mktemp("clean")
    seq = plan_manifest(synth_config(config)).get("psych", "A_D_closed_01")
    identity = identity_for(seq.subject, config["seed"])
    expression = expression_track(
        synth_config(config), sequence_scenario(synth_config(config), seq)
    )
    start = seq.n_frames // 6  # the onset, where the landmarks move most
    truth = []
    for k in range(N_FRAMES):
        synth_frame(synth_config(config), seq, identity, expression.at(start + k), k, raw, raw)
        preprocess_frame(
            raw / f"frame_{k:05d}.obj",
            clean / f"frame_{k:05d}.obj",
            clean=settings.clean,
            utm=settings.utm,
        )
        truth.append(face.landmarks(identity, expression.at(start + k)))
    return config, clean, np.array(truth)


def test_ssd_map_is_the_masked_mean_squared_difference() -> None:
    rng = np.random.default_rng(0)
    pattern, space = rng.random((5, 5, 3)), rng.random((9, 9, 3))
    pattern[0, 0] = np.nan
    space[4, 4] = np.nan
    scores = ssd_map(pattern, space)
    i, j = 2, 3
    window = space[i : i + 5, j : j + 5]
    both = ~np.isnan(pattern).any(axis=2) & ~np.isnan(window).any(axis=2)
    expected = ((window - pattern)[both] ** 2).sum() / both.sum()
    assert scores.shape == (5, 5)
    assert scores[i, j] == pytest.approx(expected, rel=1e-5)
    assert np.argmin(ssd_map(space[2:7, 3:8], space)) == np.ravel_multi_index((2, 3), (5, 5))


def _grid_frame(n: int = 6) -> FrameSurface:
    """A flat ``n`` x ``n`` grid of unit squares split into triangles, in the z = 0 plane."""
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    vertices = np.stack([j.ravel(), i.ravel(), np.zeros(i.size)], axis=1).astype(float)
    k = (i[:-1, :-1] * (n + 1) + j[:-1, :-1]).ravel()
    faces = np.concatenate(
        [np.stack([k, k + 1, k + n + 2], 1), np.stack([k, k + n + 2, k + n + 1], 1)]
    )
    return FrameSurface(vertices, faces, vertices[:, :2] / n, np.zeros((4, 4, 3), np.float32))


def test_ring_faces_grow_by_shared_vertices() -> None:
    frame = _grid_frame()
    seeds = [0, 17, 40]
    for rings in range(4):
        for seed, found in zip(seeds, ring_faces(frame, seeds, rings), strict=True):
            expected = {seed}
            for _ in range(rings):  # ring i+1: every face sharing a vertex with rings 0..i
                verts = set(frame.faces[sorted(expected)].ravel())
                expected |= {f for f, tri in enumerate(frame.faces) if verts & set(tri)}
            assert found.tolist() == sorted(expected)


def test_rasterize_many_takes_the_front_most_face() -> None:
    frame = _grid_frame(2)
    lower = frame.faces
    # the same grid 1 mm higher along the plane's normal, listed after the lower one
    frame = FrameSurface(
        np.concatenate([frame.vertices, frame.vertices + np.array([0.0, 0.0, 1.0])]),
        np.concatenate([lower, lower + len(frame.vertices)]),
        np.concatenate([frame.uv, frame.uv]),
        frame.texture,
    )
    axes = np.eye(3)
    [raster] = rasterize_many(frame, [np.arange(len(frame.faces))], [[1, 1, 0]], [axes], 0.25, 5)
    assert (raster.face >= len(lower)).all()  # every pixel sees the upper copy
    assert np.allclose(raster.bary.sum(axis=-1), 1.0)
    centre = frame.surface_point(raster.face[2, 2], raster.bary[2, 2])
    assert np.allclose(centre.xyz, [1, 1, 1])
    # flipped normal: the lower copy is now in front
    [raster] = rasterize_many(
        frame, [np.arange(len(frame.faces))], [[1, 1, 0]], [axes * [[1], [-1], [-1]]], 0.25, 5
    )
    assert (raster.face < len(lower)).all()


def test_lincomb_weights_decrease_quadratically() -> None:
    w = lincomb_weights(10, 2.0)
    assert w.sum() == pytest.approx(1.0)
    assert np.all(np.diff(w) < 0)
    assert w[0] / w[-1] == pytest.approx(100.0)


@pytest.mark.parametrize(
    ("measure", "features"),
    [("ssd", ("texture",)), ("pca", ("texture",)), ("lincomb", ("texture", "curvature"))],
)
def test_every_measure_finds_a_point_in_its_own_frame(smile, measure, features) -> None:
    _config, clean, truth = smile
    frame = read_frame_surface(clean / "frame_00000.obj")
    params = SearchParams(descriptor=DescriptorParams(rings=6), measure=measure, features=features)
    tracker = LandmarkTracker(frame, truth[0], params)
    start = np.array([q.xyz for q in tracker.points])
    for _ in range(3):  # the pca measure needs two descriptors before it is used
        results = tracker.step(frame)
    moved = np.linalg.norm([res.point.xyz for res in results] - start, axis=1)
    assert np.median(moved) < 0.5  # mm, on a 6 mm-edge mesh


def test_tracks_forwards_and_backwards_from_a_middle_frame(smile, tmp_path) -> None:
    config, clean, truth = smile
    paths = cleaned_frame_paths(clean)
    frames = CleanedFrames(paths)
    tracks = track_sequence(
        frames,
        MIDDLE,
        truth[MIDDLE],
        TrackSettings.from_mapping(config["track"]).search,
        source_frame=frames.source_frames,
    )
    errors = tracking_errors(tracks.points, truth)
    summary = summarise(errors).set_index("group")
    motion = np.linalg.norm(truth - truth[MIDDLE], axis=2).mean(axis=1)  # mm per frame
    tracked = errors.groupby("frame")["error_mm"].mean()
    # measured: mean 1.1 % IOD (eyes 1.7, nose 1.3, lips 0.9, chin 0.9), p95 2.6 %; the
    # first frame lies 1.8 % IOD from the middle one and is tracked to 1.6 %
    assert summary.loc["all", "mean_pct_iod"] < 1.5
    assert summary.loc["all", "p95_pct_iod"] < 4.0
    assert summary.loc["eyes", "mean_pct_iod"] < 1.8
    assert tracked[0] < 0.95 * motion[0]  # better than not tracking
    assert {0, N_FRAMES - 1} <= set(tracked.index)
    # every tracked point lies on its frame's surface, its uv in the frame's UTM (5.2.1)
    last = read_frame_surface(paths[0])
    on_surface = last.closest_points(tracks.points[0])
    assert np.allclose([p.xyz for p in on_surface], tracks.points[0], atol=1e-6)
    assert np.allclose([p.uv for p in on_surface], tracks.uv[0], atol=1e-6)
    out = write_tracks(tmp_path / "tracks.csv", tracks)
    frames, points, extras = read_landmark_track(out)
    assert np.array_equal(frames, np.arange(N_FRAMES)) and np.allclose(points, tracks.points)
    assert {"u", "v", "score", "source_frame"} <= set(extras.columns)
    assert (extras.loc[extras["frame"] == MIDDLE, "score"] == 0).all()


def test_the_anchor_blends_the_annotated_frames_descriptor_into_the_pattern(smile) -> None:
    _config, clean, truth = smile
    frames = [read_frame_surface(clean / f"frame_{k:05d}.obj") for k in range(3)]
    plain = LandmarkTracker(frames[0], truth[0], SearchParams(anchor=0.0))
    anchored = LandmarkTracker(frames[0], truth[0], SearchParams(anchor=0.25))
    first = anchored.history[0]["texture"][0]
    for frame in frames[1:]:
        plain.step(frame)
        anchored.step(frame)
    assert anchored.anchors[0]["texture"] is first  # kept while the buffer moves on
    own = list(anchored.history[0]["texture"])
    lincomb = combine(own, lincomb_weights(len(own), 2.0))
    expected = combine([lincomb, first], np.array([0.75, 0.25]))
    assert np.array_equal(anchored.pattern(0, "texture"), expected, equal_nan=True)
    own = list(plain.history[0]["texture"])
    assert np.array_equal(
        plain.pattern(0, "texture"), combine(own, lincomb_weights(3, 2.0)), equal_nan=True
    )
    with pytest.raises(ValueError, match="anchor"):
        SearchParams(anchor=1.5)


def test_the_anchor_limits_drift_over_a_long_track(smile) -> None:
    """There and back again four times (25 frames from the annotated one): the
    buffer-only pattern carries each step's error on, the anchored one returns."""
    config, clean, truth = smile
    order = [*range(N_FRAMES), *range(N_FRAMES - 2, 0, -1)] * 2 + [0]
    paths = [cleaned_frame_paths(clean)[k] for k in order]
    errors = {}
    for anchor in (0.0, 0.5):
        params = replace(TrackSettings.from_mapping(config["track"]).search, anchor=anchor)
        tracks = track_sequence(CleanedFrames(paths), 0, truth[0], params)
        errors[anchor] = tracking_errors(tracks.points, truth[order])
    mean = {a: e["error_pct_iod"].mean() for a, e in errors.items()}
    end = len(order) - 1
    last = {a: e.loc[e["frame"] == end, "error_pct_iod"].mean() for a, e in errors.items()}
    # measured: mean 1.62 / 1.34 % IOD, back on the annotated frame 1.68 / 0.61
    assert mean[0.5] < 0.9 * mean[0.0]
    assert last[0.5] < 0.5 * last[0.0]


def test_the_motion_error_cancels_the_annotations_own_error() -> None:
    rng = np.random.default_rng(1)
    truth = face.landmarks(identity_for("A", 0), face.Expression.neutral())
    truth = truth + rng.normal(0, 2.0, (5, 1, 3)) * np.linspace(0, 1, 28)[None, :, None]
    tracked = truth + rng.normal(0, 1.0, (1, 28, 3))  # the annotation's error, carried on
    errors = tracking_errors(tracked, truth, annotated=2)
    assert errors["error_pct_iod"].min() > 0
    assert np.allclose(errors["motion_error_pct_iod"], 0.0, atol=1e-9)
    drifted = tracked + np.arange(5)[:, None, None] * np.array([0.5, 0.0, 0.0])
    moved = tracking_errors(drifted, truth, annotated=2).groupby("frame")["motion_error_pct_iod"]
    iod = np.linalg.norm(truth[:, 4] - truth[:, 0], axis=1)  # the outer eye corners
    assert np.allclose(moved.mean(), 100 * 0.5 * np.abs(np.arange(5) - 2) / iod)
    assert "mean_motion_pct_iod" in summarise(errors).columns
    with pytest.raises(ValueError, match="annotated frame 5"):
        tracking_errors(tracked, truth, annotated=5)


def test_optical_flow_baseline_tracks_the_same_sequence(smile) -> None:
    _config, clean, truth = smile
    tracks = track_sequence_flow(
        CleanedFrames(cleaned_frame_paths(clean)), MIDDLE, truth[MIDDLE], size=384
    )
    summary = summarise(tracking_errors(tracks.points, truth)).set_index("group")
    assert summary.loc["all", "mean_pct_iod"] < 3.0  # measured: 2.0 % IOD


def test_failed_frames_are_tracked_on_their_replacement(smile, tmp_path) -> None:
    _, clean, _ = smile
    for k in range(3):
        (tmp_path / "0000").mkdir(exist_ok=True)
        for ext in ("obj", "mtl", "png"):
            src = clean / f"frame_{k:05d}.{ext}"
            (tmp_path / "0000" / src.name).write_bytes(src.read_bytes())
    qc = pd.DataFrame(
        {
            "frame": [0, 1, 2],
            "ok": [True, False, True],
            "source_frame": [0, 0, 2],
            "source_chunk": ["0000"] * 3,
        }
    )
    qc.to_csv(tmp_path / "qc.csv", index=False)
    paths = cleaned_frame_paths(tmp_path)
    assert [p.name for p in paths] == ["frame_00000.obj", "frame_00000.obj", "frame_00002.obj"]


def test_bad_landmark_files_and_frames_are_clear_errors(smile, tmp_path) -> None:
    _, clean, truth = smile
    good = tmp_path / "good.csv"
    write_landmarks(good, truth[0])
    with pytest.raises(CaptureFormatError, match="no frame column"):
        read_annotation(good)
    assert read_annotation(good, frame=2)[0] == 2
    table = pd.read_csv(good)
    table.insert(0, "frame", 0)
    table.drop(index=5).to_csv(missing := tmp_path / "missing.csv", index=False)
    with pytest.raises(CaptureFormatError, match=str(missing.name)):
        read_annotation(missing)
    extra = pd.concat([table, table.iloc[[0]].assign(landmark="ear_l")])
    extra.to_csv(extra_path := tmp_path / "extra.csv", index=False)
    with pytest.raises(CaptureFormatError, match="ear_l"):
        read_annotation(extra_path)
    unnamed = copy.deepcopy(table)
    unnamed.loc[3, "landmark"] = ""
    unnamed.to_csv(unnamed_path := tmp_path / "unnamed.csv", index=False)
    with pytest.raises(CaptureFormatError):
        read_annotation(unnamed_path)
    with pytest.raises(FourDFaceError, match="outside the sequence"):
        track_sequence(CleanedFrames(cleaned_frame_paths(clean)), N_FRAMES, truth[0])
    with pytest.raises(CaptureFormatError):
        track_sequence(CleanedFrames(cleaned_frame_paths(clean)), 0, truth[0, :27])


def test_track_command_writes_the_named_table(smile, tmp_path, capsys) -> None:
    _, clean, truth = smile
    init = tmp_path / "init.csv"
    write_landmarks(init, truth[MIDDLE])
    out = tmp_path / "tracks.csv"
    args = ["track", str(clean), "--init", str(init), "--frame", str(MIDDLE), "-o", str(out)]
    assert main([*args, "--preset", "tiny", "--measure", "ssd"]) == 0
    table = pd.read_csv(out)
    assert list(table.columns[:5]) == ["frame", "landmark", "x", "y", "z"]
    assert len(table) == N_FRAMES * len(LANDMARK_NAMES)
    assert "28 landmarks x 7 frames" in capsys.readouterr().out
