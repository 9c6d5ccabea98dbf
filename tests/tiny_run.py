"""Running the workflow on the `tiny` preset in an empty working directory (for the
end-to-end and SLURM tests)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from fourdface.config import default_values, load_config, run_paths
from fourdface.runs import RunPaths

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def run_folder(preset: str = "tiny", overrides: dict | None = None) -> RunPaths:
    """The folders of a run of the repository's configuration (fourdface.runs)."""
    return run_paths(load_config(preset=preset, overrides=overrides), default_values())


TINY = run_folder("tiny")
# Every table of chapter 7 (experiments 1-4, Table 7.1, the stimulus design), the
# tracking evaluation, and every thesis figure with the contact sheet (rule `figures`).
TINY_TARGETS = [
    *(
        str(TINY.results / name)
        for name in (
            "eval/tracking_psych_summary.csv",
            "exp1_classification.csv",
            "exp1_confusion.csv",
            "tables/table7_1_sequences.csv",
            "exp2_amplitude_summary.csv",
            "exp3_predicted_classification.csv",
            "exp4_predicted_similarity.csv",
            "stimuli/study_design.csv",
        )
    ),
    "figures",
]
RUN_TIMEOUT_S = 2400  # the figures target adds about half the work of the tables


def workdir(path: Path) -> Path:
    """An empty working directory that reads the checkout's configuration."""
    path.mkdir()
    (path / "config").symlink_to(REPO / "config", target_is_directory=True)
    return path


def report(workdir: Path, targets: list[str], path: Path) -> str:
    """The HTML report (``snakemake --report``) of ``targets``' outputs in ``workdir``."""
    snakemake(workdir, targets, "--report", str(path))
    return path.read_text()


def snakemake(workdir: Path, targets: list[str], *args: str, preset: str = "tiny") -> str:
    """Run snakemake on ``targets`` in ``workdir``; its output, asserted successful."""
    cmd = [
        *SNAKEMAKE,
        "--snakefile",
        str(REPO / "Snakefile"),
        "--directory",
        str(workdir),
        *args,
        "--config",
        f"preset={preset}",
        "--",
        *targets,
    ]
    run = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=RUN_TIMEOUT_S)
    log = run.stdout + run.stderr
    (workdir / "snakemake.out").write_text(log)
    assert run.returncode == 0, f"{' '.join(cmd)} failed:\n{log[-6000:]}"
    return log
