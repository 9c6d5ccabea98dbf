"""File-to-file entry point of rule ``registration_eval`` (thesis 5.7.2): the accuracy of
the registered frames against the synthetic ground truth (:mod:`fourdface.io.truth`),
through the canonical chart coordinate of every mask vertex
(:mod:`fourdface.register.evaluate`)."""

from __future__ import annotations

import logging
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.errors import CaptureFormatError
from fourdface.io.cleaned import cleaned_frame_sources
from fourdface.io.landmarks import read_landmark_track
from fourdface.io.manifest import Sequence as ManifestSequence
from fourdface.io.manifest import frame_files
from fourdface.io.mask import read_mask
from fourdface.io.obj import read_obj
from fourdface.io.registered import read_register_qc, read_shape, registered_frame_paths
from fourdface.io.tables import write_table
from fourdface.io.truth import read_canonical
from fourdface.register.evaluate import canonical_of, frame_errors, summarise

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]


def mask_canonical(
    mask_source: npt.ArrayLike,
    reference_obj: str | Path,
    raw_obj: str | Path,
    truth_npz: str | Path,
) -> FloatArray:
    """``(n_mask, 2)`` canonical ``st`` of the mask's vertices.

    Parameters
    ----------
    mask_source
        ``(n_mask,)`` reference-frame vertex of each mask vertex.
    reference_obj
        The cleaned reference frame the mask was cut from.
    raw_obj, truth_npz
        Its raw frame and that frame's ground truth.
    """
    reference = read_obj(reference_obj, load_texture=False)
    raw = read_obj(raw_obj, load_texture=False)
    st = canonical_of(reference.vertices, raw.vertices, read_canonical(truth_npz))
    return st[np.asarray(mask_source, dtype=np.int64)]


def evaluate_sequence(
    chunk_dirs: list[str | Path],
    mask_faces: npt.ArrayLike,
    mask_st: npt.ArrayLike,
    clean_qc: str | Path,
    raw_frames: list[Path],
    truth_dir: str | Path,
) -> pd.DataFrame:
    """Per-frame errors of one registered sequence (rows of :meth:`FrameErrors.summary`).

    Parameters
    ----------
    chunk_dirs
        The sequence's registered chunk folders.
    mask_faces, mask_st
        The mask's triangles and its vertices' canonical coordinates.
    clean_qc
        The sequence's cleaning ``qc.csv`` (which cleaned file each frame used).
    raw_frames
        The sequence's raw OBJ files, by frame.
    truth_dir
        ``truth/<dataset>/<sequence>``: ``frame_NNNNN.npz`` and ``landmarks.csv``.

    Returns
    -------
    pandas.DataFrame
        One row per registered frame: ``frame, source_frame``, the errors, ``seconds``.
    """
    truth_dir = Path(truth_dir)
    sources = cleaned_frame_sources(clean_qc)
    true_frames, true_points, _ = read_landmark_track(truth_dir / layout.TRUTH_LANDMARKS_NAME)
    landmarks_of = dict(zip(true_frames.tolist(), true_points, strict=True))
    seconds = pd.concat([read_register_qc(d) for d in chunk_dirs]).set_index("frame")["seconds"]
    rows = []
    for k, npz, _ in registered_frame_paths(chunk_dirs):
        source = int(sources.loc[k, "source_frame"])
        cleaned = read_obj(sources.loc[k, "path"], load_texture=False)
        raw = read_obj(raw_frames[source], load_texture=False)
        registered = read_shape(npz).astype(np.float64)
        errors = frame_errors(
            registered,
            mask_faces,
            mask_st,
            cleaned.vertices,
            cleaned.faces,
            raw.vertices,
            read_canonical(layout.frame_file(truth_dir, source, ".npz")),
            landmarks_of[source],
        )
        rows.append({"frame": k, "source_frame": source, **errors.summary(), "seconds": seconds[k]})
    return pd.DataFrame(rows)


def evaluate_dataset(
    sequences: list[tuple[str, list[Path], Path, list[Path], Path]],
    mask_obj: str | Path,
    reference: tuple[Path, int, list[Path], Path],
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per-frame errors of registered sequences and their summary per sequence and overall.

    Parameters
    ----------
    sequences
        Per sequence: ``(name, registered chunk folders, cleaning qc.csv, raw frame OBJs,
        truth folder)``.
    mask_obj
        The mask OBJ (its ``<stem>_source.npy`` says which reference vertex each mask
        vertex is).
    reference
        ``(cleaning qc.csv, annotated frame, raw frame OBJs, truth folder)`` of the
        reference sequence the mask was cut from.

    Returns
    -------
    frames, summary : pandas.DataFrame
        One row per registered frame (``sequence, frame, ...``); the mean of every error
        column per sequence and over all frames (``sequence == "all"``).
    """
    mask_obj = Path(mask_obj)
    mask = read_mask(mask_obj)
    if mask.source_vertices is None:
        raise CaptureFormatError(mask_obj, "a hand-made mask has no ground-truth correspondence")
    ref_qc, ref_frame, ref_raw, ref_truth = reference
    ref_source = cleaned_frame_sources(ref_qc).loc[ref_frame]
    source = int(ref_source["source_frame"])
    st = mask_canonical(
        mask.source_vertices,
        ref_source["path"],
        ref_raw[source],
        layout.frame_file(Path(ref_truth), source, ".npz"),
    )
    tables = []
    for name, chunk_dirs, clean_qc, raw, truth in sequences:
        table = evaluate_sequence(chunk_dirs, mask.faces, st, clean_qc, raw, truth)
        table.insert(0, "sequence", name)
        tables.append(table)
    frames = pd.concat(tables, ignore_index=True)
    per_sequence = summarise(frames, ["sequence"])
    overall = summarise(frames)
    overall.insert(0, "sequence", "all")
    return frames, pd.concat([per_sequence, overall], ignore_index=True)


def registration_eval(
    data_root: str | Path,
    sequences: Sequence[ManifestSequence],
    registered: Iterable[str | Path],
    clean_qc: Sequence[str | Path],
    truth: Sequence[str | Path],
    mask_obj: str | Path,
    reference: ManifestSequence,
    reference_qc: str | Path,
    reference_truth: str | Path,
    frames_out: str | Path,
    summary_out: str | Path,
) -> pd.DataFrame:
    """Rule ``registration_eval``: :func:`evaluate_dataset` of a data set's ``sequences``
    (their registered chunk folders among ``registered``, their cleaning ``qc.csv`` and
    truth folders in the same order), the mask cut from ``reference``'s annotated frame.
    Writes the per-frame errors and their summary; returns the summary."""
    root = Path(data_root)
    folders = [Path(p) for p in registered]
    table = [
        (
            s.sequence,
            [p for p in folders if p.parent.name == s.sequence],
            Path(qc),
            frame_files(root, s),
            Path(t),
        )
        for s, qc, t in zip(sequences, clean_qc, truth, strict=True)
    ]
    ref = (
        Path(reference_qc),
        reference.annotated_frame,
        frame_files(root, reference),
        Path(reference_truth),
    )
    frames, summary = evaluate_dataset(table, mask_obj, ref)
    write_table(frames_out, frames)
    write_table(summary_out, summary)
    log.info("registration errors:\n%s", summary.to_string(index=False))
    return summary
