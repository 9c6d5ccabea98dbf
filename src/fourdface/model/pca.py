"""Principal component analysis of rows streamed from disk (thesis 2.7.3, 6.3).

:func:`streamed_pca` reads its ``N x p`` data a block of rows at a time: memory holds one
block, the modes and an ``N x N`` matrix at most. It is a randomized SVD when few modes
carry the energy, else the exact eigen-decomposition of the ``N x N`` Gram matrix (the Gram
trick) or, where ``p <= N``, of the ``p x p`` covariance; never a ``p x p`` matrix for
``p > N``. Each PCA keeps the fewest modes whose eigenvalues reach ``energy`` of the total
variance (:func:`n_modes`, thesis 6.3: 95 %). The rows come from an array or any
:class:`Rows` (such as :class:`fourdface.io.rows.RowFile`, raw float32 rows on disk).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError

log = logging.getLogger("fourdface.model.pca")

BLOCK_BYTES = 128 << 20
"""Bytes of cached float32 rows a PCA pass reads at a time (the block of rows is smaller
for wide rows, so memory stays bounded at any texture size)."""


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
        ``(N, p)`` data: an array or :class:`Rows` (anything with ``shape`` and row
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


class RowCache(Protocol):
    """Where a build keeps rows it reads more than once: :meth:`store` takes ``n`` rows in
    blocks and returns them as ``(n, p)`` float32 rows (anything with ``shape``, ``len``
    and row slicing). :class:`MemoryRows` keeps them in memory;
    :class:`fourdface.io.rows.RowFiles` on disk, a block in memory at a time."""

    def store(self, name: str, n: int, blocks: Iterator[np.ndarray]) -> Rows: ...


class Rows(Protocol):
    """``(n, p)`` rows read by slices."""

    shape: tuple[int, ...]

    def __len__(self) -> int: ...

    def __getitem__(self, rows: slice) -> np.ndarray: ...


class MemoryRows:
    """A :class:`RowCache` in memory: the rows stacked as one ``(n, p) float32`` array."""

    def store(self, name: str, n: int, blocks: Iterator[np.ndarray]) -> np.ndarray:
        """Stack ``n`` rows given in blocks (``name`` is not used)."""
        parts = [np.ascontiguousarray(b, dtype="<f4") for b in blocks]
        got = sum(len(p) for p in parts)
        if not parts or got != n:
            raise FourDFaceError(f"expected {n} frames, the frame source gave {got}")
        return np.concatenate(parts)


def row_blocks(rows: Rows, block: int) -> Iterator[np.ndarray]:
    """Yield the ``rows`` ``block`` at a time, in order."""
    for i in range(0, len(rows), block):
        yield np.asarray(rows[i : i + block])
