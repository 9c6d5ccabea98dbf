"""Registering a frame to the mask (thesis 5.6).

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

The files of registered chunks are :mod:`fourdface.io.registered`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.mesh.frame import FrameSurface
from fourdface.mesh.surface import SurfacePoints
from fourdface.register.dense import DenseReference
from fourdface.register.mask import RegistrationMask
from fourdface.register.snap import CASE_FACE, Snapped, SurfaceSnapper
from fourdface.register.texture import warp_texture
from fourdface.register.tps import fit_tps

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
    spline: str = "thin_plate",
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
    spline
        The landmark spline, one of :data:`fourdface.register.tps.SPLINES`
        (``register.spline``).

    Returns
    -------
    RegisteredFrame
    """
    warp = fit_tps(mask.landmarks, landmarks, spline)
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


def register_from_reference(
    mask: RegistrationMask,
    reference: DenseReference,
    on_reference: SurfacePoints,
    frame: FrameSurface,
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
