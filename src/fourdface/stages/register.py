"""File-to-file entry points of ``workflow/rules/register.smk`` (thesis 5.6): the
registration mask, the subject's averaged annotations and the registration of a chunk of
cleaned frames. The registration's accuracy against the synthetic ground truth is
:mod:`fourdface.stages.register_eval`'s.

The registration itself (:mod:`fourdface.register`) takes and returns arrays; this module
reads the work tree's cleaned frames, tracks and masks and writes ``register/mask.obj``
and the files beside it (:mod:`fourdface.io.mask`, :func:`make_registration_mask`) and
per chunk folder ``register/{dataset}/{sequence}/{chunk}/`` the registered frames and the
chunk's ``qc.csv`` (:mod:`fourdface.io.registered`). A frame that fails is recorded with
its error and has no files.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.config import RegisterSettings
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.experiments.smiles import sequence_smiles, smile_frames
from fourdface.io.cleaned import cleaned_frame_sources, read_frame_surface
from fourdface.io.landmarks import (
    check_landmark_array,
    inter_ocular_distance,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
)
from fourdface.io.manifest import Sequence as ManifestSequence
from fourdface.io.manifest import chunk_frames_range, chunks
from fourdface.io.mask import (
    mask_from_obj,
    mask_landmarks_path,
    read_mask,
    write_coverage,
    write_mask,
)
from fourdface.io.obj import read_obj
from fourdface.io.registered import write_register_qc, write_registered_frame
from fourdface.io.smiles import read_smile_table
from fourdface.io.tables import write_table
from fourdface.mesh.frame import FrameSurface
from fourdface.register.consensus import subject_consensus
from fourdface.register.dense import DenseParams, DenseReference
from fourdface.register.frames import (
    RegisteredFrame,
    RegistrationError,
    register_frame,
    register_from_reference,
)
from fourdface.register.mask import MaskError, RegistrationMask, auto_mask
from fourdface.register.texture import mask_coverage

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]


def mask_from_reference(
    reference_obj: str | Path, landmarks_path: str | Path, margin_iod: float, *, frame: int
) -> RegistrationMask:
    """:func:`auto_mask` of a cleaned frame file and its annotation file.

    Parameters
    ----------
    reference_obj
        The cleaned reference frame (OBJ).
    landmarks_path
        Its annotated landmarks (one-frame table or track holding ``frame``).
    margin_iod
        See :func:`auto_mask`.
    frame
        Frame index of the annotation to read.
    """
    mesh = read_obj(reference_obj, load_texture=False)
    landmarks = read_landmarks(landmarks_path, frame=frame)
    try:
        return auto_mask(mesh.vertices, mesh.faces, landmarks, margin_iod)
    except MaskError as exc:
        raise MaskError(f"{reference_obj}: {exc}") from exc


def make_registration_mask(
    clean_qc: str | Path,
    annotation: str | Path,
    obj_path: str | Path,
    landmarks_path: str | Path,
    *,
    mask: str = "auto",
    margin_iod: float,
    texture_size: int,
    truth: str | Path | None = None,
    mm_per_unit: float = 1.0,
) -> RegistrationMask:
    """Build and write the registration mask of the workflow (rule ``registration_mask``).

    Parameters
    ----------
    clean_qc
        The cleaning ``qc.csv`` of the reference sequence (its folder holds the chunks).
    annotation
        The reference sequence's annotated frame (28 landmarks, one frame).
    obj_path, landmarks_path
        The mask OBJ and landmark table to write; the valid-texel image
        (:func:`~fourdface.io.mask.coverage_path`, side ``texture_size``) and the
        reference vertex of each mask vertex (:func:`~fourdface.io.mask.source_path`) go
        beside the OBJ.
    mask
        ``"auto"`` or the path of a hand-made mask OBJ (its landmarks: a
        ``<stem>_landmarks.csv`` beside it if there is one, else the annotation snapped
        onto it).
    margin_iod
        Margin of the automatic mask, share of the IOD.
    texture_size
        Side of the registered texture maps, texels.
    truth
        A landmark track (or a folder holding it as ``landmarks.csv``) to take the
        annotated frame's landmarks from instead of ``annotation``: the synthetic truth,
        when frames are registered with their true landmarks too.
    mm_per_unit
        Millimetres per unit of a hand-made mask OBJ and of its own landmark table (the
        data root's units, like the captures it was cut from); the annotation is in mm.
    """
    frames, _, _ = read_landmark_track(annotation)
    if len(frames) != 1:
        raise CaptureFormatError(annotation, f"holds {len(frames)} annotated frames, not 1")
    if truth is not None:
        truth = Path(truth)
        annotation = truth / layout.TRUTH_LANDMARKS_NAME if truth.is_dir() else truth
    if mask == "auto":
        source = cleaned_frame_sources(clean_qc).loc[int(frames[0]), "path"]
        result = mask_from_reference(source, annotation, margin_iod, frame=int(frames[0]))
    else:
        own = mask_landmarks_path(mask)
        result = (
            mask_from_obj(mask, own, mm_per_unit=mm_per_unit, landmarks_mm_per_unit=mm_per_unit)
            if own.is_file()
            else mask_from_obj(mask, annotation, frame=int(frames[0]), mm_per_unit=mm_per_unit)
        )
    write_mask(result, obj_path, landmarks_path)
    write_coverage(obj_path, mask_coverage(result.uv, result.faces, texture_size))
    return result


def registration_mask(
    clean_qc: str | Path,
    annotation: str | Path,
    obj_path: str | Path,
    landmarks_path: str | Path,
    register: RegisterSettings,
    *,
    truth: str | Path | None = None,
    subject_annotations: str | Path | None = None,
    sequence: ManifestSequence | None = None,
    mm_per_unit: float = 1.0,
) -> RegistrationMask:
    """Rule ``registration_mask``: :func:`make_registration_mask` with the ``register``
    section's mask, margin and texture size (a hand-made mask in the data root's units,
    ``mm_per_unit``); with ``subject_annotations`` (the folder of
    :func:`subject_annotations`, ``register.annotation: subject``) the reference
    ``sequence``'s landmarks come from there instead of ``annotation``."""
    if subject_annotations is not None:
        if sequence is None:
            raise ValueError("subject_annotations needs the reference sequence")
        annotation = layout.subject_annotation(
            subject_annotations, sequence.dataset, sequence.sequence
        )
    mask = make_registration_mask(
        clean_qc,
        annotation,
        obj_path,
        landmarks_path,
        mask=register.mask,
        margin_iod=register.mask_margin_iod,
        texture_size=register.texture_size,
        truth=truth,
        mm_per_unit=mm_per_unit,
    )
    log.info("registration mask: %d vertices, %d faces", len(mask.vertices), len(mask.faces))
    return mask


def subject_annotations(
    clean_qcs: Sequence[str | Path],
    annotations: Sequence[str | Path],
    sequences: Sequence[ManifestSequence],
    out_dir: str | Path,
    *,
    dense: DenseParams | None = None,
) -> pd.DataFrame:
    """Rule ``subject_annotations``: a subject's annotations averaged through the dense
    maps between its captures (:func:`fourdface.register.consensus.subject_consensus`),
    on the first sequence's annotated frame.

    Parameters
    ----------
    clean_qcs, annotations
        Per sequence: its cleaning ``qc.csv`` and its annotation (one annotated frame).
    sequences
        The subject's sequences, the reference first.
    out_dir
        The folder to write: ``{dataset}/{sequence}.csv`` (the landmarks of each
        sequence's annotated frame) and ``qc.csv``.

    Returns
    -------
    pandas.DataFrame
        ``dataset, sequence, frame, used, icp_residual_mm, moved_pct_iod`` per sequence:
        whether it took part, the larger ICP residual of its maps and how far its
        landmarks moved from its own annotation (mean, % IOD).
    """
    if not len(clean_qcs) == len(annotations) == len(sequences) > 0:
        raise ValueError("one cleaning QC table and annotation per sequence expected")
    frames, own = [], []
    for qc, annotation, seq in zip(clean_qcs, annotations, sequences, strict=True):
        k, points, _ = read_landmark_track(annotation)
        if len(k) != 1 or int(k[0]) != seq.annotated_frame:
            raise CaptureFormatError(
                annotation, f"must hold the one annotated frame {seq.annotated_frame}"
            )
        own.append(check_landmark_array(points[0], f"{annotation}"))
        sources = cleaned_frame_sources(qc)
        if seq.annotated_frame not in sources.index:
            raise CaptureFormatError(qc, f"has no frame {seq.annotated_frame}")
        frames.append(read_frame_surface(sources.loc[seq.annotated_frame, "path"]))
    found = subject_consensus(frames, own, dense)
    out_dir = Path(out_dir)
    rows = []
    for i, seq in enumerate(sequences):
        path = layout.subject_annotation(out_dir, seq.dataset, seq.sequence)
        path.parent.mkdir(parents=True, exist_ok=True)
        write_landmark_track(path, [seq.annotated_frame], found.landmarks[i][None])
        moved = np.linalg.norm(found.landmarks[i] - own[i], axis=1).mean()
        rows.append(
            {
                "dataset": seq.dataset,
                "sequence": seq.sequence,
                "frame": seq.annotated_frame,
                "used": bool(found.used[i]),
                "icp_residual_mm": round(float(found.residual[i]), 4),
                "moved_pct_iod": round(100 * moved / inter_ocular_distance(own[i]), 3),
            }
        )
    table = pd.DataFrame(rows)
    write_table(layout.qc_file(out_dir), table)
    log.info(
        "%d of %d annotations averaged; landmarks moved %.2f %% IOD on average",
        int(found.used.sum()),
        len(sequences),
        table["moved_pct_iod"].mean(),
    )
    return table


# ------------------------------------------------------- registered chunks
def register_chunk(
    mask_obj: str | Path,
    mask_landmarks: str | Path,
    clean_qc: str | Path,
    track: str | Path,
    sequence: ManifestSequence,
    chunk: str,
    chunk_frames: int,
    out_dir: str | Path,
    *,
    register: RegisterSettings,
    dense: DenseParams,
    smiles: str | Path | None = None,
    subject_annotations: str | Path | None = None,
) -> pd.DataFrame:
    """Rule ``register_chunk``: chunk ``chunk`` (of ``chunk_frames`` frames) of ``sequence``
    registered to the mask of :func:`make_registration_mask`; see :func:`register_frames`.

    With ``smiles`` (a smile table, ``register.frames: smiles``) only the chunk's frames
    inside one of the sequence's smiles are registered: the frames the models read. A
    sequence the table does not list (an unvalidated psych capture) is registered whole,
    as the figures may draw it. With ``subject_annotations`` (:func:`subject_annotations`'
    folder) the sequence's annotated frame takes its landmarks from there, not ``track``.
    """
    if subject_annotations is not None:
        track = layout.subject_annotation(subject_annotations, sequence.dataset, sequence.sequence)
    frames = chunk_frames_range(chunk, chunk_frames, sequence.n_frames)
    if smiles is not None:
        rows = sequence_smiles(read_smile_table(smiles), sequence.dataset, sequence.sequence)
        if len(rows):  # a sequence the table does not list is registered whole
            wanted = smile_frames(rows)
            frames = [k for k in frames if k in wanted]
            log.info("%d of the chunk's frames lie in the sequence's smiles", len(frames))
    qc = register_frames(
        read_mask(mask_obj, mask_landmarks),
        clean_qc,
        track,
        frames,
        out_dir,
        texture_size=register.texture_size,
        method=register.method,
        annotated_frame=sequence.annotated_frame,
        dense=dense,
        spline=register.spline,
    )
    log.info("registered %d of %d frames", int(qc["ok"].sum()), len(qc))
    return qc


def register_folder(
    mask: RegistrationMask,
    clean_qc: str | Path,
    track: str | Path,
    out_dir: str | Path,
    *,
    chunk_frames: int,
    texture_size: int,
    method: str = "tps",
    annotated_frame: int | None = None,
    dense: DenseParams | None = None,
    spline: str = "thin_plate",
) -> pd.DataFrame:
    """What ``fourdface register`` runs on a whole sequence: every frame of a clean folder
    registered into the workflow's layout of one sequence.

    ``out_dir`` gets what the ``register_chunk`` jobs write for a sequence
    (:data:`fourdface.layout.REGISTER_CHUNK`): one chunk folder ``NNNN/`` of
    ``chunk_frames`` frames each (:func:`register_frames`), which
    :func:`~fourdface.io.registered.registered_frame_paths`
    and ``fourdface aam`` read. The other parameters are :func:`register_frames`'.

    Returns
    -------
    pandas.DataFrame
        Every chunk's QC rows, in frame order.

    Raises
    ------
    FourDFaceError
        ``out_dir`` holds chunk folders of an earlier, longer run
        (:func:`fourdface.layout.check_chunk_folders`); see also :func:`register_frames`.
    """
    n_frames = len(cleaned_frame_sources(clean_qc))
    names = chunks(n_frames, chunk_frames)
    layout.check_chunk_folders(out_dir, names)
    tables = []
    for chunk in names:
        frames = chunk_frames_range(chunk, chunk_frames, n_frames)
        tables.append(
            register_frames(
                mask,
                clean_qc,
                track,
                frames,
                Path(out_dir) / chunk,
                texture_size=texture_size,
                method=method,
                annotated_frame=annotated_frame,
                dense=dense,
                spline=spline,
            )
        )
        log.info("chunk %s: %d of %d frames registered", chunk, tables[-1]["ok"].sum(), len(frames))
    return pd.concat(tables, ignore_index=True)


def register_frames(
    mask: RegistrationMask,
    clean_qc: str | Path,
    track: str | Path,
    frames: Iterable[int],
    out_dir: str | Path,
    *,
    texture_size: int,
    method: str = "tps",
    annotated_frame: int | None = None,
    dense: DenseParams | None = None,
    spline: str = "thin_plate",
) -> pd.DataFrame:
    """Register frames of a sequence; a failing frame is recorded, not dropped.

    Parameters
    ----------
    mask
        The registration mask.
    clean_qc
        The sequence's cleaning ``qc.csv``; its folder holds the chunk folders of cleaned
        frames. A frame whose cleaning failed uses its replacement (``source_frame``,
        ``source_chunk``).
    track
        The sequence's landmark track (``frame, landmark, x, y, z``...), or a folder holding
        one as ``landmarks.csv`` (the synthetic ground truth). With ``method="dense"``
        only its annotated frame's row is used: the annotation file will do.
    frames
        Frame indices to register.
    out_dir
        The chunk folder to write (``frame_NNNNN.npz/.png`` and ``qc.csv``).
    texture_size
        Side of the registered texture maps.
    method
        ``"tps"`` (every frame from its landmarks) or ``"dense"`` (module notes).
    annotated_frame
        The sequence's annotated frame (``method="dense"``).
    dense
        Parameters of the dense map (default :class:`DenseParams`).
    spline
        The landmark spline of every TPS registration (``register.spline``,
        :data:`fourdface.register.tps.SPLINES`): each frame's (``tps``) or the annotated
        frame's (``dense``: the registration between subjects).

    Returns
    -------
    pandas.DataFrame
        The chunk's QC table (also written to ``out_dir/qc.csv``).

    Raises
    ------
    CaptureFormatError
        The QC table or the track cannot be read.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if method not in ("tps", "dense"):
        raise ValueError(f"register method must be 'tps' or 'dense', got {method!r}")
    sources = cleaned_frame_sources(clean_qc)
    track = Path(track)
    track_frames, track_points, _ = read_landmark_track(
        track / layout.TRUTH_LANDMARKS_NAME if track.is_dir() else track
    )
    landmark_of = {int(k): p for k, p in zip(track_frames, track_points, strict=True)}
    register_one = partial(_register_one, mask, sources, landmark_of, spline=spline)
    frames = list(frames)
    if method == "dense" and frames:
        if annotated_frame is None:
            raise ValueError("method 'dense' needs the sequence's annotated frame")
        annotated = _annotated(
            mask,
            sources,
            landmark_of,
            int(annotated_frame),
            dense or DenseParams(),
            texture_size,
            spline,
        )
        register_one = partial(_register_dense, mask, sources, annotated)
    rows = []
    for k in frames:
        start = time.perf_counter()
        row: dict[str, Any] = {"frame": int(k), "ok": False, "error": ""}
        try:
            row.update(register_one(int(k), out_dir, texture_size))
            row["ok"] = True
        except (FourDFaceError, ValueError, OSError) as exc:
            row["error"] = str(exc)
            log.warning("frame %d not registered: %s", k, exc)
        row["seconds"] = round(time.perf_counter() - start, 4)
        rows.append(row)
        log.info("frame %d: %s", k, "ok" if row["ok"] else "FAILED")
    return write_register_qc(out_dir, rows)


def _register_one(
    mask: RegistrationMask,
    sources: pd.DataFrame,
    landmark_of: Mapping[int, FloatArray],
    k: int,
    out_dir: Path,
    texture_size: int,
    *,
    spline: str = "thin_plate",
) -> dict[str, Any]:
    if k not in sources.index:
        raise RegistrationError(f"frame {k} is not in the cleaning QC table")
    if k not in landmark_of:
        raise RegistrationError(f"frame {k} has no tracked landmarks")
    source = sources.loc[k]
    frame = read_frame_surface(source["path"])
    # the landmarks of the surface registered to: a failed frame is its replacement (4.7)
    on = int(source["source_frame"]) if int(source["source_frame"]) in landmark_of else k
    landmarks = check_landmark_array(landmark_of[on], f"track, frame {on}")
    return _write(out_dir, k, source, _register_tps(mask, frame, landmarks, texture_size, spline))


def _register_dense(
    mask: RegistrationMask,
    sources: pd.DataFrame,
    annotated: tuple[Path, DenseReference, RegisteredFrame],
    k: int,
    out_dir: Path,
    texture_size: int,
) -> dict[str, Any]:
    if k not in sources.index:
        raise RegistrationError(f"frame {k} is not in the cleaning QC table")
    path, reference, on_reference = annotated
    source = sources.loc[k]
    if Path(source["path"]) == path:
        registered = on_reference  # the annotated frame itself, or a frame replaced by it
    else:
        registered = register_from_reference(
            mask,
            reference,
            on_reference.snapped.surface,
            read_frame_surface(source["path"]),
            texture_size=texture_size,
        )
    return _write(out_dir, k, source, registered)


def _annotated(
    mask: RegistrationMask,
    sources: pd.DataFrame,
    landmark_of: Mapping[int, FloatArray],
    a: int,
    params: DenseParams,
    texture_size: int,
    spline: str = "thin_plate",
) -> tuple[Path, DenseReference, RegisteredFrame]:
    """The annotated frame's cleaned file, dense reference and own registration."""
    if a not in sources.index:
        raise RegistrationError(f"the annotated frame {a} is not in the cleaning QC table")
    if a not in landmark_of:
        raise RegistrationError(f"the annotated frame {a} has no landmarks")
    path = Path(sources.loc[a, "path"])
    frame = read_frame_surface(path)
    landmarks = check_landmark_array(landmark_of[a], f"annotated frame {a}")
    registered = _register_tps(mask, frame, landmarks, texture_size, spline)
    return path, DenseReference(frame, landmarks, params), registered


def _register_tps(
    mask: RegistrationMask,
    frame: FrameSurface,
    landmarks: FloatArray,
    texture_size: int,
    spline: str = "thin_plate",
) -> RegisteredFrame:
    """:func:`register_frame` of a cleaned frame read for the dense map."""
    return register_frame(
        mask,
        frame.vertices,
        frame.faces,
        landmarks,
        uv=frame.uv,
        utm=frame.utm,
        texture_size=texture_size,
        spline=spline,
    )


def _write(out_dir: Path, k: int, source: pd.Series, registered: RegisteredFrame) -> dict[str, Any]:
    """Write a registered frame; its QC row's fields."""
    write_registered_frame(out_dir, k, registered)
    counts = registered.snapped.case_counts()
    return {
        "source_frame": int(source["source_frame"]),
        "source_chunk": source["source_chunk"],
        "replaced": int(source["source_frame"]) != k,
        "snap_face": counts["face"],
        "snap_edge": counts["edge"],
        "snap_vertex": counts["vertex"],
        "snap_mean_mm": round(float(registered.snapped.distance.mean()), 5),
        "snap_max_mm": round(float(registered.snapped.distance.max()), 5),
    }
