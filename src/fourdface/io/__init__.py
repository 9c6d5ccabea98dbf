"""Reading and writing what captures, annotations and landmark tables are made of.

- :mod:`fourdface.io.obj`: per-frame OBJ + MTL + texture (3dMD, MeshLab and Di4D styles).
- :mod:`fourdface.io.elan`: ELAN ``.eaf`` annotations with the CCDb tiers.
- :mod:`fourdface.io.landmarks`: the 28-landmark scheme and named landmark tables.
- :mod:`fourdface.io.bayer`: demosaicing of raw colour-camera images.
- :mod:`fourdface.io.manifest`: the data root's manifest of sequences.
- :mod:`fourdface.io.check`: every problem of a data root at once (``manifest --check``).
"""

from fourdface.io.bayer import demosaic, demosaic_file
from fourdface.io.elan import CCDB_TIERS, EafAnnotations, read_eaf, write_eaf
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    inter_ocular_distance,
    landmark_groups,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
    write_landmarks,
)
from fourdface.io.manifest import Manifest, Sequence, read_manifest, write_manifest
from fourdface.io.obj import read_obj, write_obj
from fourdface.io.texture import read_texture, write_texture

__all__ = [
    "CCDB_TIERS",
    "LANDMARK_NAMES",
    "EafAnnotations",
    "Manifest",
    "Sequence",
    "demosaic",
    "demosaic_file",
    "inter_ocular_distance",
    "landmark_groups",
    "read_eaf",
    "read_landmark_track",
    "read_landmarks",
    "read_manifest",
    "read_obj",
    "read_texture",
    "write_eaf",
    "write_landmark_track",
    "write_landmarks",
    "write_manifest",
    "write_obj",
    "write_texture",
]
