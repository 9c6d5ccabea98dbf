"""Registering frames to the mask, and the registered-frame files (thesis 5.6).

Two methods (``register.method``):

``tps`` (the thesis's)
    Every frame: TPS-warp the mask's vertices from the mask's landmarks to the frame's
    tracked landmarks (:mod:`.tps`) and snap them onto the frame's surface (:mod:`.snap`).
``dense``
    The sequence's annotated frame is registered so, once, from its annotation; every
    other frame takes the mask's vertices from it through the dense within-sequence map
    (:mod:`.dense`), straight onto its surface. Frames stay independent of each other.

Either way the frame's UTM is then warped into the mask's texture layout
(:mod:`.texture`).

Files, per chunk folder ``register/{dataset}/{sequence}/{chunk}/``:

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
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.landmarks import check_landmark_array, read_landmark_track
from fourdface.io.manifest import frame_name
from fourdface.io.texture import read_texture, write_texture
from fourdface.mesh.surface import SurfacePoints
from fourdface.preprocess import cleaned_frame_sources
from fourdface.register.dense import DenseFrame, DenseParams, DenseReference, dense_frame
from fourdface.register.mask import RegistrationMask
from fourdface.register.snap import CASE_FACE, Snapped, SurfaceSnapper
from fourdface.register.texture import warp_texture
from fourdface.register.tps import fit_tps

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]


class RegistrationError(FourDFaceError):
    """A frame cannot be registered (its cleaned file, UTM or landmarks are unusable)."""


@dataclass(frozen=True)
class RegisteredFrame:
    """One frame in the mask's topology.

    Attributes
    ----------
    vertices
        ``(n_mask, 3) float64`` snapped positions on the frame's surface, mm.
    texture
        ``(s, s, 3) uint8`` registered texture map, or None for an untextured frame.
    snapped
        Where each vertex lies on the frame (face, barycentric, snap case).
    warped
        ``(n_mask, 3)`` TPS-warped positions before snapping, mm.
    uv
        ``(n_mask, 2)`` uv of each vertex in the frame's UTM.
    """

    vertices: FloatArray
    texture: npt.NDArray[np.uint8] | None
    snapped: Snapped
    warped: FloatArray
    uv: FloatArray | None


def register_frame(
    mask: RegistrationMask,
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    landmarks: npt.ArrayLike,
    *,
    uv: npt.ArrayLike | None = None,
    utm: npt.ArrayLike | None = None,
    texture_size: int = 512,
) -> RegisteredFrame:
    """Register one cleaned frame to the mask (TPS, snapping, texture warp).

    Parameters
    ----------
    mask
        The registration mask.
    vertices, faces
        ``(V, 3)`` mm and ``(F, 3)``: the cleaned frame.
    landmarks
        ``(28, 3)`` its tracked landmarks, mm.
    uv
        ``(V, 2)`` its per-vertex UTM uv, or None (then no texture is made).
    utm
        ``(H, W, 3) uint8`` its Unified Texture Map, or None.
    texture_size
        Side of the registered texture map, texels.

    Returns
    -------
    RegisteredFrame
    """
    warp = fit_tps(mask.landmarks, landmarks)
    warped = warp(mask.vertices)
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    snapped = SurfaceSnapper(v, f)(warped)
    positions = snapped.surface.xyz(v, f)
    frame_uv, texture = None, None
    if uv is not None:
        frame_uv = snapped.surface.uv(uv, f)
        if utm is not None:
            texture, _ = warp_texture(mask.uv, mask.faces, frame_uv, utm, texture_size)
    return RegisteredFrame(positions, texture, snapped, warped, frame_uv)


def write_registered_frame(chunk_dir: str | Path, frame: int, registered: RegisteredFrame) -> Path:
    """Write ``frame_NNNNN.npz`` (+ ``.png`` when textured) into ``chunk_dir``; returns the npz."""
    chunk_dir = Path(chunk_dir)
    chunk_dir.mkdir(parents=True, exist_ok=True)
    npz = chunk_dir / f"{frame_name(frame)}.npz"
    arrays: dict[str, np.ndarray] = {
        "vertices": registered.vertices.astype(np.float32),
        "face": registered.snapped.surface.face.astype(np.int32),
        "bary": registered.snapped.surface.bary.astype(np.float32),
    }
    if registered.uv is not None:
        arrays["uv"] = registered.uv.astype(np.float32)
    np.savez_compressed(npz, **arrays)
    if registered.texture is not None:
        write_texture(chunk_dir / f"{frame_name(frame)}.png", registered.texture)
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
    npz = chunk_dir / f"{frame_name(frame)}.npz"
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
        qc_path = folder / "qc.csv"
        if not qc_path.is_file():
            raise CaptureFormatError(qc_path, "the registered chunk has no qc.csv")
        qc = pd.read_csv(qc_path, keep_default_na=False)
        for frame in qc.loc[qc["ok"].astype(str) == "True", "frame"].astype(int):
            npz = folder / f"{frame_name(frame)}.npz"
            png = npz.with_suffix(".png")
            for path in (npz, png):
                if not path.is_file():
                    raise CaptureFormatError(
                        path, f"qc.csv lists frame {frame} as registered but this file is missing"
                    )
            out.append((int(frame), npz, png))
    return sorted(out, key=lambda row: row[0])


def register_from_reference(
    mask: RegistrationMask,
    reference: DenseReference,
    on_reference: SurfacePoints,
    frame: DenseFrame,
    *,
    texture_size: int = 512,
) -> RegisteredFrame:
    """Register one frame through the dense map from its sequence's annotated frame.

    Parameters
    ----------
    mask
        The registration mask.
    reference
        The annotated frame, prepared for the dense map.
    on_reference
        Where each mask vertex lies on the annotated frame (its own registration,
        :func:`register_frame`).
    frame
        The frame to register (another frame of the same capture).
    texture_size
        Side of the registered texture map, texels.
    """
    ref = reference.frame
    uv_ref = on_reference.uv(ref.uv, ref.faces)
    mapped = reference.map_to(frame)
    found, distance = mapped.surface_points(uv_ref)
    positions = found.xyz(frame.vertices, frame.faces)
    frame_uv = found.uv(frame.uv, frame.faces)
    texture, _ = warp_texture(mask.uv, mask.faces, frame_uv, frame.utm, texture_size)
    snapped = Snapped(found, np.full(len(found), CASE_FACE, dtype=np.int8), distance)
    return RegisteredFrame(positions, texture, snapped, positions, frame_uv)


def register_chunk(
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
    sources = cleaned_frame_sources(clean_qc)
    track = Path(track)
    track_frames, track_points, _ = read_landmark_track(
        track / "landmarks.csv" if track.is_dir() else track
    )
    landmark_of = {int(k): p for k, p in zip(track_frames, track_points, strict=True)}
    register_one = partial(_register_one, mask, sources, landmark_of)
    if method == "dense":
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
    table.to_csv(out_dir / "qc.csv", index=False)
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
