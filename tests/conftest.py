"""Shared test fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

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
