"""Shared test fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest
from tiny_run import TINY_TARGETS, snakemake, workdir

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture
def repo() -> Path:
    """The repository root."""
    return REPO


@pytest.fixture
def meshmonk_face() -> Path:
    """A real face scan (MeshMonk demo face, 10,000 vertices); skips where it is absent."""
    path = SHARED_DATA / "meshmonk" / "DemoFace_10K.obj"
    if not path.is_file():
        pytest.skip(f"real scan not available here ({path} absent)")
    return path


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> Path:
    """The `tiny` preset run locally (2 cores) from synthetic data to every table of
    chapter 7, in an empty working directory; shared by the end-to-end and SLURM tests."""
    path = workdir(tmp_path_factory.mktemp("tiny") / "local")
    snakemake(path, TINY_TARGETS, "--cores", "2")
    return path
