"""The workflow on a real SLURM cluster through `--profile workflow/profiles/slurm`.

Runs the ``tiny`` preset's cleaning-to-experiment-1 path through the SLURM profile on the
local single-node Slurm that ``.ci/slurm/`` installs, configures and starts (CI does,
before the test command), beside the local run of the end-to-end test (``tiny_run``,
``--cores 2``). The raw synthetic data of the local run is copied into the SLURM run, so
both clean the same captures; everything downstream runs as SLURM jobs, under a copy of the
profile whose account placeholder is set. The test checks the
snakemake log shows every job submitted with sbatch and tracked to completion, that Slurm itself
reports those jobs COMPLETED, and that every output file equals the local run's (tables
without their timing columns, cleaned OBJ/MTL byte for byte, texture maps pixel for
pixel, arrays value for value).

Skips, with a one-line reason, where ``sbatch`` is not on PATH or no Slurm node is up.
Without Slurm: the profile's account placeholder stops a dry run at planning.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from tiny_run import REPO, SNAKEMAKE, TINY, snakemake, workdir

from fourdface.io.texture import read_texture

# What the cluster builds: the main job (experiment 1) from the raw captures.
TARGETS = [str(TINY.results / "exp1_classification.csv")]
# Outputs compared between the runs: these folders of each working directory.
COMPARED = (TINY.work, TINY.results)
# Table columns that hold timings (seconds) rather than results.
TIMING_COLUMN = re.compile(r"(^|_)(s|seconds|time)$")
# Slurm states of a node that accepts jobs.
UP = {"idle", "mixed", "allocated", "completing"}
PROFILE = REPO / "workflow" / "profiles" / "slurm"
# The profile's account until a user sets theirs (workflow/Snakefile refuses it).
PLACEHOLDER = "SET-YOUR-ACCOUNT"


def _profile_with_account(folder: Path, account: str) -> Path:
    """A copy of the SLURM profile in ``folder`` with ``account`` for its placeholder."""
    text = (PROFILE / "config.yaml").read_text()
    assert f'slurm_account: "{PLACEHOLDER}"' in text
    folder.mkdir()
    (folder / "config.yaml").write_text(text.replace(PLACEHOLDER, account))
    return folder


def _node_states() -> set[str]:
    """States of the cluster's nodes as `sinfo` reports them (empty when it cannot)."""
    try:
        out = subprocess.run(
            ["sinfo", "--noheader", "--format=%T"],
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.TimeoutExpired):
        return set()
    if out.returncode != 0:
        return set()
    return {s.strip().rstrip("*~#") for s in out.stdout.split() if s.strip()}


@pytest.fixture(scope="session")
def slurm_up() -> None:
    """Skip unless a Slurm with a node that accepts jobs answers here (session scope, so
    that it is set up, and skips, before the session's ``tiny_run``)."""
    if shutil.which("sbatch") is None:
        pytest.skip("sbatch not on PATH: no Slurm here (.ci/slurm/ provisions one)")
    if not _node_states() & UP:
        pytest.skip("Slurm not up: no idle node in sinfo (start it: .ci/slurm/start.sh)")


def _outputs(workdir: Path) -> dict[str, Path]:
    """Every file under the compared folders, by path relative to `workdir`."""
    return {
        str(p.relative_to(workdir)): p
        for folder in COMPARED
        if (workdir / folder).is_dir()
        for p in sorted((workdir / folder).rglob("*"))
        if p.is_file()
    }


def _differences(local: Path, cluster: Path) -> str | None:
    """Why two output files differ (None when they are equal)."""
    suffix = local.suffix.lower()
    if suffix == ".csv":
        a, b = pd.read_csv(local), pd.read_csv(cluster)
        if list(a.columns) != list(b.columns):
            return f"columns {list(a.columns)} != {list(b.columns)}"
        kept = [c for c in a.columns if not TIMING_COLUMN.search(c)]
        try:
            pd.testing.assert_frame_equal(a[kept], b[kept])
        except AssertionError as error:
            return str(error)
        return None
    if suffix == ".png":
        return (
            None if np.array_equal(read_texture(local), read_texture(cluster)) else "pixels differ"
        )
    if suffix == ".npz":
        with np.load(local) as a, np.load(cluster) as b:
            if sorted(a.files) != sorted(b.files):
                return f"arrays {sorted(a.files)} != {sorted(b.files)}"
            bad = [k for k in a.files if not np.array_equal(a[k], b[k])]
        return f"arrays {bad} differ" if bad else None
    return None if local.read_bytes() == cluster.read_bytes() else "bytes differ"


def _slurm_states(job_ids: list[str]) -> dict[str, str]:
    """{job id: state} of finished and running jobs, as squeue (MinJobAge) reports them."""
    out = subprocess.run(
        ["squeue", "--states=all", "--noheader", "--format=%i|%T", "--jobs", ",".join(job_ids)],
        capture_output=True,
        text=True,
        timeout=20,
        check=True,
    )
    return dict(line.split("|", 1) for line in out.stdout.split())


@pytest.mark.slow
def test_slurm_run_equals_local_run(slurm_up, tiny_run: Path, tmp_path: Path) -> None:
    local_outputs = _outputs(tiny_run)
    assert set(TARGETS) <= set(local_outputs), "the local run made no target"

    cluster = workdir(tmp_path / "slurm")
    shutil.copytree(tiny_run / "data", cluster / "data")  # copy2: the mtimes stay
    log = snakemake(
        cluster,
        TARGETS,
        "--profile",
        # The local Slurm keeps no accounts (no slurmdbd): any name passes.
        str(_profile_with_account(tmp_path / "profile", "fourdface")),
        # Group jobs no wider than the one local node (profile: 4 CPUs); a wider one
        # would wait in the queue for ever (PartitionConfig).
        "--cores",
        str(os.cpu_count() or 1),
        # First status query 2 s after submission (profile: 20 s) for a quick test.
        "--slurm-init-seconds-before-status-checks",
        "2",
    )

    # Every job went through sbatch and was seen to finish.
    planned = int(re.search(r"^total\s+(\d+)$", log, re.MULTILINE).group(1))
    submitted = re.findall(r"has been submitted with SLURM jobid (\d+)", log)
    finished = re.findall(r"^Finished jobid: \S+", log, re.MULTILINE)
    assert submitted, f"no job was submitted with sbatch:\n{log[-4000:]}"
    assert len(finished) == planned, f"{len(finished)} of {planned} jobs tracked to completion"
    assert f"{planned} of {planned} steps (100%) done" in log
    assert "localrule" not in log, "a job ran on the submitting machine, not on the cluster"
    assert len(submitted) < planned, "the profile's groups packed no jobs together"
    states = _slurm_states(submitted)
    assert states == dict.fromkeys(submitted, "COMPLETED"), states

    # The cluster made the local run's outputs (which also hold the other experiments'),
    # with the same contents.
    cluster_outputs = _outputs(cluster)
    assert set(cluster_outputs) <= set(local_outputs)
    differing = {
        name: why
        for name, path in cluster_outputs.items()
        if (why := _differences(local_outputs[name], path)) is not None
    }
    assert not differing, differing


def test_account_placeholder_stops_planning(tmp_path: Path) -> None:
    run = subprocess.run(
        [*SNAKEMAKE, "--snakefile", str(REPO / "Snakefile"), "-n", "--profile", str(PROFILE)],
        cwd=workdir(tmp_path / "run"),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode != 0
    message = [line for line in run.stderr.splitlines() if PLACEHOLDER in line]
    assert len(message) == 1, run.stdout + run.stderr
    assert "slurm_account" in message[0]
    assert "workflow/profiles/slurm/config.yaml" in message[0]
    assert "Traceback" not in run.stderr
