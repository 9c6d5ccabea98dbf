"""The generator's configuration: the ``synth`` section with the run's ``seed`` and
``preset``, typed (config/config.yaml documents every value and its source).

Values are kept as the configuration gives them (an integer stays an integer), so the data
set is the same byte for byte whichever way a value was written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from fourdface.synth.defects import DefectRates


@dataclass(frozen=True)
class Duration:
    """A truncated normal distribution of durations, seconds: N(``mean``, ``sd``) within
    [``min``, ``max``] (:func:`fourdface.synth.plan.truncated_normal`)."""

    mean: float
    sd: float
    min: float
    max: float

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> Duration:
        """From a ``{mean, sd, min, max}`` entry."""
        return cls(section["mean"], section["sd"], section["min"], section["max"])


@dataclass(frozen=True)
class Offset:
    """The backchannel's start after its frontchannel smile's, frames at 60 fps: ``mean``
    and ``sd`` of a gamma distribution."""

    mean: float
    sd: float

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> Offset:
        """From a ``{mean, sd}`` entry."""
        return cls(section["mean"], section["sd"])


@dataclass(frozen=True)
class AnnotatorParams:
    """The simulated annotator's error components, mean distance in % of the inter-ocular
    distance: per annotation, per subject and landmark, per landmark (5.7.1)."""

    sequence_pct_iod: float
    subject_pct_iod: float
    landmark_pct_iod: float

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> AnnotatorParams:
        """From the ``synth.annotator`` entry."""
        return cls(
            section["sequence_pct_iod"], section["subject_pct_iod"], section["landmark_pct_iod"]
        )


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

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> DuchenneParams:
        """From the ``synth.duchenne`` entry."""
        return cls(
            scale=section["scale"],
            cheek_up_mm=section["cheek_up_mm"],
            cheek_forward_mm=section["cheek_forward_mm"],
            lower_lid_up_mm=section["lower_lid_up_mm"],
            non_duchenne_share=section["non_duchenne_share"],
            lag_s=section["lag_s"],
            lag_sd_s=section["lag_sd_s"],
            smile_cv=section["smile_cv"],
            subject_cv=section["subject_cv"],
        )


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
            psych_duration_s=Duration.from_mapping(section["psych_duration_s"]),
            conversations=section["conversations"],
            conversation_s=section["conversation_s"],
            fc_duration_s=Duration.from_mapping(section["fc_duration_s"]),
            bc_duration_s=Duration.from_mapping(section["bc_duration_s"]),
            bc_offset_frames_60fps=Offset.from_mapping(section["bc_offset_frames_60fps"]),
            annotator=AnnotatorParams.from_mapping(section["annotator"]),
            duchenne=DuchenneParams.from_mapping(section["duchenne"]),
        )
