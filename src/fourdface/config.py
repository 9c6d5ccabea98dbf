"""Configuration: presets merged over base values, validated against the JSON schema.

The single source of every parameter is ``config/config.yaml`` (with the thesis value and
section of each in a comment) and its schema ``workflow/schemas/config.schema.yaml``. The
workflow and the ``fourdface`` command both go through :func:`resolve_config`, so a preset
means the same thing everywhere and a bad key or value stops either with a message that
names it.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from fourdface.errors import ConfigError

#: The repository checkout this package was installed from (``pip install -e .``).
REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = REPO_ROOT / "config" / "config.yaml"
SCHEMA_PATH = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"


@cache
def load_schema() -> dict[str, Any]:
    """The configuration schema (JSON Schema 2020-12), read once."""
    if not SCHEMA_PATH.is_file():
        raise ConfigError(
            f"{SCHEMA_PATH}: schema not found; fourdface reads its configuration from the "
            "repository checkout it was installed from (pip install -e .)"
        )
    return yaml.safe_load(SCHEMA_PATH.read_text())


def _relaxed(schema: Any) -> Any:
    """Copy of ``schema`` with every ``required`` list removed (for preset overrides)."""
    if isinstance(schema, dict):
        return {k: _relaxed(v) for k, v in schema.items() if k != "required"}
    if isinstance(schema, list):
        return [_relaxed(v) for v in schema]
    return schema


def _key_path(error: jsonschema.ValidationError, prefix: str) -> str:
    parts = [prefix] if prefix else []
    parts += [str(p) for p in error.absolute_path]
    return ".".join(parts) or "<top level>"


def _message(error: jsonschema.ValidationError) -> str:
    if error.validator == "additionalProperties":
        known = sorted(error.schema.get("properties", {}))
        extra = sorted(set(error.instance) - set(known))
        hint = f"; known keys: {', '.join(known)}" if known else ""
        return f"unknown key(s) {', '.join(map(repr, extra))}{hint}"
    if error.validator == "required":
        return error.message.replace("is a required property", "is missing (required key)")
    return error.message


def _check(instance: Any, schema: dict[str, Any], *, source: str, prefix: str = "") -> None:
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(instance), key=lambda e: list(e.absolute_path))
    if errors:
        lines = [f"{_key_path(e, prefix)}: {_message(e)}" for e in errors]
        raise ConfigError(f"invalid configuration ({source}):\n  " + "\n  ".join(lines))


def deep_merge(
    base: Mapping[str, Any], override: Mapping[str, Any], schema: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Recursively merge ``override`` into a copy of ``base``.

    Sections (objects with named ``properties`` in ``schema``) merge key by key; anything
    else replaces, including tables keyed by data such as the per-subject smile counts
    (``additionalProperties`` objects), so a preset with two subjects has two subjects.
    Without a schema every mapping merges.
    """
    merged = copy.deepcopy(dict(base))
    properties = (schema or {}).get("properties", {})
    for key, value in override.items():
        sub = properties.get(key) if schema is not None else None
        mergeable = schema is None or (sub is not None and "properties" in sub)
        if mergeable and isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = deep_merge(merged[key], value, sub)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def resolve_config(
    raw: Mapping[str, Any], preset: str | None = None, *, source: str = "config"
) -> dict[str, Any]:
    """Validate a raw configuration and merge the chosen preset over its base values.

    Parameters
    ----------
    raw
        The configuration as read from ``config/config.yaml`` (and ``--config`` overrides).
    preset
        Preset name; ``None`` takes ``raw["preset"]`` (``default`` in the shipped file).
    source
        What ``raw`` came from, for error messages.

    Returns
    -------
    dict
        The merged configuration: every key of the schema, ``preset`` set to the preset
        used, ``presets`` kept for reference.

    Raises
    ------
    ConfigError
        Naming each bad key (dotted path) and what is wrong with it.
    """
    schema = load_schema()
    _check(raw, schema, source=source)
    presets = raw["presets"]
    name = preset if preset is not None else raw["preset"]
    if name not in presets:
        raise ConfigError(
            f"invalid configuration ({source}):\n  preset: unknown preset {name!r}; "
            f"available: {', '.join(sorted(presets))}"
        )
    overrides = presets[name]
    forbidden = {"preset", "presets"} & set(overrides)
    if forbidden:
        raise ConfigError(
            f"invalid configuration ({source}):\n  presets.{name}: a preset cannot set "
            f"{', '.join(sorted(forbidden))}"
        )
    _check(overrides, _relaxed(schema), source=source, prefix=f"presets.{name}")
    merged = deep_merge({k: v for k, v in raw.items() if k != "presets"}, overrides, schema)
    merged["preset"] = name
    merged["presets"] = copy.deepcopy(dict(presets))
    _check(merged, schema, source=f"{source}, preset {name!r}")
    return merged


def load_config(
    path: str | Path | None = None,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Read a configuration file, apply ``overrides`` and resolve ``preset``.

    Parameters
    ----------
    path
        YAML file; ``None`` for the repository's ``config/config.yaml``.
    preset
        Preset name, or ``None`` for the file's ``preset`` key.
    overrides
        Values merged over the file before the preset (as ``snakemake --config`` does).
    """
    path = Path(path) if path is not None else DEFAULT_CONFIG
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read configuration ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from exc
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: expected a mapping of configuration keys")
    if overrides:
        raw = deep_merge(raw, overrides, load_schema())
    return resolve_config(raw, preset, source=str(path))


def data_root(config: Mapping[str, Any]) -> Path:
    """Data root of a resolved configuration: the real captures, or the synthetic set."""
    if config["data_root"] is not None:
        return Path(config["data_root"])
    return Path("data") / "synthetic" / config["preset"]


def work_dir(config: Mapping[str, Any]) -> Path:
    """Folder of the intermediate files of a resolved configuration (one per preset)."""
    return Path(config["work_dir"]) / config["preset"]


def is_synthetic(config: Mapping[str, Any]) -> bool:
    """Whether the configuration runs on the generated synthetic data set."""
    return config["data_root"] is None
