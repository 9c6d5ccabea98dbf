"""A study folder's files (issue #25): the package's study template (``index.html`` with
the library tags, ``experiment.js``, ``study.css``, ``package.json``), ``study.js`` (the
trials, :func:`write_study_script`), and jsPsych and its plugins: installed from the npm
registry at the versions the template's ``package.json`` pins, copied with their
licences into the folder's ``lib/``, or, without ``npm``, loaded from the unpkg CDN."""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
from importlib import resources
from pathlib import Path

from fourdface.errors import FourDFaceError

log = logging.getLogger(__name__)

PathLike = str | Path

TEMPLATE_FILES = ("index.html", "experiment.js", "study.css", "package.json")
"""The template's files a study folder gets."""
LIBRARIES_MARK = "<!-- fourdface:libraries -->"
"""Where ``index.html`` gets the tags that load jsPsych and its plugins."""


def template_dir() -> Path:
    """The package's study template (``fourdface/study_template``)."""
    return Path(str(resources.files("fourdface") / "study_template"))


def write_template(out_dir: PathLike, tags: list[str]) -> None:
    """Copy :data:`TEMPLATE_FILES` into ``out_dir``, ``tags`` (:func:`copy_libraries` or
    :func:`cdn_tags`) in ``index.html`` at :data:`LIBRARIES_MARK`."""
    template = template_dir()
    for name in TEMPLATE_FILES:
        text = (template / name).read_text()
        if name == "index.html":
            text = text.replace(LIBRARIES_MARK, "\n    ".join(tags))
        (Path(out_dir) / name).write_text(text)


def write_study_script(out_dir: PathLike, dataset: str, definition: dict) -> Path:
    """Write ``study.js``: ``window.FOURDFACE_STUDY``, the trials of every group of the
    ``dataset`` study (:func:`fourdface.stages.study.study_definition`); returns it."""
    path = Path(out_dir) / "study.js"
    path.write_text(
        "// Written by fourdface (stages/study.py): the trials of every group of the "
        f"{dataset} study.\nwindow.FOURDFACE_STUDY = {json.dumps(definition, indent=1)};\n"
    )
    return path


def pinned_packages() -> dict[str, str]:
    """``package -> version`` of the template's ``package.json``."""
    spec = json.loads((template_dir() / "package.json").read_text())
    return dict(spec["dependencies"])


def install_libraries(cache: PathLike, npm: str | None = None) -> Path | None:
    """Install the template's pinned packages from the npm registry into ``cache``.

    Returns
    -------
    pathlib.Path or None
        ``cache/node_modules``; ``None`` (with one log line) where there is no ``npm``.
        An installation already there with the pinned versions is reused.

    Raises
    ------
    FourDFaceError
        If npm fails (its last output lines in the message).
    """
    npm = npm or shutil.which("npm")
    cache = Path(cache)
    modules = cache / "node_modules"
    if npm is None:
        log.warning("npm not found: the study loads jsPsych from the unpkg CDN instead")
        return None
    wanted = pinned_packages()
    if all(_installed_version(modules, name) == v for name, v in wanted.items()):
        return modules
    cache.mkdir(parents=True, exist_ok=True)
    shutil.copy2(template_dir() / "package.json", cache / "package.json")
    run = subprocess.run(
        [npm, "install", "--no-audit", "--no-fund", "--ignore-scripts", "--omit=dev"],
        cwd=cache,
        capture_output=True,
        text=True,
        check=False,
    )
    if run.returncode != 0:
        tail = " ".join((run.stdout + run.stderr).strip().splitlines()[-5:])
        raise FourDFaceError(f"npm install in {cache} failed: {tail}")
    for name, version in wanted.items():
        if _installed_version(modules, name) != version:
            raise FourDFaceError(
                f"npm installed {name} {_installed_version(modules, name)}, not {version}"
            )
    return modules


def _installed_version(modules: Path, name: str) -> str | None:
    spec = modules / name / "package.json"
    return json.loads(spec.read_text()).get("version") if spec.is_file() else None


def _licence_files(package: Path) -> list[Path]:
    return sorted(
        p
        for p in package.iterdir()
        if p.is_file() and p.name.lower().startswith(("licen", "copying"))
    )


def copy_libraries(modules: Path, lib: Path) -> list[str]:
    """Copy jsPsych's and each plugin's browser bundle into ``lib/<package>/`` with its
    licence: the package's licence file, or (jsPsych's npm packages ship none) a
    ``LICENSE.txt`` naming the licence, author and homepage their ``package.json``
    declares. The packages the bundles include (jsPsych's dependencies) get theirs too.

    Returns
    -------
    list of str
        The ``<script>``/``<link>`` tags of ``index.html``, paths relative to the folder.
    """
    tags = []
    bundled: set[str] = set()
    for name, version in pinned_packages().items():
        package = modules / name
        target = lib / name.replace("@jspsych/", "")
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(package / "dist" / "index.browser.min.js", target / "index.browser.min.js")
        rel = target.relative_to(lib.parent).as_posix()
        if name == "jspsych":
            shutil.copy2(package / "css" / "jspsych.css", target / "jspsych.css")
            tags.insert(0, f'<link rel="stylesheet" href="{rel}/jspsych.css" />')
            tags.insert(1, f'<script src="{rel}/index.browser.min.js"></script>')
        else:
            tags.append(f'<script src="{rel}/index.browser.min.js"></script>')
        _write_licence(package, target, version)
        spec = json.loads((package / "package.json").read_text())
        bundled.update(spec.get("dependencies", {}))
    for name in sorted(bundled - set(pinned_packages())):
        package = modules / name
        if package.is_dir():
            target = lib / "bundled" / name
            target.mkdir(parents=True, exist_ok=True)
            _write_licence(package, target, _installed_version(modules, name) or "")
    return tags


def _write_licence(package: Path, target: Path, version: str) -> None:
    found = _licence_files(package)
    for path in found:
        shutil.copy2(path, target / path.name)
    if not found:
        spec = json.loads((package / "package.json").read_text())
        author = spec.get("author")
        author = author.get("name") if isinstance(author, dict) else author
        (target / "LICENSE.txt").write_text(
            f"{spec['name']} {version}\n"
            f"Licence: {spec.get('license', 'not declared')} (as declared in the package's "
            "package.json; the npm package ships no licence file)\n"
            f"Author: {author or 'not declared'}\n"
            f"Homepage: {spec.get('homepage', '')}\n"
            f"Repository: {json.dumps(spec.get('repository', ''))}\n"
        )


def cdn_tags() -> list[str]:
    """The ``<script>``/``<link>`` tags that load the pinned versions from unpkg (the
    links of jsPsych's documentation)."""
    packages = pinned_packages()
    base = f"https://unpkg.com/jspsych@{packages['jspsych']}"
    tags = [
        f'<link rel="stylesheet" href="{base}/css/jspsych.css" />',
        f'<script src="{base}"></script>',
    ]
    tags += [
        f'<script src="https://unpkg.com/{n}@{v}"></script>'
        for n, v in packages.items()
        if n != "jspsych"
    ]
    return tags
