"""Dense inter-subject registration (thesis 5.6): mask, TPS, snapping, texture warping.

Every frame of every subject becomes a mesh with the vertices and faces of one reference
mesh, the *registration mask* (:mod:`.mask`), nearly identical in shape to the frame
(:mod:`.tps`, :mod:`.snap`, or the dense within-sequence map of :mod:`.dense`), with a
texture map in the mask's layout (:mod:`.texture`). :mod:`.frames` registers one frame,
:mod:`.evaluate` measures a registered frame against the synthetic ground truth. The
package takes and returns arrays; the files of the work tree (the mask, the registered
chunks) are :mod:`fourdface.io.mask`'s and :mod:`fourdface.io.registered`'s.
"""

from fourdface.register.frames import (
    RegisteredFrame,
    RegistrationError,
    register_frame,
    register_from_reference,
)
from fourdface.register.mask import MaskError, RegistrationMask, auto_mask, mask_from_mesh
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
    "mask_from_mesh",
    "register_frame",
    "register_from_reference",
    "snap_to_surface",
    "warp_texture",
]
