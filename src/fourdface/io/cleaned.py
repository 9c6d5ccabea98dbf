"""Cleaned frames as the surfaces tracking and registration query: a cleaned OBJ (one uv
per vertex, its UTM as texture; :func:`fourdface.stages.clean.preprocess_frame` writes
them) read into a :class:`~fourdface.mesh.frame.FrameSurface`, and a sequence's cleaned
frames read one at a time as they are used; the cleaning QC tables: a chunk's
``qc.csv`` (one row per frame, :data:`CHUNK_QC_COLUMNS` and the QC record) and the
sequence's (:data:`fourdface.layout.CLEAN_QC`: every chunk's rows with the failed-frame
replacements), read for the file standing for each frame (4.7)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import overload

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.obj import read_obj
from fourdface.io.tables import require_columns, write_table
from fourdface.layout import frame_file, qc_file
from fourdface.mesh.frame import FrameSurface

CHUNK_QC_COLUMNS: tuple[str, ...] = ("frame", "raw", "ok", "reason")
"""The first columns of a cleaned chunk's ``qc.csv``: the frame, its raw OBJ's name,
whether it was cleaned and why not; the cleaning's QC record follows (repair counts,
mesh sizes, per-phase CPU seconds ``*_s``)."""
SOURCE_COLUMNS: tuple[str, ...] = ("frame", "source_frame", "source_chunk")
"""The columns of a sequence's cleaning ``qc.csv`` that say which cleaned frame stands
for each frame (4.7)."""


def write_chunk_qc(chunk_dir: str | Path, table: pd.DataFrame) -> Path:
    """Write a cleaned chunk's ``qc.csv`` (:data:`CHUNK_QC_COLUMNS` first); returns it."""
    return write_table(qc_file(chunk_dir), table)


def read_chunk_qc(chunk_dir: str | Path) -> pd.DataFrame:
    """A cleaned chunk's ``qc.csv`` (empty cells as ``""``).

    Raises
    ------
    CaptureFormatError
        The chunk folder has no ``qc.csv``, or it lacks one of :data:`CHUNK_QC_COLUMNS`.
    """
    path = qc_file(chunk_dir)
    if not path.is_file():
        raise CaptureFormatError(path, "the cleaned chunk has no qc.csv")
    table = pd.read_csv(path, keep_default_na=False)
    require_columns(path, table, CHUNK_QC_COLUMNS)
    return table


def write_clean_qc(clean_qc: str | Path, table: pd.DataFrame) -> Path:
    """Write a sequence's cleaning ``qc.csv`` (:data:`~fourdface.layout.CLEAN_QC`:
    :data:`CHUNK_QC_COLUMNS`, ``chunk``, the QC record, :data:`SOURCE_COLUMNS` and
    ``replaced``); returns it."""
    return write_table(clean_qc, table)


def read_clean_qc(clean_qc: str | Path, columns: Sequence[str] = SOURCE_COLUMNS) -> pd.DataFrame:
    """A sequence's cleaning ``qc.csv`` (:data:`~fourdface.layout.CLEAN_QC`), one row per
    frame, ``source_chunk`` as text.

    Raises
    ------
    CaptureFormatError
        If the table is absent or lacks one of ``columns``.
    """
    clean_qc = Path(clean_qc)
    if not clean_qc.is_file():
        raise CaptureFormatError(clean_qc, "the cleaning QC table does not exist")
    qc = pd.read_csv(clean_qc, dtype={"source_chunk": str})
    missing = set(columns) - set(qc.columns)
    if missing:
        raise CaptureFormatError(clean_qc, f"lacks column(s) {sorted(missing)}")
    return qc


def read_frame_surface(path: str | Path) -> FrameSurface:
    """Read a cleaned frame.

    Raises
    ------
    CaptureFormatError
        The file cannot be read, or it has no per-vertex uv or no UTM texture
        (:func:`~fourdface.mesh.surface.cleaned_frame_maps`).
    """
    return FrameSurface.from_mesh(read_obj(path))


def cleaned_frame_sources(clean_qc: str | Path) -> pd.DataFrame:
    """Per frame, the cleaned file that stands for it (4.7 replacement): the reader of
    :data:`~fourdface.layout.CLEAN_QC`, for every stage after cleaning.

    Parameters
    ----------
    clean_qc
        The sequence's cleaning ``qc.csv`` (columns ``frame, source_frame, source_chunk``)
        in the sequence's clean folder.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``frame`` (0..n-1): ``source_frame``, ``source_chunk`` (``"NNNN"``),
        ``path`` (the cleaned OBJ).

    Raises
    ------
    CaptureFormatError
        If the table is absent, lacks a column, or its frames do not run 0..n-1.
    FourDFaceError
        If a frame has no replacement: no frame of the sequence could be cleaned.
    """
    clean_qc = Path(clean_qc)
    qc = read_clean_qc(clean_qc).sort_values("frame")
    if not np.array_equal(qc["frame"].to_numpy(), np.arange(len(qc))):
        raise CaptureFormatError(clean_qc, "frames must run 0..n-1 without gaps")
    if qc["source_frame"].isna().any():
        raise FourDFaceError(f"{clean_qc}: no frame of the sequence could be cleaned")
    table = pd.DataFrame(
        {
            "frame": qc["frame"].astype(int).to_numpy(),
            "source_frame": qc["source_frame"].astype(int).to_numpy(),
            "source_chunk": [str(c).zfill(4) for c in qc["source_chunk"]],
        }
    ).set_index("frame")
    table["path"] = [
        frame_file(clean_qc.parent / c, f, ".obj")
        for f, c in zip(table["source_frame"], table["source_chunk"], strict=True)
    ]
    return table


def cleaned_frame_paths(clean: str | Path) -> list[Path]:
    """The cleaned OBJ to track on for every frame of a sequence, index = frame.

    ``clean`` is a sequence's cleaning ``qc.csv`` (:data:`~fourdface.layout.CLEAN_QC`, read by
    :func:`cleaned_frame_sources`) or a folder: a clean folder holding that ``qc.csv``,
    or any folder of ``frame_NNNNN.obj`` files (in it or below), whose indices must run
    0..n-1 without gaps.
    """
    clean = Path(clean)
    qc_path = clean if clean.suffix == ".csv" else qc_file(clean)
    if qc_path.is_file() or clean.suffix == ".csv":
        paths = list(cleaned_frame_sources(qc_path)["path"])
    else:
        found = sorted(clean.rglob("frame_*.obj"))
        index = [int(p.stem.split("_")[-1]) for p in found]
        if not found or sorted(index) != list(range(len(found))):
            raise FourDFaceError(
                f"{clean}: expected cleaned frames frame_00000.obj .. without gaps "
                f"(found {len(found)})"
            )
        paths = [p for _, p in sorted(zip(index, found, strict=True))]
    absent = [p for p in paths if not p.is_file()]
    if absent:
        raise FourDFaceError(f"{clean}: cleaned frame missing: {absent[0]}")
    return paths


def frame_index(path: str | Path) -> int:
    """The frame index in a ``frame_NNNNN.obj`` name."""
    return int(Path(path).stem.split("_")[-1])


class CleanedFrames(Sequence[FrameSurface]):
    """A sequence's cleaned frames, by frame, each read when it is asked for (never all
    in memory at once).

    Parameters
    ----------
    paths
        The cleaned OBJ of every frame, index = frame
        (:func:`cleaned_frame_paths`: a failed frame's entry is its 4.7
        replacement's file).
    """

    def __init__(self, paths: Sequence[str | Path]) -> None:
        self.paths = [Path(p) for p in paths]

    def __len__(self) -> int:
        return len(self.paths)

    @overload
    def __getitem__(self, k: int) -> FrameSurface: ...

    @overload
    def __getitem__(self, k: slice) -> list[FrameSurface]: ...

    def __getitem__(self, k: int | slice) -> FrameSurface | list[FrameSurface]:
        if isinstance(k, slice):
            return [read_frame_surface(p) for p in self.paths[k]]
        return read_frame_surface(self.paths[k])

    @property
    def source_frames(self) -> npt.NDArray[np.int64]:
        """``(F,)`` the cleaned frame each entry is (from its file name): the frame
        itself, or the replacement a failed frame is tracked and registered on."""
        return np.array([frame_index(p) for p in self.paths], dtype=np.int64)
