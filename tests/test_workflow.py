"""The Snakemake workflow: lint-clean, and it plans a job graph for every preset."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from check_roots import make_root
from synthetic_config import micro_raw
from tiny_run import run_folder

from fourdface.config import load_config, resolve_config, synth_config
from fourdface.io.check import check_data_root, format_report
from fourdface.io.landmarks import read_landmark_track, write_landmark_track
from fourdface.io.manifest import chunks
from fourdface.io.obj import read_obj, write_obj
from fourdface.stages.synth import synth_frame
from fourdface.synth import face, plan_manifest
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for


def snakemake(repo, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["snakemake", *args], cwd=repo, capture_output=True, text=True, timeout=300
    )


def dry_run(repo, workdir, target: str, **config: str) -> subprocess.CompletedProcess:
    """A dry run in an empty working directory, so no earlier output shortens the plan."""
    pairs = [f"{k}={v}" for k, v in config.items()]
    return snakemake(
        repo,
        "--snakefile",
        str(repo / "Snakefile"),
        "--directory",
        str(workdir),
        "--configfile",
        str(repo / "config" / "config.yaml"),
        "-n",
        "--quiet=rules",
        target,
        "--config",
        *pairs,
    )


def job_counts(stdout: str) -> dict[str, int]:
    """The "Job stats" table of a dry run, as {rule: count}."""
    rows = (line.split() for line in stdout.splitlines())
    return {r[0]: int(r[1]) for r in rows if len(r) == 2 and r[1].isdigit()}


def test_lint_clean(repo) -> None:
    result = snakemake(repo, "--lint")
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "Congratulations, your workflow is in a good condition!" in output


@pytest.mark.parametrize("preset", ["tiny", "default", "thesis"])
def test_dry_run_plans_experiment1(repo, tmp_path, preset: str) -> None:
    # the default run's table is where the README says; every run's is rule experiment1's
    target = "results/exp1_classification.csv" if preset == "default" else "experiment1"
    result = dry_run(repo, tmp_path, target, preset=preset)
    assert result.returncode == 0, result.stdout + result.stderr
    config = load_config(preset=preset)
    manifest = plan_manifest(synth_config(config))
    n_chunks = sum(len(chunks(s.n_frames, config["chunk_frames"])) for s in manifest.sequences)
    counts = job_counts(result.stdout)
    assert counts["clean_chunk"] == counts["register_chunk"] == n_chunks
    # registered through the dense map from each annotated frame, no frame needs a track
    tracked = len(manifest.sequences) if config["register"]["method"] == "tps" else 0
    assert counts.get("track_sequence", 0) == tracked
    # one AAM per target subject and data set, from the other subjects' frames (7.3)
    n_targets = sum(len({s.subject for s in manifest.select(d)}) for d in ("psych", "convo"))
    assert counts["aam"] == n_targets
    assert counts["experiment1"] == 1


def test_bad_config_stops_the_workflow_naming_the_key(repo) -> None:
    result = snakemake(repo, "-n", "--config", "chunk_frames=0")
    assert result.returncode != 0
    assert "chunk_frames: 0 is less than the minimum of 1" in result.stdout + result.stderr


def test_real_data_root_is_planned_from_its_manifest(repo, tmp_path) -> None:
    root = tmp_path / "captures"
    root.mkdir()
    (root / "manifest.yaml").write_text(
        "format: fourdface-manifest/1\nfps: 60\nsubjects: [A, B]\nsequences:\n"
        "  - {dataset: psych, sequence: A_01, subject: A, n_frames: 330, path: psych/A_01}\n"
        "  - {dataset: psych, sequence: B_01, subject: B, n_frames: 70, path: psych/B_01}\n"
    )
    run = run_folder("default", {"data_root": str(root)})
    assert run.name.startswith("captures-default-seed0-")
    target = str(run.work / "clean/psych/A_01/qc.csv")
    result = dry_run(repo, tmp_path, target, data_root=str(root))
    assert result.returncode != 0  # the planning check: no frames yet
    assert "captures/psych/A_01: frame folder of sequence psych/A_01 not found" in result.stderr
    for name, n in (("A_01", 330), ("B_01", 70)):
        (root / "psych" / name).mkdir(parents=True)
        for k in range(n):
            (root / "psych" / name / f"{name}_{k:04d}.obj").write_text("v 0 0 0\n")
    (root / "psych" / "labels.csv").write_text(
        "subject,sequence,smile_type,duchenne,open_mouth,validated\n"
        "A,A_01,D_closed,True,False,True\nB,B_01,ND_open,False,True,True\n"
    )
    result = dry_run(repo, tmp_path, target, data_root=str(root))
    assert result.returncode == 0, result.stdout + result.stderr
    # 330 frames in chunks of the default preset's 300 frames
    assert job_counts(result.stdout) == {"clean_chunk": 2, "clean_qc": 1, "total": 3}


def _root_in_metres(root: Path) -> np.ndarray:
    """A data root in metres: one psych sequence of one synthetic frame and its annotation
    (frame 0), both stored in metres; returns the frame's vertices in mm."""
    config = resolve_config(micro_raw(), "micro")
    seq = plan_manifest(synth_config(config)).get("psych", "A_D_closed_01")
    identity = identity_for(seq.subject, config["seed"])
    track = expression_track(synth_config(config), sequence_scenario(synth_config(config), seq))
    folder = root / "psych" / "A_01"
    folder.mkdir(parents=True)
    synth_frame(synth_config(config), seq, identity, track.at(0), 0, folder, folder)
    mesh = read_obj(folder / "frame_00000.obj")
    mm = mesh.vertices.copy()
    mesh.vertices = mm / 1000.0
    write_obj(mesh, folder / "frame_00000.obj")
    for extra in folder.glob("*.npz"):  # the generator's truth, not part of a capture
        extra.unlink()
    annotation = root / "annotations" / "psych" / "A_01.csv"
    annotation.parent.mkdir(parents=True)
    write_landmark_track(annotation, [0], face.landmarks(identity)[None] / 1000.0)
    (root / "psych" / "labels.csv").write_text(
        "subject,sequence,smile_type,duchenne,open_mouth,validated\nA,A_01,D_closed,True,False,True\n"
    )
    (root / "manifest.yaml").write_text(
        "format: fourdface-manifest/1\nfps: 60\nunits: m\nsubjects: [A]\nsequences:\n"
        "  - {dataset: psych, sequence: A_01, subject: A, n_frames: 1, path: psych/A_01}\n"
    )
    return mm


def test_a_data_root_in_metres_is_read_in_mm(repo, tmp_path) -> None:
    """`units: m`: the registration mask's plan, run up to its cleaning and the rule that
    imports the annotation: the cleaned frame and the imported annotation are in mm."""
    root = tmp_path / "captures"
    mm = _root_in_metres(root)
    run = snakemake(
        repo,
        *("--snakefile", str(repo / "Snakefile"), "--directory", str(tmp_path)),
        *("--configfile", str(repo / "config" / "config.yaml"), "--cores", "1"),
        *("registration_mask", "--config", f"data_root={root}"),
        *("--until", "clean_chunk", "import_annotation"),
    )
    assert run.returncode == 0, run.stdout + run.stderr
    counts = job_counts(run.stdout + run.stderr)
    assert counts["import_annotation"] == 1 and counts["clean_chunk"] == 1
    (imported,) = tmp_path.glob("**/imported/annotations/psych/A_01.csv")
    (cleaned,) = tmp_path.glob("**/clean/psych/A_01/0000/frame_00000.obj")
    _, points, _ = read_landmark_track(imported)
    identity = identity_for("A", resolve_config(micro_raw(), "micro")["seed"])
    np.testing.assert_allclose(points[0], face.landmarks(identity), rtol=1e-9)
    vertices = read_obj(cleaned, load_texture=False).vertices
    assert np.abs(vertices).max() > 50  # mm, not m
    assert {tuple(v) for v in np.round(vertices, 6)} <= {tuple(v) for v in np.round(mm, 6)}


def test_planning_check_stops_with_every_problem(repo, tmp_path) -> None:
    root = make_root(tmp_path / "rig")
    (root / "psych" / "labels.csv").unlink()
    (root / "convo" / "Ap-07_1" / "Ap-07_1_C2.eaf").unlink()
    (root / "psych" / "A_D_closed_01" / "Take2_0003.obj").write_text("v 0 0 0\n")
    problems = check_data_root(root)
    assert len(problems) == 4  # the stray also breaks its folder's frame count
    result = dry_run(repo, tmp_path / "run", "all", data_root=str(root))
    assert result.returncode == 1
    # the same report as `fourdface manifest --check`, and nothing like a crash
    assert format_report(problems, root, None) + "\n" in result.stderr
    assert "4 problems; fix them before running the workflow" in result.stderr
    for crash in ("Traceback", "Exception", "Error", 'File "'):
        assert crash not in result.stdout + result.stderr
