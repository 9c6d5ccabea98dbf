"""What happens in each synthetic sequence, as plain data.

A scenario is the script of one sequence: its smiles (:class:`SmileEvent`), speech, head
motion and other annotated behaviour (:class:`Interval`), in frames at the preset's capture
rate. The face and expression model renders it; :mod:`fourdface.synth.annotate` writes it
as the labels and ELAN files of the data root. Every draw comes from
:func:`fourdface.synth.plan.stream` named after the sequence or conversation, so a scenario
depends only on the configuration and the seed, never on the order jobs run in.

Psych (3.4)
    One posed smile per capture: neutral, onset, apex, offset, neutral. The type comes from
    :func:`~fourdface.synth.plan.psych_sequences`. A capture the FACS coder rejected
    (``validated`` false) shows the wrong Duchenne marker, the distinction the coder judged:
    a requested Duchenne smile comes out without AU6 (a posed, moderately intense smile)
    and a requested non-Duchenne smile comes out with AU6 (AU12 so strong that the cheeks
    rise). Its :class:`SmileEvent` says what the face does; ``psych/labels.csv`` says what
    was requested.

Convo (3.3, 6.5.2)
    The two subjects alternate speaker turns. The speaker's frontchannel (FC) smiles start
    during its turn (they may outlast it); the listener answers some of them with a
    backchannel (BC) smile that starts 0 to 2 s after the FC smile starts (the interaction
    window of 6.5.2), the delay drawn from a gamma distribution with the thesis's mean and
    standard deviation (``synth.bc_offset_frames_60fps``, converted to the preset's rate; a
    normal truncated at 0 would shift the mean from 22.9 to about 29 frames at 60 fps).
    The listener also smiles now and then outside any interaction window, nods (often
    agreeing), now and then shakes its head, says "uh-huh" or "yeah", and both sides laugh
    and tilt their heads. Backchannels (:attr:`Interval.backchannel`, and BC
    smiles) lie wholly outside the side's own turns and never overlap its FC smiles, so the
    annotation tiers tell FC smiles from BC smiles (:mod:`fourdface.synth.annotate`).
    Every side that gets a turn is the frontchannel side of at least one interaction
    whenever there is room for one, so each subject pair has interactions in both
    directions even at the tiny preset.

    The planted FC/BC difference is realistic rather than a giveaway: FC smiles co-occur
    with speech and are longer (``synth.fc_duration_s`` vs ``synth.bc_duration_s``), a
    little more intense, more often open-mouthed (35 % vs 15 %) and Duchenne (45 % vs
    35 %); BC smiles are silent apart from the short utterances they sometimes overlap.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field, replace

import numpy as np

from fourdface.io.manifest import Sequence
from fourdface.synth import plan
from fourdface.synth.params import Duration, Offset, SynthParams

#: The interaction window of 6.5.2: a BC smile answers an FC smile when it starts within
#: this many seconds after the FC smile's start.
INTERACTION_WINDOW_S = 2.0

ROLES = ("psych", "frontchannel", "backchannel")

# Psych phase durations, seconds (uniform ranges), scaled together to fit the capture.
_PSYCH_PHASES_S = ((0.5, 1.0), (0.5, 1.5), (1.0, 3.0), (0.7, 2.0), (0.5, 1.0))
_PSYCH_INTENSITY = (0.6, 1.0)
MEAN_PSYCH_INTENSITY = 0.5 * sum(_PSYCH_INTENSITY)
"""AU12 at the apex of a validated posed smile, on average (uniform in ``(0.6, 1)``)."""
_REJECTED_D_INTENSITY = (0.4, 0.75)
_REJECTED_ND_INTENSITY = (0.85, 1.0)

# Conversation turns, seconds.
_TURN_S = Duration(mean=7.0, sd=3.5, min=3.0, max=15.0)
_TURN_MAX_SHARE = 0.45  # of the conversation, so that both sides get a turn
_FIRST_TURN_S = (0.0, 1.0)
_TURN_GAP_S = (0.2, 1.0)
_END_MARGIN_S = 0.3
_MIN_TURN_S = 1.0
# Speech inside a turn: chunks of words separated by pauses, some chunks fillers.
_SPEECH_CHUNK_S = (0.8, 4.0)
_PAUSE_S = (0.15, 0.6)
_FILLER_S = (0.3, 0.7)
_P_FILLER = 0.2
_MIN_CHUNK_S = 0.2
_FILLERS = ("umm", "err")

# Smiles: how often, and their character.
_FC_WAIT_S = 1.5  # mean wait before a speaker's next FC smile, seconds of its turns
_FC_START_MARGIN_S = 0.5  # an FC smile starts at least this long before its turn ends
_P_ANSWER = 0.65
_ISOLATED_BC_RATE = 0.05  # per second of listening
_SMILE_GAP_S = 0.2  # neutral face between two smiles (or a smile and a laugh) of a side
_FORCE_TRIES = 20
_P_DUCHENNE = {"frontchannel": 0.45, "backchannel": 0.35}
_P_OPEN = {"frontchannel": 0.35, "backchannel": 0.15}
_INTENSITY = {"frontchannel": (0.35, 0.95), "backchannel": (0.25, 0.8)}
_ONSET_SHARE = (0.2, 0.4)
_OFFSET_SHARE = (0.25, 0.45)
_MIN_SMILE_FRAMES = 3

# Other behaviour: (rate per second of the period it may start in, duration range in s).
_LISTENER_NOD = (0.12, (0.5, 1.5))
_LISTENER_SHAKE = (0.01, (0.6, 1.6))
_LISTENER_UTTERANCE = (0.08, (0.3, 0.7))
_LISTENER_YEAH = (0.02, (0.25, 0.6))
_SPEAKER_NOD = (0.08, (0.4, 1.2))
_SPEAKER_SHAKE = (0.02, (0.6, 1.6))
_TILT = (0.03, (1.0, 3.0))
_LAUGH = (0.01, (1.0, 3.0))
_P_AGREE_NOD = 0.5
_P_DISAGREE_SHAKE = 0.5
_LISTENER_SOUNDS = ("uh-huh", "mm-hm", "mm")
_MOTION_GAP_S = 0.2  # between two head motions, or two utterances, of a side


@dataclass(frozen=True)
class SmileEvent:
    """One smile: neutral -> onset -> apex -> offset -> neutral.

    The phases are half-open frame ranges at the preset's capture rate: onset
    ``[onset_start, apex_start)``, apex ``[apex_start, apex_end)``, offset
    ``[apex_end, offset_end)``; the smile covers ``[onset_start, offset_end)``.

    Attributes
    ----------
    onset_start, apex_start, apex_end, offset_end
        Frame indices, ``onset_start < apex_start <= apex_end < offset_end``.
    duchenne
        Whether the face shows the Duchenne marker (AU6, cheek raiser) with AU12.
    open_mouth
        Whether the lips part at the apex.
    intensity
        AU12 intensity at the apex, in ``(0, 1]``.
    role
        ``"psych"``, ``"frontchannel"`` or ``"backchannel"``.
    """

    onset_start: int
    apex_start: int
    apex_end: int
    offset_end: int
    duchenne: bool
    open_mouth: bool
    intensity: float
    role: str

    def __post_init__(self) -> None:
        if not self.onset_start < self.apex_start <= self.apex_end < self.offset_end:
            raise ValueError(
                f"smile phases must satisfy onset_start < apex_start <= apex_end < "
                f"offset_end, got {self.onset_start}, {self.apex_start}, {self.apex_end}, "
                f"{self.offset_end}"
            )
        if not 0 < self.intensity <= 1:
            raise ValueError(f"smile intensity must be in (0, 1], got {self.intensity}")
        if self.role not in ROLES:
            raise ValueError(f"smile role must be one of {', '.join(ROLES)}, got {self.role!r}")

    @property
    def n_frames(self) -> int:
        """Length of the smile, frames (``offset_end - onset_start``)."""
        return self.offset_end - self.onset_start


@dataclass(frozen=True)
class Interval:
    """A stretch of annotated behaviour other than a smile.

    Attributes
    ----------
    start, end
        Frames, ``start < end``, end exclusive.
    kind
        ``"turn"`` (a speaker period), ``"speech"`` (words), ``"utterance_nonverbal"``
        (fillers, "uh-huh"), ``"nod"``, ``"shake"``, ``"tilt"``, ``"laugh"``, ``"agree"``
        or ``"disagree"``.
    value
        The annotation text: the words' gist for speech (``"words"``, ``"yeah"``), the
        sound for non-verbal utterances, the direction for tilts (``"left"``/``"right"``),
        ``"backchannel"`` or ``"speech"`` for nods and shakes, what expressed it for
        agree/disagree, ``"speaker"`` for turns.
    backchannel
        Whether it is a listener's response to the other side (a backchannel of 3.3.2).
    """

    start: int
    end: int
    kind: str
    value: str
    backchannel: bool = False

    def __post_init__(self) -> None:
        if not self.start < self.end:
            raise ValueError(f"interval must satisfy start < end, got {self.start}-{self.end}")


@dataclass
class SequenceScenario:
    """Everything that happens in one sequence, in frames at ``fps``.

    Attributes
    ----------
    dataset, sequence, subject
        As in the manifest.
    n_frames
        Frames of the sequence.
    fps
        Capture rate, frames per second.
    smiles
        Smiles in time order, never overlapping.
    speaking
        Speech (``"speech"``) and non-verbal utterances (``"utterance_nonverbal"``) in time
        order, never overlapping.
    head
        Nods, shakes and tilts in time order, never overlapping.
    other
        Laughs, agree and disagree periods, in time order.
    turns
        The side's speaker periods (Frontchannel of 3.3.2), in time order; empty for psych.
    conversation, side
        Convo only: the conversation and the side (``"C1"``/``"C2"``).
    """

    dataset: str
    sequence: str
    subject: str
    n_frames: int
    fps: int
    smiles: list[SmileEvent]
    speaking: list[Interval]
    head: list[Interval]
    other: list[Interval]
    turns: list[Interval] = field(default_factory=list)
    conversation: str | None = None
    side: str | None = None


@dataclass(frozen=True)
class Interaction:
    """A frontchannel smile and the backchannel smile that answers it (6.5.2).

    Attributes
    ----------
    fc_side, bc_side
        The sides (``"C1"``/``"C2"``) of the two smiles.
    fc, bc
        The smiles.
    offset_frames
        ``bc.onset_start - fc.onset_start``, frames at the capture rate.
    """

    fc_side: str
    fc: SmileEvent
    bc_side: str
    bc: SmileEvent
    offset_frames: int


# --- shared helpers ----------------------------------------------------------------------


def _frames(seconds: float, fps: int) -> int:
    return round(seconds * fps)


def _uniform_frames(rng: np.random.Generator, bounds: tuple[float, float], fps: int) -> int:
    """A duration drawn uniformly from ``bounds`` seconds, in whole frames (at least 1)."""
    return max(1, _frames(rng.uniform(*bounds), fps))


def _split(total: int, weights: list[float]) -> list[int]:
    """``total`` frames split in proportion to ``weights``, every part at least one frame."""
    if total < len(weights):
        raise ValueError(f"cannot split {total} frames into {len(weights)} non-empty phases")
    share = np.asarray(weights) / np.sum(weights) * (total - len(weights))
    parts = np.floor(share).astype(int) + 1
    remainder = total - int(parts.sum())
    parts[np.argsort(-(share - np.floor(share)), kind="stable")[:remainder]] += 1
    return parts.tolist()


def _smile(
    start: int,
    phases: list[int],
    *,
    duchenne: bool,
    open_mouth: bool,
    intensity: float,
    role: str,
) -> SmileEvent:
    """The smile whose onset, apex and offset last ``phases`` frames from ``start``."""
    onset, apex, offset = phases
    return SmileEvent(
        onset_start=start,
        apex_start=start + onset,
        apex_end=start + onset + apex,
        offset_end=start + onset + apex + offset,
        duchenne=duchenne,
        open_mouth=open_mouth,
        intensity=intensity,
        role=role,
    )


# --- psych -------------------------------------------------------------------------------


def psych_scenario(synth: SynthParams, sequence: str) -> SequenceScenario:
    """The one posed smile of a psych capture (3.4).

    Parameters
    ----------
    synth
        The generator's configuration.
    sequence
        A psych sequence name from :func:`~fourdface.synth.plan.psych_sequences`.

    Returns
    -------
    SequenceScenario
        One smile with role ``"psych"``: neutral lead-in (0.5-1 s), onset (0.5-1.5 s),
        apex (1-3 s), offset (0.7-2 s), neutral lead-out (0.5-1 s), the drawn durations
        scaled together to the capture's frame count. A rejected capture's smile has the
        wrong Duchenne marker (see the module docstring).

    Raises
    ------
    KeyError
        If the configuration has no psych sequence of that name.
    """
    matches = [(s, t, v) for s, t, v in plan.psych_sequences(synth) if s.sequence == sequence]
    if not matches:
        raise KeyError(f"no psych sequence {sequence!r} in this configuration")
    seq, smile_type, validated = matches[0]
    duchenne, open_mouth = {name: (d, o) for name, d, o in plan.SMILE_TYPES}[smile_type]
    rng = plan.stream(synth.seed, "psych", sequence, "scenario")
    phases = _split(seq.n_frames, [rng.uniform(lo, hi) for lo, hi in _PSYCH_PHASES_S])
    if validated:
        intensity = rng.uniform(*_PSYCH_INTENSITY)
    else:
        intensity = rng.uniform(*(_REJECTED_D_INTENSITY if duchenne else _REJECTED_ND_INTENSITY))
        duchenne = not duchenne
    smile = _smile(
        phases[0],
        phases[1:4],
        duchenne=duchenne,
        open_mouth=open_mouth,
        intensity=float(intensity),
        role="psych",
    )
    return SequenceScenario(
        dataset="psych",
        sequence=sequence,
        subject=seq.subject,
        n_frames=seq.n_frames,
        fps=synth.fps,
        smiles=[smile],
        speaking=[],
        head=[],
        other=[],
    )


# --- convo -------------------------------------------------------------------------------


class _Side:
    """One side of a conversation while it is being generated: events and occupancy."""

    def __init__(self, sequence: Sequence, fps: int) -> None:
        self.sequence, self.fps, self.n = sequence, fps, sequence.n_frames
        self.turns: list[Interval] = []
        self.speaking: list[Interval] = []
        self.head: list[Interval] = []
        self.other: list[Interval] = []
        self.smiles: list[SmileEvent] = []
        # face: smiles and laughs; own: turns and FC smiles, which backchannels avoid.
        self.busy = {name: np.zeros(self.n, bool) for name in ("face", "head", "voice", "own")}

    def free(self, track: str, start: int, end: int, gap_s: float = 0.0) -> bool:
        """Whether ``[start, end)`` lies in the sequence and ``track`` is free around it."""
        gap = _frames(gap_s, self.fps)
        if start < 0 or end > self.n:
            return False
        return not self.busy[track][max(0, start - gap) : end + gap].any()

    def fits_backchannel(self, start: int, end: int) -> bool:
        """Whether a backchannel may occupy ``[start, end)`` (outside turns and FC smiles)."""
        return self.free("own", start, end)

    def occupy(self, track: str, start: int, end: int) -> None:
        self.busy[track][start:end] = True

    def frontchannel(self) -> list[SmileEvent]:
        return [s for s in self.smiles if s.role == "frontchannel"]

    def gaps(self) -> Iterator[tuple[int, int]]:
        """The listening periods: the frames outside the side's own turns."""
        start = 0
        for turn in self.turns:
            if turn.start > start:
                yield start, turn.start
            start = turn.end
        if start < self.n:
            yield start, self.n

    def scenario(self, conversation: str) -> SequenceScenario:
        """The finished side, every list in time order."""
        return SequenceScenario(
            dataset="convo",
            sequence=self.sequence.sequence,
            subject=self.sequence.subject,
            n_frames=self.n,
            fps=self.fps,
            smiles=sorted(self.smiles, key=lambda s: s.onset_start),
            speaking=sorted(self.speaking, key=lambda i: i.start),
            head=sorted(self.head, key=lambda i: i.start),
            other=sorted(self.other, key=lambda i: (i.start, i.kind)),
            turns=sorted(self.turns, key=lambda i: i.start),
            conversation=conversation,
            side=self.sequence.side,
        )


def _poisson_starts(
    rng: np.random.Generator, rate: float, start: int, end: int, fps: int
) -> list[int]:
    """Start frames of a Poisson process of ``rate`` per second over ``[start, end)``."""
    if end <= start:
        return []
    count = rng.poisson(rate * (end - start) / fps)
    return sorted(rng.integers(start, end, count).tolist())


def _wait(rng: np.random.Generator, mean_s: float, fps: int) -> int:
    """An exponential wait of mean ``mean_s`` seconds, in whole frames (at least 1)."""
    return max(1, _frames(rng.exponential(mean_s), fps))


def _turn_spans(rng: np.random.Generator, n: int, fps: int) -> list[tuple[int, int, int]]:
    """Alternating speaker turns as ``(speaker 0/1, start, end)`` drafts, frames."""
    cap = _TURN_MAX_SHARE * n / fps
    spec = replace(_TURN_S, max=max(_TURN_S.min, min(_TURN_S.max, cap)))
    speaker = int(rng.integers(2))
    t = _frames(rng.uniform(*_FIRST_TURN_S), fps)
    limit = n - _frames(_END_MARGIN_S, fps)
    spans = []
    while t < limit:
        end = min(t + _frames(plan.truncated_normal(rng, spec), fps), limit)
        if end - t >= _frames(_MIN_TURN_S, fps):
            spans.append((speaker, t, end))
        t = end + _uniform_frames(rng, _TURN_GAP_S, fps)
        speaker = 1 - speaker
    return spans


def _speech(rng: np.random.Generator, start: int, end: int, fps: int) -> list[Interval]:
    """Words and fillers filling a turn draft ``[start, end)``, separated by pauses.

    A turn starts and ends with words.
    """
    chunks: list[Interval] = []
    t = start
    while end - t >= max(1, _frames(_MIN_CHUNK_S, fps)):
        if chunks and rng.random() < _P_FILLER:
            kind, value = "utterance_nonverbal", str(rng.choice(_FILLERS))
            length = _uniform_frames(rng, _FILLER_S, fps)
        else:
            kind, value, length = "speech", "words", _uniform_frames(rng, _SPEECH_CHUNK_S, fps)
        chunk_end = min(t + length, end)
        chunks.append(Interval(t, chunk_end, kind, value))
        t = chunk_end + _uniform_frames(rng, _PAUSE_S, fps)
    while chunks[-1].kind != "speech":
        chunks.pop()
    return chunks


def _add_turns(rng: np.random.Generator, sides: tuple[_Side, _Side], fps: int) -> None:
    for speaker, start, end in _turn_spans(rng, sides[0].n, fps):
        side = sides[speaker]
        chunks = _speech(rng, start, end, fps)
        side.speaking += chunks
        turn = Interval(chunks[0].start, chunks[-1].end, "turn", "speaker")
        side.turns.append(turn)
        side.occupy("own", turn.start, turn.end)
        for chunk in chunks:
            side.occupy("voice", chunk.start, chunk.end)


def _smile_frames(rng: np.random.Generator, spec: Duration, fps: int) -> int:
    return max(_MIN_SMILE_FRAMES, _frames(plan.truncated_normal(rng, spec), fps))


def _smile_fits(side: _Side, start: int, end: int, role: str) -> bool:
    """Whether a conversational smile may occupy ``[start, end)`` of ``side``.

    Every smile needs a neutral face around it; a BC smile also needs to lie outside the
    side's turns and FC smiles.
    """
    if not side.free("face", start, end, _SMILE_GAP_S):
        return False
    return role == "frontchannel" or side.fits_backchannel(start, end)


def _place_smile(
    rng: np.random.Generator, side: _Side, start: int, length: int, role: str
) -> SmileEvent:
    """Add a conversational smile of ``length`` frames at ``start``, its character drawn."""
    onset, offset = rng.uniform(*_ONSET_SHARE), rng.uniform(*_OFFSET_SHARE)
    smile = _smile(
        start,
        _split(length, [onset, 1.0 - onset - offset, offset]),
        duchenne=bool(rng.random() < _P_DUCHENNE[role]),
        open_mouth=bool(rng.random() < _P_OPEN[role]),
        intensity=float(rng.uniform(*_INTENSITY[role])),
        role=role,
    )
    side.smiles.append(smile)
    side.occupy("face", start, start + length)
    if role == "frontchannel":
        side.occupy("own", start, start + length)
    return smile


def _try_smile(
    rng: np.random.Generator, side: _Side, start: int, length: int, role: str
) -> SmileEvent | None:
    """Place a conversational smile if it fits (:func:`_smile_fits`), else ``None``."""
    if not _smile_fits(side, start, start + length, role):
        return None
    return _place_smile(rng, side, start, length, role)


def _fc_start_range(turn: Interval, fps: int) -> tuple[int, int]:
    return turn.start, max(turn.start + 1, turn.end - _frames(_FC_START_MARGIN_S, fps))


def _fc_spaced(side: _Side, start: int, window: int) -> bool:
    """Whether an FC smile at ``start`` is a window or more from the side's other FC smiles.

    The spacing keeps every BC smile inside the window of one FC smile only.
    """
    return all(abs(start - fc.onset_start) >= window for fc in side.frontchannel())


def _add_frontchannel_smiles(
    rng: np.random.Generator, side: _Side, spec: Duration, window: int
) -> None:
    """FC smiles starting during the side's turns, each after a random wait.

    The waits are exponential (mean ``_FC_WAIT_S``) and count from the end of the previous
    FC smile; starts stay at least one window apart (:func:`_fc_spaced`).
    """
    fps = side.fps
    for turn in side.turns:
        start, hi = _fc_start_range(turn, fps)
        start += _wait(rng, _FC_WAIT_S, fps)
        while start < hi:
            length = _smile_frames(rng, spec, fps)
            smile = None
            if _fc_spaced(side, start, window):
                smile = _try_smile(rng, side, start, length, "frontchannel")
            if smile is not None:
                start = smile.offset_end + _frames(_SMILE_GAP_S, fps)
            start += _wait(rng, _FC_WAIT_S, fps)


def _offset_frames(rng: np.random.Generator, spec: Offset, fps: int, window: int) -> int:
    """BC start after FC start, frames at ``fps``: gamma with the 60 fps moments, < window."""
    mean, sd = spec.mean * fps / 60.0, spec.sd * fps / 60.0
    for _ in range(100):
        x = mean if mean == 0 or sd == 0 else rng.gamma((mean / sd) ** 2, sd**2 / mean)
        if round(x) < window:
            return round(x)
    return min(round(mean), window - 1)


def _draw_answer(
    rng: np.random.Generator, fc_start: int, synth: SynthParams, fps: int, window: int
) -> tuple[int, int]:
    """Start and length (frames) of a BC smile answering an FC smile that starts at ``fc_start``."""
    offset = _offset_frames(rng, synth.bc_offset_frames_60fps, fps, window)
    return fc_start + offset, _smile_frames(rng, synth.bc_duration_s, fps)


def _answer(
    rng: np.random.Generator,
    fc: SmileEvent,
    listener: _Side,
    synth: SynthParams,
    window: int,
) -> bool:
    """Try to place the listener's BC smile answering ``fc``; whether it was placed."""
    start, length = _draw_answer(rng, fc.onset_start, synth, listener.fps, window)
    return _try_smile(rng, listener, start, length, "backchannel") is not None


def _force_interaction(
    rng: np.random.Generator,
    speaker: _Side,
    listener: _Side,
    synth: SynthParams,
    window: int,
) -> None:
    """Give ``speaker`` one answered FC smile: answer one it has, else plant a new pair."""
    for fc in speaker.frontchannel():
        if any(_answer(rng, fc, listener, synth, window) for _ in range(_FORCE_TRIES)):
            return
    fps = speaker.fps
    for _ in range(_FORCE_TRIES * max(1, len(speaker.turns))):
        turn = speaker.turns[int(rng.integers(len(speaker.turns)))]
        fc_start = int(rng.integers(*_fc_start_range(turn, fps)))
        fc_length = _smile_frames(rng, synth.fc_duration_s, fps)
        bc_start, bc_length = _draw_answer(rng, fc_start, synth, fps, window)
        if (
            _fc_spaced(speaker, fc_start, window)
            and _smile_fits(speaker, fc_start, fc_start + fc_length, "frontchannel")
            and _smile_fits(listener, bc_start, bc_start + bc_length, "backchannel")
        ):
            _place_smile(rng, speaker, fc_start, fc_length, "frontchannel")
            _place_smile(rng, listener, bc_start, bc_length, "backchannel")
            return


def _add_backchannel_smiles(
    rng: np.random.Generator, sides: tuple[_Side, _Side], synth: SynthParams, window: int
) -> None:
    """Answer FC smiles (probability ``_P_ANSWER``); make sure each side has an answer.

    A side with turns whose FC smiles all went unanswered gets one interaction from
    :func:`_force_interaction`.
    """
    fcs = sorted(
        ((fc.onset_start, k, fc) for k, side in enumerate(sides) for fc in side.frontchannel()),
        key=lambda x: x[:2],
    )
    answered = [False, False]
    for _, k, fc in fcs:
        if rng.random() < _P_ANSWER and _answer(rng, fc, sides[1 - k], synth, window):
            answered[k] = True
    for k, side in enumerate(sides):
        if side.turns and not answered[k]:
            _force_interaction(rng, side, sides[1 - k], synth, window)


def _add_isolated_smiles(
    rng: np.random.Generator,
    listener: _Side,
    speaker: _Side,
    spec: Duration,
    window: int,
) -> None:
    """BC-like smiles of the listener outside every interaction window of the speaker."""
    in_window = np.zeros(listener.n, bool)
    for fc in speaker.frontchannel():
        in_window[fc.onset_start : fc.onset_start + window] = True
    for lo, hi in listener.gaps():
        for start in _poisson_starts(rng, _ISOLATED_BC_RATE, lo, hi, listener.fps):
            if not in_window[start]:
                _try_smile(
                    rng, listener, start, _smile_frames(rng, spec, listener.fps), "backchannel"
                )


def _try_interval(
    rng: np.random.Generator,
    side: _Side,
    track: str,
    start: int,
    bounds: tuple[float, float],
    kind: str,
    value: str,
    *,
    backchannel: bool,
) -> Interval | None:
    """Place an interval of drawn length at ``start`` on ``track`` if the side allows it."""
    end = start + _uniform_frames(rng, bounds, side.fps)
    if not side.free(track, start, end, _MOTION_GAP_S if track != "face" else _SMILE_GAP_S):
        return None
    if backchannel and not side.fits_backchannel(start, end):
        return None
    interval = Interval(start, end, kind, value, backchannel)
    side.occupy(track, start, end)
    {"head": side.head, "voice": side.speaking, "face": side.other}[track].append(interval)
    return interval


def _add_listener_cues(rng: np.random.Generator, side: _Side) -> None:
    """Backchannel nods, shakes, "uh-huh"s and "yeah"s in the side's listening periods."""
    fps = side.fps
    for lo, hi in side.gaps():
        for start in _poisson_starts(rng, _LISTENER_NOD[0], lo, hi, fps):
            nod = _try_interval(
                rng, side, "head", start, _LISTENER_NOD[1], "nod", "backchannel", backchannel=True
            )
            if nod and rng.random() < _P_AGREE_NOD:
                side.other.append(Interval(nod.start, nod.end, "agree", "nod", True))
        for start in _poisson_starts(rng, _LISTENER_SHAKE[0], lo, hi, fps):
            shake = _try_interval(
                rng,
                side,
                "head",
                start,
                _LISTENER_SHAKE[1],
                "shake",
                "backchannel",
                backchannel=True,
            )
            if shake and rng.random() < _P_DISAGREE_SHAKE:
                side.other.append(Interval(shake.start, shake.end, "disagree", "shake", True))
        for start in _poisson_starts(rng, _LISTENER_UTTERANCE[0], lo, hi, fps):
            sound = str(rng.choice(_LISTENER_SOUNDS))
            _try_interval(
                rng,
                side,
                "voice",
                start,
                _LISTENER_UTTERANCE[1],
                "utterance_nonverbal",
                sound,
                backchannel=True,
            )
        for start in _poisson_starts(rng, _LISTENER_YEAH[0], lo, hi, fps):
            yeah = _try_interval(
                rng, side, "voice", start, _LISTENER_YEAH[1], "speech", "yeah", backchannel=True
            )
            if yeah:
                side.other.append(Interval(yeah.start, yeah.end, "agree", "yeah", True))


def _add_speaker_head(rng: np.random.Generator, side: _Side) -> None:
    """Nods and shakes that go with speech, starting during the side's turns."""
    for turn in side.turns:
        for (rate, bounds), kind in ((_SPEAKER_NOD, "nod"), (_SPEAKER_SHAKE, "shake")):
            for start in _poisson_starts(rng, rate, turn.start, turn.end, side.fps):
                _try_interval(rng, side, "head", start, bounds, kind, "speech", backchannel=False)


def _add_tilts(rng: np.random.Generator, side: _Side) -> None:
    """In-plane head tilts to the left or right, at any time."""
    for start in _poisson_starts(rng, _TILT[0], 0, side.n, side.fps):
        direction = str(rng.choice(("left", "right")))
        _try_interval(rng, side, "head", start, _TILT[1], "tilt", direction, backchannel=False)


def _add_laughs(rng: np.random.Generator, side: _Side) -> None:
    """Laughs; one that starts while the side listens is a backchannel."""
    for start in _poisson_starts(rng, _LAUGH[0], 0, side.n, side.fps):
        listening = not side.busy["own"][start]
        _try_interval(rng, side, "face", start, _LAUGH[1], "laugh", "laugh", backchannel=listening)


def _conversation_sides(synth: SynthParams, conv: str) -> tuple[Sequence, Sequence]:
    sides = {s.side: s for s in plan.convo_sequences(synth) if s.conversation == conv}
    if set(sides) != {"C1", "C2"}:
        raise KeyError(f"no conversation {conv!r} in this configuration")
    return sides["C1"], sides["C2"]


def conversation_scenario(
    synth: SynthParams, conv: str
) -> tuple[SequenceScenario, SequenceScenario]:
    """The script of one conversation: what each side does (3.3, 6.5.2).

    Parameters
    ----------
    synth
        The generator's configuration.
    conv
        A conversation name from :func:`~fourdface.synth.plan.convo_sequences` (``AB_1``).

    Returns
    -------
    tuple of SequenceScenario
        The C1 side and the C2 side, frames at ``synth.fps``. Smiles have role
        ``"frontchannel"`` or ``"backchannel"``; see the module docstring for the rules.

    Raises
    ------
    KeyError
        If the configuration has no conversation of that name.
    """
    seed, fps = synth.seed, synth.fps
    window = _frames(INTERACTION_WINDOW_S, fps)
    c1, c2 = _conversation_sides(synth, conv)
    sides = (_Side(c1, fps), _Side(c2, fps))

    def rng(part: str) -> np.random.Generator:
        return plan.stream(seed, "convo", conv, part)

    _add_turns(rng("turns"), sides, fps)
    fc_rng = rng("frontchannel")
    for side in sides:
        _add_frontchannel_smiles(fc_rng, side, synth.fc_duration_s, window)
    _add_backchannel_smiles(rng("backchannel"), sides, synth, window)
    iso_rng, cue_rng, head_rng = rng("isolated"), rng("listener"), rng("speaker")
    tilt_rng, laugh_rng = rng("tilts"), rng("laughs")
    for listener, speaker in (sides, sides[::-1]):
        _add_isolated_smiles(iso_rng, listener, speaker, synth.bc_duration_s, window)
    for side in sides:
        _add_listener_cues(cue_rng, side)
        _add_speaker_head(head_rng, side)
        _add_tilts(tilt_rng, side)
        _add_laughs(laugh_rng, side)
    return sides[0].scenario(conv), sides[1].scenario(conv)


def interactions(
    c1: SequenceScenario,
    c2: SequenceScenario,
    fps: int,
    window_s: float = INTERACTION_WINDOW_S,
) -> list[Interaction]:
    """FC -> BC smile interactions of a conversation (6.5.2).

    A backchannel smile of one side answers a frontchannel smile of the other when it
    starts no earlier than the FC smile and less than ``window_s`` after it; the same rule
    applies to smiles recovered from the ELAN files.

    Parameters
    ----------
    c1, c2
        The two sides of the conversation.
    fps
        Capture rate, frames per second.
    window_s
        The interaction window, seconds.

    Returns
    -------
    list of Interaction
        In order of FC start (C1 first on ties).
    """
    window = window_s * fps
    out = []
    for fc_side, bc_side in ((c1, c2), (c2, c1)):
        for fc in (s for s in fc_side.smiles if s.role == "frontchannel"):
            for bc in (s for s in bc_side.smiles if s.role == "backchannel"):
                offset = bc.onset_start - fc.onset_start
                if 0 <= offset < window:
                    out.append(Interaction(fc_side.side, fc, bc_side.side, bc, offset))
    return sorted(out, key=lambda i: (i.fc.onset_start, i.fc_side, i.bc.onset_start))
