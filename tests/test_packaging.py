"""The install files agree with each other and with the README."""

from __future__ import annotations

import re
import tomllib

import yaml


def _names(requirements: list[str]) -> set[str]:
    return {re.split(r"[<>=!~ \[]", r, maxsplit=1)[0].lower() for r in requirements}


def test_environment_yml_mirrors_pyproject(repo) -> None:
    project = tomllib.loads((repo / "pyproject.toml").read_text())["project"]
    wanted = _names(project["dependencies"]) | _names(project["optional-dependencies"]["test"])
    env = yaml.safe_load((repo / "environment.yml").read_text())
    conda = [d for d in env["dependencies"] if isinstance(d, str)]
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    have = (_names(conda) | _names(pip)) - {"python", "pip"}
    assert have == wanted


def test_readme_starts_with_the_two_commands(repo) -> None:
    lines = (repo / "README.md").read_text().splitlines()
    head = "\n".join(lines[:20])
    assert "pip install -e . && snakemake --cores 2 results/exp1_classification.csv" in head
    assert TEST_COMMAND in head


def test_ci_runs_exactly_the_readme_test_command(repo) -> None:
    ci = (repo / ".ci" / "run").read_text()
    assert TEST_COMMAND in ci


TEST_COMMAND = 'pip install -e ".[test]" && python -m pytest'
