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
5. each PCA keeps the fewest modes whose eigenvalues reach ``energy`` (thesis 6.3: 95 %)
   of the total variance. The **b-vector** of a frame is its combined parameter vector.

Frames stream from disk (:class:`RegisteredFrames`) or come from arrays
(:class:`ArrayFrames`). The build reads each file once, caching the frames' float32 rows
(raw shapes, normalised texture vectors, aligned shapes) in a temporary folder, and every
later pass reads those rows back a block at a time: memory holds one block, the modes and
an ``N x N`` matrix at most. Each PCA (:func:`streamed_pca`) is a randomized SVD when few
modes carry the energy, else the exact eigen-decomposition of the ``N x N`` Gram matrix
(the Gram trick) or, where ``p <= N``, of the ``p x p`` covariance; never a ``p x p``
matrix for ``p > N``.

Files: :meth:`AAM.save` / :meth:`AAM.load` (``.npz``); b-vectors as a wide CSV
``dataset, sequence, frame, b1..bk`` (:func:`write_bvectors` / :func:`read_bvectors`, which
returns ``(dataset, sequence) -> (frames (F,) int64, B (F, k) float64)``, rows by frame).
"""

from __future__ import annotations

import csv
import logging
import math
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.model.procrustes import generalised_procrustes, similarity_to

log = logging.getLogger("fourdface.model.aam")

BLOCK = 64
"""Frames per streamed block of files."""

BLOCK_BYTES = 128 << 20
"""Bytes of cached float32 rows a PCA pass reads at a time (the block of rows is smaller
for wide rows, so memory stays bounded at any texture size)."""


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


class RegisteredFrames:
    """Registered frames on disk: ``frame_NNNNN.npz`` (key ``vertices``) + ``frame_NNNNN.png``.

    Parameters
    ----------
    paths
        ``(npz, png)`` per frame, in the order the model lists them.
    """

    def __init__(self, paths: Sequence[tuple[str | Path, str | Path]]) -> None:
        self.paths = [(Path(a), Path(b)) for a, b in paths]

    def __len__(self) -> int:
        return len(self.paths)

    def shapes(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.float32]]:
        for i in range(0, len(self), block):
            yield np.stack([read_shape(p) for p, _ in self.paths[i : i + block]])

    def textures(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.uint8]]:
        for i in range(0, len(self), block):
            yield np.stack([read_map(p) for _, p in self.paths[i : i + block]])


def read_shape(path: Path) -> npt.NDArray[np.float32]:
    """The ``(n, 3) float32`` vertices of a registered frame's NPZ file."""
    try:
        with np.load(path) as data:
            vertices = np.asarray(data["vertices"], dtype=np.float32)
    except (OSError, ValueError, KeyError) as exc:
        raise CaptureFormatError(
            path, f"not a registered frame NPZ with 'vertices' ({exc})"
        ) from exc
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise CaptureFormatError(path, f"'vertices' must be (n, 3), got {vertices.shape}")
    return vertices


def read_map(path: Path) -> npt.NDArray[np.uint8]:
    """The ``(s, s, 3) uint8`` RGB registered texture map of a PNG file."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise CaptureFormatError(path, "cannot be read as an image")
    return image[..., ::-1]


@dataclass(frozen=True)
class PCA:
    """A principal component model ``x ~ mean + b @ modes``.

    Attributes
    ----------
    mean
        ``(p,) float32``.
    modes
        ``(k, p) float32``, orthonormal rows, by decreasing variance.
    variances
        ``(k,)`` eigenvalues (variance along each mode, ``1 / (N - 1)`` convention).
    total_variance
        Sum of all eigenvalues of the data (kept and discarded).
    """

    mean: npt.NDArray[np.float32]
    modes: npt.NDArray[np.float32]
    variances: npt.NDArray[np.float64]
    total_variance: float

    @property
    def energy(self) -> float:
        """Share of the total variance the kept modes explain."""
        return float(self.variances.sum() / self.total_variance) if self.total_variance else 1.0


def n_modes(variances: npt.ArrayLike, total: float, energy: float) -> int:
    """The fewest leading modes whose variances reach ``energy * total`` (thesis eq. 6.2)."""
    cumulative = np.cumsum(np.asarray(variances, dtype=np.float64))
    if total <= 0.0 or len(cumulative) == 0:
        return max(1, min(1, len(cumulative)))
    reached = np.nonzero(cumulative >= energy * total * (1.0 - 1e-9))[0]
    return int(reached[0] + 1) if len(reached) else len(cumulative)


def streamed_pca(
    rows: npt.ArrayLike,
    energy: float,
    *,
    rank: int = 32,
    power_iterations: int = 1,
    block: int = 256,
    seed: int = 0,
) -> tuple[PCA, npt.NDArray[np.float64]]:
    """PCA of ``N`` data rows read in blocks, keeping ``energy`` of the variance.

    A randomized SVD (range finder of ``rank + 10`` columns, then 4 times that, with
    ``power_iterations`` subspace iterations) when few modes carry the energy; otherwise,
    or when that rank nears ``N / 2``, or when the first range's spectrum predicts that
    the larger one cannot reach the energy either (:func:`_power_law_sum`), the exact
    eigen-decomposition of the smaller of the ``N x N`` Gram matrix (the Gram trick: only
    the kept modes are formed, and the scores come from its eigenvectors) and the
    ``p x p`` covariance (only when ``p <= N``). Nothing of size ``p x p`` is formed for
    ``p > N``.

    Parameters
    ----------
    rows
        ``(N, p)`` data: an array or a :class:`RowFile` (anything with ``shape`` and row
        slicing); read ``block`` rows at a time.
    energy
        Share of the total variance to keep, in ``(0, 1]``.
    rank
        First guess at the number of modes.
    power_iterations
        Subspace iterations of the randomized range finder.
    block
        Rows per block.
    seed
        Seed of the random test matrix.

    Returns
    -------
    tuple
        The :class:`PCA` and the ``(N, k)`` scores (parameters) of the data rows.
    """
    if not 0.0 < energy <= 1.0:
        raise FourDFaceError(f"aam.energy must be in (0, 1], got {energy}")
    count, p = np.shape(rows)
    if count == 0:
        raise FourDFaceError("PCA of no data")
    block = max(8, min(block, BLOCK_BYTES // (4 * p)))  # ~128 MB of rows at a time

    def blocks(size: int = block) -> Iterator[np.ndarray]:
        for i in range(0, count, size):
            yield np.asarray(rows[i : i + size], dtype=np.float32)

    total = np.zeros(p)
    sum_sq = 0.0
    for b in blocks():
        total += b.sum(axis=0, dtype=np.float64)
        sum_sq += float(np.einsum("ij,ij->", b, b, dtype=np.float64))
    mean = (total / count).astype(np.float32)
    dof = max(count - 1, 1)
    total_variance = max(sum_sq - count * float((mean.astype(np.float64) ** 2).sum()), 0.0) / dof
    rng = np.random.default_rng(seed)
    for size in (rank + 10, 4 * (rank + 10)):
        if 2 * size >= min(count, p):
            break
        omega = rng.standard_normal((p, size)).astype(np.float32)
        y = _times(blocks, mean, omega)  # (N, size)
        for _ in range(power_iterations):
            # subspace iteration on (X - mean)(X - mean)^T; only the N-row factor is
            # orthonormalised, the p-row one never (it is large)
            y = _times(blocks, mean, _transpose_times(blocks, mean, _orthonormal(y)))
        z = _transpose_times(blocks, mean, _orthonormal(y)).astype(np.float64)  # (p, size)
        # SVD of Q^T (X - mean) = z^T through the small matrix z^T z
        eigenvalues, u = np.linalg.eigh(z.T @ z)
        variances, u = _descending(eigenvalues, u, dof)
        if variances.sum() >= energy * total_variance * (1.0 - 1e-6):
            k = n_modes(variances, total_variance, energy)
            modes = ((z @ u[:, :k]) / np.sqrt(variances[:k] * dof)).T
            break
        log.info("PCA: %d modes do not reach %.3f of the energy", size, energy)
        # the larger range only pays if its modes can reach the energy: predict their
        # share from the spectrum's tail so far, else go straight to the exact PCA
        larger = 4 * (rank + 10)
        if size < larger and _power_law_sum(variances[:rank], larger) < energy * total_variance:
            log.info("PCA: the spectrum's tail predicts no reach at %d modes either", larger)
            size = None
            break
    else:
        size = None
    scores = None
    if size is None or 2 * size >= min(count, p):
        modes, variances, scores = _exact_pca(
            blocks, mean, count, p, dof, block, lambda v: n_modes(v, total_variance, energy)
        )
        k = len(modes)
    positive = int(np.count_nonzero(variances[:k] > variances[0] * 1e-12)) if k else 0
    k = max(1, positive)
    modes = np.ascontiguousarray(modes[:k], dtype=np.float32)
    if scores is None:
        scores = _times(blocks, mean, modes.T).astype(np.float64)  # exact projections
    return PCA(mean, modes, variances[:k], float(total_variance)), scores[:, :k]


def _descending(eigenvalues, vectors, dof):
    order = np.argsort(eigenvalues)[::-1]
    return np.clip(eigenvalues[order], 0.0, None) / dof, vectors[:, order]


def _power_law_sum(variances: np.ndarray, n: int) -> float:
    """Predicted sum of the ``n`` largest variances given the first ``m`` (descending):
    theirs plus, for ``i = m+1 .. n``, the power law ``v_m (i / m)^-a`` through the
    ``m/2``-th and ``m``-th (eigenvalue spectra of images decay about so; only the choice
    of PCA method, never its result, depends on it)."""
    m = len(variances)
    half = m // 2
    if half < 1 or variances[m - 1] <= 0.0:
        return float(variances.sum())
    slope = math.log(variances[half - 1] / variances[m - 1]) / math.log(m / half)
    i = np.arange(m + 1, n + 1, dtype=np.float64)
    return float(variances.sum() + (variances[m - 1] * (i / m) ** -slope).sum())


def _exact_pca(
    blocks, mean, count, p, dof, block, kept
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The ``kept(variances)`` leading modes ``(k, p)``, all variances, and the rows'
    ``(N, k)`` scores where they come free: eigen-decomposition of the covariance when
    ``p <= N`` (scores ``None``), else of the ``N x N`` Gram matrix ``G = U L U^T`` (one
    pass per 4 blocks of rows; only the kept modes are formed from it, one more pass; the
    scores are ``U sqrt(L)``)."""
    if p <= count:
        scatter = np.zeros((p, p))
        for b in blocks():
            c = (b - mean).astype(np.float64)
            scatter += c.T @ c
        eigenvalues, vectors = np.linalg.eigh(scatter)
        variances, vectors = _descending(eigenvalues, vectors, dof)
        return vectors[:, : kept(variances)].T, variances, None
    gram = np.zeros((count, count))
    start = 0
    for outer in blocks(4 * block):
        a = outer - mean
        stop = start + len(a)
        col = 0
        for inner in blocks():
            width = len(inner)
            if col + width > start:
                gram[start:stop, col : col + width] = (a @ (inner - mean).T).astype(np.float64)
            col += width
        start = stop
    gram = np.triu(gram) + np.triu(gram, 1).T
    eigenvalues, u = np.linalg.eigh(gram)
    variances, u = _descending(eigenvalues, u, dof)
    k = max(1, min(kept(variances), int(np.count_nonzero(variances > variances[0] * 1e-12))))
    singular = np.sqrt(variances[:k] * dof)
    modes = _transpose_times(blocks, mean, u[:, :k].astype(np.float32))  # (p, k) float32
    modes /= np.maximum(singular, 1e-30).astype(np.float32)  # all-equal rows: a zero mode
    return modes.T, variances, u[:, :k] * singular


def _orthonormal(y: np.ndarray) -> np.ndarray:
    return np.linalg.qr(y.astype(np.float64))[0].astype(np.float32)


def _times(blocks, mean, matrix) -> np.ndarray:
    """``(X - mean) @ matrix`` over the streamed rows."""
    shift = mean @ matrix
    return np.concatenate([b @ matrix - shift for b in blocks()])


def _transpose_times(blocks, mean, q) -> np.ndarray:
    """``(X - mean)^T @ q`` over the streamed rows, ``q`` of shape ``(N, l)`` (each block
    centred, then float32 accumulation into one preallocated ``(p, l)`` buffer: no other
    array of that size)."""
    q = np.asarray(q, dtype=np.float32)
    out = np.zeros((len(mean), q.shape[1]), dtype=np.float32)
    part_product = np.empty_like(out)
    start = 0
    for b in blocks():
        np.matmul((b - mean).T, q[start : start + len(b)], out=part_product)
        out += part_product
        start += len(b)
    return out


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
        cache_dir: str | Path | None = None,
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
        cache_dir
            Where the float32 rows of the frames are cached during the build (a temporary
            folder inside it, removed after; default the system's temporary folder). It
            needs ``4 N (3 n + 3 n_valid) * 1.5`` bytes of disk space.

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
        with tempfile.TemporaryDirectory(prefix="fourdface-aam-", dir=cache_dir) as tmp:
            # one pass over the files; the PCAs' passes then read flat float32 rows from
            # disk a block at a time, never the whole data set into memory
            log.info("AAM: caching %d frames as float32 rows in %s", n, tmp)
            raw = _cache_rows(
                Path(tmp) / "shapes.f4", n, (s.reshape(len(s), -1) for s in frames.shapes(block))
            )
            stats: list[np.ndarray] = []

            def normalised() -> Iterator[np.ndarray]:
                for maps in frames.textures(block):
                    g, a, b = _normalise(maps, valid_mask)
                    stats.append(np.stack([a, b], axis=1))
                    yield g

            textures = _cache_rows(Path(tmp) / "textures.f4", n, normalised())
            log.info("AAM: Procrustes alignment")
            alignment = generalised_procrustes(
                lambda: (b.reshape(len(b), -1, 3) for b in _blocks(raw, block))
            )
            aligned = _cache_rows(
                Path(tmp) / "aligned.f4",
                n,
                (
                    alignment.transforms[i].apply(row.reshape(-1, 3)).reshape(1, -1)
                    for i, row in enumerate(r for b in _blocks(raw, block) for r in b)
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
        combined = PCA(np.zeros_like(combined.mean), *_fields(combined)[1:])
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

    # -------------------------------------------------------------- save/load
    def save(self, path: str | Path) -> Path:
        """Write the model to an ``.npz`` file (uncompressed float32 arrays)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for name in ("shape", "texture", "combined"):
            pca = getattr(self, name)
            arrays.update(
                {
                    f"{name}_mean": pca.mean,
                    f"{name}_modes": pca.modes,
                    f"{name}_variances": pca.variances,
                    f"{name}_total_variance": np.float64(pca.total_variance),
                }
            )
        with path.open("wb") as handle:
            np.savez(
                handle,
                format=np.array("fourdface-aam-1"),
                weight=np.float64(self.weight),
                valid=self.valid,
                alpha=np.float64(self.alpha),
                beta=np.float64(self.beta),
                faces=self.faces,
                uv=self.uv,
                energy=np.float64(self.energy),
                reference=self.reference,
                **arrays,
            )
        return path

    @classmethod
    def load(cls, path: str | Path) -> AAM:
        """Read a model written by :meth:`save`."""
        path = Path(path)
        try:
            with np.load(path) as d:
                if str(d["format"]) != "fourdface-aam-1":
                    raise CaptureFormatError(path, f"unknown AAM format {d['format']}")
                pcas = {
                    name: PCA(
                        d[f"{name}_mean"],
                        d[f"{name}_modes"],
                        d[f"{name}_variances"],
                        float(d[f"{name}_total_variance"]),
                    )
                    for name in ("shape", "texture", "combined")
                }
                return cls(
                    **pcas,
                    weight=float(d["weight"]),
                    valid=d["valid"].astype(bool),
                    alpha=float(d["alpha"]),
                    beta=float(d["beta"]),
                    faces=d["faces"].astype(np.int64),
                    uv=d["uv"].astype(np.float64),
                    energy=float(d["energy"]),
                    reference=d["reference"].astype(np.float64),
                )
        except (OSError, ValueError, KeyError) as exc:
            raise CaptureFormatError(path, f"not an AAM file written by AAM.save ({exc})") from exc


class RowFile:
    """``(n, p)`` float32 rows in a raw file, read back by slices (plain reads, no memory
    map, so only the block being read is in memory).

    Parameters
    ----------
    path
        The file (``n * p`` little-endian float32 values, row-major).
    shape
        ``(n, p)``.
    """

    def __init__(self, path: Path, shape: tuple[int, int]) -> None:
        self.path, self.shape = Path(path), shape

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, rows: slice) -> np.ndarray:
        start, stop, _ = rows.indices(self.shape[0])
        count = max(stop - start, 0) * self.shape[1]
        offset = start * self.shape[1] * 4
        values = np.fromfile(self.path, dtype="<f4", count=count, offset=offset)
        return values.reshape(-1, self.shape[1])


def _cache_rows(path: Path, n: int, blocks: Iterator[np.ndarray]) -> RowFile:
    """Write ``n`` rows, given in blocks, to a raw float32 file."""
    width = None
    start = 0
    with path.open("wb") as handle:
        for block in blocks:
            block = np.ascontiguousarray(block, dtype="<f4")
            width = block.shape[1] if width is None else width
            block.tofile(handle)
            start += len(block)
    if width is None or start != n:
        raise FourDFaceError(f"expected {n} frames, the frame source gave {start}")
    return RowFile(path, (n, width))


def _blocks(rows: RowFile, block: int) -> Iterator[np.ndarray]:
    for i in range(0, len(rows), block):
        yield np.asarray(rows[i : i + block])


def _fields(pca: PCA) -> tuple:
    return pca.mean, pca.modes, pca.variances, pca.total_variance


def _normalise(
    maps: npt.NDArray[np.uint8], valid: npt.NDArray[np.bool_]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Texture vectors ``(b, 3 n_valid) float32`` normalised per frame, with ``alpha, beta``."""
    values = np.asarray(maps)[:, valid].reshape(len(maps), -1).astype(np.float32) / 255.0
    beta = values.mean(axis=1)
    alpha = np.maximum(values.std(axis=1), 1e-6)
    return (values - beta[:, None]) / alpha[:, None], alpha, beta


# ------------------------------------------------------------------ b-vectors CSV
BVECTOR_KEYS = ("dataset", "sequence", "frame")


def write_bvectors(
    path: str | Path,
    table: dict[tuple[str, str], tuple[npt.ArrayLike, npt.ArrayLike]],
) -> Path:
    """Write b-vectors as a wide CSV ``dataset, sequence, frame, b1..bk``.

    Parameters
    ----------
    path
        Output CSV.
    table
        ``(dataset, sequence) -> (frames (F,) int, B (F, k))``: frame indices of the
        sequence and their b-vectors (rows in frame order).

    Returns
    -------
    pathlib.Path
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    widths = {np.asarray(b).shape[1] for _, b in table.values()}
    if len(widths) > 1:
        raise FourDFaceError(f"b-vectors of different lengths {sorted(widths)}")
    k = widths.pop() if widths else 0
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*BVECTOR_KEYS, *(f"b{i + 1}" for i in range(k))])
        for (dataset, sequence), (frames, b) in table.items():
            for frame, row in zip(np.asarray(frames, dtype=np.int64), np.asarray(b), strict=True):
                writer.writerow([dataset, sequence, int(frame), *(f"{v:.7g}" for v in row)])
    return path


def read_bvectors(
    path: str | Path,
) -> dict[tuple[str, str], tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]]:
    """Read a CSV of :func:`write_bvectors`.

    Returns
    -------
    dict
        ``(dataset, sequence) -> (frames (F,) int64, B (F, k) float64)``, rows sorted by
        frame.
    """
    path = Path(path)
    try:
        table = pd.read_csv(path, dtype={"dataset": str, "sequence": str})
    except (OSError, ValueError) as exc:
        raise CaptureFormatError(path, f"cannot read b-vectors CSV ({exc})") from exc
    missing = [c for c in BVECTOR_KEYS if c not in table.columns]
    columns = [c for c in table.columns if c not in BVECTOR_KEYS]
    if missing or any(c != f"b{i + 1}" for i, c in enumerate(columns)):
        raise CaptureFormatError(
            path, f"expected columns dataset, sequence, frame, b1..bk; got {list(table.columns)}"
        )
    out = {}
    for (dataset, sequence), group in table.groupby(["dataset", "sequence"], sort=False):
        group = group.sort_values("frame")
        out[(dataset, sequence)] = (
            group["frame"].to_numpy(np.int64),
            group[columns].to_numpy(np.float64),
        )
    return out


# ------------------------------------------------------------- models of smile frames
def _chunk_key(folder: Path) -> tuple[str, str]:
    """``(dataset, sequence)`` of a chunk folder ``.../{dataset}/{sequence}/{chunk}``."""
    return folder.parent.parent.name, folder.parent.name


def smile_frame_paths(
    registered: Sequence[str | Path], smiles: pd.DataFrame
) -> dict[tuple[str, str], list[tuple[int, Path, Path]]]:
    """The registered frames inside each sequence's smiles (start <= frame < stop).

    Parameters
    ----------
    registered
        Chunk folders ``register/{dataset}/{sequence}/{chunk}`` (with ``qc.csv``).
    smiles
        Smile table rows (columns ``dataset, sequence, start, stop``).

    Returns
    -------
    dict
        ``(dataset, sequence) -> [(frame, npz, png), ...]`` by frame, each frame once even
        where smiles overlap; sequences without a smile are left out. Smile frames whose
        registration failed are missing here and counted in the log.
    """
    from fourdface.register import registered_frame_paths

    folders: dict[tuple[str, str], list[Path]] = {}
    for folder in map(Path, registered):
        folders.setdefault(_chunk_key(folder), []).append(folder)
    out = {}
    for (dataset, sequence), rows in smiles.groupby(["dataset", "sequence"], sort=False):
        key = (str(dataset), str(sequence))
        wanted = set()
        for start, stop in zip(rows["start"].astype(int), rows["stop"].astype(int), strict=False):
            wanted.update(range(start, stop))
        if key not in folders:
            raise FourDFaceError(f"smiles of {dataset}/{sequence} but no registered chunk of it")
        frames = [p for p in registered_frame_paths(folders[key]) if p[0] in wanted]
        if len(frames) < len(wanted):
            log.warning(
                "%s/%s: %d of %d smile frames have no registered frame (failed registration)",
                dataset,
                sequence,
                len(wanted) - len(frames),
                len(wanted),
            )
        out[key] = frames
    return out


def mask_texture_coverage(mask_obj: str | Path, size: int) -> npt.NDArray[np.bool_]:
    """Valid texels of the registered texture maps: the mask's ``<stem>_coverage.png`` saved
    by registration when present, else the texels the registration's warp covers
    (:func:`~fourdface.register.texture.mask_coverage`)."""
    from fourdface.io.obj import read_obj
    from fourdface.register.texture import mask_coverage

    mask_obj = Path(mask_obj)
    saved = mask_obj.with_name(f"{mask_obj.stem}_coverage.png")
    if saved.is_file():
        image = cv2.imread(str(saved), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise CaptureFormatError(saved, "cannot be read as an image")
        if image.shape == (size, size):
            return image > 0
    mesh = read_obj(mask_obj, load_texture=False)
    uv = mesh.vertex_uv()
    if uv is None:
        raise CaptureFormatError(mask_obj, "the mask needs one uv per vertex")
    return mask_coverage(uv, mesh.faces, size)


def build_smile_aam(
    registered: Sequence[str | Path],
    smiles: pd.DataFrame,
    mask_obj: str | Path,
    *,
    train: Callable[[pd.DataFrame], pd.Series],
    energy: float,
    project: Callable[[pd.DataFrame], pd.Series] | None = None,
    seed: int = 0,
) -> tuple[AAM, dict[tuple[str, str], tuple[np.ndarray, np.ndarray]], int]:
    """Build an AAM from the smile frames of some smiles and project others (ch. 7).

    Parameters
    ----------
    registered
        Registered chunk folders of every sequence involved.
    smiles
        The data set's smile table.
    mask_obj
        The registration mask OBJ (its topology, uv layout and texture coverage).
    train
        Selects the smiles whose frames train the model (e.g. all subjects but one).
    energy
        ``aam.energy``.
    project
        Selects the smiles whose frames get b-vectors (default: every smile).
    seed
        Seed of the randomized SVDs.

    Returns
    -------
    tuple
        The model, the b-vector table ``(dataset, sequence) -> (frames, B)`` for
        :func:`write_bvectors`, and the number of training frames. Training frames keep
        the b-vectors the build computed (equal to :meth:`AAM.project` of them to float32
        precision); only the other frames are read again and projected.
    """
    from fourdface.io.obj import read_obj

    training = smile_frame_paths(registered, smiles[train(smiles)])
    paths = [(npz, png) for frames in training.values() for _, npz, png in frames]
    if len(paths) < 2:
        raise FourDFaceError(f"only {len(paths)} registered smile frames to build an AAM from")
    size = read_map(paths[0][1]).shape[0]
    mesh = read_obj(mask_obj, load_texture=False)
    model, b_train = AAM.build(
        RegisteredFrames(paths),
        energy=energy,
        valid=mask_texture_coverage(mask_obj, size),
        faces=mesh.faces,
        uv=mesh.vertex_uv(),
        seed=seed,
    )
    trained = {npz: b for (npz, _), b in zip(paths, b_train, strict=True)}
    chosen = smiles if project is None else smiles[project(smiles)]
    table = {}
    for key, frames in smile_frame_paths(registered, chosen).items():
        # training frames have their b-vectors from the build; only the others are read
        new = [(npz, png) for _, npz, png in frames if npz not in trained]
        projected = iter(model.project_frames(RegisteredFrames(new)))
        table[key] = (
            np.array([f for f, _, _ in frames], dtype=np.int64),
            np.array(
                [trained[npz] if npz in trained else next(projected) for _, npz, _ in frames]
            ).reshape(len(frames), model.n_params),
        )
        log.info("b-vectors of %s/%s: %d frames (%d projected)", *key, len(frames), len(new))
    return model, table, len(paths)


def build_registered_aam(
    chunk_dirs: Sequence[str | Path],
    mask_obj: str | Path,
    *,
    energy: float,
    seed: int = 0,
) -> tuple[AAM, dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]]:
    """An AAM of every registered frame of some chunk folders, and their b-vectors.

    Parameters
    ----------
    chunk_dirs
        Folders ``.../{dataset}/{sequence}/{chunk}`` with ``qc.csv``.
    mask_obj
        The registration mask OBJ.
    energy
        Share of the variance each PCA keeps.
    seed
        Seed of the randomized SVDs.

    Returns
    -------
    tuple
        The model and ``(dataset, sequence) -> (frames, B)``.
    """
    from fourdface.register import registered_frame_paths

    folders: dict[tuple[str, str], list[Path]] = {}
    for folder in map(Path, chunk_dirs):
        folders.setdefault(_chunk_key(folder), []).append(folder)
    rows = [
        {"dataset": d, "sequence": s, "start": f, "stop": f + 1}
        for (d, s), dirs in folders.items()
        for f, _, _ in registered_frame_paths(dirs)
    ]
    smiles = pd.DataFrame(rows, columns=["dataset", "sequence", "start", "stop"])
    model, table, _ = build_smile_aam(
        chunk_dirs, smiles, mask_obj, train=lambda s: s["start"] >= 0, energy=energy, seed=seed
    )
    return model, table
