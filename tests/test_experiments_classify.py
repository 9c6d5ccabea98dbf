"""nu-SVM leave-one-subject-out classification (7.3) on synthetic feature data."""

from __future__ import annotations

import numpy as np
import pytest

from fourdface.experiments.classify import (
    FeatureKey,
    auc_score,
    classify_subject,
    confusion_counts,
    feasible_nu,
    fit_decision,
    max_feasible_nu,
    select_nested,
)

KEY = FeatureKey(degree=3, n_pcs=2, use_mu=True, use_frames=True)
PARAMS = [(0.3, 0.1), (0.5, 0.1), (0.5, 1.0)]


def _data(shift: float, seed: int, subjects: int = 4, per_class: int = 6):
    """Two Gaussian classes per subject in 5-D, class means ``shift`` apart."""
    rng = np.random.default_rng(seed)
    X, y, g = [], [], []
    for s in range(subjects):
        for label in (True, False):
            X.append(rng.normal(size=(per_class, 5)) + (shift if label else 0.0))
            y += [label] * per_class
            g += [f"S{s}"] * per_class
    return np.vstack(X), np.array(y), np.array(g)


def _mean_auc(shift: float, seeds: range, selection: str = "nested") -> float:
    aucs = []
    for seed in seeds:
        X, y, g = _data(shift, seed)
        for subject in np.unique(g):
            result = classify_subject({KEY: X}, y, g, subject, PARAMS, selection=selection)
            aucs.append(result.auc)
    return float(np.mean(aucs))


def test_separated_classes_give_auc_near_one() -> None:
    assert _mean_auc(3.0, range(2)) > 0.97


def test_no_class_difference_gives_chance() -> None:
    assert abs(_mean_auc(0.0, range(6)) - 0.5) < 0.12


def test_per_subject_selection_is_optimistic_on_noise() -> None:
    # choosing the grid point on the test subject itself inflates a null result
    assert _mean_auc(0.0, range(6), "per_subject") > _mean_auc(0.0, range(6), "nested")


def test_nested_selection_never_sees_the_test_subject() -> None:
    X, y, g = _data(1.0, 3)
    other = {KEY: X, FeatureKey(4, 2, False, True): X[:, ::-1] ** 2}
    base = classify_subject(other, y, g, "S0", PARAMS)
    rng = np.random.default_rng(0)
    test = g == "S0"
    X2 = X.copy()
    X2[test] = rng.normal(scale=50, size=(test.sum(), 5))
    y2 = y.copy()
    y2[test] = rng.random(test.sum()) < 0.5
    changed = {KEY: X2, FeatureKey(4, 2, False, True): X2[:, ::-1] ** 2}
    again = classify_subject(changed, y2, g, "S0", PARAMS)
    assert again.point == base.point
    assert again.selection_auc == base.selection_auc
    # it is the choice made from the training subjects alone
    assert select_nested({k: v[~test] for k, v in other.items()}, y[~test], g[~test], PARAMS) == (
        base.point,
        base.selection_auc,
    )


def test_nu_is_kept_feasible() -> None:
    y = np.array([True] * 2 + [False] * 8)
    assert max_feasible_nu(y) == pytest.approx(0.4)
    assert feasible_nu(0.9, y) < 0.4 + 1e-12
    assert feasible_nu(0.1, y) == 0.1
    X = np.random.default_rng(0).normal(size=(10, 3))
    decision = fit_decision(X, y, X, nu=0.9, gamma=0.1)  # would raise without the bound
    assert np.isfinite(decision).all()
    assert np.isnan(fit_decision(X, np.ones(10, bool), X, 0.5, 0.1)).all()


def test_confusion_counts_and_auc_on_a_hand_made_case() -> None:
    y = np.array([True, True, True, False, False])
    decision = np.array([2.0, 0.5, -0.1, -1.0, 0.3])
    counts = confusion_counts(y, decision)
    assert counts == {(True, True): 2, (True, False): 1, (False, True): 1, (False, False): 1}
    assert sum(counts.values()) == y.size
    # pairs (pos, neg) ordered correctly: 2.0>-1, 2.0>.3, .5>-1, .5>.3, -.1>-1 -> 5 of 6
    assert auc_score(y, decision) == pytest.approx(5 / 6)
    assert np.isnan(auc_score(np.ones(3, bool), np.zeros(3)))
