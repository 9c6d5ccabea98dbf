"""Triangle-triangle intersection tests, vectorised, for rejecting hole fills (4.1.4)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

EPSILON = 1e-9
"""Relative tolerance: contacts this close to an edge or corner do not count."""


def triangle_pairs_intersect(
    first: npt.NDArray[np.float64], second: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """Whether paired triangles cross each other (an edge of one pierces the other).

    Coplanar overlaps and contacts at edges or corners are not counted.

    Parameters
    ----------
    first, second
        ``(p, 3, 3)`` corner positions of ``p`` triangle pairs.

    Returns
    -------
    numpy.ndarray
        ``(p,) bool``.
    """
    return _edges_pierce(first, second) | _edges_pierce(second, first)


def _edges_pierce(
    edges_of: npt.NDArray[np.float64], triangle: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """``(p,) bool``: an edge of ``edges_of[i]`` crosses the interior of ``triangle[i]``."""
    a, b, c = triangle[:, 0], triangle[:, 1], triangle[:, 2]
    e1, e2 = b - a, c - a
    hit = np.zeros(len(triangle), dtype=bool)
    for k in range(3):
        origin = edges_of[:, k]
        direction = edges_of[:, (k + 1) % 3] - origin
        p = np.cross(direction, e2)
        det = np.einsum("ij,ij->i", e1, p)
        scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(p, axis=1)
        ok = np.abs(det) > EPSILON * np.maximum(scale, 1e-300)
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        s = origin - a
        u = np.einsum("ij,ij->i", s, p) * inv
        q = np.cross(s, e1)
        v = np.einsum("ij,ij->i", direction, q) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        lo, hi = EPSILON, 1.0 - EPSILON
        hit |= ok & (u > lo) & (v > lo) & (u + v < hi) & (t > lo) & (t < hi)
    return hit


def new_faces_intersect(
    positions: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    new_faces: npt.NDArray[np.int64],
) -> bool:
    """Whether new faces cross the mesh near them or each other.

    Only faces with a vertex in the new faces' bounding box, enlarged on every side by
    their longest side, are tested (a face reaching into the box from farther away would
    need a longer side), and pairs sharing a vertex are skipped (they meet there by
    construction).

    Parameters
    ----------
    positions
        ``(k, 3)`` vertex positions.
    faces
        ``(f, 3)`` the mesh's faces.
    new_faces
        ``(q, 3)`` the faces of a fill.
    """
    corners = positions[new_faces]
    pad = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max()
    lo, hi = corners.min(axis=(0, 1)) - pad, corners.max(axis=(0, 1)) + pad
    inside = np.all((positions >= lo) & (positions <= hi), axis=1)
    near = inside[faces].any(axis=1)
    others = np.concatenate([faces[near], new_faces])
    a, b = positions[new_faces], positions[others]
    # only pairs whose bounding boxes overlap can cross
    overlap = np.all(
        (a.min(axis=1)[:, None] <= b.max(axis=1)[None])
        & (b.min(axis=1)[None] <= a.max(axis=1)[:, None]),
        axis=2,
    )
    i, j = np.nonzero(overlap)
    shares = (new_faces[i][:, :, None] == others[j][:, None, :]).any(axis=(1, 2))
    i, j = i[~shares], j[~shares]
    return bool(triangle_pairs_intersect(a[i], b[j]).any())
