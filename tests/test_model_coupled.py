"""The coupled model's kNN imputation (6.6.1, 7.6)."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.impute import KNNImputer

from fourdface.model.coupled import (
    CoupledLayout,
    coupled_vectors,
    impute_blocks,
    knn_impute,
    predict_side,
)


@pytest.mark.parametrize("k", [1, 5, 15])
def test_equals_sklearn_knn_imputer_when_training_columns_are_complete(k: int) -> None:
    rng = np.random.default_rng(k)
    train = rng.normal(size=(40, 12))
    queries = rng.normal(size=(10, 12))
    queries[rng.random(queries.shape) < 0.3] = np.nan
    queries[:, 0] = np.nan  # every query misses something
    sklearn = KNNImputer(n_neighbors=k, weights="distance").fit(train).transform(queries)
    ours = np.vstack([knn_impute(q, train, k) for q in queries])
    np.testing.assert_allclose(ours, sklearn, rtol=1e-10, atol=1e-12)


def test_zero_distance_neighbour_takes_all_weight_like_sklearn() -> None:
    rng = np.random.default_rng(1)
    train = rng.normal(size=(20, 5))
    query = train[3].copy()
    query[[1, 4]] = np.nan
    train = np.vstack([train, train[3] + [0, 7, 0, 0, 7]])  # a second zero-distance column
    sklearn = KNNImputer(n_neighbors=4, weights="distance").fit(train).transform(query[None])
    ours = knn_impute(query, train, 4)
    np.testing.assert_allclose(ours, sklearn[0])
    assert ours[1] == pytest.approx(train[3, 1] + 3.5)


def test_distance_uses_co_observed_entries_only() -> None:
    columns = np.array([[0.0, 0.0, 10.0], [5.0, np.nan, 20.0], [1.0, 1.0, 30.0]])
    query = np.array([0.0, 0.0, np.nan])
    # distances: column 0 -> 0 (takes all weight) if k >= 1
    assert knn_impute(query, columns, 3)[2] == 10.0
    # without column 0: column 1 at distance 5 (first entry only), column 2 at sqrt(2)
    got = knn_impute(query, columns[1:], 2)[2]
    w = np.array([1 / 5, 1 / np.sqrt(2)])
    assert got == pytest.approx((w @ [20.0, 30.0]) / w.sum())
    # an entry nobody observes stays missing
    assert np.isnan(knn_impute(np.array([np.nan, 0.0, 0.0]), np.full((2, 3), np.nan), 2)[0])


def test_layout_indices() -> None:
    layout = CoupledLayout(n_pcs=2, pc_length=5, n_coefficients=3)
    assert layout.n_rows == 21 and layout.offset_index == 10
    assert layout.coefficient_indices("FC", 1).tolist() == [5, 6, 7]
    assert layout.coefficient_indices("BC", 0).tolist() == [11, 12, 13]
    assert layout.coefficient_indices("BC").tolist() == [11, 12, 13, 16, 17, 18]
    one = CoupledLayout(n_pcs=3, pc_length=4, n_coefficients=2, two_sided=False)
    assert one.n_rows == 12 and one.coefficient_indices("BC", 2).tolist() == [8, 9]
    with pytest.raises(ValueError):
        one.offset_index  # noqa: B018


def _planted(n: int, seed: int = 0) -> tuple[np.ndarray, CoupledLayout]:
    """FC features random; BC coefficients a linear function of FC's plus small noise."""
    rng = np.random.default_rng(seed)
    layout = CoupledLayout(n_pcs=2, pc_length=4, n_coefficients=3)
    fc = rng.normal(size=(n, layout.side_length))
    mix = rng.normal(size=(layout.side_length, layout.side_length))
    bc = fc @ mix + 0.05 * rng.normal(size=fc.shape)
    offsets = rng.integers(0, 40, n)
    return coupled_vectors(fc, offsets * 0.01, bc), layout


@pytest.mark.parametrize("imputation", ["pc_by_pc", "all_pcs"])
def test_imputation_recovers_a_planted_relation_better_than_the_mean(imputation: str) -> None:
    vectors, layout = _planted(300)
    truth = vectors[:, layout.side_slice("BC")]
    predicted = predict_side(vectors, layout, "BC", k=15, imputation=imputation)
    idx = layout.coefficient_indices("BC") - layout.side_slice("BC").start
    knn_error = np.mean((predicted[:, idx] - truth[:, idx]) ** 2)
    mean_error = np.mean((truth[:, idx] - truth[:, idx].mean(axis=0)) ** 2)
    assert knn_error < 0.6 * mean_error
    # the entries that are not coefficients are the originals
    rest = np.setdiff1d(np.arange(layout.side_length), idx)
    np.testing.assert_array_equal(predicted[:, rest], truth[:, rest])


def test_impute_blocks_never_uses_the_column_itself() -> None:
    vectors = np.array([[0.0, 100.0], [1.0, 1.0], [1.5, 2.0]])
    out = impute_blocks(vectors, [np.array([1])], k=1)
    # each column's nearest other column gives the value, never its own (100 for column 0)
    assert out[:, 1].tolist() == [1.0, 2.0, 1.0]


def test_impute_blocks_leaves_related_columns_out() -> None:
    # columns 0 and 1 share their first entry (one FC smile answered twice): imputing the
    # second entry of column 0 must not read column 1's, which is an exact copy of it
    vectors = np.array([[0.0, 5.0], [0.0, 5.0], [1.0, 2.0], [3.0, 7.0]])
    related = np.zeros((4, 4), dtype=bool)
    related[0, 1] = related[1, 0] = True
    assert impute_blocks(vectors, [np.array([1])], k=1)[0, 1] == 5.0
    out = impute_blocks(vectors, [np.array([1])], k=1, related=related)
    assert out[:2, 1].tolist() == [2.0, 2.0]
    with pytest.raises(ValueError, match="related must have shape"):
        impute_blocks(vectors, [np.array([1])], related=related[:3])


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="same interactions"):
        coupled_vectors(np.zeros((3, 4)), np.zeros(2), np.zeros((3, 4)))
    layout = CoupledLayout(n_pcs=1, pc_length=2, n_coefficients=1)
    with pytest.raises(ValueError, match="imputation"):
        predict_side(np.zeros((4, 5)), layout, "BC", imputation="guess")
    with pytest.raises(ValueError, match="k must"):
        knn_impute(np.zeros(2), np.zeros((2, 2)), 0)
