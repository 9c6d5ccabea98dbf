"""Dense inter-subject registration (thesis 5.6): mask, TPS, snapping, texture warping.

Every frame of every subject becomes a mesh with the vertices and faces of one reference
mesh, the *registration mask* (:mod:`.mask`), nearly identical in shape to the frame
(:mod:`.tps`, :mod:`.snap`), with a texture map in the mask's layout (:mod:`.texture`).
:mod:`.frames` registers frames and reads/writes the per-frame files the AAM streams.
"""

from fourdface.register.frames import (
    RegisteredFrame,
    RegistrationError,
    read_registered_frame,
    register_chunk,
    register_frame,
    registered_frame_paths,
    write_registered_frame,
)
from fourdface.register.mask import (
    MaskError,
    RegistrationMask,
    auto_mask,
    mask_from_obj,
    mask_from_reference,
    read_mask,
    write_mask,
)
from fourdface.register.snap import Snapped, SurfaceSnapper, snap_to_surface
from fourdface.register.texture import mask_coverage, warp_texture
from fourdface.register.tps import fit_tps

__all__ = [
    "MaskError",
    "RegisteredFrame",
    "RegistrationError",
    "RegistrationMask",
    "Snapped",
    "SurfaceSnapper",
    "auto_mask",
    "fit_tps",
    "mask_coverage",
    "mask_from_obj",
    "mask_from_reference",
    "read_mask",
    "read_registered_frame",
    "register_chunk",
    "register_frame",
    "registered_frame_paths",
    "snap_to_surface",
    "warp_texture",
    "write_mask",
    "write_registered_frame",
]
