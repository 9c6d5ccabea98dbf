"""Code style: the ruff linter and formatter are clean on the whole repository."""

from __future__ import annotations

import shutil
import subprocess

import pytest


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]])
def test_ruff(repo, args: list[str]) -> None:
    ruff = shutil.which("ruff")
    assert ruff is not None, "ruff is a test dependency: pip install -e '.[test]'"
    result = subprocess.run([ruff, *args], cwd=repo, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
