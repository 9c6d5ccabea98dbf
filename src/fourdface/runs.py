"""Run folders: where a run's data, work tree, results and logs live, so that no run
overwrites another.

A *run* is one resolved configuration (:func:`fourdface.config.resolve_config`). Its
folders follow from what it would compute, compared with the configuration file's own
values for the same preset (the *defaults*, ``config/config.yaml``):

- the **default run** (synthetic data, the file's preset and seed, nothing else changed)
  keeps the top-level folders: ``data/synthetic/<preset>``, ``work/<preset>``,
  ``results``, ``logs/<preset>``;
- **every other run** (another preset or seed, any override that changes outputs, or a
  real ``data_root``) lives in ``runs/<name>/`` with ``work/``, ``results/``, ``logs/``
  and ``run.yaml`` (the changed values and the whole configuration). ``<name>`` is
  ``<data>-<preset>-seed<seed>``, where ``<data>`` is ``synthetic`` or the manifest's
  ``name`` (else the data root folder's), followed by ``-<hash>`` (8 hex digits of the
  changed values and the data root's absolute path) when anything other than the preset
  and the seed differs from the defaults, as it always does for a real data root.
- Synthetic data depend on the generator's configuration alone (the ``synth`` section and
  the seed): ``data/synthetic/<preset>`` where it is the preset's own, else
  ``data/synthetic/<preset>-seed<seed>``, with ``-<hash>`` where the ``synth`` section
  differs too. Runs that differ only downstream of the generator share its data.

Keys that do not change any output (:data:`NEUTRAL_KEYS`) take no part. The folders of a
configuration are :func:`fourdface.config.run_paths`'s (it resolves the defaults at the
run's preset); this module holds what it compares with and where runs are recorded.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from fourdface.errors import FourDFaceError

#: Configuration keys that name folders or hold other presets: they change no output.
NEUTRAL_KEYS = frozenset({"presets", "work_dir", "results_dir", "runs_dir"})
#: Keys named in a run's folder name rather than in its hash.
NAMED_KEYS = frozenset({"preset", "seed"})


@dataclass(frozen=True)
class RunPaths:
    """The folders of one run (paths relative to the working directory where the
    configuration gives relative ones).

    ``name`` is ``None`` for the default run; ``changed`` maps each dotted configuration
    key whose value differs from the defaults to its value in this run.
    """

    name: str | None
    data: Path
    work: Path
    results: Path
    logs: Path
    changed: Mapping[str, Any] = field(default_factory=dict)

    @property
    def is_default(self) -> bool:
        """Whether this is the default run (top-level folders)."""
        return self.name is None

    @property
    def root(self) -> Path | None:
        """``runs/<name>``, the folder of a run other than the default one."""
        return None if self.name is None else self.results.parent

    @property
    def record(self) -> Path | None:
        """``runs/<name>/run.yaml`` (none for the default run)."""
        return None if self.root is None else self.root / "run.yaml"


def flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted keys of every leaf of a nested mapping (lists are leaves)."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            out.update(flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def changed_values(config: Mapping[str, Any], defaults: Mapping[str, Any]) -> dict[str, Any]:
    """The dotted keys of ``config`` whose values differ from ``defaults`` (a key that only
    ``defaults`` has maps to ``None``), leaving out :data:`NEUTRAL_KEYS`."""
    mine = {k: v for k, v in config.items() if k not in NEUTRAL_KEYS}
    theirs = {k: v for k, v in defaults.items() if k not in NEUTRAL_KEYS}
    a, b = flatten(mine), flatten(theirs)
    return {k: a.get(k) for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}


def digest(values: Mapping[str, Any]) -> str:
    """8 hex digits of a mapping's canonical JSON."""
    text = json.dumps(dict(values), sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def slug(text: str) -> str:
    """``text`` as a folder-name part: runs of other characters than letters, digits,
    ``.``, ``_`` and ``-`` become ``-``."""
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-.") or "data"


def data_name(data_root: str | Path) -> str:
    """A real data root's name: its manifest's ``name``, else its folder's name."""
    root = Path(data_root)
    try:
        name = (yaml.safe_load((root / "manifest.yaml").read_text()) or {}).get("name")
    except (OSError, yaml.YAMLError, AttributeError):
        name = None
    return slug(str(name or root.resolve().name))


def read_run_record(record: str | Path) -> dict[str, Any]:
    """A run's ``run.yaml`` (:func:`write_run_record`): ``run``, ``changed`` and
    ``config``; an empty file reads as ``{}``.

    Raises
    ------
    FourDFaceError
        The file cannot be read or is not a YAML mapping.
    """
    record = Path(record)
    try:
        data = yaml.safe_load(record.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise FourDFaceError(f"{record}: cannot read the run record ({exc})") from exc
    if not isinstance(data, dict):
        raise FourDFaceError(f"{record}: the run record is not a mapping")
    return data


def write_run_record(paths: RunPaths, config: Mapping[str, Any]) -> Path | None:
    """Write ``runs/<name>/run.yaml`` (what differs from the defaults, then the whole
    configuration without ``presets``) where its content changed; none for the default
    run. Returns its path."""
    if paths.record is None:
        return None
    whole = {k: v for k, v in config.items() if k != "presets"}
    text = yaml.safe_dump(
        {"run": paths.name, "changed": dict(paths.changed), "config": whole}, sort_keys=False
    )
    if not paths.record.is_file() or paths.record.read_text() != text:
        paths.record.parent.mkdir(parents=True, exist_ok=True)
        paths.record.write_text(text)
    return paths.record
