"""Generating synthetic sequences: files, ground truth, determinism, defects, workflow."""

from __future__ import annotations

import copy
import filecmp
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from synthetic_config import MICRO, micro_raw

from fourdface.cli import main
from fourdface.config import default_values, resolve_config, run_paths, synth_config
from fourdface.io.elan import read_eaf
from fourdface.io.landmarks import inter_ocular_distance, read_landmark_track
from fourdface.io.manifest import read_manifest
from fourdface.io.obj import read_obj
from fourdface.stages.synth import synth_sequence
from fourdface.synth import chart, face
from fourdface.synth.generate import (
    annotate,
    expression_track,
    planned_sequence,
    sequence_scenario,
    shared_annotator_error,
    smile_dynamics,
)
from fourdface.synth.identity import identity_for, reference_identity
from fourdface.synth.plan import plan_manifest, stream


@pytest.fixture(scope="module")
def micro() -> dict:
    return resolve_config(micro_raw(), "micro")


@pytest.fixture(scope="module")
def psych_a(micro, tmp_path_factory) -> Path:
    """One generated psych sequence (subject A's Duchenne smile), with truth."""
    out = tmp_path_factory.mktemp("psych")
    synth_sequence(
        synth_config(micro),
        "psych",
        "A_D_closed_01",
        out / "frames",
        out / "annotation.csv",
        out / "truth",
    )
    return out


def test_same_seed_gives_byte_identical_files(micro, psych_a, tmp_path) -> None:
    synth_sequence(
        synth_config(micro),
        "psych",
        "A_D_closed_01",
        tmp_path / "frames",
        tmp_path / "annotation.csv",
        tmp_path / "truth",
    )
    for folder in ("frames", "truth"):
        names = sorted(p.name for p in (psych_a / folder).iterdir())
        assert names == sorted(p.name for p in (tmp_path / folder).iterdir())
        _, mismatch, errors = filecmp.cmpfiles(
            psych_a / folder, tmp_path / folder, names, shallow=False
        )
        assert not mismatch and not errors
    assert filecmp.cmp(psych_a / "annotation.csv", tmp_path / "annotation.csv", shallow=False)


def _topology(mesh) -> dict[str, int]:
    """Counts on a raw frame with seam duplicates welded by position."""
    _, weld = np.unique(mesh.vertices, axis=0, return_inverse=True)
    faces = weld.ravel()[mesh.faces]
    distinct = faces[
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    ]
    edges = np.sort(
        np.concatenate([distinct[:, [0, 1]], distinct[:, [1, 2]], distinct[:, [2, 0]]]), axis=1
    )
    _, per_edge = np.unique(edges, axis=0, return_counts=True)
    used = np.zeros(len(mesh.vertices), dtype=bool)
    used[mesh.faces.ravel()] = True
    return {
        "duplicate_v_lines": len(mesh.vertices) - len(np.unique(mesh.vertices, axis=0)),
        "non_manifold_edges": int(np.sum(per_edge > 2)),
        "isolated_v_lines": int(np.sum(~used)),
        "degenerate_faces": len(faces) - len(distinct),
    }


def test_raw_frames_look_like_3dmd_captures(psych_a) -> None:
    frames = sorted((psych_a / "frames").glob("*.obj"))
    meshes = [read_obj(p) for p in frames]
    counts = [_topology(m) for m in meshes]
    assert all(c["duplicate_v_lines"] > 0 for c in counts)  # seam duplicates, 3dMD style
    assert sum(c["non_manifold_edges"] for c in counts) > 0
    assert sum(c["isolated_v_lines"] for c in counts) > 0
    assert len({len(m.vertices) for m in meshes}) > 1  # a fresh triangulation per frame
    for mesh in meshes:
        assert mesh.texture.shape == (256, 256, 3)
        assert mesh.texture_path.suffix == ".bmp"
        assert mesh.vertex_uv() is not None  # one vt per v
    truth = pd.read_csv(psych_a / "truth" / "frames.csv")
    assert len(truth) == len(frames)
    assert truth["layout"].nunique() + truth["view_order"].nunique() > 2  # layouts vary
    assert truth["v_lines"].tolist() == [len(m.vertices) for m in meshes]
    assert truth["au12"].max() > 0.3 and truth["au12"].iloc[0] < 0.05  # neutral -> smile


def test_ground_truth_files(micro, psych_a) -> None:
    seq = planned_sequence(synth_config(micro), "psych", "A_D_closed_01")
    frames, points, _ = read_landmark_track(psych_a / "truth" / "landmarks.csv")
    assert frames.tolist() == list(range(seq.n_frames))
    assert points.shape == (seq.n_frames, 28, 3)
    for k in (0, seq.n_frames - 1):
        mesh = read_obj(psych_a / "frames" / f"frame_{k:05d}.obj", load_texture=False)
        canonical = np.load(psych_a / "truth" / f"frame_{k:05d}.npz")["canonical"]
        assert canonical.shape == (len(mesh.vertices), 2)
        skin = ~np.isnan(canonical[:, 0])
        assert skin.mean() > 0.95
        # the canonical coordinate of a v line names the surface point it was sampled at
        identity = identity_for("A", micro["seed"])
        expression = expression_track(
            synth_config(micro), sequence_scenario(synth_config(micro), seq)
        ).at(k)
        true_xyz = face.surface(identity, canonical[skin], expression)
        error = np.linalg.norm(true_xyz - mesh.vertices[skin], axis=1)
        assert np.median(error) < 3 * micro["synth"]["noise_mm"]
    annotated, annotated_points, _ = read_landmark_track(psych_a / "annotation.csv")
    assert annotated.tolist() == [seq.annotated_frame]
    error = np.linalg.norm(annotated_points[0] - points[seq.annotated_frame], axis=1)
    assert 0 < error.mean() < 0.1 * inter_ocular_distance(points[seq.annotated_frame])


def test_the_annotators_shared_error_is_shared(micro) -> None:
    identity = identity_for("B", 0)
    iod = face.inter_ocular_distance(identity)
    config = copy.deepcopy(micro)
    config["synth"]["annotator"].update(subject_pct_iod=1.0, landmark_pct_iod=2.0)
    b = shared_annotator_error(synth_config(config), "B", identity)
    c = shared_annotator_error(synth_config(config), "C", identity)
    assert np.array_equal(b, shared_annotator_error(synth_config(config), "B", identity))
    config["synth"]["annotator"]["subject_pct_iod"] = 0.0
    landmark = shared_annotator_error(synth_config(config), "B", identity)
    # per landmark: the same offset for every subject (in % IOD)
    other = identity_for("C", 0)
    scaled = shared_annotator_error(synth_config(config), "C", other) / face.inter_ocular_distance(
        other
    )
    assert np.allclose(landmark / iod, scaled)
    subject = np.linalg.norm(b - landmark, axis=1).mean() / iod * 100
    assert 0.6 < subject < 1.5 and not np.allclose(b, c)
    config["synth"]["annotator"]["landmark_pct_iod"] = 0.0
    assert not shared_annotator_error(synth_config(config), "B", identity).any()


def test_annotator_noise_has_the_configured_size(micro) -> None:
    identity = identity_for("B", 0)
    expression = face.Expression.neutral()
    truth = face.landmarks(identity, expression)
    iod = face.inter_ocular_distance(identity)
    errors = np.concatenate(
        [
            np.linalg.norm(
                annotate(identity, expression, stream(0, "t", str(i)), 2.49) - truth, axis=1
            )
            for i in range(60)
        ]
    )
    # one annotation's error: thesis 5.7.1's 3.52 % between two annotations / sqrt(2)
    assert errors.mean() / iod * 100 == pytest.approx(2.49, rel=0.15)
    assert np.all(annotate(identity, expression, stream(0, "x"), 0.0) == truth)


@pytest.mark.parametrize("scale", [1.0, 0.0])
def test_the_planted_difference_scales_and_its_control(micro, scale: float) -> None:
    config = copy.deepcopy(micro)
    config["synth"]["duchenne"]["scale"] = scale
    ratio = {True: [], False: []}
    for seed in range(12):
        config["seed"] = seed
        for name in ("A_D_closed_01", "A_ND_closed_01"):
            seq = planned_sequence(synth_config(config), "psych", name)
            track = expression_track(
                synth_config(config), sequence_scenario(synth_config(config), seq)
            )
            ratio[name.startswith("A_D_")].append(track.au6.max() / track.au12.max())
    d, nd = np.mean(ratio[True]), np.mean(ratio[False])
    share = config["synth"]["duchenne"]["non_duchenne_share"]
    if scale:
        assert nd / d == pytest.approx(share, rel=0.35)  # Duchenne smiles carry AU6 (3.4)
    else:
        assert d / nd == pytest.approx(1.0, rel=0.2)  # the control: one AU6 distribution


def test_a_duchenne_apex_moves_the_cheeks_as_configured(micro) -> None:
    """At AU12 = 0.8 a mean Duchenne smile's AU6 moves the mean face's cheeks and lower
    lids by the configured mm (non-Duchenne: the configured share of it)."""
    duchenne = micro["synth"]["duchenne"]
    dynamics = smile_dynamics(synth_config(micro), "A")
    raiser = dynamics.cheek_raiser
    identity = reference_identity()
    lower = float(chart.eye_margins(np.array([chart.S_EYE]))[2][0])
    st = np.array([[0.33, 0.30], [-0.33, 0.30], [chart.S_EYE, lower - 0.002]])
    for is_d, share in ((True, 1.0), (False, duchenne["non_duchenne_share"])):
        au6 = dynamics.mean_gain(is_d) * 0.8
        moved = face.surface(identity, st, face.Expression(au6=au6, cheek_raiser=raiser))
        d = moved - face.surface(identity, st)
        got = [d[:2, 1].mean(), d[:2, 2].mean(), d[2, 1]]
        want = [share * duchenne[k] for k in ("cheek_up_mm", "cheek_forward_mm", "lower_lid_up_mm")]
        assert got == pytest.approx(want, rel=0.1, abs=0.02)
    apex = np.array(raiser.coefficients()) * dynamics.mean_gain(True) * 0.8
    assert face.au6_motion(tuple(apex)) == pytest.approx(
        [duchenne[k] for k in ("cheek_up_mm", "cheek_forward_mm", "lower_lid_up_mm")], abs=2e-3
    )


def test_every_scale_plays_the_same_smiles_but_for_their_au6(micro) -> None:
    tracks = {}
    for scale in (0.0, 1.0, 2.0):
        config = copy.deepcopy(micro)
        config["synth"]["duchenne"]["scale"] = scale
        seq = planned_sequence(synth_config(config), "psych", "A_D_closed_01")
        tracks[scale] = expression_track(
            synth_config(config), sequence_scenario(synth_config(config), seq)
        )
    for scale in (1.0, 2.0):
        assert np.array_equal(tracks[scale].au12, tracks[0.0].au12)
        assert np.array_equal(tracks[scale].au45, tracks[0.0].au45)
        assert np.array_equal(tracks[scale].rotation, tracks[0.0].rotation)
    peak = {s: t.au6.max() for s, t in tracks.items()}
    assert peak[0.0] < peak[1.0] < peak[2.0] < 1.0


def test_workflow_generates_the_data_root_and_figure(repo, tmp_path) -> None:
    configfile = tmp_path / "micro.yaml"
    configfile.write_text(yaml.safe_dump({"preset": "micro", "presets": {"micro": MICRO}}))
    run = run_paths(resolve_config(micro_raw(), "micro"), default_values())
    targets = ["synth_all", str(run.results / "figures" / "fig3_12_synthetic_smiles.png")]
    result = subprocess.run(
        [
            "snakemake",
            "--snakefile",
            str(repo / "Snakefile"),
            "--directory",
            str(tmp_path),
            "--configfile",
            str(repo / "config" / "config.yaml"),
            str(configfile),
            "--cores",
            "2",
            *targets,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    root = tmp_path / "data" / "synthetic" / "micro"
    manifest = read_manifest(root)
    assert (
        manifest.to_dict()
        == plan_manifest(synth_config(resolve_config(micro_raw(), "micro"))).to_dict()
    )
    for seq in manifest.sequences:
        assert len(list((root / seq.path).glob("*.obj"))) == seq.n_frames
    labels = pd.read_csv(root / "psych" / "labels.csv")
    assert sorted(labels["sequence"]) == ["A_D_closed_01", "A_ND_closed_01", "C_D_open_01"]
    eaf = read_eaf(root / "convo" / "AB_1" / "AB_1_C1.eaf")
    assert "Smile" in eaf.tiers and "Frontchannel" in eaf.tiers
    figure = pd.read_csv(tmp_path / run.results / "figures" / "fig3_12_synthetic_smiles.csv")
    assert figure["smile_type"].tolist() == ["D_closed", "ND_closed"]
    assert (tmp_path / run.logs / "synth_psych_sequence" / "A_D_closed_01.log").is_file()
    assert run.name == "synthetic-micro-seed0"  # a preset of its own: a run folder of its own


def test_cli_synth(tmp_path, capsys) -> None:
    configfile = tmp_path / "config.yaml"
    raw = micro_raw()
    raw["presets"]["micro"]["synth"]["psych_validated"] = {"A": [1, 0, 0, 0], "B": [0] * 4}
    raw["presets"]["micro"]["synth"]["conversations"] = 0
    configfile.write_text(yaml.safe_dump(raw))
    out = tmp_path / "root"
    assert (
        main(
            [
                "synth",
                "--configfile",
                str(configfile),
                "--preset",
                "micro",
                "--seed",
                "3",
                "--out",
                str(out),
                "--jobs",
                "1",
            ]
        )
        == 0
    )
    manifest = read_manifest(out)
    assert manifest.generator["seed"] == 3
    assert [s.sequence for s in manifest.sequences] == ["A_D_closed_01"]
    assert (out / "annotations" / "psych" / "A_D_closed_01.csv").is_file()
    assert "1 sequences" in capsys.readouterr().out
