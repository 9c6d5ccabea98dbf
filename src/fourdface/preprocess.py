"""Pre-processing of raw frames (thesis 4.6): a cleaned mesh with its Unified Texture Map.

:func:`preprocess_frame` cleans one raw OBJ (:func:`fourdface.mesh.clean_frame`), flattens
it and renders its UTM (:func:`fourdface.utm.make_utm`), and writes the cleaned OBJ (one
``vt`` per ``v``: the flattened coordinates), its MTL and the UTM PNG. A frame that fails
is recorded, not dropped; :func:`sequence_qc` then applies the failed-frame rule of 4.7.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError, MissingTextureError
from fourdface.io.manifest import frame_name
from fourdface.io.obj import CaptureMesh, read_obj, write_obj
from fourdface.mesh import clean_frame, count_topology
from fourdface.mesh.clean import CleanedFrame
from fourdface.mesh.replacement import apply_replacements
from fourdface.utm import make_utm
from fourdface.utm.flatten import parameterize

log = logging.getLogger(__name__)


class PreprocessError(FourDFaceError):
    """A cleaned frame is not what the later stages need (not one manifold disk-like
    component, or its flattening is not an embedding)."""


NO_UV = (-1.0, -1.0)
"""Atlas uv that marks the corners of faces without texture coordinates during cleaning
(outside the unit square, so no ``vt`` of a capture has it)."""

CLOSED_SURFACE_HINT = (
    "the cleaned mesh is a closed surface (it has no boundary), and a closed surface cannot "
    "be flattened to a unified texture map; clean it without flattening (fourdface clean "
    "--no-utm), or cut it open first: for a scanned head keep the face, e.g. by cropping it "
    "to the registration mask or by cutting with a plane behind the ears"
)
"""Why a closed frame is refused, and what to do about it."""


def preprocess_frame(
    raw: str | Path,
    out_obj: str | Path,
    *,
    clean: Mapping[str, Any],
    utm: Mapping[str, Any],
    flatten: bool = True,
    require_utm: bool = False,
) -> dict[str, Any]:
    """Clean one raw frame and write it with its Unified Texture Map.

    A frame without a usable texture (no texture coordinates, or a missing MTL, material
    or image) is cleaned and flattened without a UTM; where it has texture coordinates or
    names a material, one warning naming the file says that no UTM was made. Faces
    without texture coordinates in a textured frame are black in the UTM.

    Parameters
    ----------
    raw
        The raw OBJ (with its MTL and multi-view atlas).
    out_obj
        The cleaned OBJ to write; its MTL and ``<stem>.png`` (the UTM) go beside it.
    clean, utm
        The ``clean`` and ``utm`` sections of the configuration.
    flatten
        Flatten the cleaned mesh and make its UTM. If False, the cleaned mesh is written
        with its multi-view atlas uv and the raw texture image (a closed surface can be
        cleaned so).
    require_utm
        Refuse a frame whose texture is missing instead of cleaning it without a UTM.

    Returns
    -------
    dict
        The frame's QC record: counts of what cleaning removed and filled, the cleaned
        mesh's size, flipped and degenerate uv triangles, the UTM's side (0 without a
        UTM), ``faces_without_uv`` (raw triangles without texture coordinates), seconds.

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
    mesh, atlas, why = _read_raw(raw, require_utm and flatten)
    with _naming(raw, "cleaning failed"):
        cleaned = clean_frame(
            _mark_missing_uv(mesh) if atlas is not None else mesh,
            small_component_fraction=clean["small_component_fraction"],
            uv_perimeter_threshold_scale=clean["uv_perimeter_threshold_scale"],
            hole_filling=clean["hole_filling"],
            reject_self_intersecting_fills=clean["reject_self_intersecting_fills"],
        )
    if not cleaned.qc["converged"]:
        raise PreprocessError(f"{raw}: cleaning did not converge ({cleaned.qc})")
    cleaned_s = time.perf_counter() - start
    no_uv = np.zeros(len(cleaned.faces), dtype=bool)
    if atlas is not None and mesh.face_missing_vt is not None:
        no_uv = (cleaned.atlas_corner_uv == NO_UV).all(axis=2).any(axis=1)
    if not flatten:
        out, flipped, degenerate = _unflattened(mesh, cleaned, atlas is not None, no_uv), 0, 0
    else:
        if not _has_boundary(cleaned.faces):
            raise CaptureFormatError(raw, CLOSED_SURFACE_HINT)
        with _naming(raw, "flattening failed"):
            if atlas is None:  # an untextured scan: flatten only, no texture to transfer
                flat = parameterize(cleaned.vertices, cleaned.faces, weights=utm["weights"])
                uv, image, flipped, degenerate = flat.uv, None, flat.flipped, flat.degenerate
            else:
                corner_uv, atlas = _black_where_no_uv(cleaned.atlas_corner_uv, atlas, no_uv)
                texture = make_utm(
                    cleaned.vertices,
                    cleaned.faces,
                    corner_uv,
                    atlas,
                    size=utm["size"],
                    weights=utm["weights"],
                )
                uv, image = texture.uv, texture.image
                flipped, degenerate = texture.flipped, texture.degenerate
        if flipped or degenerate:
            raise PreprocessError(
                f"{raw}: flattening has {flipped} flipped and {degenerate} degenerate uv triangles"
            )
        out = CaptureMesh(
            vertices=cleaned.vertices,
            faces=cleaned.faces,
            texcoords=uv,
            face_texcoords=cleaned.faces,
            texture=image,
            material="utm" if image is not None else None,
        )
    Path(out_obj).parent.mkdir(parents=True, exist_ok=True)
    write_obj(out, out_obj, texture_format="png" if flatten and out.texture is not None else None)
    if why is not None and flatten:
        log.warning("%s: no UTM was made: %s; the geometry was cleaned and flattened", raw, why)
    counts = count_topology(out)
    record: dict[str, Any] = {k: v for k, v in cleaned.qc.items() if k != "converged"}
    record.update(
        vertices=len(out.vertices),
        faces=len(out.faces),
        # distinct raw positions = v lines less the seam duplicates cleaning welded
        kept_share=len(out.vertices)
        / max(1, cleaned.qc["vertices_in"] - cleaned.qc["duplicate_vertices_welded"]),
        components=counts.components,
        non_manifold_edges=counts.non_manifold_edges,
        non_manifold_vertices=counts.non_manifold_vertices,
        flipped_uv=flipped,
        degenerate_uv=degenerate,
        faces_without_uv=_faces_without_uv(mesh),
        utm_px=utm["size"] if flatten and out.texture is not None else 0,
        iterations=cleaned.iterations,
        clean_s=round(cleaned_s, 4),
        total_s=round(time.perf_counter() - start, 4),
    )
    return record


def _read_raw(
    raw: Path, require_texture: bool
) -> tuple[CaptureMesh, npt.NDArray[np.uint8] | None, str | None]:
    """The raw frame, its atlas (None without a usable texture) and why it has none.

    ``why`` is None for a textured frame and for an untextured scan (no ``vt``, no
    material): only a frame that looks textured but is not gets a reason to warn. A
    missing MTL file, material or image leaves the geometry, read without materials.

    Raises
    ------
    CaptureFormatError
        The frame cannot be read, or ``require_texture`` and it has no usable texture.
    """
    try:
        mesh, why = read_obj(raw), None
    except MissingTextureError as error:
        if require_texture:
            raise CaptureFormatError(
                raw, f"a UTM was asked for, but the texture is missing ({error})"
            ) from error
        mesh, why = read_obj(raw, materials=False), f"its texture is missing ({error})"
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


@contextmanager
def _naming(raw: Path, what: str) -> Iterator[None]:
    """Re-raise a library error of a stage that does not know the file as one naming it."""
    try:
        yield
    except FourDFaceError as error:
        if isinstance(error, CaptureFormatError) and error.path is not None:
            raise
        if isinstance(error, PreprocessError) or str(raw) in str(error):
            raise
        raise CaptureFormatError(raw, f"{what}: {error}") from error


def _has_boundary(faces: npt.NDArray[np.int64]) -> bool:
    """Whether some edge of the ``(f, 3)`` triangles is used by exactly one of them."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return bool((counts == 1).any())


def _faces_without_uv(mesh: CaptureMesh) -> int:
    """Raw triangles without texture coordinates (all of them in an untextured file)."""
    if mesh.face_texcoords is None:
        return len(mesh.faces)
    return 0 if mesh.face_missing_vt is None else int(mesh.face_missing_vt.sum())


def _mark_missing_uv(mesh: CaptureMesh) -> CaptureMesh:
    """``mesh`` with the corners of its faces without ``vt`` at uv :data:`NO_UV`, so that
    cleaning carries the mark (new faces choose among their corners' uv, 4.4.6)."""
    if mesh.face_missing_vt is None:
        return mesh
    face_texcoords = mesh.face_texcoords.copy()
    face_texcoords[mesh.face_missing_vt] = len(mesh.texcoords)
    return replace(
        mesh,
        texcoords=np.vstack([mesh.texcoords, NO_UV]),
        face_texcoords=face_texcoords,
        face_missing_vt=None,
    )


def _black_where_no_uv(
    corner_uv: npt.NDArray[np.float64],
    atlas: npt.NDArray[np.uint8],
    no_uv: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8]]:
    """Atlas uv and atlas with the ``no_uv`` faces mapped to two black columns added on
    the atlas's right: faces without texture coordinates have no texture in the UTM.

    Parameters
    ----------
    corner_uv
        ``(f, 3, 2)`` atlas uv of the cleaned faces.
    atlas
        ``(H, W, 3) uint8``.
    no_uv
        ``(f,) bool``.
    """
    if not no_uv.any():
        return corner_uv, atlas
    width = atlas.shape[1]
    padded = np.zeros((atlas.shape[0], width + 2, 3), dtype=np.uint8)
    padded[:, :width] = atlas
    uv = corner_uv * np.array([width / (width + 2), 1.0])
    uv[no_uv] = ((width + 1) / (width + 2), 0.5)  # between the two black columns
    return uv, padded


def _unflattened(
    mesh: CaptureMesh, cleaned: CleanedFrame, textured: bool, no_uv: npt.NDArray[np.bool_]
) -> CaptureMesh:
    """The cleaned mesh as it is: its atlas uv (none on ``no_uv`` faces) and the raw
    texture image, if any."""
    if not textured or no_uv.all():
        return CaptureMesh(cleaned.vertices, cleaned.faces)
    corner_uv = cleaned.atlas_corner_uv.copy()
    corner_uv[no_uv] = corner_uv[~no_uv][0, 0]  # a uv the file has; marked missing below
    out = CaptureMesh.from_corner_uv(cleaned.vertices, cleaned.faces, corner_uv)
    return replace(
        out,
        material=mesh.material or "atlas",
        texture_path=mesh.texture_path,
        face_missing_vt=no_uv,
    )


def preprocess_chunk(
    raw_frames: Sequence[str | Path],
    first_frame: int,
    out_dir: str | Path,
    *,
    clean: Mapping[str, Any],
    utm: Mapping[str, Any],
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
        Configuration sections.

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
                preprocess_frame(raw, out_dir / f"{frame_name(k)}.obj", clean=clean, utm=utm)
            )
        except (FourDFaceError, ValueError) as exc:  # recorded, replaced by the 4.7 rule
            row.update(ok=False, reason=str(exc))
            log.warning("frame %d failed: %s", k, exc)
        rows.append(row)
        log.info("frame %d: %s", k, "ok" if row["ok"] else "FAILED")
    table = pd.DataFrame(rows)
    counts = table.columns.difference(["frame", "raw", "ok", "reason"])
    table[counts] = table[counts].fillna(0)  # a kind of repair a frame did not need
    table.to_csv(out_dir / "qc.csv", index=False)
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
        table = pd.read_csv(Path(folder) / "qc.csv", keep_default_na=False)
        table.insert(1, "chunk", Path(folder).name)
        tables.append(table)
    qc = apply_replacements(pd.concat(tables, ignore_index=True))
    chunk_of = dict(zip(qc["frame"], qc["chunk"], strict=True))
    qc["source_chunk"] = qc["source_frame"].map(chunk_of)
    return qc


def cleaned_frame_sources(clean_qc: str | Path) -> pd.DataFrame:
    """Per frame, the cleaned file that stands for it (4.7 replacement): the reader of the
    table :func:`sequence_qc` writes, for every stage after cleaning.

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
    if not clean_qc.is_file():
        raise CaptureFormatError(clean_qc, "the cleaning QC table does not exist")
    qc = pd.read_csv(clean_qc, dtype={"source_chunk": str})
    missing = {"frame", "source_frame", "source_chunk"} - set(qc.columns)
    if missing:
        raise CaptureFormatError(clean_qc, f"lacks column(s) {sorted(missing)}")
    qc = qc.sort_values("frame")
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
        clean_qc.parent / c / f"{frame_name(f)}.obj"
        for f, c in zip(table["source_frame"], table["source_chunk"], strict=True)
    ]
    return table
