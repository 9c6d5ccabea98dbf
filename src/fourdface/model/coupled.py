"""Coupled models of conversational expression interactions and kNN imputation (6.6, 7.6).

The coupled model (Table 6.1) has one column per interaction: the frontchannel (FC)
sequence's combined feature vector, the interaction's offset (frames from the FC smile's
start to the BC smile's start) and the backchannel (BC) sequence's combined feature
vector, concatenated. Here the columns are the *rows* of an array ``C`` of shape
``(n_interactions, n_rows)``, scikit-learn's samples-by-features convention.

A missing block is imputed by kNN (6.6.1): the Euclidean distance between two columns
over the entries observed in both (Eq. 6.8), and the weighted mean of the ``k`` nearest
columns with weights inversely proportional to the distance (Eqs. 6.9-6.10; the thesis's
Eq. 6.10 prints a sum, but the text says each weight is ``1/d_i``, which is what is done).
A neighbour at distance zero takes all the weight (shared equally between such
neighbours), as scikit-learn's ``KNNImputer(weights="distance")`` does; when the
candidate neighbours are complete this imputer gives the same values as ``KNNImputer``
(tested), because its ``nan_euclidean`` distance only rescales all distances of one query
by the same factor.

Imputation strategies (7.6): ``"pc_by_pc"``, the thesis's, removes and imputes the
polynomial coefficients of one PC of one side at a time, every other entry of the column
(the other PCs, the normalisation and shift values, the offset, the other side) staying
observed; ``"all_pcs"``, the thesis's future work (8.4), removes the coefficients of
every PC of the side together.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IMPUTATIONS: tuple[str, ...] = ("pc_by_pc", "all_pcs")
SIDES: tuple[str, ...] = ("FC", "BC")


@dataclass(frozen=True)
class CoupledLayout:
    """Where each part of a coupled feature vector lies.

    Attributes
    ----------
    n_pcs
        PCs per side.
    pc_length
        Entries of one PC's feature vector (coefficients + extras).
    n_coefficients
        Polynomial coefficients at the start of each PC's feature vector (degree + 1).
    two_sided
        ``True`` for FC + offset + BC; ``False`` for a one-sided model (psych, 7.8.1).
    """

    n_pcs: int
    pc_length: int
    n_coefficients: int
    two_sided: bool = True

    @property
    def side_length(self) -> int:
        """Entries of one side's combined feature vector."""
        return self.n_pcs * self.pc_length

    @property
    def n_rows(self) -> int:
        """Entries of a coupled feature vector."""
        return 2 * self.side_length + 1 if self.two_sided else self.side_length

    @property
    def offset_index(self) -> int:
        """Index of the offset entry (two-sided models only)."""
        if not self.two_sided:
            raise ValueError("a one-sided coupled model has no offset")
        return self.side_length

    def side_slice(self, side: str) -> slice:
        """The entries of one side's combined feature vector."""
        if side == "FC" or not self.two_sided:
            return slice(0, self.side_length)
        if side == "BC":
            start = self.side_length + 1
            return slice(start, start + self.side_length)
        raise ValueError(f"side must be one of {', '.join(SIDES)}, got {side!r}")

    def coefficient_indices(self, side: str, pc: int | None = None) -> npt.NDArray[np.int64]:
        """Indices of the polynomial coefficients of one PC (0-based) or all PCs of a side."""
        base = self.side_slice(side).start
        pcs = range(self.n_pcs) if pc is None else [pc]
        if pc is not None and not 0 <= pc < self.n_pcs:
            raise ValueError(f"pc must be in [0, {self.n_pcs}), got {pc}")
        return np.array(
            [base + p * self.pc_length + c for p in pcs for c in range(self.n_coefficients)],
            dtype=np.int64,
        )


def coupled_vectors(
    fc: npt.ArrayLike, offsets: npt.ArrayLike, bc: npt.ArrayLike
) -> npt.NDArray[np.float64]:
    """Concatenate FC feature vectors, offsets and BC feature vectors (Table 6.1).

    Parameters
    ----------
    fc, bc
        ``(n_interactions, n_side)`` combined feature vectors of the two sides.
    offsets
        ``(n_interactions,)`` offsets, frames.

    Returns
    -------
    numpy.ndarray
        ``(n_interactions, 2 * n_side + 1)`` coupled feature vectors.
    """
    fc, bc = np.atleast_2d(np.asarray(fc, float)), np.atleast_2d(np.asarray(bc, float))
    offsets = np.asarray(offsets, float).reshape(-1, 1)
    if not fc.shape == bc.shape or fc.shape[0] != offsets.shape[0]:
        raise ValueError(
            f"FC {fc.shape}, offsets {offsets.shape[0]} and BC {bc.shape} must describe "
            "the same interactions with equally long feature vectors"
        )
    return np.hstack([fc, offsets, bc])


def _inverse_distance_weights(distances: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    zero = distances == 0
    if zero.any():
        return zero.astype(float)
    return 1.0 / distances


def knn_impute(
    query: npt.ArrayLike, columns: npt.ArrayLike, k: int = 15
) -> npt.NDArray[np.float64]:
    """Fill the missing (NaN) entries of ``query`` from its ``k`` nearest columns (6.6.1).

    Parameters
    ----------
    query
        ``(n_rows,)`` one coupled feature vector with NaN where it is missing.
    columns
        ``(n_columns, n_rows)`` the other coupled feature vectors (the model); they may
        have NaN too.
    k
        Neighbours (7.6: 15); fewer if fewer candidates observe the entry.

    Returns
    -------
    numpy.ndarray
        ``(n_rows,)`` ``query`` with every missing entry imputed. An entry no candidate
        observes (or one whose candidates share no observed entry with the query) stays
        NaN.

    Notes
    -----
    For each missing entry, the candidates are the columns that observe it; the distance
    to each is the Euclidean distance over the entries observed in both (Eq. 6.8); the
    value is the inverse-distance weighted mean of the nearest ``k`` (Eqs. 6.9-6.10).
    """
    if k < 1:
        raise ValueError(f"k must be at least 1, got {k}")
    q = np.asarray(query, float).copy()
    cols = np.atleast_2d(np.asarray(columns, float))
    if cols.shape[1] != q.shape[0]:
        raise ValueError(f"query has {q.shape[0]} entries, columns have {cols.shape[1]}")
    q_obs = ~np.isnan(q)
    c_obs = ~np.isnan(cols)
    both = c_obs & q_obs
    diff = np.where(both, cols - np.where(q_obs, q, 0.0), 0.0)
    dist = np.sqrt((diff**2).sum(axis=1))
    comparable = both.any(axis=1)
    for j in np.flatnonzero(~q_obs):
        cand = np.flatnonzero(c_obs[:, j] & comparable)
        if cand.size == 0:
            continue
        nearest = cand[np.argsort(dist[cand], kind="stable")[:k]]
        w = _inverse_distance_weights(dist[nearest])
        q[j] = np.sum(w * cols[nearest, j]) / np.sum(w)
    return q


def impute_blocks(
    vectors: npt.ArrayLike,
    blocks: Sequence[npt.ArrayLike],
    k: int = 15,
    related: npt.ArrayLike | None = None,
) -> npt.NDArray[np.float64]:
    """Leave-one-out imputation of each block of entries of every column in turn.

    For every column ``i`` and every block (a set of entry indices), that block of column
    ``i`` is removed and imputed by :func:`knn_impute` from all other columns (but those
    ``related`` to it), which keep their observed values; the column's original stays the
    ground truth (7.6).

    Parameters
    ----------
    vectors
        ``(n_columns, n_rows)`` complete coupled feature vectors.
    blocks
        Index arrays into the rows, each imputed separately (PC by PC: one block per PC
        of a side; all at once: one block holding a side's coefficients).
    k
        Neighbours.
    related
        ``(n_columns, n_columns)`` bool, or ``None`` for none: columns ``j`` with
        ``related[i, j]`` are left out with column ``i``. Two interactions that share a
        smile (an FC smile answered twice) hold the same feature vector of that smile, so
        each would otherwise impute the other's from an exact copy of the answer.

    Returns
    -------
    numpy.ndarray
        ``(n_columns, n_rows)``: the originals with every block's entries replaced by
        their imputations.
    """
    data = np.atleast_2d(np.asarray(vectors, float))
    n = data.shape[0]
    left_out = np.eye(n, dtype=bool)
    if related is not None:
        rel = np.asarray(related, dtype=bool)
        if rel.shape != (n, n):
            raise ValueError(f"related must have shape ({n}, {n}), got {rel.shape}")
        left_out |= rel
    out = data.copy()
    for i in range(n):
        others = data[~left_out[i]]
        for block in blocks:
            idx = np.asarray(block, dtype=np.int64)
            query = data[i].copy()
            query[idx] = np.nan
            out[i, idx] = knn_impute(query, others, k)[idx]
    return out


def predict_side(
    vectors: npt.ArrayLike,
    layout: CoupledLayout,
    side: str,
    *,
    k: int = 15,
    imputation: str = "pc_by_pc",
    related: npt.ArrayLike | None = None,
) -> npt.NDArray[np.float64]:
    """Predict one side's polynomial coefficients of every interaction from the rest (7.6).

    Parameters
    ----------
    vectors
        ``(n_interactions, layout.n_rows)`` complete coupled feature vectors.
    layout
        Where the PCs and coefficients lie.
    side
        ``"FC"`` (predict FC given BC) or ``"BC"`` (BC given FC); ignored for one-sided
        models.
    k
        Neighbours of the kNN imputation (7.6: 15).
    imputation
        ``"pc_by_pc"`` (the thesis's, 7.6) or ``"all_pcs"`` (its future work).
    related
        Interactions left out with each one (:func:`impute_blocks`).

    Returns
    -------
    numpy.ndarray
        ``(n_interactions, layout.side_length)`` the side's combined feature vectors with
        the imputed coefficients; its normalisation and shift values and frame count are
        the originals (7.6: they are not imputed).
    """
    if imputation not in IMPUTATIONS:
        raise ValueError(f"imputation must be one of {', '.join(IMPUTATIONS)}, got {imputation!r}")
    data = np.atleast_2d(np.asarray(vectors, float))
    if data.shape[1] != layout.n_rows:
        raise ValueError(f"coupled vectors have {data.shape[1]} rows, layout says {layout.n_rows}")
    if imputation == "pc_by_pc":
        blocks = [layout.coefficient_indices(side, p) for p in range(layout.n_pcs)]
    else:
        blocks = [layout.coefficient_indices(side)]
    imputed = impute_blocks(data, blocks, k, related)
    return imputed[:, layout.side_slice(side)]
