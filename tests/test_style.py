"""Code style: the ruff linter and formatter are clean on the whole repository, and the
package's import graph is layered: no import cycle between its modules, no stage
importing another stage, no domain package importing the stages, the layout or the
configuration (a static check over ``src/fourdface``, imports inside functions included)."""

from __future__ import annotations

import ast
import shutil
import subprocess
from pathlib import Path

import pytest


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]])
def test_ruff(repo, args: list[str]) -> None:
    ruff = shutil.which("ruff")
    assert ruff is not None, "ruff is a test dependency: pip install -e '.[test]'"
    result = subprocess.run([ruff, *args], cwd=repo, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


# --------------------------------------------------------------- the import graph
SRC = Path(__file__).resolve().parents[1] / "src"
DOMAIN = ("register", "track", "model", "experiments", "synth", "mesh", "utm", "render", "figures")
"""The packages that take and return arrays and typed objects: they import no stage, no
work-tree layout and no configuration (``landmarks`` is the landmarking tool, with its
server, and not among them)."""
WORKFLOW = ("fourdface.stages", "fourdface.layout", "fourdface.config")


def _module_names() -> dict[str, Path]:
    """Dotted name -> file of every module of the package."""
    out = {}
    for path in (SRC / "fourdface").rglob("*.py"):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The fourdface modules ``name`` imports, at module level or inside functions
    (``from a.b import c`` counts as ``a.b.c`` when that is a module, else ``a.b``)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            targets = [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target.startswith("fourdface") and target != name:
                found.add(target)
    return found


@pytest.fixture(scope="module")
def import_graph() -> dict[str, set[str]]:
    modules = _module_names()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` (its modules in order, the first again at the end)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_no_import_cycle(import_graph) -> None:
    cycle = _cycle(import_graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_cycle_check_finds_a_circle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycle(graph) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_stages_import_no_stage(import_graph) -> None:
    wrong = [
        f"{name} imports {target}"
        for name, targets in import_graph.items()
        if name.startswith("fourdface.stages.")
        for target in targets
        if target.startswith("fourdface.stages")
    ]
    assert not wrong, "readers and writers of workflow files belong in fourdface.io: " + str(wrong)


def test_domain_packages_import_no_stage_layout_or_config(import_graph) -> None:
    wrong = [
        f"{name} imports {target}"
        for name, targets in import_graph.items()
        if name.split(".")[1:2] and name.split(".")[1] in DOMAIN
        for target in targets
        if any(target == w or target.startswith(w + ".") for w in WORKFLOW)
    ]
    assert not wrong, wrong
