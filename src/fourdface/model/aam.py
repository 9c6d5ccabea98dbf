"""3D Active Appearance Model of registered frames (thesis 2.7.3, 6.3).

A registered frame is a shape (the mask's ``n`` vertices, mm) and a registered texture map
(the mask's uv layout). The AAM is built as Cootes et al.'s, in 3D:

1. generalised Procrustes alignment of the shapes (:mod:`fourdface.model.procrustes`);
2. shape PCA of the aligned shapes ``x`` (``3n`` values, mm);
3. texture PCA of the texture vectors ``g``: the RGB values of the valid texels (those the
   mask's uv triangles cover), in ``[0, 1]``, intensity-normalised per frame to zero mean
   and unit standard deviation (``g = (t - beta) / alpha``, ``beta`` the frame's mean,
   ``alpha`` its standard deviation; unprojection restores the training frames' mean
   ``alpha`` and ``beta``, since a b-vector does not carry them);
4. combined PCA of ``c = [Ws b_s ; b_g]`` with the usual weighting
   ``Ws = r I``, ``r = sqrt(sum of texture variances / sum of shape variances)``;
5. each PCA (:func:`fourdface.model.pca.streamed_pca`) keeps the fewest modes whose
   eigenvalues reach ``energy`` (thesis 6.3: 95 %) of the total variance. The
   **b-vector** of a frame is its combined parameter vector.

Frames come from any :class:`FrameSource`: arrays (:class:`ArrayFrames`) or files
(:class:`fourdface.io.registered.RegisteredFrames`). The build reads each frame once,
caching the frames' float32 rows (raw shapes, normalised texture vectors, aligned shapes)
in a :class:`~fourdface.model.pca.RowCache` (in memory, or on disk with
:class:`fourdface.io.rows.RowFiles`), and every later pass reads those rows back a block
at a time.

Files: :mod:`fourdface.io.aam` (the model, ``.npz``) and :mod:`fourdface.io.bvectors`.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import FourDFaceError
from fourdface.model.pca import PCA, MemoryRows, RowCache, row_blocks, streamed_pca
from fourdface.model.procrustes import generalised_procrustes, similarity_to

log = logging.getLogger("fourdface.model.aam")

BLOCK = 64
"""Frames per streamed block of files."""


class FrameSource(Protocol):
    """Frames of an AAM, read in blocks: ``len()``, :meth:`shapes`, :meth:`textures`."""

    def __len__(self) -> int: ...

    def shapes(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.float32]]:
        """Yield ``(b, n, 3) float32`` shapes, mm, in frame order."""
        ...

    def textures(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.uint8]]:
        """Yield ``(b, s, s, 3) uint8`` registered texture maps, in frame order."""
        ...


class ArrayFrames:
    """Frames held in memory.

    Parameters
    ----------
    vertices
        ``(N, n, 3)`` shapes, mm.
    textures
        ``(N, s, s, 3) uint8`` texture maps.
    """

    def __init__(self, vertices: npt.ArrayLike, textures: npt.ArrayLike) -> None:
        self.vertices = np.asarray(vertices, dtype=np.float32)
        self.maps = np.asarray(textures, dtype=np.uint8)
        if len(self.vertices) != len(self.maps):
            raise FourDFaceError(f"{len(self.vertices)} shapes but {len(self.maps)} texture maps")

    def __len__(self) -> int:
        return len(self.vertices)

    def shapes(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.float32]]:
        for i in range(0, len(self), block):
            yield self.vertices[i : i + block]

    def textures(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.uint8]]:
        for i in range(0, len(self), block):
            yield self.maps[i : i + block]


@dataclass
class AAM:
    """A 3D AAM: shape, texture and combined PCA (see the module docstring).

    Attributes
    ----------
    shape
        PCA of the aligned shapes, ``p = 3n`` (vertex-major ``x0 y0 z0 x1 ...``), mm.
    texture
        PCA of the normalised texture vectors of the valid texels (``p = 3 * n_valid``).
    combined
        PCA of ``[r b_s ; b_g]`` (its mean is zero).
    weight
        ``r``, the shape weighting.
    valid
        ``(s, s) bool`` texels that enter the texture vectors.
    alpha, beta
        Mean intensity scale and offset of the training textures (restored on unprojection).
    faces, uv
        The mask's ``(m, 3)`` triangles and ``(n, 2)`` per-vertex uv (empty if not given).
    energy
        The energy each PCA kept.
    reference
        ``(n, 3)`` the Procrustes mean every shape is aligned to (mm, centroid size the
        training shapes' mean centroid size).
    """

    shape: PCA
    texture: PCA
    combined: PCA
    weight: float
    valid: npt.NDArray[np.bool_]
    alpha: float
    beta: float
    faces: npt.NDArray[np.int64]
    uv: npt.NDArray[np.float64]
    energy: float
    reference: npt.NDArray[np.float64]

    @property
    def n_params(self) -> int:
        """Length of a b-vector."""
        return len(self.combined.variances)

    @property
    def n_vertices(self) -> int:
        return len(self.shape.mean) // 3

    # ----------------------------------------------------------------- build
    @classmethod
    def build(
        cls,
        frames: FrameSource,
        *,
        energy: float = 0.95,
        valid: npt.ArrayLike | None = None,
        faces: npt.ArrayLike | None = None,
        uv: npt.ArrayLike | None = None,
        block: int = BLOCK,
        seed: int = 0,
        cache: RowCache | None = None,
    ) -> tuple[AAM, npt.NDArray[np.float64]]:
        """Build the AAM of ``frames``.

        Parameters
        ----------
        frames
            The training frames (streamed).
        energy
            Share of the variance each PCA keeps (config ``aam.energy``, thesis 0.95).
        valid
            ``(s, s) bool`` texels with texture (the registration mask's coverage,
            :func:`mask_texture_coverage`); ``None``: every texel.
        faces, uv
            The mask's topology and uv layout, stored with the model for rendering.
        block
            Frames per streamed block.
        seed
            Seed of the randomized SVDs.
        cache
            Where the float32 rows of the frames are kept during the build (default
            :class:`~fourdface.model.pca.MemoryRows`; :class:`fourdface.io.rows.RowFiles`
            keeps them on disk, a block in memory at a time).

        Returns
        -------
        tuple
            The model and the ``(N, k)`` b-vectors of the training frames.
        """
        if len(frames) < 2:
            raise FourDFaceError(f"an AAM needs at least 2 frames, got {len(frames)}")
        first = next(frames.textures(1))[0]
        valid_mask = (
            np.ones(first.shape[:2], dtype=bool) if valid is None else np.asarray(valid, bool)
        )
        if valid_mask.shape != first.shape[:2]:
            raise FourDFaceError(
                f"texture coverage mask {valid_mask.shape} does not match the registered "
                f"texture maps {first.shape[:2]}"
            )
        if not valid_mask.any():
            raise FourDFaceError("texture coverage mask has no valid texel")
        n = len(frames)
        cache = MemoryRows() if cache is None else cache
        # one pass over the frames; the PCAs' passes then read flat float32 rows from
        # the cache a block at a time (on disk: never the whole data set in memory)
        log.info("AAM: caching %d frames as float32 rows", n)
        raw = cache.store("shapes", n, (s.reshape(len(s), -1) for s in frames.shapes(block)))
        stats: list[np.ndarray] = []

        def normalised() -> Iterator[np.ndarray]:
            for maps in frames.textures(block):
                g, a, b = _normalise(maps, valid_mask)
                stats.append(np.stack([a, b], axis=1))
                yield g

        textures = cache.store("textures", n, normalised())
        log.info("AAM: Procrustes alignment")
        alignment = generalised_procrustes(
            lambda: (b.reshape(len(b), -1, 3) for b in row_blocks(raw, block))
        )
        aligned = cache.store(
            "aligned",
            n,
            (
                alignment.transforms[i].apply(row.reshape(-1, 3)).reshape(1, -1)
                for i, row in enumerate(r for b in row_blocks(raw, block) for r in b)
            ),
        )
        log.info("AAM: shape PCA")
        shape_pca, bs = streamed_pca(aligned, energy, seed=seed)
        log.info("AAM: %d shape modes; texture PCA", len(shape_pca.variances))
        texture_pca, bg = streamed_pca(textures, energy, seed=seed + 1)
        log.info("AAM: %d texture modes; combined PCA", len(texture_pca.variances))
        weight = math.sqrt(texture_pca.total_variance / max(shape_pca.total_variance, 1e-30))
        c = np.hstack([weight * bs, bg]).astype(np.float32)
        combined, b = streamed_pca(c, energy, rank=c.shape[1], seed=seed + 2)
        combined = dataclasses.replace(combined, mean=np.zeros_like(combined.mean))
        b = (c.astype(np.float64)) @ combined.modes.T.astype(np.float64)
        alpha, beta = np.concatenate(stats).mean(axis=0)
        model = cls(
            shape=shape_pca,
            texture=texture_pca,
            combined=combined,
            weight=weight,
            valid=valid_mask,
            alpha=float(alpha),
            beta=float(beta),
            faces=np.zeros((0, 3), np.int64) if faces is None else np.asarray(faces, np.int64),
            uv=np.zeros((0, 2)) if uv is None else np.asarray(uv, np.float64),
            energy=float(energy),
            reference=alignment.mean,
        )
        log.info("AAM: %d combined modes (b-vector length)", model.n_params)
        return model, b

    # --------------------------------------------------------------- project
    def project(self, vertices: npt.ArrayLike, texture: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """The b-vectors of frames.

        Parameters
        ----------
        vertices
            ``(n, 3)`` or ``(N, n, 3)`` registered shapes, mm (any pose: each is aligned to
            the mean shape first).
        texture
            ``(s, s, 3)`` or ``(N, s, s, 3) uint8`` registered texture maps.

        Returns
        -------
        numpy.ndarray
            ``(k,)`` or ``(N, k)`` b-vectors.
        """
        v = np.asarray(vertices, dtype=np.float64)
        t = np.asarray(texture, dtype=np.uint8)
        single = v.ndim == 2
        v, t = (v[None], t[None]) if single else (v, t)
        mean = self.reference
        if v.shape[1:] != mean.shape:
            raise FourDFaceError(f"shape {v.shape[1:]} does not match the AAM's {mean.shape}")
        x = np.stack([similarity_to(s, mean).apply(s).ravel() for s in v])
        bs = (x - self.shape.mean) @ self.shape.modes.T.astype(np.float64)
        # float32 like the build's projections (the texture modes are large: no copies)
        g = _normalise(t, self.valid)[0]
        bg = ((g - self.texture.mean) @ self.texture.modes.T).astype(np.float64)
        c = np.hstack([self.weight * bs, bg])
        b = c @ self.combined.modes.T.astype(np.float64)
        return b[0] if single else b

    def project_frames(self, frames: FrameSource, block: int = BLOCK) -> npt.NDArray[np.float64]:
        """``(N, k)`` b-vectors of streamed frames."""
        out = [
            self.project(v, t)
            for v, t in zip(frames.shapes(block), frames.textures(block), strict=False)
        ]
        return np.concatenate(out) if out else np.zeros((0, self.n_params))

    # ------------------------------------------------------------- unproject
    def intensity(self, texture: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(alpha, beta)`` intensity scale and offset of ``(N, s, s, 3)`` texture maps."""
        _, alpha, beta = _normalise(
            np.asarray(texture, np.uint8).reshape(-1, *self.valid.shape, 3), self.valid
        )
        return alpha.astype(np.float64), beta.astype(np.float64)

    def unproject(
        self,
        b: npt.ArrayLike,
        *,
        alpha: npt.ArrayLike | None = None,
        beta: npt.ArrayLike | None = None,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
        """Mesh and texture map of b-vectors (thesis 6.3: projecting out of the model).

        Parameters
        ----------
        b
            ``(k,)`` or ``(N, k)`` b-vectors (fewer than ``k`` values: the rest are 0).
        alpha, beta
            Intensity scale and offset to restore (scalar or ``(N,)``, see
            :meth:`intensity`); default the training frames' means.

        Returns
        -------
        tuple
            Vertices ``(n, 3)`` / ``(N, n, 3) float32`` in the mean shape's frame, mm, and
            texture maps ``(s, s, 3)`` / ``(N, s, s, 3) uint8`` (black outside the valid
            texels).
        """
        arr = np.asarray(b, dtype=np.float64)
        single = arr.ndim == 1
        arr = np.atleast_2d(arr)
        if arr.shape[1] > self.n_params:
            raise FourDFaceError(f"b-vectors of {arr.shape[1]} values; the AAM has {self.n_params}")
        full = np.zeros((len(arr), self.n_params))
        full[:, : arr.shape[1]] = arr
        c = full @ self.combined.modes.astype(np.float64)
        ks = len(self.shape.variances)
        x = self.shape.mean + (c[:, :ks] / self.weight) @ self.shape.modes.astype(np.float64)
        g = self.texture.mean + c[:, ks:] @ self.texture.modes.astype(np.float64)
        a = np.reshape(self.alpha if alpha is None else alpha, (-1, 1))
        o = np.reshape(self.beta if beta is None else beta, (-1, 1))
        values = np.clip((g * a + o) * 255.0, 0.0, 255.0)
        maps = np.zeros((len(arr), *self.valid.shape, 3), dtype=np.uint8)
        maps[:, self.valid] = np.rint(values).reshape(len(arr), -1, 3).astype(np.uint8)
        vertices = x.reshape(len(arr), -1, 3).astype(np.float32)
        return (vertices[0], maps[0]) if single else (vertices, maps)

    def reconstruction_errors(
        self, vertices: npt.ArrayLike, texture: npt.ArrayLike, n_modes: Sequence[int]
    ) -> pd.DataFrame:
        """How well the first ``k`` b-vector values reproduce frames (e.g. held-out ones).

        Parameters
        ----------
        vertices
            ``(N, n, 3)`` registered shapes, mm.
        texture
            ``(N, s, s, 3) uint8`` registered texture maps.
        n_modes
            Numbers of leading combined modes to keep.

        Returns
        -------
        pandas.DataFrame
            Per ``k``: ``modes, vertex_mm`` (mean vertex distance after alignment to the
            model's frame), ``vertex_max_mm`` and ``texture_rms`` (grey levels 0-255 over
            the valid texels, each frame's own intensity restored).
        """
        v = np.asarray(vertices, dtype=np.float64)
        t = np.asarray(texture, dtype=np.uint8)
        b = self.project(v, t)
        alpha, beta = self.intensity(t)
        aligned = np.stack([similarity_to(s, self.reference).apply(s) for s in v])
        rows = []
        for k in n_modes:
            k = min(int(k), self.n_params)
            shapes, maps = self.unproject(b[:, :k], alpha=alpha, beta=beta)
            distance = np.linalg.norm(aligned - shapes, axis=2)
            diff = maps[:, self.valid].astype(np.float64) - t[:, self.valid]
            rows.append(
                {
                    "modes": k,
                    "vertex_mm": float(distance.mean()),
                    "vertex_max_mm": float(distance.max()),
                    "texture_rms": float(np.sqrt((diff**2).mean())),
                }
            )
        return pd.DataFrame(rows)

    @property
    def standard_deviations(self) -> npt.NDArray[np.float64]:
        """``(k,)`` standard deviation of each b-vector component (sqrt of eigenvalues)."""
        return np.sqrt(self.combined.variances)


def _normalise(
    maps: npt.NDArray[np.uint8], valid: npt.NDArray[np.bool_]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Texture vectors ``(b, 3 n_valid) float32`` normalised per frame, with ``alpha, beta``."""
    values = np.asarray(maps)[:, valid].reshape(len(maps), -1).astype(np.float32) / 255.0
    beta = values.mean(axis=1)
    alpha = np.maximum(values.std(axis=1), 1e-6)
    return (values - beta[:, None]) / alpha[:, None], alpha, beta
