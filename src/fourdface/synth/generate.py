"""Generating the synthetic data set: raw frames, annotated frames and ground truth.

One sequence at a time (:func:`synthetic_sequence`; one workflow job each, written by
:func:`fourdface.stages.synth.synth_sequence`; the whole data root:
:func:`fourdface.stages.synth.generate_dataset`), deterministically: every random draw
comes from :func:`fourdface.synth.plan.stream` with the sequence's name (and the frame
index for per-frame draws), so the same seed gives byte-identical files whatever the order
or the process the jobs run in.

Per sequence ``<dataset>/<sequence>`` of the data root:

``<path>/frame_NNNNN.obj`` (+ ``.mtl`` and the atlas image)
    The raw 3dMD-style frames (:func:`fourdface.synth.capture.capture_frame`).
``annotations/<dataset>/<sequence>.csv``
    The one annotated frame: 28 named landmarks as a person would place them, with the
    configured annotator error (``synth.annotator``, thesis 5.7.1).
``truth/<dataset>/<sequence>/landmarks.csv``
    The true 28 landmarks on every frame (columns frame, landmark, x, y, z; mm).
``truth/<dataset>/<sequence>/frame_NNNNN.npz``
    Array ``canonical (n_v_lines, 2)``: the canonical (anatomical) chart coordinate of every
    ``v`` line of the frame, shared by all subjects (NaN for clothing fragments).
``truth/<dataset>/<sequence>/frames.csv``
    Per frame: ``v`` lines, faces, atlas layout, the injected defects and the expression
    (action units, head pose).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fourdface.io.manifest import Sequence
from fourdface.mesh.capture import CaptureMesh
from fourdface.synth import chart, face, texture
from fourdface.synth.capture import capture_frame
from fourdface.synth.defects import DEFECT_KINDS
from fourdface.synth.expression import (
    ExpressionTrack,
    PosedSmile,
    SmileDynamics,
    blink_track,
    head_motion_track,
    smile_track,
    speech_track,
)
from fourdface.synth.identity import Identity, identity_for
from fourdface.synth.params import SynthParams
from fourdface.synth.plan import convo_sequences, psych_sequences, stream
from fourdface.synth.scenario import (
    MEAN_PSYCH_INTENSITY,
    SequenceScenario,
    conversation_scenario,
    psych_scenario,
)

log = logging.getLogger(__name__)

_HEAD_KINDS = {"nod": "nods", "shake": "shakes", "tilt": "tilt"}


def planned_sequence(synth: SynthParams, dataset: str, sequence: str) -> Sequence:
    """The manifest entry of one planned synthetic sequence."""
    planned = (
        [s for s, _, _ in psych_sequences(synth)] if dataset == "psych" else convo_sequences(synth)
    )
    for seq in planned:
        if seq.sequence == sequence:
            return seq
    raise KeyError(f"the synthetic data set has no sequence {dataset}/{sequence}")


def sequence_scenario(synth: SynthParams, seq: Sequence) -> SequenceScenario:
    """What happens in a sequence (smiles, speech, head motion), as events in frames."""
    if seq.dataset == "psych":
        return psych_scenario(synth, seq.sequence)
    c1, c2 = conversation_scenario(synth, seq.conversation)
    return c1 if seq.side == "C1" else c2


AU6_HEADROOM = 4.0
"""``au6 = 1`` is this many times a mean Duchenne apex's AU6, so that every scale of the
planted difference up to ~3 keeps AU6 inside ``[0, 1]``."""


def smile_dynamics(synth: SynthParams, subject: str) -> SmileDynamics:
    """The smiles' AU6 of one subject from ``synth.duchenne`` (see config/config.yaml).

    The configured motions are those of a Duchenne apex of mean posed intensity
    (:data:`~fourdface.synth.scenario.MEAN_PSYCH_INTENSITY`, scale 1, subject factor 1),
    where AU6 is ``1 / AU6_HEADROOM``; the subject's factor is ``1 + subject_cv * z``,
    ``z`` drawn from the subject's name (clipped at 0).
    """
    d = synth.duchenne
    gain = 1.0 / (AU6_HEADROOM * MEAN_PSYCH_INTENSITY)
    z = stream(synth.seed, "au6", subject).standard_normal()
    return SmileDynamics(
        au6_gain=gain,
        au6_non_duchenne=d.non_duchenne_share * gain,
        au6_smile_cv=d.smile_cv,
        au6_lag_s=d.lag_s,
        au6_lag_sd_s=d.lag_sd_s,
        scale=d.scale,
        subject_factor=max(0.0, 1.0 + d.subject_cv * float(z)),
        cheek_raiser=face.CheekRaiser(
            d.cheek_up_mm, d.cheek_forward_mm, d.lower_lid_up_mm, at_au6=1.0 / AU6_HEADROOM
        ),
    )


def expression_track(synth: SynthParams, scenario: SequenceScenario) -> ExpressionTrack:
    """The per-frame action units and head pose that play a scenario.

    Every smile event becomes a :func:`~fourdface.synth.expression.smile_track` (AU12,
    AU6 by the smile type and ``synth.duchenne``, :func:`smile_dynamics`, AU25/26 for
    open smiles); speech periods drive the jaw and lips, head events the pose, and blinks and
    postural drift run throughout.
    """
    n, fps = scenario.n_frames, scenario.fps
    rng = stream(synth.seed, scenario.dataset, scenario.sequence, "expression")
    track = ExpressionTrack.neutral(n)
    dynamics = smile_dynamics(synth, scenario.subject)
    for event in scenario.smiles:
        track = track.plus(
            smile_track(
                n,
                fps,
                rng,
                PosedSmile(
                    duchenne=event.duchenne,
                    open_mouth=event.open_mouth,
                    intensity=event.intensity,
                    onset=event.onset_start / fps,
                    apex_start=event.apex_start / fps,
                    apex_end=event.apex_end / fps,
                    offset_end=event.offset_end / fps,
                ),
                dynamics,
            )
        )
    speaking = np.zeros(n, dtype=bool)
    for interval in scenario.speaking:
        speaking[interval.start : interval.end] = True
    head: dict[str, list[tuple[float, float]]] = {v: [] for v in _HEAD_KINDS.values()}
    for interval in scenario.head:
        if interval.kind in _HEAD_KINDS:
            head[_HEAD_KINDS[interval.kind]].append(
                (interval.start / fps, (interval.end - interval.start) / fps)
            )
    rotation, translation = head_motion_track(n, fps, rng, **head)
    motion = ExpressionTrack.build(
        n,
        au45=blink_track(n, fps, rng),
        speech=speech_track(n, fps, rng, speaking),
        rotation=rotation,
        translation=translation,
    )
    return track.plus(motion)


def annotate(
    identity: Identity,
    expression: face.Expression,
    rng: np.random.Generator,
    noise_pct_iod: float,
    shared_mm: npt.ArrayLike | None = None,
) -> npt.NDArray[np.float64]:
    """The 28 landmarks of one frame as an annotator places them, shape (28, 3), mm.

    Each point is displaced along the surface (in its tangent plane, then back onto the
    surface through the canonical chart) by an isotropic 2D Gaussian whose mean
    displacement is ``noise_pct_iod`` % of the inter-ocular distance, plus ``shared_mm``
    ``(28, 2)`` (the parts shared with other annotations, :func:`shared_annotator_error`),
    so the annotated points lie on the face as clicked points do.
    """
    st = chart.LANDMARK_ST
    sigma = _sigma_mm(noise_pct_iod, identity)
    h = 1e-4
    base = face.surface(identity, st, expression)
    ds = (face.surface(identity, st + np.array([h, 0.0]), expression) - base) / h
    dt = (face.surface(identity, st + np.array([0.0, h]), expression) - base) / h
    jacobian = np.stack([ds, dt], axis=2)  # (28, 3, 2) mm per chart unit
    offset = rng.normal(0.0, sigma, size=(len(st), 2))
    if shared_mm is not None:
        offset = offset + np.asarray(shared_mm, dtype=np.float64)
    tangent_u = ds / np.linalg.norm(ds, axis=1, keepdims=True)
    normal = np.cross(ds, dt)
    tangent_v = np.cross(normal, tangent_u)
    tangent_v /= np.linalg.norm(tangent_v, axis=1, keepdims=True)
    move = offset[:, :1] * tangent_u + offset[:, 1:] * tangent_v  # (28, 3)
    delta = np.stack([np.linalg.lstsq(jacobian[i], move[i], rcond=None)[0] for i in range(len(st))])
    return face.surface(identity, np.clip(st + delta, -1.0, 1.0), expression)


def _sigma_mm(pct_iod: float, identity: Identity) -> float:
    """The per-axis SD (mm) of an isotropic 2D Gaussian whose mean norm is ``pct_iod`` %
    of the identity's inter-ocular distance (mean norm = sigma sqrt(pi / 2))."""
    return pct_iod / 100.0 * face.inter_ocular_distance(identity) / np.sqrt(np.pi / 2.0)


def shared_annotator_error(
    synth: SynthParams, subject: str, identity: Identity
) -> npt.NDArray[np.float64]:
    """The annotator's error shared between annotations, ``(28, 2)`` mm in each landmark's
    tangent plane: one offset per subject and landmark (``synth.annotator.subject_pct_iod``)
    plus one per landmark for every subject (``landmark_pct_iod``), each an isotropic
    Gaussian of that mean distance."""
    annotator = synth.annotator
    n = len(chart.LANDMARK_ST)
    out = np.zeros((n, 2))
    for pct, names in (
        (annotator.subject_pct_iod, (subject, "annotator")),
        (annotator.landmark_pct_iod, ("annotator",)),
    ):
        out += stream(synth.seed, *names).normal(0.0, _sigma_mm(pct, identity), size=(n, 2))
    return out


def _frame_record(k: int, raw: Any, expression: face.Expression) -> dict[str, Any]:
    record: dict[str, Any] = {
        "frame": k,
        "v_lines": len(raw.mesh.vertices),
        "faces": len(raw.mesh.faces),
        "layout": raw.layout["kind"],
        "view_order": "+".join(raw.layout["order"]),
    }
    record.update({f"defect_{kind}": raw.defects[kind] for kind in DEFECT_KINDS})
    record.update(expression.intensities())
    record.update({f"rotation_{a}": r for a, r in zip("xyz", expression.rotation, strict=True)})
    record.update(
        {f"translation_{a}": r for a, r in zip("xyz", expression.translation, strict=True)}
    )
    return record


@dataclass(frozen=True)
class SyntheticFrame:
    """One generated frame of a sequence.

    Attributes
    ----------
    mesh
        The raw 3dMD-style frame (:func:`fourdface.synth.capture.capture_frame`), mm.
    canonical
        ``(n_v_lines, 2)`` canonical chart coordinate of every ``v`` line (NaN for
        clothing fragments).
    record
        The frame's row of ``frames.csv``.
    landmarks
        ``(28, 3)`` true landmarks, mm.
    """

    mesh: CaptureMesh
    canonical: npt.NDArray[np.float64]
    record: dict[str, Any]
    landmarks: npt.NDArray[np.float64]


def generate_frame(
    synth: SynthParams,
    seq: Sequence,
    identity: Identity,
    expression: face.Expression,
    k: int,
) -> SyntheticFrame:
    """Capture frame ``k`` of a sequence: its raw mesh, canonical truth, record and true
    landmarks."""
    raw = capture_frame(
        lambda st: face.surface(identity, st, expression),
        lambda st: texture.albedo(identity, st, expression),
        lambda st: face.hole_mask(identity, st, expression),
        stream(synth.seed, seq.dataset, seq.sequence, "frame", str(k)),
        n_vertices=synth.vertices,
        atlas_size=synth.atlas_size,
        views=synth.views,
        noise_mm=synth.noise_mm,
        defect_rates=synth.defects,
    )
    return SyntheticFrame(
        raw.mesh,
        raw.canonical,
        _frame_record(k, raw, expression),
        face.landmarks(identity, expression),
    )


@dataclass(frozen=True)
class SyntheticSequence:
    """One sequence of the synthetic data set, generated frame by frame.

    Attributes
    ----------
    synth
        The generator's configuration.
    seq
        The sequence (:func:`planned_sequence`).
    identity
        Its subject's face.
    track
        Its expression over time (:func:`expression_track`).
    """

    synth: SynthParams
    seq: Sequence
    identity: Identity
    track: ExpressionTrack

    def frames(self) -> Iterator[SyntheticFrame]:
        """Every frame, in order (progress logged every 10 %)."""
        seq = self.seq
        step = max(1, seq.n_frames // 10)
        for k in range(seq.n_frames):
            yield generate_frame(self.synth, seq, self.identity, self.track.at(k), k)
            if (k + 1) % step == 0 or k + 1 == seq.n_frames:
                log.info("%s/%s: %d/%d frames", seq.dataset, seq.sequence, k + 1, seq.n_frames)

    def annotation(self) -> npt.NDArray[np.float64]:
        """``(28, 3)`` landmarks of the annotated frame as the annotator placed them, mm."""
        seq, synth = self.seq, self.synth
        return annotate(
            self.identity,
            self.track.at(seq.annotated_frame),
            stream(synth.seed, seq.dataset, seq.sequence, "annotator"),
            synth.annotator.sequence_pct_iod,
            shared_annotator_error(synth, seq.subject, self.identity),
        )


def synthetic_sequence(synth: SynthParams, dataset: str, sequence: str) -> SyntheticSequence:
    """The synthetic sequence ``dataset/sequence`` of :func:`fourdface.synth.plan.plan_manifest`
    (written by :func:`fourdface.stages.synth.synth_sequence`)."""
    seq = planned_sequence(synth, dataset, sequence)
    identity = identity_for(seq.subject, synth.seed)
    return SyntheticSequence(
        synth, seq, identity, expression_track(synth, sequence_scenario(synth, seq))
    )
