"""File-to-file entry points of ``workflow/rules/synth.smk`` (thesis 3.2-3.4 simulated):
the synthetic data root, written where :mod:`fourdface.layout` says (``MANIFEST``,
``PSYCH_LABELS``, ``CONVERSATION_EAF``, the frame folders, ``ANNOTATION``, ``TRUTH``).

``config`` is the generator's configuration (:class:`fourdface.synth.params.SynthParams`:
the ``synth`` section with ``seed`` and ``preset``).
"""

from __future__ import annotations

import logging
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from fourdface import layout
from fourdface.io.elan import write_eaf
from fourdface.io.labels import write_labels
from fourdface.io.landmarks import LANDMARK_NAMES, write_landmark_track
from fourdface.io.manifest import Manifest, Sequence, write_manifest
from fourdface.io.obj import write_obj
from fourdface.io.truth import write_canonical, write_truth_frames
from fourdface.synth.annotate import ANNOTATION_DATE, conversation_tiers, psych_labels
from fourdface.synth.face import Expression
from fourdface.synth.generate import SyntheticFrame, generate_frame, synthetic_sequence
from fourdface.synth.identity import Identity
from fourdface.synth.params import SynthParams
from fourdface.synth.plan import plan_manifest

log = logging.getLogger(__name__)


def synth_manifest(config: SynthParams, manifest: str | Path, labels: str | Path) -> None:
    """Rule ``synth_manifest``: the data root's manifest and psych labels."""
    write_manifest(plan_manifest(config), manifest)
    write_labels(labels, psych_labels(config))
    log.info("wrote %s and %s", manifest, labels)


def synth_conversation(
    config: SynthParams, conv: str, c1: str | Path, c2: str | Path
) -> tuple[Path, Path]:
    """Rule ``synth_conversation``: the two ELAN files of conversation ``conv``
    (:func:`fourdface.synth.annotate.conversation_tiers`); returns ``c1, c2``."""
    paths = []
    for (sequence, tiers), out in zip(conversation_tiers(config, conv), (c1, c2), strict=True):
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        paths.append(write_eaf(out, tiers, media_url=f"./{sequence}/", date=ANNOTATION_DATE))
    log.info("wrote %s and %s", c1, c2)
    return paths[0], paths[1]


def write_synthetic_frame(
    config: SynthParams, frame: SyntheticFrame, k: int, frames_dir: Path, truth_dir: Path
) -> None:
    """Write frame ``k``'s raw OBJ (+ MTL and atlas, ``synth.texture_format``) into
    ``frames_dir`` and its canonical truth into ``truth_dir``."""
    write_obj(
        frame.mesh,
        layout.frame_file(frames_dir, k, ".obj"),
        texture_format=config.texture_format,
    )
    write_canonical(layout.frame_file(truth_dir, k, ".npz"), frame.canonical)


def synth_frame(
    config: SynthParams,
    seq: Sequence,
    identity: Identity,
    expression: Expression,
    k: int,
    frames_dir: str | Path,
    truth_dir: str | Path,
) -> dict[str, Any]:
    """Generate and write one frame of a sequence
    (:func:`fourdface.synth.generate.generate_frame`, :func:`write_synthetic_frame`);
    returns its row of ``frames.csv``."""
    frame = generate_frame(config, seq, identity, expression, k)
    write_synthetic_frame(config, frame, k, Path(frames_dir), Path(truth_dir))
    return frame.record


def synth_sequence(
    config: SynthParams,
    dataset: str,
    sequence: str,
    frames: str | Path,
    annotation: str | Path,
    truth: str | Path,
) -> pd.DataFrame:
    """Rules ``synth_psych_sequence`` and ``synth_convo_side``: one sequence's raw frames,
    annotated frame and ground truth (:func:`fourdface.synth.generate.synthetic_sequence`;
    the files: :mod:`fourdface.synth.generate`'s module notes).

    Returns
    -------
    pandas.DataFrame
        The per-frame record written to ``truth/frames.csv``.
    """
    generated = synthetic_sequence(config, dataset, sequence)
    seq = generated.seq
    frames_dir, truth_dir = Path(frames), Path(truth)
    frames_dir.mkdir(parents=True, exist_ok=True)
    truth_dir.mkdir(parents=True, exist_ok=True)
    truth_points = np.empty((seq.n_frames, len(LANDMARK_NAMES), 3))
    records = []
    for k, frame in enumerate(generated.frames()):
        write_synthetic_frame(config, frame, k, frames_dir, truth_dir)
        records.append(frame.record)
        truth_points[k] = frame.landmarks
    write_landmark_track(layout.truth_landmarks(truth_dir), np.arange(seq.n_frames), truth_points)
    Path(annotation).parent.mkdir(parents=True, exist_ok=True)
    write_landmark_track(annotation, [seq.annotated_frame], generated.annotation()[None])
    table = pd.DataFrame.from_records(records)
    write_truth_frames(truth_dir, table)
    return table


def _sequence_files(root: Path, seq: Sequence) -> tuple[Path, Path, Path]:
    """Frame folder, annotation and truth folder of ``seq`` in the data root ``root``."""
    names = {"dataset": seq.dataset, "sequence": seq.sequence}
    return (
        root / seq.path,
        layout.ANNOTATION.path(root, **names),
        layout.TRUTH.path(root, **names),
    )


def _generate_one(args: tuple[SynthParams, Path, Sequence]) -> str:
    config, root, seq = args
    synth_sequence(config, seq.dataset, seq.sequence, *_sequence_files(root, seq))
    return seq.key


def generate_dataset(config: SynthParams, root: str | Path, *, jobs: int = 1) -> Manifest:
    """Write the whole synthetic data root of a configuration (what the synth rules
    write, for use without Snakemake).

    Parameters
    ----------
    config
        The generator's configuration (:func:`fourdface.config.synth_config`).
    root
        The data root to create.
    jobs
        Sequences generated in parallel (processes).

    Returns
    -------
    Manifest
        The manifest written to ``root/manifest.yaml``.
    """
    root = Path(root)
    manifest = plan_manifest(config)
    write_manifest(manifest, layout.MANIFEST.path(root))
    write_labels(layout.PSYCH_LABELS.path(root), psych_labels(config))
    for conv in sorted({s.conversation for s in manifest.select("convo")}):
        synth_conversation(
            config,
            conv,
            layout.CONVERSATION_EAF.path(root, conv=conv, side="C1"),
            layout.CONVERSATION_EAF.path(root, conv=conv, side="C2"),
        )
    work = [(config, root, seq) for seq in manifest.sequences]
    if jobs == 1:
        done = map(_generate_one, work)
    else:
        # spawned, not forked: a forked child would inherit this process's OpenGL context
        pool = ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"))
        done = pool.map(_generate_one, work)
    for i, key in enumerate(done, start=1):
        log.info("sequence %d/%d done: %s", i, len(work), key)
    if jobs != 1:
        pool.shutdown()
    return manifest
