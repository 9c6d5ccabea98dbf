"""The Snakemake workflow: lint-clean, and it plans a job graph for every preset."""

from __future__ import annotations

import subprocess

import pytest
from tiny_run import run_folder

from fourdface.config import load_config
from fourdface.io.manifest import chunks
from fourdface.synth import plan_manifest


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
    manifest = plan_manifest(config)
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
    assert result.returncode != 0  # the frames themselves are the input
    assert "captures/psych/A_01" in result.stdout + result.stderr
    (root / "psych" / "A_01").mkdir(parents=True)
    result = dry_run(repo, tmp_path, target, data_root=str(root))
    assert result.returncode == 0, result.stdout + result.stderr
    # 330 frames in chunks of the default preset's 300 frames
    assert job_counts(result.stdout) == {"clean_chunk": 2, "clean_qc": 1, "total": 3}
