"""Which cameras of the rig see each triangle of a frame, and how squarely.

A stereo capture loses what its cameras see at a grazing angle or not at all:
:func:`visibility` tests one camera against the triangles' camera-independent geometry
(:class:`Facing`), so :func:`fourdface.synth.capture.capture_frame` can drop the triangles
no camera sees and texture each from the camera that faces it best.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from fourdface.mesh.geometry import face_cross
from fourdface.synth.rig import ViewCamera
from fourdface.synth.sampling import cross2

GRAZING_COS = 0.12
"""A triangle is textured only from cameras that see it at more than this cosine."""
DEPTH_TOLERANCE_MM = 2.0
"""A triangle this far behind the surface drawn at its centroid still counts as seen."""


class Facing(NamedTuple):
    """What :func:`visibility` needs of the triangles whatever the camera, ``(m, 3)``
    or ``(m,)``: computed once per frame, not once per camera."""

    centroid: npt.NDArray[np.float64]
    """Corner mean, mm."""
    normal: npt.NDArray[np.float64]
    """Sum of the noise-free surface normals at the corners."""
    normal_length: npt.NDArray[np.float64]
    """Length of ``normal``."""
    measured: npt.NDArray[np.float64]
    """Normal of the measured (noisy) triangle, :func:`~fourdface.mesh.geometry.face_cross`."""

    @classmethod
    def of(
        cls,
        xyz: npt.NDArray[np.float64],
        normals: npt.NDArray[np.float64],
        faces: npt.NDArray[np.int64],
    ) -> Facing:
        """The triangles ``faces (m, 3)`` of vertices ``xyz (n, 3)`` (mm) with unit
        normals ``normals (n, 3)`` of the noise-free surface there."""
        normal = normals[faces].sum(axis=1)
        return cls(
            centroid=xyz[faces].mean(axis=1),
            normal=normal,
            normal_length=np.linalg.norm(normal, axis=1),
            measured=face_cross(xyz, faces),
        )


def visibility(
    camera: ViewCamera,
    facing: Facing,
    faces: npt.NDArray[np.int64],
    pixels: npt.NDArray[np.float64],
    depth: npt.NDArray[np.float64],
    st_buffer: npt.NDArray[np.float32],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """How each triangle faces ``camera`` and whether the camera sees it.

    A triangle is seen when it faces the camera (both the surface and the measured
    triangle, which noise can flip when it is tiny) and its centroid is not behind the
    surface drawn at the centroid's pixel: its depth exceeds the drawn depth by less than
    :data:`DEPTH_TOLERANCE_MM` plus the change of its own depth over one pixel (the
    pixel centre may be up to 0.7 pixels from the centroid). This works for triangles of
    any size, also those smaller than a pixel.

    Parameters
    ----------
    camera
        The camera.
    facing
        The triangles' camera-independent geometry.
    faces
        ``(m, 3)`` triangles, as rendered into ``st_buffer``.
    pixels, depth
        ``(n, 2)`` image positions and ``(n,)`` depths of the vertices in the camera.
    st_buffer
        The first buffer of :func:`~fourdface.synth.rig.render_view`.

    Returns
    -------
    cosine
        ``(m,)``: cosine between the surface normal at the triangle (the mean of its
        corners', so measurement noise does not fray the seams) and the direction to the
        camera.
    visible
        ``(m,) bool``.
    """
    toward = camera.position - facing.centroid
    cosine = np.sum(facing.normal * toward, axis=1) / np.maximum(
        facing.normal_length * np.linalg.norm(toward, axis=1), 1e-300
    )
    front = (np.sum(facing.measured * toward, axis=1) > 0.0) & (cosine > 0.0)
    pixel, depth = pixels[faces], depth[faces]
    h, w = st_buffer.shape[:2]
    column = np.clip(pixel[:, :, 0].mean(axis=1).astype(np.int64), 0, w - 1)
    row = np.clip(pixel[:, :, 1].mean(axis=1).astype(np.int64), 0, h - 1)
    drawn = np.where(st_buffer[row, column, 3] > 0.0, st_buffer[row, column, 2], np.inf)
    tolerance = DEPTH_TOLERANCE_MM + _depth_slope(pixel, depth)
    return cosine, front & (depth.mean(axis=1) <= drawn + tolerance)


def _depth_slope(
    pixel: npt.NDArray[np.float64], depth: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """``(m,)`` change of depth per pixel across each triangle (mm per pixel).

    Parameters
    ----------
    pixel
        ``(m, 3, 2)`` image positions of the corners.
    depth
        ``(m, 3)`` depths of the corners, mm.
    """
    along = pixel[:, 1:] - pixel[:, :1]
    rise = depth[:, 1:] - depth[:, :1]
    gradient = np.stack(
        [
            rise[:, 0] * along[:, 1, 1] - rise[:, 1] * along[:, 0, 1],
            along[:, 0, 0] * rise[:, 1] - along[:, 1, 0] * rise[:, 0],
        ],
        axis=1,
    )
    area = np.maximum(np.abs(cross2(along[:, 0], along[:, 1])), 1e-12)
    return np.linalg.norm(gradient, axis=1) / area
