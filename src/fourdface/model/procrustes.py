"""Generalised Procrustes alignment of registered shapes (thesis 2.7.2, 6.3).

Registered frames share the mask's topology, so vertex ``i`` of every frame is the same
point of the face; aligning them removes head pose and position (a similarity transform:
rotation, uniform scale, translation; never a reflection) before the shape PCA.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError


@dataclass(frozen=True)
class Similarity:
    """``x -> scale * x @ rotation.T + translation`` (points as rows).

    Attributes
    ----------
    rotation
        ``(3, 3)`` proper rotation (determinant +1).
    scale
        Uniform scale, > 0.
    translation
        ``(3,)`` mm.
    """

    rotation: npt.NDArray[np.float64]
    scale: float
    translation: npt.NDArray[np.float64]

    def apply(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Transform ``(n, 3)`` points."""
        p = np.asarray(points, dtype=np.float64)
        return self.scale * p @ self.rotation.T + self.translation

    def inverse(self) -> Similarity:
        """The transform that undoes this one."""
        rotation = self.rotation.T
        return Similarity(rotation, 1.0 / self.scale, -(self.translation @ rotation.T) / self.scale)


def similarity_to(source: npt.ArrayLike, target: npt.ArrayLike) -> Similarity:
    """Least-squares similarity mapping ``source`` onto ``target`` (Umeyama, no reflection).

    Parameters
    ----------
    source, target
        ``(n, 3)`` corresponding points, mm.

    Returns
    -------
    Similarity
        Minimises ``sum ||T(source_i) - target_i||^2`` over rotations (det +1), scales > 0
        and translations.
    """
    x = np.asarray(source, dtype=np.float64)
    y = np.asarray(target, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 2 or x.shape[1] != 3:
        raise FourDFaceError(f"Procrustes needs two (n, 3) point sets, got {x.shape} and {y.shape}")
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    u, s, vt = np.linalg.svd(yc.T @ xc)
    d = np.ones(3)
    d[2] = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = (u * d) @ vt
    norm = float((xc**2).sum())
    if norm <= 0.0:
        raise FourDFaceError("Procrustes: the source shape has all points at one place")
    scale = float((s * d).sum() / norm)
    return Similarity(rotation, scale, my - scale * mx @ rotation.T)


@dataclass(frozen=True)
class Alignment:
    """The result of :func:`generalised_procrustes`.

    Attributes
    ----------
    mean
        ``(n, 3)`` mean shape, mm, centred at the origin, its centroid size the mean
        centroid size of the inputs (so aligned shapes stay in millimetres).
    transforms
        One :class:`Similarity` per input shape, mapping it onto ``mean``.
    iterations
        Alignment rounds done.
    """

    mean: npt.NDArray[np.float64]
    transforms: list[Similarity]
    iterations: int


def generalised_procrustes(
    shapes: Callable[[], Iterator[npt.NDArray[np.floating]]],
    *,
    tol: float = 1e-6,
    max_iterations: int = 20,
) -> Alignment:
    """Align many shapes to their common mean by similarity transforms (GPA).

    Parameters
    ----------
    shapes
        Called once per pass; yields blocks ``(b, n, 3)`` of shapes in a fixed order (the
        shapes are streamed, never all held in memory).
    tol
        Stop when the mean moves by less than this share of its centroid size (RMS).
    max_iterations
        Upper bound on the alignment rounds.

    Returns
    -------
    Alignment
        The mean (oriented as the first shape) and each shape's transform onto it.
    """
    sizes: list[float] = []
    reference: npt.NDArray[np.float64] | None = None
    for block in shapes():
        for shape in np.asarray(block, dtype=np.float64):
            centred = shape - shape.mean(axis=0)
            sizes.append(float(np.sqrt((centred**2).sum())))
            if reference is None:
                reference = centred
    if reference is None:
        raise FourDFaceError("Procrustes: no shapes to align")
    size = float(np.mean(sizes))
    mean = reference * (size / sizes[0])
    rounds = 0
    for rounds in range(1, max_iterations + 1):  # noqa: B007 (the count is returned)
        total = np.zeros_like(mean)
        for shape in _each(shapes):
            total += similarity_to(shape, mean).apply(shape)
        new = total / len(sizes)
        new -= new.mean(axis=0)
        # keep the mean's orientation and size fixed, so the iteration cannot drift
        new = similarity_to(new, mean).apply(new)
        new *= size / np.sqrt((new**2).sum())
        change = np.sqrt(((new - mean) ** 2).sum()) / size
        mean = new
        if change < tol:
            break
    # one more pass: each shape's transform onto the final mean
    transforms = [similarity_to(shape, mean) for shape in _each(shapes)]
    return Alignment(mean, transforms, rounds)


def _each(shapes: Callable[[], Iterator[np.ndarray]]) -> Iterator[np.ndarray]:
    for block in shapes():
        yield from np.asarray(block, dtype=np.float64)
