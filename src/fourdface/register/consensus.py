"""A subject's annotations averaged through the dense maps between its captures.

Each capture has one annotated frame (5.5.3), and each annotation carries its annotator's
error: 3.52 % of the inter-ocular distance between two annotations of the same frame
(5.7.1). With ``register.method: dense`` that error is the whole sequence's registration
offset, since every frame carries its annotated frame's registration, so it sets how well
subjects are registered onto each other. The captures of one subject show one face, so
its annotations are repeated measurements of the same points: carried onto one reference
frame of the subject by the dense map (:class:`~fourdface.register.dense.DenseReference`,
after a rigid alignment of the two annotations), averaged, and carried back to every
capture, each capture's landmarks hold the random part of the error divided by about the
square root of the number of captures, plus the maps' own error.

The average is trimmed: per landmark, the carried points farther from their median than
:data:`TRIM` times the median distance are left out (a capture whose map failed, or a
gross mis-click), and a capture whose map's ICP residual exceeds
:data:`MAX_RESIDUAL_MM` neither contributes nor receives (it keeps its own annotation).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from fourdface.mesh.frame import FrameSurface
from fourdface.register.dense import DenseParams, DenseReference

FloatArray = npt.NDArray[np.float64]

TRIM = 2.5
"""Carried points farther than this many times the median distance from their landmark's
median are left out of its mean."""
MAX_RESIDUAL_MM = 1.5
"""A map whose ICP residual (median distance of the aligned face to the other frame) is
larger than this, mm, is taken to have failed."""


@dataclass(frozen=True)
class Consensus:
    """A subject's averaged annotation.

    Attributes
    ----------
    landmarks
        ``(n, 28, 3)`` each capture's landmarks on its annotated frame, mm: the consensus
        carried back, or the capture's own annotation where its map failed.
    carried
        ``(n, 28, 3)`` each capture's annotation carried onto the reference frame, mm.
    used
        ``(n,)`` whether each capture's annotation entered the mean and received it.
    residual
        ``(n,)`` the larger ICP residual of each capture's two maps, mm (0 for the
        reference).
    """

    landmarks: FloatArray
    carried: FloatArray
    used: npt.NDArray[np.bool_]
    residual: FloatArray


def _rigid(source: FloatArray, target: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(R, T)`` with ``x -> x @ R.T + T`` carrying ``source (n, 3)`` closest to
    ``target`` in the least-squares sense (Kabsch)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    rotation, _ = Rotation.align_vectors(target - ct, source - cs)
    r = rotation.as_matrix()
    return r, ct - cs @ r.T


def _on_surface(frame: FrameSurface, points: FloatArray) -> FloatArray:
    found, _ = frame.closest(points)
    return found.xyz(frame.vertices, frame.faces)


def _carry(
    source: FrameSurface,
    landmarks: FloatArray,
    target: FrameSurface,
    target_landmarks: FloatArray,
    params: DenseParams,
) -> tuple[FloatArray, float]:
    """``landmarks`` of ``source`` carried onto ``target`` by the dense map, and the map's
    ICP residual (mm). The source is first moved rigidly so that its landmarks lie on the
    target's (the map's ICP starts from the identity); surface points are carried as
    faces and barycentric coordinates, which the motion leaves unchanged."""
    rotation, translation = _rigid(landmarks, target_landmarks)
    posed = source.moved(source.vertices @ rotation.T + translation)
    moved = landmarks @ rotation.T + translation
    found, _ = posed.closest(moved)
    mapped = DenseReference(posed, moved, params).map_to(target)
    points, _ = mapped.surface_points(found.uv(posed.uv, posed.faces))
    return points.xyz(target.vertices, target.faces), float(mapped.icp_residual)


def trimmed_mean(points: npt.ArrayLike) -> FloatArray:
    """``(28, 3)`` per landmark the mean of ``points (n, 28, 3)`` within :data:`TRIM`
    times the median distance of their median."""
    p = np.asarray(points, dtype=np.float64)
    median = np.median(p, axis=0)
    distance = np.linalg.norm(p - median, axis=2)  # (n, 28)
    keep = distance <= TRIM * np.maximum(np.median(distance, axis=0), 1e-9)
    return (p * keep[..., None]).sum(axis=0) / keep.sum(axis=0)[:, None]


def subject_consensus(
    frames: Sequence[FrameSurface],
    annotations: Sequence[npt.ArrayLike],
    params: DenseParams | None = None,
    *,
    reference: int = 0,
) -> Consensus:
    """Average a subject's annotations through the dense maps (module notes).

    Parameters
    ----------
    frames
        The annotated (cleaned) frame of each of the subject's captures, their UTMs all of
        one size.
    annotations
        ``(28, 3)`` each frame's annotation, mm.
    params
        Dense-map parameters (default :class:`DenseParams`).
    reference
        Index of the frame the annotations are averaged on.

    Returns
    -------
    Consensus
    """
    params = params or DenseParams()
    own = np.stack([np.asarray(a, dtype=np.float64) for a in annotations])
    if own.shape[1:] != (28, 3) or len(own) != len(frames):
        raise ValueError(f"one (28, 3) annotation per frame expected, got {own.shape}")
    n, r = len(frames), reference
    base = frames[r]
    carried = np.empty_like(own)
    residual = np.zeros(n)
    for i in range(n):
        if i == r:
            carried[i] = _on_surface(base, own[r])
        else:
            carried[i], residual[i] = _carry(frames[i], own[i], base, own[r], params)
    used = residual <= MAX_RESIDUAL_MM
    mean = _on_surface(base, trimmed_mean(carried[used]))
    landmarks = own.copy()
    landmarks[r] = mean
    for i in np.flatnonzero(used):
        if i != r:
            back, back_residual = _carry(base, mean, frames[i], own[i], params)
            residual[i] = max(residual[i], back_residual)
            if back_residual <= MAX_RESIDUAL_MM:
                landmarks[i] = back
            else:
                used[i] = False
    return Consensus(landmarks, carried, used, residual)
