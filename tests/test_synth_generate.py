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
from fourdface.config import default_values, resolve_config
from fourdface.io.elan import read_eaf
from fourdface.io.landmarks import inter_ocular_distance, read_landmark_track
from fourdface.io.manifest import read_manifest
from fourdface.io.obj import read_obj
from fourdface.runs import run_paths
from fourdface.synth import face
from fourdface.synth.generate import (
    annotate,
    expression_track,
    generate_sequence,
    planned_sequence,
    sequence_scenario,
)
from fourdface.synth.plan import plan_manifest, stream


@pytest.fixture(scope="module")
def micro() -> dict:
    return resolve_config(micro_raw(), "micro")


@pytest.fixture(scope="module")
def psych_a(micro, tmp_path_factory) -> Path:
    """One generated psych sequence (subject A's Duchenne smile), with truth."""
    out = tmp_path_factory.mktemp("psych")
    generate_sequence(
        micro, "psych", "A_D_closed_01", out / "frames", out / "annotation.csv", out / "truth"
    )
    return out


def test_same_seed_gives_byte_identical_files(micro, psych_a, tmp_path) -> None:
    generate_sequence(
        micro,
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
    seq = planned_sequence(micro, "psych", "A_D_closed_01")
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
        identity = face.identity_for("A", micro["seed"])
        expression = expression_track(micro, sequence_scenario(micro, seq)).at(k)
        true_xyz = face.surface(identity, canonical[skin], expression)
        error = np.linalg.norm(true_xyz - mesh.vertices[skin], axis=1)
        assert np.median(error) < 3 * micro["synth"]["noise_mm"]
    annotated, annotated_points, _ = read_landmark_track(psych_a / "annotation.csv")
    assert annotated.tolist() == [seq.annotated_frame]
    error = np.linalg.norm(annotated_points[0] - points[seq.annotated_frame], axis=1)
    assert 0 < error.mean() < 0.1 * inter_ocular_distance(points[seq.annotated_frame])


def test_annotator_noise_has_the_configured_size(micro) -> None:
    identity = face.identity_for("B", 0)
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


@pytest.mark.parametrize("difference", [True, False])
def test_au6_control_switch(micro, difference: bool) -> None:
    config = copy.deepcopy(micro)
    config["synth"]["au6_difference"] = difference
    ratio = {True: [], False: []}
    for seed in range(12):
        config["seed"] = seed
        for name in ("A_D_closed_01", "A_ND_closed_01"):
            seq = planned_sequence(config, "psych", name)
            track = expression_track(config, sequence_scenario(config, seq))
            ratio[name.startswith("A_D_")].append(track.au6.max() / track.au12.max())
    gap = np.mean(ratio[True]) - np.mean(ratio[False])
    if difference:
        assert gap > 0.3  # Duchenne smiles carry AU6 (thesis 3.4)
    else:
        assert abs(gap) < 0.2  # the control: AU6 carries no class information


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
    assert manifest.to_dict() == plan_manifest(resolve_config(micro_raw(), "micro")).to_dict()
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
