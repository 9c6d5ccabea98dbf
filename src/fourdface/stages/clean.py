"""File-to-file entry points of ``workflow/rules/clean.smk`` (thesis 4.2-4.7): a chunk of
raw frames cleaned with their Unified Texture Maps (:data:`fourdface.layout.CLEAN_CHUNK`),
and a sequence's QC table with the failed-frame replacements of 4.7
(:data:`fourdface.layout.CLEAN_QC`); one raw OBJ cleaned into a cleaned OBJ with its UTM
(:func:`preprocess_frame`) and a folder of raw frames into one sequence's clean folder
(:func:`clean_folder`): what ``fourdface clean`` runs on a file or a folder. The cleaning
itself, in memory, is :func:`fourdface.preprocess.preprocess_mesh`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.errors import CaptureFormatError, FourDFaceError, MissingTextureError
from fourdface.io.cleaned import read_chunk_qc, write_chunk_qc, write_clean_qc
from fourdface.io.manifest import Sequence as ManifestSequence
from fourdface.io.manifest import chunk_frames_range, chunks, frame_files, obj_files
from fourdface.io.obj import read_obj, write_obj
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.replacement import apply_replacements
from fourdface.preprocess import (
    DEFAULT_UTM,
    THESIS_CLEANING,
    CleanParams,
    UtmParams,
    preprocess_mesh,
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
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Rule ``clean_chunk``: clean chunk ``chunk`` of ``sequence``'s raw frames (found in
    ``data_root`` as its manifest entry says, in its units: ``mm_per_unit``, the manifest's
    :attr:`~fourdface.io.manifest.Manifest.mm_per_unit`) into ``out_dir``, in mm; see
    :func:`preprocess_chunk`."""
    frames = chunk_frames_range(chunk, chunk_frames, sequence.n_frames)
    raw = frame_files(data_root, sequence)[frames.start : frames.stop]
    return preprocess_chunk(
        raw, frames.start, out_dir, clean=clean, utm=utm, mm_per_unit=mm_per_unit
    )


def clean_qc(chunk_dirs: Sequence[str | Path], output: str | Path) -> pd.DataFrame:
    """Rule ``clean_qc``: write a sequence's QC table (:func:`sequence_qc`) to ``output``."""
    qc = sequence_qc(chunk_dirs)
    write_clean_qc(output, qc)
    log.info("%d frames, %d failed and replaced", len(qc), int(qc["replaced"].sum()))
    return qc


def clean_folder(
    raw_dir: str | Path,
    out_dir: str | Path,
    *,
    chunk_frames: int,
    clean: CleanParams = THESIS_CLEANING,
    utm: UtmParams = DEFAULT_UTM,
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Clean a folder of one sequence's raw frames into the workflow's clean folder.

    The frames are ``raw_dir``'s ``*.obj`` files in natural order
    (:func:`fourdface.io.manifest.obj_files`), frame index = position, as a data root's
    sequence folder is read. ``out_dir`` gets what rules ``clean_chunk`` and ``clean_qc``
    write for a sequence (:data:`fourdface.layout.CLEAN_CHUNK`, :data:`~fourdface.layout.
    CLEAN_QC`): chunk folders ``NNNN/`` of ``chunk_frames`` frames each
    (:func:`preprocess_chunk`) and the sequence's ``qc.csv`` with the failed-frame
    replacements of 4.7 (:func:`clean_qc`), so ``fourdface track`` and ``register`` and the
    workflow's readers take it as they take the work tree's. ``mm_per_unit`` scales the
    raw vertices to mm (:data:`fourdface.io.manifest.MM_PER_UNIT`).

    Returns
    -------
    pandas.DataFrame
        The sequence's QC table (:func:`sequence_qc`), also written to ``out_dir/qc.csv``.

    Raises
    ------
    FourDFaceError
        ``raw_dir`` is not a folder or holds no OBJ file, or ``out_dir`` holds chunk
        folders of an earlier, longer run (:func:`fourdface.layout.check_chunk_folders`).
    """
    raw_dir, out_dir = Path(raw_dir), Path(out_dir)
    if not raw_dir.is_dir():
        raise CaptureFormatError(raw_dir, "is not a folder of raw frames")
    raw = obj_files(raw_dir)
    if not raw:
        raise CaptureFormatError(raw_dir, "holds no *.obj frame")
    names = chunks(len(raw), chunk_frames)
    layout.check_chunk_folders(out_dir, names)
    log.info("%s: %d frames in %d chunk(s) of %d", raw_dir, len(raw), len(names), chunk_frames)
    for chunk in names:
        frames = chunk_frames_range(chunk, chunk_frames, len(raw))
        preprocess_chunk(
            raw[frames.start : frames.stop],
            frames.start,
            out_dir / chunk,
            clean=clean,
            utm=utm,
            mm_per_unit=mm_per_unit,
        )
    return clean_qc([out_dir / chunk for chunk in names], layout.qc_file(out_dir))


def preprocess_frame(
    raw: str | Path,
    out_obj: str | Path,
    *,
    clean: CleanParams = THESIS_CLEANING,
    utm: UtmParams = DEFAULT_UTM,
    flatten: bool = True,
    require_utm: bool = False,
    mm_per_unit: float = 1.0,
) -> dict[str, Any]:
    """Clean one raw frame and write it with its Unified Texture Map
    (:func:`fourdface.preprocess.preprocess_mesh`).

    A frame without a usable texture (no texture coordinates, or a missing MTL, material
    or image) is cleaned and flattened without a UTM; where it has texture coordinates or
    names a material, one warning naming the file says that no UTM was made.

    Parameters
    ----------
    raw
        The raw OBJ (with its MTL and multi-view atlas).
    out_obj
        The cleaned OBJ to write; its MTL and ``<stem>.png`` (the UTM) go beside it.
    clean, utm, flatten
        As :func:`~fourdface.preprocess.preprocess_mesh`.
    require_utm
        Refuse a frame whose texture is missing instead of cleaning it without a UTM.
    mm_per_unit
        Millimetres per unit of the raw frame's coordinates; the cleaned frame is in mm.

    Returns
    -------
    dict
        The frame's QC record (:func:`~fourdface.preprocess.preprocess_mesh`'s) with
        ``total_s``, the seconds of reading, cleaning and writing.

    Raises
    ------
    CaptureFormatError
        The raw frame cannot be read or flattened (a closed surface), or a required
        texture is missing; any library error of cleaning or flattening, naming ``raw``.
    PreprocessError
        Cleaning did not converge, or the flattening is not an embedding.
    """
    start = time.perf_counter()
    raw = Path(raw)
    mesh, atlas, why = _read_raw(raw, require_utm and flatten, mm_per_unit)
    frame = preprocess_mesh(mesh, atlas, clean=clean, utm=utm, flatten=flatten, source=raw)
    out = frame.mesh
    Path(out_obj).parent.mkdir(parents=True, exist_ok=True)
    write_obj(out, out_obj, texture_format="png" if flatten and out.texture is not None else None)
    if why is not None and flatten:
        log.warning("%s: no UTM was made: %s; the geometry was cleaned and flattened", raw, why)
    return {**frame.record, "total_s": round(time.perf_counter() - start, 4)}


def _read_raw(
    raw: Path, require_texture: bool, mm_per_unit: float
) -> tuple[CaptureMesh, npt.NDArray[np.uint8] | None, str | None]:
    """The raw frame (in mm: its coordinates times ``mm_per_unit``), its atlas (None
    without a usable texture) and why it has none.

    ``why`` is None for a textured frame and for an untextured scan (no ``vt``, no
    material): only a frame that looks textured but is not gets a reason to warn. A
    missing MTL file, material or image leaves the geometry, read without materials.

    Raises
    ------
    CaptureFormatError
        The frame cannot be read, or ``require_texture`` and it has no usable texture.
    """
    try:
        mesh, why = read_obj(raw, mm_per_unit=mm_per_unit), None
    except MissingTextureError as error:
        if require_texture:
            raise CaptureFormatError(
                raw, f"a UTM was asked for, but the texture is missing ({error})"
            ) from error
        mesh = read_obj(raw, materials=False, mm_per_unit=mm_per_unit)
        why = f"its texture is missing ({error})"
    if mesh.texture is not None and mesh.face_texcoords is not None:
        return mesh, mesh.texture, None
    if why is None and mesh.material is not None:
        why = (
            "the frame has no texture coordinates (vt)"
            if mesh.texture is not None
            else f"its material {mesh.material!r} has no texture image"
        )
    elif why is None and mesh.face_texcoords is not None:
        why = "the frame has texture coordinates but no material (no mtllib or usemtl)"
    if require_texture:
        raise CaptureFormatError(
            raw, f"a UTM was asked for, but {why or 'the frame has no texture'}"
        )
    return mesh, None, why


def preprocess_chunk(
    raw_frames: Sequence[str | Path],
    first_frame: int,
    out_dir: str | Path,
    *,
    clean: CleanParams = THESIS_CLEANING,
    utm: UtmParams = DEFAULT_UTM,
    mm_per_unit: float = 1.0,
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
    mm_per_unit
        Millimetres per unit of the raw frames' coordinates (the data root's
        :attr:`~fourdface.io.manifest.Manifest.mm_per_unit`); the cleaned frames are in mm.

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
                preprocess_frame(
                    raw,
                    layout.frame_file(out_dir, k, ".obj"),
                    clean=clean,
                    utm=utm,
                    mm_per_unit=mm_per_unit,
                )
            )
        except (FourDFaceError, ValueError) as exc:  # recorded, replaced by the 4.7 rule
            row.update(ok=False, reason=str(exc))
            log.warning("frame %d failed: %s", k, exc)
        rows.append(row)
        log.info("frame %d: %s", k, "ok" if row["ok"] else "FAILED")
    table = pd.DataFrame(rows)
    counts = table.columns.difference(["frame", "raw", "ok", "reason"])
    table[counts] = table[counts].fillna(0)  # a kind of repair a frame did not need
    write_chunk_qc(out_dir, table)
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
        table = read_chunk_qc(folder)
        table.insert(1, "chunk", Path(folder).name)
        tables.append(table)
    qc = apply_replacements(pd.concat(tables, ignore_index=True))
    chunk_of = dict(zip(qc["frame"], qc["chunk"], strict=True))
    qc["source_chunk"] = qc["source_frame"].map(chunk_of)
    return qc
