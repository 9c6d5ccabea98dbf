"""Planning the synthetic data set from the configuration alone.

The workflow plans its jobs from a manifest; for the synthetic data set that manifest is a
pure function of the configuration (counts, durations and capture rate of the preset, and
the seed), so ``snakemake -n`` knows every sequence and frame before anything is
generated. The generator writes exactly this manifest into the data root.
"""

from __future__ import annotations

import hashlib
import itertools

import numpy as np

from fourdface import __version__
from fourdface.errors import ConfigError
from fourdface.io.manifest import Manifest, Sequence
from fourdface.synth.params import Duration, SynthParams

#: The four psych smile types in the order of Table 3.1: (name, Duchenne, open mouth).
SMILE_TYPES: tuple[tuple[str, bool, bool], ...] = (
    ("D_closed", True, False),
    ("D_open", True, True),
    ("ND_closed", False, False),
    ("ND_open", False, True),
)


def stream(seed: int, *names: str) -> np.random.Generator:
    """An independent random stream for one named part of the data set.

    The same ``seed`` and ``names`` give the same stream on every machine and in every
    process, so per-sequence jobs generate byte-identical files in any order.
    """
    digest = hashlib.sha256("/".join(names).encode()).digest()
    words = np.frombuffer(digest[:16], dtype=np.uint32)
    return np.random.default_rng(np.random.SeedSequence([seed, *words.tolist()]))


def truncated_normal(rng: np.random.Generator, spec: Duration) -> float:
    """One draw of N(mean, sd) clipped to [min, max] by rejection (clip after 100 tries)."""
    for _ in range(100):
        x = rng.normal(spec.mean, spec.sd)
        if spec.min <= x <= spec.max:
            return float(x)
    return float(np.clip(spec.mean, spec.min, spec.max))


def _frames(seconds: float, fps: int) -> int:
    return max(2, round(seconds * fps) + 1)


def psych_sequences(synth: SynthParams) -> list[tuple[Sequence, str, bool]]:
    """The psych smiles: (sequence, smile type, validated) in subject and Table 3.1 order."""
    validated, rejected = synth.psych_validated, synth.psych_unvalidated
    unknown = sorted(set(rejected) - set(validated))
    if unknown:
        raise ConfigError(
            f"synth.psych_unvalidated: subject(s) {', '.join(unknown)} have no "
            "synth.psych_validated entry"
        )
    out = []
    for subject in validated:
        n_valid, n_rejected = validated[subject], rejected.get(subject, (0, 0, 0, 0))
        for (smile, _, _), nv, nr in zip(SMILE_TYPES, n_valid, n_rejected, strict=True):
            for k in range(nv + nr):
                name = f"{subject}_{smile}_{k + 1:02d}"
                rng = stream(synth.seed, "psych", name, "duration")
                n = _frames(truncated_normal(rng, synth.psych_duration_s), synth.fps)
                seq = Sequence("psych", name, subject, n, f"psych/{name}", annotated_frame=0)
                out.append((seq, smile, k < nv))
    return out


def conversation_pairs(subjects: list[str]) -> list[tuple[str, str]]:
    """Every unordered pair of subjects, in order (six pairs for four subjects, 3.3)."""
    return list(itertools.combinations(subjects, 2))


def convo_sequences(synth: SynthParams) -> list[Sequence]:
    """Both sides of every conversation capture.

    Conversation ``i`` is held by pair ``i mod n_pairs`` (session ``i // n_pairs + 1``);
    the subjects swap systems from one session to the next, as the thesis rotated them
    (3.3). Each side's annotated frame is its middle frame.
    """
    pairs = conversation_pairs(synth.subjects)
    n = _frames(synth.conversation_s, synth.fps) - 1
    out = []
    for i in range(synth.conversations):
        a, b = pairs[i % len(pairs)]
        session = i // len(pairs) + 1
        conv = f"{a}{b}_{session}"
        sides = (a, b) if session % 2 else (b, a)
        for side, subject in zip(("C1", "C2"), sides, strict=True):
            name = f"{conv}_{side}"
            out.append(
                Sequence(
                    "convo",
                    name,
                    subject,
                    n,
                    f"convo/{conv}/{name}",
                    annotated_frame=n // 2,
                    conversation=conv,
                    side=side,
                )
            )
    return out


def plan_manifest(synth: SynthParams) -> Manifest:
    """The manifest of the synthetic data set of the generator's configuration."""
    sequences = [s for s, _, _ in psych_sequences(synth)] + convo_sequences(synth)
    return Manifest(
        fps=synth.fps,
        subjects=synth.subjects,
        sequences=sequences,
        name=f"fourdface synthetic ({synth.preset})",
        generator={
            "name": "fourdface.synth",
            "version": __version__,
            "preset": synth.preset,
            "seed": synth.seed,
        },
    )
