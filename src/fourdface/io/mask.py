"""The registration mask's files (thesis 5.6.1): the mask OBJ (one ``vt`` per ``v``) and,
beside it, ``<stem>_landmarks.csv`` (its 28 landmarks), ``<stem>_source.npy`` (the
reference-frame vertex of each mask vertex, -1 for a hand-made mask) and
``<stem>_coverage.png`` (the valid texels of the registered texture maps)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import read_landmarks, write_landmarks
from fourdface.io.obj import read_obj, write_obj
from fourdface.io.texture import write_texture
from fourdface.mesh.capture import CaptureMesh
from fourdface.register.mask import RegistrationMask, mask_from_mesh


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


def mask_from_obj(
    path: str | Path,
    landmarks_path: str | Path,
    *,
    frame: int | None = None,
    mm_per_unit: float = 1.0,
    landmarks_mm_per_unit: float = 1.0,
) -> RegistrationMask:
    """A hand-made registration mask (or one :func:`write_mask` wrote).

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


def write_coverage(obj_path: str | Path, covered: npt.NDArray[np.bool_]) -> Path:
    """Write the valid texels ``(s, s) bool`` as :func:`coverage_path` (white = valid)."""
    path = coverage_path(obj_path)
    write_texture(path, np.repeat(covered[..., None], 3, axis=2).astype(np.uint8) * 255)
    return path


def read_coverage(obj_path: str | Path, size: int) -> npt.NDArray[np.bool_] | None:
    """The ``(size, size) bool`` valid texels saved beside a mask OBJ; None where there is
    no such image or it has another size.

    Raises
    ------
    CaptureFormatError
        The image exists but cannot be read.
    """
    saved = coverage_path(obj_path)
    if not saved.is_file():
        return None
    image = cv2.imread(str(saved), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise CaptureFormatError(saved, "cannot be read as an image")
    return image > 0 if image.shape == (size, size) else None
