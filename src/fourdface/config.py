"""Configuration: presets merged over base values, validated against the JSON schema, and
read once into typed sections.

The single source of every parameter is ``config/config.yaml`` (with the thesis value and
section of each in a comment) and its schema, shipped with the package as
``fourdface/resources/config.schema.yaml`` (``workflow/schemas/config.schema.yaml`` links to
it). The workflow and the ``fourdface`` command both go through :func:`resolve_config`, so
a preset means the same thing everywhere and a bad key or value stops either with a
message that names it; :meth:`Settings.from_mapping` then turns the resolved mapping into
one frozen dataclass per section, which is what the stages and library functions take.

A section's dataclass is the typed parameter object of the library that uses it where
one exists (``dense``: :class:`~fourdface.register.dense.DenseParams`), else a small one
here or in the stage's library module (``clean``/``utm``: :mod:`fourdface.preprocess`).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

import jsonschema
import yaml

from fourdface.errors import ConfigError
from fourdface.experiments.params import (
    Exp1Params,
    Exp2Params,
    Exp3Params,
    Exp4Params,
    InteractionParams,
)
from fourdface.preprocess import CleanParams, UtmParams
from fourdface.register.dense import DenseParams
from fourdface.runs import NAMED_KEYS, RunPaths, changed_values, data_name, digest
from fourdface.synth.params import SynthParams
from fourdface.track.descriptor import DescriptorParams
from fourdface.track.search import SearchParams

#: The repository checkout this package was installed from (``pip install -e .``).
REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_CONFIG = REPO_ROOT / "config" / "config.yaml"
SCHEMA_RESOURCE = "config.schema.yaml"


@cache
def load_schema() -> dict[str, Any]:
    """The configuration schema (JSON Schema 2020-12, package data), read once."""
    text = resources.files("fourdface").joinpath("resources", SCHEMA_RESOURCE).read_text()
    return yaml.safe_load(text)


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


@cache
def _default_file(path: Path) -> dict[str, Any]:
    return yaml.safe_load(path.read_text())


def default_values(path: str | Path | None = None) -> dict[str, Any]:
    """A configuration file as read (before presets; the repository's
    ``config/config.yaml`` by default): the defaults runs are named against
    (:func:`run_paths`)."""
    return copy.deepcopy(_default_file(Path(path) if path is not None else DEFAULT_CONFIG))


def is_synthetic(config: Mapping[str, Any]) -> bool:
    """Whether the configuration runs on the generated synthetic data set."""
    return config["data_root"] is None


# --- typed sections ---------------------------------------------------------------------


@dataclass(frozen=True)
class TrackSettings:
    """The ``track`` section: which tracker, how the annotated frame is found, and the
    descriptor tracker's search (thesis 5.5, 7.2).

    ``method``: ``descriptor`` (the thesis's tracker, :attr:`search`) or ``dense`` (the
    dense map, the ``dense`` section); ``initialisation``: ``annotation`` (the data
    root's, placed automatically where a sequence has none) or ``auto`` (every one).
    """

    method: str = "descriptor"
    initialisation: str = "annotation"
    search: SearchParams = field(default_factory=SearchParams)

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> TrackSettings:
        """From the resolved ``track`` section."""
        return cls(
            method=str(section["method"]),
            initialisation=str(section["initialisation"]),
            search=SearchParams(
                descriptor=DescriptorParams(
                    rings=int(section["rings"]), resolution=section["descriptor_size"]
                ),
                features=tuple(section["features"]),
                measure=section["measure"],
                coefficient=float(section["coefficient"]),
                buffer=int(section["buffer"]),
                anchor=float(section["anchor"]),
            ),
        )


@dataclass(frozen=True)
class RegisterSettings:
    """The ``register`` section (thesis 5.6, 7.2): ``method`` ``tps`` (the thesis's) or
    ``dense``; ``mask`` ``auto`` or a hand-made mask OBJ; ``mask_subject`` whose annotated
    frame the mask is cut from (``None``: chosen from the data,
    :func:`fourdface.supports.mask_subject`); ``mask_margin_iod`` its margin (share of the IOD);
    ``texture_size`` the registered texture maps' side (texels); ``landmarks`` ``track``
    or (synthetic data) ``truth``; ``frames`` ``smiles`` (only the smile table's frames)
    or ``all``; ``annotation`` ``subject`` (each annotated frame's landmarks averaged over
    its subject's captures through the dense maps) or ``own``; ``spline`` the landmark
    spline of the TPS registrations (:data:`fourdface.register.tps.SPLINES`)."""

    method: str = "dense"
    mask: str = "auto"
    mask_subject: str | None = None
    mask_margin_iod: float = 0.35
    texture_size: int = 512
    landmarks: str = "track"
    frames: str = "smiles"
    annotation: str = "subject"
    spline: str = "thin_plate"

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> RegisterSettings:
        """From the resolved ``register`` section."""
        return cls(
            method=str(section["method"]),
            mask=str(section["mask"]),
            mask_subject=(
                None if section["mask_subject"] is None else str(section["mask_subject"])
            ),
            mask_margin_iod=float(section["mask_margin_iod"]),
            texture_size=int(section["texture_size"]),
            landmarks=str(section["landmarks"]),
            frames=str(section["frames"]),
            annotation=str(section["annotation"]),
            spline=str(section["spline"]),
        )


@dataclass(frozen=True)
class AamSettings:
    """The ``aam`` section (6.3, 7.3): the share of the eigen-energy each PCA keeps."""

    energy: float = 0.95

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> AamSettings:
        """From the resolved ``aam`` section."""
        return cls(energy=float(section["energy"]))


@dataclass(frozen=True)
class CurvesSettings:
    """The ``curves`` section (6.4): the B-spline fit's equispaced control points
    (Figs. 6.5, 6.7)."""

    bspline_control_points: int = 30

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> CurvesSettings:
        """From the resolved ``curves`` section."""
        return cls(bspline_control_points=int(section["bspline_control_points"]))


@dataclass(frozen=True)
class Settings:
    """A resolved configuration, one typed object per section.

    Build it once (:meth:`from_mapping`, :func:`load_settings`) where the configuration
    enters (a rule script, a CLI command, a benchmark) and pass its sections on.
    ``synth`` is the generator's configuration (the ``synth`` section with ``seed`` and
    ``preset``); ``mapping`` the whole resolved configuration (read-only), as it was
    validated.
    """

    preset: str
    run: RunPaths
    synthetic: bool
    seed: int
    chunk_frames: int
    synth: SynthParams
    clean: CleanParams
    utm: UtmParams
    track: TrackSettings
    dense: DenseParams
    register: RegisterSettings
    aam: AamSettings
    curves: CurvesSettings
    interactions: InteractionParams
    exp1: Exp1Params
    exp2: Exp2Params
    exp3: Exp3Params
    exp4: Exp4Params
    mapping: Mapping[str, Any]

    @property
    def data_root(self) -> Path:
        """The captures: a real data root, or the synthetic data set's folder."""
        return self.run.data

    @property
    def work_dir(self) -> Path:
        """The run's work tree (cleaned frames, tracks, registered frames, models)."""
        return self.run.work

    @property
    def results_dir(self) -> Path:
        """The run's tables, figures and videos."""
        return self.run.results

    @property
    def logs_dir(self) -> Path:
        """The run's job logs (and ``benchmark/``)."""
        return self.run.logs

    @classmethod
    def from_mapping(
        cls, config: Mapping[str, Any], defaults: Mapping[str, Any] | None = None
    ) -> Settings:
        """From a configuration resolved by :func:`resolve_config` / :func:`load_config`
        (validated there; this only types it). ``defaults``: the configuration file its
        run folders are named against (:func:`default_values`, the repository's file by
        default)."""
        frozen = MappingProxyType(copy.deepcopy(dict(config)))
        return cls(
            preset=str(config["preset"]),
            run=run_paths(config, defaults if defaults is not None else default_values()),
            synthetic=is_synthetic(config),
            seed=int(config["seed"]),
            chunk_frames=int(config["chunk_frames"]),
            synth=synth_config(config),
            clean=CleanParams.from_mapping(config["clean"]),
            utm=UtmParams.from_mapping(config["utm"]),
            track=TrackSettings.from_mapping(config["track"]),
            dense=DenseParams.from_mapping(config["dense"]),
            register=RegisterSettings.from_mapping(config["register"]),
            aam=AamSettings.from_mapping(config["aam"]),
            curves=CurvesSettings.from_mapping(config["curves"]),
            interactions=InteractionParams.from_mapping(config["interactions"]),
            exp1=Exp1Params.from_mapping(config["exp1"]),
            exp2=Exp2Params.from_mapping(config["exp2"]),
            exp3=Exp3Params.from_mapping(config["exp3"]),
            exp4=Exp4Params.from_mapping(config["exp4"], imputation=config["exp3"]["imputation"]),
            mapping=frozen,
        )


def synth_config(config: Mapping[str, Any]) -> SynthParams:
    """What the synthetic generator reads of a resolved configuration: the ``synth``
    section, ``seed`` and ``preset`` (its plan, frames and labels depend on nothing else)."""
    return SynthParams.from_mapping(
        config["synth"], seed=int(config["seed"]), preset=str(config["preset"])
    )


def load_settings(
    path: str | Path | None = None,
    preset: str | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> Settings:
    """:func:`load_config`, typed: the :class:`Settings` of a configuration file."""
    return Settings.from_mapping(load_config(path, preset, overrides))


def run_paths(config: Mapping[str, Any], defaults: Mapping[str, Any]) -> RunPaths:
    """The folders of the run of ``config``.

    Parameters
    ----------
    config
        The resolved configuration of the run.
    defaults
        The configuration file as read (YAML, before presets are merged and without
        overrides): the run is compared with the file's values at the run's preset, and
        is the default run at the file's own preset.
    """
    preset, seed = str(config["preset"]), int(config["seed"])
    # a preset that only the run's configuration defines is taken as it defines it
    presets = {**config.get("presets", {}), **defaults["presets"]}
    same_preset = resolve_config({**defaults, "presets": presets}, preset, source="defaults")
    changed = changed_values(config, same_preset)
    synthetic = config["data_root"] is None
    default_run = synthetic and not changed and preset == defaults["preset"]

    synth_changed = {k: v for k, v in changed.items() if k.startswith("synth.")}
    data = Path("data") / "synthetic" / preset
    if synthetic and (synth_changed or "seed" in changed):
        data = data.with_name(f"{preset}-seed{seed}")
        if synth_changed:
            data = data.with_name(f"{data.name}-{digest(synth_changed)}")
    if not synthetic:
        data = Path(config["data_root"])
    if default_run:
        return RunPaths(
            None,
            data,
            Path(config["work_dir"]) / preset,
            Path(config["results_dir"]),
            Path("logs") / preset,
        )

    named = f"{'synthetic' if synthetic else data_name(data)}-{preset}-seed{seed}"
    hashed = {k: v for k, v in changed.items() if k not in NAMED_KEYS}
    if not synthetic:
        hashed["data_root"] = str(data.resolve())
    if hashed:
        named += f"-{digest(hashed)}"
    root = Path(config.get("runs_dir") or "runs") / named
    return RunPaths(named, data, root / "work", root / "results", root / "logs", changed)
