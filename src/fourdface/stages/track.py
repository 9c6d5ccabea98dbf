"""File-to-file entry points of ``workflow/rules/track.smk`` (thesis 5.5): a sequence's
landmarks tracked through its cleaned frames (:data:`fourdface.layout.TRACK`), the
automatic annotation of a sequence without one (:data:`fourdface.layout.INIT_LANDMARKS`,
issue #10), a real data root's annotation imported into the work tree in mm
(:data:`fourdface.layout.IMPORTED_ANNOTATION`), and on synthetic data the tracking error
against the ground truth.

A sequence's cleaned frames are found through its cleaning QC table
(:func:`fourdface.io.cleaned.cleaned_frame_paths`: a failed frame is tracked on its 4.7
replacement).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface import layout
from fourdface.config import TrackSettings
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.cleaned import CleanedFrames, cleaned_frame_paths
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    inter_ocular_distance,
    is_landmark_track,
    read_annotation,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
)
from fourdface.io.obj import read_obj
from fourdface.io.tables import write_table
from fourdface.io.tracks import write_tracks
from fourdface.landmarks.init import initialise_landmarks, template_reference
from fourdface.register.dense import DenseParams
from fourdface.track.evaluate import evaluate_tracks, tracking_summary
from fourdface.track.flow import track_sequence_flow
from fourdface.track.sequence import Tracks, track_sequence, track_sequence_dense

log = logging.getLogger(__name__)

PLAUSIBLE_IOD_MM = (40.0, 200.0)
"""Inter-ocular distances (outer eye corners, mm) outside which an imported annotation is
reported as probably in other units than the manifest's ``units`` say (adults: ~90)."""


def import_annotation(
    source: str | Path, frame: int, output: str | Path, *, mm_per_unit: float = 1.0
) -> np.ndarray:
    """Rule ``import_annotation``: a data root's annotation of one sequence, checked and
    written into the work tree in mm, so that no stage reads the data root's units.

    Parameters
    ----------
    source
        The data root's ``annotations/<dataset>/<sequence>.csv``: 28 named landmarks,
        ``frame, landmark, x, y, z`` (or ``landmark, x, y, z`` for the annotated frame),
        in the data root's units.
    frame
        The sequence's ``annotated_frame`` in the manifest.
    output
        The table to write: one frame, ``frame, landmark, x, y, z``, mm.
    mm_per_unit
        Millimetres per unit of the data root (:attr:`~fourdface.io.manifest.Manifest.
        mm_per_unit`).

    Returns
    -------
    numpy.ndarray
        ``(28, 3)`` landmarks, mm.

    Raises
    ------
    CaptureFormatError
        The table is malformed (see :func:`~fourdface.io.landmarks.read_landmark_track`),
        or it does not annotate the manifest's annotated frame.
    """
    source = Path(source)
    if is_landmark_track(source):
        frames, points, _ = read_landmark_track(source)
        hit = np.flatnonzero(frames == frame)
        if hit.size == 0:
            raise CaptureFormatError(
                source,
                f"annotates frame(s) {', '.join(map(str, frames[:5]))}, but the manifest "
                f"says the sequence's annotated_frame is {frame}",
            )
        points = points[hit[0]]
    else:
        points = read_landmarks(source)
    points = points * mm_per_unit
    write_landmark_track(output, [frame], points[None])
    iod = float(inter_ocular_distance(points))
    low, high = PLAUSIBLE_IOD_MM
    if not low <= iod <= high:
        log.warning(
            "%s: inter-ocular distance %.4g mm after scaling by %g mm per unit; is the "
            "manifest's `units` right?",
            source,
            iod,
            mm_per_unit,
        )
    log.info("%s: frame %d imported, IOD %.1f mm", source, frame, iod)
    return points


def track_cleaned_sequence(
    clean: str | Path,
    annotation: str | Path,
    output: str | Path,
    track: TrackSettings,
    *,
    frame: int | None = None,
    dense: DenseParams | None = None,
) -> Tracks:
    """Rule ``track_sequence``: track a sequence's cleaned frames from its annotation file
    and write the landmark table.

    Parameters
    ----------
    clean
        The sequence's cleaning ``qc.csv`` (or a folder of cleaned frames,
        :func:`fourdface.io.cleaned.cleaned_frame_paths`).
    annotation
        The annotated frame's landmark file.
    output
        The track table to write (:func:`fourdface.io.tracks.write_tracks`).
    track
        The ``track`` section: ``method`` ``descriptor`` (the thesis's tracker, its
        ``search``) or ``dense`` (:func:`~fourdface.track.sequence.track_sequence_dense`
        with ``dense``).
    frame
        The annotated frame, when the annotation file has no frame column.

    Progress is logged every 10 %.
    """
    frames = CleanedFrames(cleaned_frame_paths(clean))
    annotated, landmarks = read_annotation(annotation, frame)
    step = max(1, len(frames) // 10)

    def report(done: int, total: int) -> None:
        if done % step == 0 or done == total:
            log.info("%s: tracked %d/%d frames", clean, done, total)

    if track.method == "dense":
        tracks = track_sequence_dense(
            frames, annotated, landmarks, dense, progress=report, source_frame=frames.source_frames
        )
    else:
        tracks = track_sequence(
            frames,
            annotated,
            landmarks,
            track.search,
            progress=report,
            source_frame=frames.source_frames,
        )
    write_tracks(output, tracks)
    log.info(
        "%s: %d frames in %.1f s (%.1f frames/s) from frame %d",
        clean,
        tracks.n_frames,
        tracks.seconds,
        tracks.n_frames / max(tracks.seconds, 1e-9),
        annotated,
    )
    return tracks


def track_folder(
    clean: str | Path,
    output: str | Path,
    track: TrackSettings,
    *,
    annotation: str | Path | None = None,
    frame: int | None = None,
    dense: DenseParams | None = None,
) -> tuple[Tracks, Path]:
    """What ``fourdface track`` runs: :func:`track_cleaned_sequence` on a clean folder, from
    its annotation or, without one, from an automatic one.

    Parameters
    ----------
    clean, output, track, dense
        As :func:`track_cleaned_sequence` (``clean``: a sequence's clean folder as
        ``fourdface clean`` or the workflow writes it, its ``qc.csv``, or a folder of
        ``frame_NNNNN.obj`` files).
    annotation
        The annotated frame's landmarks; None to place them automatically on ``frame``
        (:func:`initialise_sequence` from the template face, as rule
        ``initialise_landmarks`` does for a sequence without annotation), written beside
        ``output`` as ``<stem>_annotation.csv`` with its QC record ``<stem>_init.csv``.
    frame
        The annotated frame: the one to annotate automatically (default 0, the
        manifest's default for a psych capture), or the frame of an ``annotation`` file
        without a frame column.

    Returns
    -------
    tracks : Tracks
        The landmark track (also written to ``output``).
    annotation : Path
        The annotation it was tracked from (given or written).
    """
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    if annotation is None:
        annotation = output.with_name(f"{output.stem}_annotation.csv")
        initialise_sequence(
            clean, frame or 0, annotation, output.with_name(f"{output.stem}_init.csv")
        )
        frame = None
    tracks = track_cleaned_sequence(clean, annotation, output, track, frame=frame, dense=dense)
    return tracks, Path(annotation)


def initialise_sequence(
    clean: str | Path,
    frame: int,
    output: str | Path,
    record: str | Path,
    *,
    reference_clean: str | Path | None = None,
    reference_annotation: str | Path | None = None,
) -> np.ndarray:
    """Rule ``initialise_landmarks``: place the landmarks of ``frame`` of a cleaned
    sequence automatically (:func:`fourdface.landmarks.init.initialise_landmarks`).

    The reference is an annotated cleaned frame of the data root or, where none is
    annotated, the synthetic template face
    (:func:`~fourdface.landmarks.init.template_reference`). The landmark file has the
    layout of a person's annotation (``frame, landmark, x, y, z``) so tracking reads
    either; the one-row QC record says it was placed automatically and how well the fit
    went.

    Parameters
    ----------
    clean
        The sequence's cleaning ``qc.csv`` (or clean folder).
    frame
        The frame to annotate (a failed frame uses its replacement, 4.7).
    output, record
        The landmark file to write (one frame, with its index) and the QC record (CSV).
    reference_clean, reference_annotation
        An annotated sequence to take the reference from (its cleaning ``qc.csv`` and
        its annotation); both None for the template face.

    Returns
    -------
    numpy.ndarray
        ``(28, 3)`` landmarks on the frame's surface, mm.
    """
    target = read_obj(cleaned_frame_paths(clean)[frame], load_texture=False)
    if reference_annotation is None:
        ref_v, ref_f, ref_lm = template_reference()
        source = "template face"
    else:
        ref_frame, ref_lm = read_annotation(reference_annotation)
        ref_path = cleaned_frame_paths(reference_clean)[ref_frame]
        ref = read_obj(ref_path, load_texture=False)
        ref_v, ref_f = ref.vertices, ref.faces
        source = f"{reference_annotation} (frame {ref_frame})"
    points, diagnostics = initialise_landmarks(ref_v, ref_f, ref_lm, target.vertices, target.faces)
    table = pd.DataFrame(points, columns=["x", "y", "z"])
    table.insert(0, "landmark", LANDMARK_NAMES)
    table.insert(0, "frame", frame)
    write_table(output, table)
    qc = {"frame": frame, **diagnostics.to_record(), "init_reference": source}
    write_table(record, pd.DataFrame([qc]))
    log.info("%s: frame %d landmarks placed automatically from %s", clean, frame, source)
    return points


def track_eval(
    sequences: Sequence[str],
    tracks: Sequence[str | Path],
    truth: Sequence[str | Path],
    annotated: Sequence[int],
    psych: Sequence[str],
    fps: float,
    errors_out: str | Path,
    summary_out: str | Path,
) -> pd.DataFrame:
    """Rule ``track_eval``: tracking error against the synthetic ground truth (5.7.1).

    ``sequences``, ``tracks``, ``truth`` (:data:`fourdface.layout.TRUTH` folders) and
    ``annotated`` (annotated frames) run in step; ``psych`` names the psych smile
    sequences of the thesis's protocols. Writes the per-frame errors and the summary
    (:func:`fourdface.track.evaluate.tracking_summary`); returns the summary.
    """
    parts = []
    for name, track, truth_dir, frame in zip(sequences, tracks, truth, annotated, strict=True):
        true = read_landmark_track(layout.truth_landmarks(truth_dir))[:2]
        try:
            parts.append(
                evaluate_tracks({name: read_landmark_track(track)[:2]}, {name: true}, {name: frame})
            )
        except FourDFaceError as error:  # name the files
            raise FourDFaceError(f"{track} against {truth_dir}: {error}") from error
    errors = pd.concat(parts, ignore_index=True)
    write_table(errors_out, errors)
    summary = tracking_summary(errors, list(psych), fps)
    write_table(summary_out, summary)
    return summary


def track_flow(clean: str | Path, annotation: str | Path, output: str | Path) -> Tracks:
    """Rule ``track_flow``: the 2D baseline the thesis argues against (5.5), the landmarks
    followed by optical flow on fixed-camera renders of the cleaned frames
    (:func:`fourdface.track.flow.track_sequence_flow`), written as a track table.

    Parameters are those of :func:`track_cleaned_sequence`.
    """
    frames = CleanedFrames(cleaned_frame_paths(clean))
    tracks = track_sequence_flow(
        frames, *read_annotation(annotation), source_frame=frames.source_frames
    )
    write_tracks(output, tracks)
    log.info("%s: optical flow through %d frames in %.1f s", clean, tracks.n_frames, tracks.seconds)
    return tracks
