"""File-to-file entry points of ``workflow/rules/clean.smk`` (thesis 4.2-4.7): a chunk of
raw frames cleaned with their Unified Texture Maps (:data:`fourdface.layout.CLEAN_CHUNK`),
and a sequence's QC table with the failed-frame replacements of 4.7
(:data:`fourdface.layout.CLEAN_QC`). One frame's cleaning is
:func:`fourdface.preprocess.preprocess_frame`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from fourdface import layout
from fourdface.errors import FourDFaceError
from fourdface.io.manifest import Sequence as ManifestSequence
from fourdface.io.manifest import chunk_frames_range, frame_files
from fourdface.mesh.replacement import apply_replacements
from fourdface.preprocess import (
    DEFAULT_UTM,
    THESIS_CLEANING,
    CleanParams,
    UtmParams,
    preprocess_frame,
)

log = logging.getLogger(__name__)


def clean_chunk(
    data_root: str | Path,
    sequence: ManifestSequence,
    chunk: str,
    chunk_frames: int,
    out_dir: str | Path,
    *,
    clean: CleanParams,
    utm: UtmParams,
) -> pd.DataFrame:
    """Rule ``clean_chunk``: clean chunk ``chunk`` of ``sequence``'s raw frames (found in
    ``data_root`` as its manifest entry says) into ``out_dir``; see :func:`preprocess_chunk`."""
    frames = chunk_frames_range(chunk, chunk_frames, sequence.n_frames)
    raw = frame_files(data_root, sequence)[frames.start : frames.stop]
    return preprocess_chunk(raw, frames.start, out_dir, clean=clean, utm=utm)


def clean_qc(chunk_dirs: Sequence[str | Path], output: str | Path) -> pd.DataFrame:
    """Rule ``clean_qc``: write a sequence's QC table (:func:`sequence_qc`) to ``output``."""
    qc = sequence_qc(chunk_dirs)
    qc.to_csv(output, index=False)
    log.info("%d frames, %d failed and replaced", len(qc), int(qc["replaced"].sum()))
    return qc


def preprocess_chunk(
    raw_frames: Sequence[str | Path],
    first_frame: int,
    out_dir: str | Path,
    *,
    clean: CleanParams = THESIS_CLEANING,
    utm: UtmParams = DEFAULT_UTM,
) -> pd.DataFrame:
    """Pre-process consecutive frames; a failing frame is recorded with its reason.

    Parameters
    ----------
    raw_frames
        The raw OBJ files of frames ``first_frame, first_frame + 1, ...``.
    first_frame
        Index of the first of them in the sequence.
    out_dir
        Folder of the cleaned ``frame_NNNNN.obj`` / ``.png`` files and of ``qc.csv``.
    clean, utm
        The ``clean`` and ``utm`` sections of the configuration.

    Returns
    -------
    pandas.DataFrame
        One row per frame (``frame``, ``raw``, ``ok``, ``reason`` and the QC record),
        also written to ``out_dir/qc.csv``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for offset, raw in enumerate(raw_frames):
        k = first_frame + offset
        row: dict[str, Any] = {"frame": k, "raw": Path(raw).name, "ok": True, "reason": ""}
        try:
            row.update(
                preprocess_frame(raw, layout.frame_file(out_dir, k, ".obj"), clean=clean, utm=utm)
            )
        except (FourDFaceError, ValueError) as exc:  # recorded, replaced by the 4.7 rule
            row.update(ok=False, reason=str(exc))
            log.warning("frame %d failed: %s", k, exc)
        rows.append(row)
        log.info("frame %d: %s", k, "ok" if row["ok"] else "FAILED")
    table = pd.DataFrame(rows)
    counts = table.columns.difference(["frame", "raw", "ok", "reason"])
    table[counts] = table[counts].fillna(0)  # a kind of repair a frame did not need
    table.to_csv(layout.qc_file(out_dir), index=False)
    return table


def sequence_qc(chunk_dirs: Sequence[str | Path]) -> pd.DataFrame:
    """The per-sequence QC table: every chunk's rows, with the failed-frame replacements.

    Returns
    -------
    pandas.DataFrame
        One row per frame with ``chunk`` (the folder holding the frame's files) and
        ``source_frame`` / ``source_chunk`` (whose cleaned mesh stands for it, 4.7).
    """
    tables = []
    for folder in chunk_dirs:
        table = pd.read_csv(layout.qc_file(folder), keep_default_na=False)
        table.insert(1, "chunk", Path(folder).name)
        tables.append(table)
    qc = apply_replacements(pd.concat(tables, ignore_index=True))
    chunk_of = dict(zip(qc["frame"], qc["chunk"], strict=True))
    qc["source_chunk"] = qc["source_frame"].map(chunk_of)
    return qc
