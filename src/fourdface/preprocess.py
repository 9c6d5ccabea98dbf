"""Pre-processing of a raw frame in memory (thesis 4.6): a cleaned mesh with its Unified
Texture Map.

:func:`preprocess_mesh` cleans a raw capture mesh (:func:`fourdface.mesh.clean_frame`),
flattens it and renders its UTM (:func:`fourdface.utm.make_utm`). The clean stage
(:mod:`fourdface.stages.clean`) reads the raw OBJ files, writes the cleaned OBJ (one ``vt``
per ``v``: the flattened coordinates), its MTL and the UTM PNG, records a frame that fails
instead of dropping it, and writes the chunk and sequence QC tables with the failed-frame
rule of 4.7.

:class:`CleanParams` and :class:`UtmParams` are the ``clean`` and ``utm`` sections of the
configuration (:class:`fourdface.config.Settings`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.mesh import clean_frame, count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.clean import CleanedFrame
from fourdface.mesh.geometry import boundary_edges
from fourdface.utm import make_utm
from fourdface.utm.flatten import parameterize

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CleanParams:
    """The ``clean`` section: mesh cleaning (thesis 4.2-4.4; defaults: the thesis's).

    ``small_component_fraction``: components with fewer faces than this share of the
    largest are removed (4.3.1); ``uv_perimeter_threshold_scale``: the uv perimeter
    threshold, a multiple of the mean uv-triangle perimeter (4.4.6); ``hole_filling``:
    ``anchor`` (4.4.5) or ``min_area``; ``reject_self_intersecting_fills``.
    """

    small_component_fraction: float = 0.05
    uv_perimeter_threshold_scale: float = 10.0
    hole_filling: str = "anchor"
    reject_self_intersecting_fills: bool = True

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> CleanParams:
        """From the resolved ``clean`` section."""
        return cls(
            small_component_fraction=section["small_component_fraction"],
            uv_perimeter_threshold_scale=section["uv_perimeter_threshold_scale"],
            hole_filling=section["hole_filling"],
            reject_self_intersecting_fills=section["reject_self_intersecting_fills"],
        )


@dataclass(frozen=True)
class UtmParams:
    """The ``utm`` section: the Unified Texture Map (4.5): ``size`` (pixels a side) and
    the flattening ``weights`` (``uniform``, the thesis's, or ``cotangent``)."""

    size: int = 1024
    weights: str = "uniform"

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> UtmParams:
        """From the resolved ``utm`` section."""
        return cls(size=section["size"], weights=section["weights"])


THESIS_CLEANING = CleanParams()
"""The thesis's cleaning (4.2-4.4)."""
DEFAULT_UTM = UtmParams()
"""A 1024-pixel UTM with the thesis's uniform flattening weights."""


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


@dataclass(frozen=True)
class Preprocessed:
    """A cleaned frame in memory.

    ``mesh``: the cleaned mesh to write, with one ``vt`` per ``v`` (the flattened
    coordinates) and its UTM as texture, or (not flattened) its multi-view atlas uv and
    the raw texture; ``record``: its QC record (see :func:`preprocess_mesh`).
    """

    mesh: CaptureMesh
    record: dict[str, Any]


def preprocess_mesh(
    mesh: CaptureMesh,
    atlas: npt.NDArray[np.uint8] | None,
    *,
    clean: CleanParams = THESIS_CLEANING,
    utm: UtmParams = DEFAULT_UTM,
    flatten: bool = True,
    source: str | Path = "<mesh>",
) -> Preprocessed:
    """Clean one raw frame and make its Unified Texture Map (4.2-4.6).

    Faces without texture coordinates in a textured frame are black in the UTM.

    Parameters
    ----------
    mesh
        The raw capture mesh.
    atlas
        Its multi-view texture ``(H, W, 3) uint8``, or None where it has no usable
        texture (the mesh is then cleaned and flattened without a UTM).
    clean, utm
        The ``clean`` and ``utm`` sections of the configuration (default: the thesis's
        cleaning, a 1024-pixel UTM).
    flatten
        Flatten the cleaned mesh and make its UTM. If False, the cleaned mesh keeps its
        multi-view atlas uv and the raw texture image (a closed surface can be cleaned so).
    source
        What the mesh was read from, for error messages.

    Returns
    -------
    Preprocessed
        The cleaned mesh and its QC record: counts of what cleaning removed and filled,
        the cleaned mesh's size, flipped and degenerate uv triangles, the UTM's side (0
        without a UTM), ``faces_without_uv`` (raw triangles without texture coordinates),
        ``iterations`` and ``clean_s`` (seconds of cleaning).

    Raises
    ------
    CaptureFormatError
        The frame cannot be flattened (a closed surface); any library error of cleaning
        or flattening, naming ``source``.
    PreprocessError
        Cleaning did not converge, or the flattening is not an embedding.
    """
    start = time.perf_counter()
    raw = Path(source)
    with _naming(raw, "cleaning failed"):
        cleaned = clean_frame(
            _mark_missing_uv(mesh) if atlas is not None else mesh,
            small_component_fraction=clean.small_component_fraction,
            uv_perimeter_threshold_scale=clean.uv_perimeter_threshold_scale,
            hole_filling=clean.hole_filling,
            reject_self_intersecting_fills=clean.reject_self_intersecting_fills,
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
                flat = parameterize(cleaned.vertices, cleaned.faces, weights=utm.weights)
                uv, image, flipped, degenerate = flat.uv, None, flat.flipped, flat.degenerate
            else:
                corner_uv, atlas = _black_where_no_uv(cleaned.atlas_corner_uv, atlas, no_uv)
                texture = make_utm(
                    cleaned.vertices,
                    cleaned.faces,
                    corner_uv,
                    atlas,
                    size=utm.size,
                    weights=utm.weights,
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
        utm_px=utm.size if flatten and out.texture is not None else 0,
        iterations=cleaned.iterations,
        clean_s=round(cleaned_s, 4),
    )
    return Preprocessed(out, record)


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
    return len(boundary_edges(faces)) > 0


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
