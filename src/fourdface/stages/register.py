"""File-to-file entry points of ``workflow/rules/register.smk`` (thesis 5.6, 5.7.2): the
registration mask, the registration of a chunk of cleaned frames, the files of registered
chunks, and the registration's accuracy against the synthetic ground truth.

The registration itself (:mod:`fourdface.register`) takes and returns arrays; this module
reads the work tree's cleaned frames, tracks and masks and writes:

``register/mask.obj`` (:func:`make_registration_mask`)
    The mask (one ``vt`` per ``v``), with ``mask_landmarks.csv``, the valid-texel image
    ``mask_coverage.png`` (:func:`coverage_path`) and ``mask_source.npy``, the reference
    vertex of each mask vertex (:func:`source_path`; -1 for a hand-made mask).

and per chunk folder ``register/{dataset}/{sequence}/{chunk}/``:

``frame_NNNNN.npz``
    ``vertices (n_mask, 3) float32`` mm, in the mask's topology; also ``face (n_mask,)
    int32`` and ``bary (n_mask, 3) float32`` (where each vertex lies on the cleaned frame
    it was snapped to) and ``uv (n_mask, 2) float32`` (its position in that frame's UTM).
``frame_NNNNN.png``
    The registered texture map, ``(s, s, 3)`` RGB, in the mask's uv layout (row 0 is
    v = 1), black outside the mask (see :func:`~.texture.mask_coverage`).
``qc.csv``
    One row per frame of the chunk: ``frame, ok, error, source_frame, source_chunk,
    replaced``, the snap case counts ``snap_face, snap_edge, snap_vertex``, the TPS
    residual to the surface (``snap_mean_mm, snap_max_mm``) and ``seconds``. A frame
    that fails is recorded with its error and has no npz/png.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.config import RegisterSettings
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.landmarks import (
    check_landmark_array,
    inter_ocular_distance,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
    write_landmarks,
)
from fourdface.io.manifest import Sequence as ManifestSequence
from fourdface.io.manifest import chunk_frames_range, chunks, frame_files
from fourdface.io.obj import CaptureMesh, read_obj, write_obj
from fourdface.io.smiles import read_smile_table
from fourdface.io.texture import read_texture, write_texture
from fourdface.register.consensus import subject_consensus
from fourdface.register.dense import DenseFrame, DenseParams, DenseReference, dense_frame
from fourdface.register.evaluate import canonical_of, frame_errors, summarise
from fourdface.register.frames import (
    RegisteredFrame,
    RegistrationError,
    register_frame,
    register_from_reference,
)
from fourdface.register.mask import MaskError, RegistrationMask, auto_mask, mask_from_mesh
from fourdface.register.texture import mask_coverage

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]


# ---------------------------------------------------------------- the registration mask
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


def mask_from_obj(
    path: str | Path,
    landmarks_path: str | Path,
    *,
    frame: int | None = None,
    mm_per_unit: float = 1.0,
    landmarks_mm_per_unit: float = 1.0,
) -> RegistrationMask:
    """A hand-made registration mask (or one this module wrote).

    Parameters
    ----------
    path
        The mask OBJ; its per-vertex uv is kept if it has one (else it is flattened).
    landmarks_path
        Its 28 landmarks, or the reference frame's annotation (they are snapped onto the
        mask either way).
    frame
        Frame to read from a track-style landmark file; None for a one-frame table.
    mm_per_unit, landmarks_mm_per_unit
        Millimetres per unit of the OBJ's and of the landmark file's coordinates: a
        hand-made mask and its own landmarks are in the data root's units; the mask
        returned is in mm.

    Raises
    ------
    CaptureFormatError
        A file is missing or malformed, or the OBJ's uv is not one per vertex.
    """
    path = Path(path)
    if not path.is_file():
        raise CaptureFormatError(path, "the registration mask OBJ does not exist")
    mesh = read_obj(path, load_texture=False, mm_per_unit=mm_per_unit)
    uv = None
    if mesh.face_texcoords is not None:
        uv = mesh.vertex_uv()
        if uv is None or np.isnan(uv).any():
            raise CaptureFormatError(path, "the mask needs one uv per vertex (3dMD style)")
    landmarks = read_landmarks(landmarks_path, frame=frame) * landmarks_mm_per_unit
    return mask_from_mesh(mesh.vertices, mesh.faces, landmarks, None, uv)


def write_mask(mask: RegistrationMask, obj_path: str | Path, landmarks_path: str | Path) -> None:
    """Write the mask OBJ (one ``vt`` per ``v``) and its landmark table.

    The reference-frame vertex of each mask vertex (-1 for a hand-made mask) goes to
    :func:`source_path` beside the OBJ (used only to evaluate against ground truth).
    """
    obj_path = Path(obj_path)
    obj_path.parent.mkdir(parents=True, exist_ok=True)
    mesh = CaptureMesh(mask.vertices, mask.faces, texcoords=mask.uv, face_texcoords=mask.faces)
    write_obj(mesh, obj_path)
    write_landmarks(landmarks_path, mask.landmarks)
    source = mask.source_vertices
    np.save(source_path(obj_path), np.full(len(mask), -1) if source is None else source)


def read_mask(obj_path: str | Path, landmarks_path: str | Path | None = None) -> RegistrationMask:
    """Read a mask written by :func:`write_mask` (landmarks taken as stored; default
    :func:`mask_landmarks_path`)."""
    obj_path = Path(obj_path)
    landmarks_path = mask_landmarks_path(obj_path) if landmarks_path is None else landmarks_path
    mask = mask_from_obj(obj_path, landmarks_path)
    stored = read_landmarks(landmarks_path)
    source = source_path(obj_path)
    vertices = np.load(source) if source.is_file() else None
    if vertices is not None and (len(vertices) != len(mask) or (vertices < 0).any()):
        vertices = None
    return replace(mask, landmarks=stored, source_vertices=vertices)


def mask_landmarks_path(obj_path: str | Path) -> Path:
    """The mask's landmark table beside its OBJ: ``<stem>_landmarks.csv``."""
    obj_path = Path(obj_path)
    return obj_path.with_name(f"{obj_path.stem}_landmarks.csv")


def source_path(obj_path: str | Path) -> Path:
    """Where :func:`write_mask` puts each mask vertex's reference vertex: ``<stem>_source.npy``."""
    obj_path = Path(obj_path)
    return obj_path.with_name(f"{obj_path.stem}_source.npy")


def coverage_path(obj_path: str | Path) -> Path:
    """The valid-texel image saved beside a mask OBJ: ``<stem>_coverage.png``."""
    obj_path = Path(obj_path)
    return obj_path.with_name(f"{obj_path.stem}_coverage.png")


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
        (:func:`coverage_path`, side ``texture_size``) and the reference vertex of each
        mask vertex (:func:`source_path`) go beside the OBJ.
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
        source = layout.cleaned_frame_sources(clean_qc).loc[int(frames[0]), "path"]
        result = mask_from_reference(source, annotation, margin_iod, frame=int(frames[0]))
    else:
        own = mask_landmarks_path(mask)
        result = (
            mask_from_obj(mask, own, mm_per_unit=mm_per_unit, landmarks_mm_per_unit=mm_per_unit)
            if own.is_file()
            else mask_from_obj(mask, annotation, frame=int(frames[0]), mm_per_unit=mm_per_unit)
        )
    write_mask(result, obj_path, landmarks_path)
    covered = mask_coverage(result.uv, result.faces, texture_size)
    write_texture(
        coverage_path(obj_path), np.repeat(covered[..., None], 3, axis=2).astype(np.uint8) * 255
    )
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
        sources = layout.cleaned_frame_sources(qc)
        if seq.annotated_frame not in sources.index:
            raise CaptureFormatError(qc, f"has no frame {seq.annotated_frame}")
        frames.append(dense_frame(sources.loc[seq.annotated_frame, "path"]))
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
    table.to_csv(layout.qc_file(out_dir), index=False)
    log.info(
        "%d of %d annotations averaged; landmarks moved %.2f %% IOD on average",
        int(found.used.sum()),
        len(sequences),
        table["moved_pct_iod"].mean(),
    )
    return table


# ------------------------------------------------------- registered chunks
def write_registered_frame(chunk_dir: str | Path, frame: int, registered: RegisteredFrame) -> Path:
    """Write ``frame_NNNNN.npz`` (+ ``.png`` when textured) into ``chunk_dir``; returns the npz."""
    chunk_dir = Path(chunk_dir)
    chunk_dir.mkdir(parents=True, exist_ok=True)
    npz = layout.frame_file(chunk_dir, frame, ".npz")
    arrays: dict[str, np.ndarray] = {
        "vertices": registered.vertices.astype(np.float32),
        "face": registered.snapped.surface.face.astype(np.int32),
        "bary": registered.snapped.surface.bary.astype(np.float32),
    }
    if registered.uv is not None:
        arrays["uv"] = registered.uv.astype(np.float32)
    np.savez_compressed(npz, **arrays)
    if registered.texture is not None:
        write_texture(layout.frame_file(chunk_dir, frame, ".png"), registered.texture)
    return npz


def read_registered_frame(
    chunk_dir: str | Path, frame: int
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """The registered vertices and texture map of one frame.

    Parameters
    ----------
    chunk_dir
        A chunk folder ``register/{dataset}/{sequence}/{chunk}``.
    frame
        Frame index in its sequence.

    Returns
    -------
    vertices : numpy.ndarray
        ``(n_mask, 3) float32``, mm.
    texture : numpy.ndarray
        ``(s, s, 3) uint8`` in the mask's layout.

    Raises
    ------
    CaptureFormatError
        A file is missing or lacks ``vertices``.
    """
    chunk_dir = Path(chunk_dir)
    npz = layout.frame_file(chunk_dir, frame, ".npz")
    png = npz.with_suffix(".png")
    for path in (npz, png):
        if not path.is_file():
            raise CaptureFormatError(path, f"registered frame {frame} is missing this file")
    with np.load(npz) as data:
        if "vertices" not in data:
            raise CaptureFormatError(npz, "has no 'vertices' array", element="vertices")
        vertices = data["vertices"].astype(np.float32)
    return vertices, read_texture(png)


def registered_frame_paths(chunk_dirs: Iterable[str | Path]) -> list[tuple[int, Path, Path]]:
    """``(frame, npz, png)`` of every registered frame of some chunk folders, by frame.

    Frames come from each folder's ``qc.csv`` (rows with ``ok``); failed frames have no
    files and are left out (their ``qc.csv`` row says why).

    Raises
    ------
    CaptureFormatError
        A folder has no ``qc.csv``, or a frame its QC lists as registered has no files.
    """
    out = []
    for folder in map(Path, chunk_dirs):
        qc_path = layout.qc_file(folder)
        if not qc_path.is_file():
            raise CaptureFormatError(qc_path, "the registered chunk has no qc.csv")
        qc = pd.read_csv(qc_path, keep_default_na=False)
        for frame in qc.loc[qc["ok"].astype(str) == "True", "frame"].astype(int):
            npz = layout.frame_file(folder, frame, ".npz")
            png = npz.with_suffix(".png")
            for path in (npz, png):
                if not path.is_file():
                    raise CaptureFormatError(
                        path, f"qc.csv lists frame {frame} as registered but this file is missing"
                    )
            out.append((int(frame), npz, png))
    return sorted(out, key=lambda row: row[0])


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
        table = read_smile_table(smiles)
        rows = table[
            (table["dataset"] == sequence.dataset) & (table["sequence"] == sequence.sequence)
        ]
        if len(rows):  # a sequence the table does not list is registered whole
            wanted = {
                k for a, b in zip(rows["start"], rows["stop"], strict=True) for k in range(a, b)
            }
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
) -> pd.DataFrame:
    """What ``fourdface register`` runs on a whole sequence: every frame of a clean folder
    registered into the workflow's layout of one sequence.

    ``out_dir`` gets what the ``register_chunk`` jobs write for a sequence
    (:data:`fourdface.layout.REGISTER_CHUNK`): one chunk folder ``NNNN/`` of
    ``chunk_frames`` frames each (:func:`register_frames`), which :func:`registered_frame_paths`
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
    n_frames = len(layout.cleaned_frame_sources(clean_qc))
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
    sources = layout.cleaned_frame_sources(clean_qc)
    track = Path(track)
    track_frames, track_points, _ = read_landmark_track(
        track / layout.TRUTH_LANDMARKS_NAME if track.is_dir() else track
    )
    landmark_of = {int(k): p for k, p in zip(track_frames, track_points, strict=True)}
    register_one = partial(_register_one, mask, sources, landmark_of)
    frames = list(frames)
    if method == "dense" and frames:
        if annotated_frame is None:
            raise ValueError("method 'dense' needs the sequence's annotated frame")
        annotated = _annotated(
            mask, sources, landmark_of, int(annotated_frame), dense or DenseParams(), texture_size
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
    table = pd.DataFrame(rows, columns=_QC_COLUMNS)
    table.to_csv(layout.qc_file(out_dir), index=False)
    return table


_QC_COLUMNS = [
    "frame",
    "ok",
    "error",
    "source_frame",
    "source_chunk",
    "replaced",
    "snap_face",
    "snap_edge",
    "snap_vertex",
    "snap_mean_mm",
    "snap_max_mm",
    "seconds",
]


def _register_one(
    mask: RegistrationMask,
    sources: pd.DataFrame,
    landmark_of: Mapping[int, FloatArray],
    k: int,
    out_dir: Path,
    texture_size: int,
) -> dict[str, Any]:
    if k not in sources.index:
        raise RegistrationError(f"frame {k} is not in the cleaning QC table")
    if k not in landmark_of:
        raise RegistrationError(f"frame {k} has no tracked landmarks")
    source = sources.loc[k]
    frame = dense_frame(source["path"])
    # the landmarks of the surface registered to: a failed frame is its replacement (4.7)
    on = int(source["source_frame"]) if int(source["source_frame"]) in landmark_of else k
    landmarks = check_landmark_array(landmark_of[on], f"track, frame {on}")
    return _write(out_dir, k, source, _register_tps(mask, frame, landmarks, texture_size))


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
            dense_frame(source["path"]),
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
) -> tuple[Path, DenseReference, RegisteredFrame]:
    """The annotated frame's cleaned file, dense reference and own registration."""
    if a not in sources.index:
        raise RegistrationError(f"the annotated frame {a} is not in the cleaning QC table")
    if a not in landmark_of:
        raise RegistrationError(f"the annotated frame {a} has no landmarks")
    path = Path(sources.loc[a, "path"])
    frame = dense_frame(path)
    landmarks = check_landmark_array(landmark_of[a], f"annotated frame {a}")
    registered = _register_tps(mask, frame, landmarks, texture_size)
    return path, DenseReference(frame, landmarks, params), registered


def _register_tps(
    mask: RegistrationMask, frame: DenseFrame, landmarks: FloatArray, texture_size: int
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


# ------------------------------------------------- accuracy against the ground truth
def read_canonical(truth_npz: str | Path) -> FloatArray:
    """``(n_v_lines, 2)`` canonical ``st`` of every raw vertex of a synthetic frame."""
    path = Path(truth_npz)
    if not path.is_file():
        raise CaptureFormatError(path, "the ground-truth file does not exist")
    with np.load(path) as data:
        if "canonical" not in data:
            raise CaptureFormatError(path, "has no 'canonical' array", element="canonical")
        return np.asarray(data["canonical"], dtype=np.float64)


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
    sources = layout.cleaned_frame_sources(clean_qc)
    true_frames, true_points, _ = read_landmark_track(truth_dir / layout.TRUTH_LANDMARKS_NAME)
    landmarks_of = dict(zip(true_frames.tolist(), true_points, strict=True))
    seconds = pd.concat(
        [pd.read_csv(layout.qc_file(d), keep_default_na=False) for d in chunk_dirs]
    ).set_index("frame")["seconds"]
    rows = []
    for k, npz, _ in registered_frame_paths(chunk_dirs):
        source = int(sources.loc[k, "source_frame"])
        cleaned = read_obj(sources.loc[k, "path"], load_texture=False)
        raw = read_obj(raw_frames[source], load_texture=False)
        with np.load(npz) as data:
            registered = data["vertices"].astype(np.float64)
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
    ref_source = layout.cleaned_frame_sources(ref_qc).loc[ref_frame]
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
    frames.to_csv(frames_out, index=False)
    summary.to_csv(summary_out, index=False)
    log.info("registration errors:\n%s", summary.to_string(index=False))
    return summary
