"""The generator's configuration: the ``synth`` section with the run's ``seed`` and
``preset``, typed (config/config.yaml documents every value and its source).

Values are kept as the configuration gives them (an integer stays an integer), so the data
set is the same byte for byte whichever way a value was written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, TypeVar

from fourdface.synth.defects import DefectRates

_Entry = TypeVar("_Entry")


def _entry(cls: type[_Entry], section: Mapping[str, Any]) -> _Entry:
    """The dataclass ``cls`` from the configuration entry holding each of its fields by
    name (values as given)."""
    return cls(**{f.name: section[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class Duration:
    """A truncated normal distribution of durations, seconds: N(``mean``, ``sd``) within
    [``min``, ``max``] (:func:`fourdface.synth.plan.truncated_normal`)."""

    mean: float
    sd: float
    min: float
    max: float


@dataclass(frozen=True)
class Offset:
    """The backchannel's start after its frontchannel smile's, frames at 60 fps: ``mean``
    and ``sd`` of a gamma distribution."""

    mean: float
    sd: float


@dataclass(frozen=True)
class AnnotatorParams:
    """The simulated annotator's error components, mean distance in % of the inter-ocular
    distance: per annotation, per subject and landmark, per landmark (5.7.1)."""

    sequence_pct_iod: float
    subject_pct_iod: float
    landmark_pct_iod: float


@dataclass(frozen=True)
class DuchenneParams:
    """The planted AU6 difference of the psych smiles (``synth.duchenne``;
    :class:`fourdface.synth.expression.SmileDynamics`, docs/planted-effect.md): its
    ``scale`` (0: the control), the apex motions of a Duchenne smile of mean intensity
    (mm), a non-Duchenne smile's share of them, AU6's lag (s) and its spread between
    smiles and subjects (SD / mean)."""

    scale: float
    cheek_up_mm: float
    cheek_forward_mm: float
    lower_lid_up_mm: float
    non_duchenne_share: float
    lag_s: float
    lag_sd_s: float
    smile_cv: float
    subject_cv: float


@dataclass(frozen=True)
class SynthParams:
    """What the synthetic generator reads (thesis 3.2-3.4 simulated): the ``synth``
    section, the ``seed`` every random stream derives from and the ``preset`` named in the
    manifest; its plan, frames and labels depend on nothing else.

    ``psych_validated`` / ``psych_unvalidated``: per subject the D-closed, D-open,
    ND-closed and ND-open captures the FACS coder accepted / rejected (Table 3.1), in the
    configuration's subject order.
    """

    seed: int
    preset: str
    fps: int
    vertices: int
    atlas_size: int
    views: int
    texture_format: str
    noise_mm: float
    defects: DefectRates
    psych_validated: Mapping[str, tuple[int, ...]]
    psych_unvalidated: Mapping[str, tuple[int, ...]]
    psych_duration_s: Duration
    conversations: int
    conversation_s: float
    fc_duration_s: Duration
    bc_duration_s: Duration
    bc_offset_frames_60fps: Offset
    annotator: AnnotatorParams
    duchenne: DuchenneParams

    @property
    def subjects(self) -> list[str]:
        """The subjects, in the configuration's order."""
        return list(self.psych_validated)

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any], *, seed: int, preset: str) -> SynthParams:
        """From the resolved ``synth`` section, the run's ``seed`` and its ``preset``."""
        return cls(
            seed=seed,
            preset=preset,
            fps=section["fps"],
            vertices=section["vertices"],
            atlas_size=section["atlas_size"],
            views=section["views"],
            texture_format=section["texture_format"],
            noise_mm=section["noise_mm"],
            defects=DefectRates(**section["defects"]),
            psych_validated={s: tuple(n) for s, n in section["psych_validated"].items()},
            psych_unvalidated={s: tuple(n) for s, n in section["psych_unvalidated"].items()},
            psych_duration_s=_entry(Duration, section["psych_duration_s"]),
            conversations=section["conversations"],
            conversation_s=section["conversation_s"],
            fc_duration_s=_entry(Duration, section["fc_duration_s"]),
            bc_duration_s=_entry(Duration, section["bc_duration_s"]),
            bc_offset_frames_60fps=_entry(Offset, section["bc_offset_frames_60fps"]),
            annotator=_entry(AnnotatorParams, section["annotator"]),
            duchenne=_entry(DuchenneParams, section["duchenne"]),
        )
