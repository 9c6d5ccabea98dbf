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

import pandas as pd

from fourdface import layout
from fourdface.io.manifest import Manifest, Sequence, write_manifest
from fourdface.synth.annotate import write_conversation_eafs, write_labels
from fourdface.synth.generate import generate_sequence
from fourdface.synth.params import SynthParams
from fourdface.synth.plan import plan_manifest

log = logging.getLogger(__name__)


def synth_manifest(config: SynthParams, manifest: str | Path, labels: str | Path) -> None:
    """Rule ``synth_manifest``: the data root's manifest and psych labels."""
    write_manifest(plan_manifest(config), manifest)
    write_labels(config, labels)
    log.info("wrote %s and %s", manifest, labels)


def synth_conversation(config: SynthParams, conv: str, c1: str | Path, c2: str | Path) -> None:
    """Rule ``synth_conversation``: the two ELAN files of conversation ``conv``."""
    write_conversation_eafs(config, conv, c1, c2)
    log.info("wrote %s and %s", c1, c2)


def synth_sequence(
    config: SynthParams,
    dataset: str,
    sequence: str,
    frames: str | Path,
    annotation: str | Path,
    truth: str | Path,
) -> pd.DataFrame:
    """Rules ``synth_psych_sequence`` and ``synth_convo_side``: one sequence's raw frames,
    annotated frame and ground truth (:func:`fourdface.synth.generate.generate_sequence`)."""
    return generate_sequence(config, dataset, sequence, frames, annotation, truth)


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
    generate_sequence(config, seq.dataset, seq.sequence, *_sequence_files(root, seq))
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
    write_labels(config, layout.PSYCH_LABELS.path(root))
    for conv in sorted({s.conversation for s in manifest.select("convo")}):
        write_conversation_eafs(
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
