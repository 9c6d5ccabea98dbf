"""The annotation files of a synthetic data root: psych labels and conversation ELAN files.

``psych/labels.csv`` lists every psych capture with the smile type the subject was asked
for and whether the FACS coder validated it (3.4). Each conversation side gets an ELAN file
in the CCDb layout (3.3.2, :mod:`fourdface.io.elan`) written from its
:class:`~fourdface.synth.scenario.SequenceScenario`; times are integer milliseconds, frame
``k`` becoming ``frame_to_ms(k)`` (the first millisecond inside it), so ``ms_to_frame``
gives every frame back exactly. Annotations of one tier never overlap: overlapping
behaviours of one tier (a nod and a "yeah" on Agree, a smile and a nod on Backchannel) are
merged into one annotation whose value joins theirs with ``+``.

Tiers
    Frontchannel: the side's speaker turns. Backchannel: its backchannel periods, the
    union of its BC smiles, backchannel nods and shakes, "uh-huh"s, "yeah"s and laughs
    while listening. Utterance: all its speech and non-verbal sounds; Verbal: words;
    Non-Verbal: fillers and "uh-huh"s. Smile: every smile, value ``Smile``; Laugh: laughs;
    Happy: smiles and laughs, value ``Happy``. Head Nodding, Head Shake, Head Tilt: head
    motion. Agree, Disagree: agreeing nods and "yeah"s, disagreeing shakes. The other CCDb
    tiers exist and are empty.

Telling frontchannel from backchannel smiles (the rule a later stage relies on)
    A Smile annotation of a file is a *frontchannel smile* when it overlaps a Frontchannel
    annotation of the same file, and a *backchannel smile* when it overlaps a Backchannel
    annotation of the same file; the generator makes exactly one of the two true for every
    smile (FC smiles start during the speaker's turn and never touch its backchannels; BC
    smiles lie wholly outside its turns). An interaction is a frontchannel smile of one
    side and a backchannel smile of the other that starts no earlier than it and less than
    2 s after it (6.5.2), as :func:`fourdface.synth.scenario.interactions` finds it.
"""

from __future__ import annotations

from collections.abc import Iterable

import pandas as pd

from fourdface.io.elan import CCDB_TIERS, frame_to_ms
from fourdface.io.labels import LABEL_COLUMNS
from fourdface.synth import plan
from fourdface.synth.params import SynthParams
from fourdface.synth.scenario import SequenceScenario, conversation_scenario

_HEAD_TIERS = {"nod": "Head Nodding", "shake": "Head Shake", "tilt": "Head Tilt"}
_SPEECH_TIERS = {"speech": "Verbal", "utterance_nonverbal": "Non-Verbal"}
_OTHER_TIERS = {"laugh": "Laugh", "agree": "Agree", "disagree": "Disagree"}

Span = tuple[int, int, str]


def psych_labels(synth: SynthParams) -> pd.DataFrame:
    """The psych label table: one row per capture, columns
    :data:`~fourdface.io.labels.LABEL_COLUMNS` (written by
    :func:`fourdface.io.labels.write_labels`).

    ``duchenne`` and ``open_mouth`` are those of the requested smile type; ``validated``
    says whether the FACS coder accepted the capture as that type (3.4, Table 3.1).
    """
    types = {name: (d, o) for name, d, o in plan.SMILE_TYPES}
    rows = [
        (seq.subject, seq.sequence, smile, *types[smile], valid, seq.n_frames)
        for seq, smile, valid in plan.psych_sequences(synth)
    ]
    table = pd.DataFrame(rows, columns=list(LABEL_COLUMNS[:-1]))
    table["fps"] = synth.fps
    return table


def _merged(spans: Iterable[Span]) -> list[Span]:
    """Spans (frames) with overlapping ones merged, values of merged ones joined by ``+``.

    Spans that only touch stay apart.
    """
    out: list[tuple[int, int, list[str]]] = []
    for start, end, value in sorted(spans):
        if out and start < out[-1][1]:
            last = out[-1]
            values = last[2] if value in last[2] else [*last[2], value]
            out[-1] = (last[0], max(last[1], end), values)
        else:
            out.append((start, end, [value]))
    return [(start, end, "+".join(values)) for start, end, values in out]


def _frame_tiers(scenario: SequenceScenario) -> dict[str, list[Span]]:
    """The tiers of a scenario as frame spans, before merging."""
    tiers: dict[str, list[Span]] = {tier: [] for tier in CCDB_TIERS}
    tiers["Frontchannel"] = [(t.start, t.end, t.value) for t in scenario.turns]
    for smile in scenario.smiles:
        span = (smile.onset_start, smile.offset_end)
        tiers["Smile"].append((*span, "Smile"))
        tiers["Happy"].append((*span, "Happy"))
        if smile.role == "backchannel":
            tiers["Backchannel"].append((*span, "smile"))
    for interval in scenario.speaking:
        tiers[_SPEECH_TIERS[interval.kind]].append((interval.start, interval.end, interval.value))
        tiers["Utterance"].append((interval.start, interval.end, interval.value))
    for interval in scenario.head:
        tiers[_HEAD_TIERS[interval.kind]].append((interval.start, interval.end, interval.value))
    for interval in scenario.other:
        tiers[_OTHER_TIERS[interval.kind]].append((interval.start, interval.end, interval.value))
        if interval.kind == "laugh":
            tiers["Happy"].append((interval.start, interval.end, "Happy"))
    for interval in [*scenario.speaking, *scenario.head, *scenario.other]:
        if interval.backchannel and interval.kind not in ("agree", "disagree"):
            label = interval.value if interval.kind in _SPEECH_TIERS else interval.kind
            tiers["Backchannel"].append((interval.start, interval.end, label))
    return tiers


def scenario_tiers(scenario: SequenceScenario) -> dict[str, list[tuple[int, int, str]]]:
    """The CCDb ELAN tiers of one sequence (see the module docstring).

    Parameters
    ----------
    scenario
        A conversation side (a psych scenario gives Smile and Happy only).

    Returns
    -------
    dict
        Every tier of :data:`~fourdface.io.elan.CCDB_TIERS` -> its annotations
        ``(start_ms, end_ms, value)`` in time order, integer milliseconds, none of one tier
        overlapping another.
    """
    fps = scenario.fps
    return {
        tier: [
            (int(frame_to_ms(start, fps)), int(frame_to_ms(end, fps)), value)
            for start, end, value in _merged(spans)
        ]
        for tier, spans in _frame_tiers(scenario).items()
    }


ANNOTATION_DATE = "2014-05-20T12:00:00+01:00"
"""The DATE of the synthetic ELAN files (the CCDb was captured in May 2014, thesis 3.1): a
fixed date keeps generated files byte-identical from run to run."""


def conversation_tiers(
    synth: SynthParams, conv: str
) -> list[tuple[str, dict[str, list[tuple[int, int, str]]]]]:
    """The ELAN tiers of a conversation's two sides (C1, then C2).

    Parameters
    ----------
    synth
        The generator's configuration.
    conv
        The conversation (``AB_1``).

    Returns
    -------
    list
        Per side: its sequence (``AB_1_C1``; its ``<conv>_C1.eaf`` links ``./AB_1_C1/``,
        the side's frame folder relative to the file, as its media) and its tiers
        (:func:`scenario_tiers`), for :func:`fourdface.io.elan.write_eaf` with
        :data:`ANNOTATION_DATE`.
    """
    return [(s.sequence, scenario_tiers(s)) for s in conversation_scenario(synth, conv)]
