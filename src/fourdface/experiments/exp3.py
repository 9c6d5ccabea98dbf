"""Experiment 3 (7.6-7.7): classifying sequences predicted by the coupled model.

One AAM of all sequences gives every smile's b-vectors; each FC and BC smile of an
interaction becomes a feature vector (degree 7, 3 PCs, 7.7); the coupled model holds one
column per interaction (FC + offset + BC, 6.6). For each interaction the FC coefficients
are predicted from the rest of the model (FC given BC) and the BC coefficients likewise
(BC given FC), by kNN imputation (k = 15), PC by PC (the thesis's) or all at once (its
future work). A nu-SVM trained on the original FC and BC coefficient vectors then
classifies the predicted ones (Table 7.15).

As in the thesis only the polynomial coefficients are imputed and classified: the frame
count and normalisation values are not imputed (7.6), so they would tell the SVM the
original. The SVM's ``(nu, gamma)`` is chosen by leave-one-subject-out on the originals
(the training set) only. Each predicted vector's original is in the training set, which
is the thesis's design; it makes the test easier than an independent one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from fourdface.experiments.classify import (
    FeatureKey,
    auc_score,
    confusion_counts,
    feasible_nu,
    fit_decision,
    select_nested,
)
from fourdface.experiments.features import BVectors, Featuriser, default_featuriser, smile_curves
from fourdface.model.coupled import IMPUTATIONS, CoupledLayout, coupled_vectors, predict_side

PREDICTED_COLUMNS: tuple[str, ...] = (
    "table",
    "test_set",
    "imputation",
    "actual",
    "predicted",
    "count",
    "n_test",
    "accuracy",
    "auc",
    "nu",
    "nu_used",
    "gamma",
)


@dataclass(frozen=True)
class CoupledModel:
    """A coupled model of interactions (Table 6.1) with what is needed to undo it.

    Attributes
    ----------
    vectors
        ``(n_interactions, layout.n_rows)`` coupled feature vectors.
    layout
        Where each part lies.
    pairs
        The interaction table rows, one per vector.
    degree
        Polynomial degree of the feature vectors.
    """

    vectors: np.ndarray
    layout: CoupledLayout
    pairs: pd.DataFrame
    degree: int

    @property
    def related(self) -> np.ndarray:
        """``(n, n)`` bool: columns that share a smile (left out with each other when one
        is imputed, :func:`~fourdface.model.coupled.impute_blocks`)."""
        keys = [c for c in ("smile", "fc_smile", "bc_smile") if c in self.pairs]
        shared = np.zeros((len(self.pairs),) * 2, dtype=bool)
        for key in keys:
            ids = self.pairs[key].to_numpy()
            shared |= ids[:, None] == ids[None, :]
        np.fill_diagonal(shared, False)
        return shared

    def side(self, side: str) -> np.ndarray:
        """``(n_interactions, side_length)`` the original feature vectors of one side."""
        return self.vectors[:, self.layout.side_slice(side)]

    def coefficients(self, side_vectors: np.ndarray, side: str) -> np.ndarray:
        """The polynomial-coefficient entries of side feature vectors."""
        idx = self.layout.coefficient_indices(side) - self.layout.side_slice(side).start
        return np.asarray(side_vectors)[:, idx]


def side_features(
    curves: Sequence[np.ndarray], degree: int, n_pcs: int, featuriser: Featuriser
) -> np.ndarray:
    """``(n, n_pcs * values_per_pc)`` full feature vectors (mu, sigma, frames included)."""
    narrow = min(B.shape[1] for B in curves)
    if narrow < n_pcs:
        raise ValueError(f"the AAM kept {narrow} modes; {n_pcs} PCs were asked for")
    return np.vstack(
        [featuriser(B[:, :n_pcs], degree, use_mu=True, use_frames=True) for B in curves]
    )


def build_coupled_model(
    smiles: pd.DataFrame,
    pairs: pd.DataFrame,
    bvectors: BVectors,
    *,
    degree: int,
    n_pcs: int,
    featuriser: Featuriser | None = None,
    source: str = "bvectors_all",
) -> CoupledModel:
    """The coupled model of the interactions ``pairs`` (:func:`~fourdface.experiments.
    smiles.interactions`) from the all-sequence AAM's b-vectors."""
    featuriser = featuriser or default_featuriser()
    by_id = smiles.set_index("smile")
    fc = by_id.loc[pairs["fc_smile"]].reset_index()
    bc = by_id.loc[pairs["bc_smile"]].reset_index()
    f_fc = side_features(smile_curves(fc, bvectors, source=source), degree, n_pcs, featuriser)
    f_bc = side_features(smile_curves(bc, bvectors, source=source), degree, n_pcs, featuriser)
    layout = CoupledLayout(n_pcs=n_pcs, pc_length=f_fc.shape[1] // n_pcs, n_coefficients=degree + 1)
    vectors = coupled_vectors(f_fc, pairs["offset"].to_numpy(float), f_bc)
    return CoupledModel(vectors, layout, pairs.reset_index(drop=True), degree)


def build_one_sided_model(
    smiles: pd.DataFrame,
    bvectors: BVectors,
    *,
    degree: int,
    n_pcs: int,
    featuriser: Featuriser | None = None,
    source: str = "bvectors_all",
) -> CoupledModel:
    """The one-sided "coupled" model of the psych smiles: one column per smile (7.8.1)."""
    featuriser = featuriser or default_featuriser()
    features = side_features(
        smile_curves(smiles, bvectors, source=source), degree, n_pcs, featuriser
    )
    layout = CoupledLayout(
        n_pcs=n_pcs,
        pc_length=features.shape[1] // n_pcs,
        n_coefficients=degree + 1,
        two_sided=False,
    )
    return CoupledModel(features, layout, smiles.reset_index(drop=True), degree)


def experiment3(
    model: CoupledModel,
    params: Sequence[tuple[float, float]],
    *,
    k: int = 15,
    imputations: Sequence[str] = IMPUTATIONS,
) -> pd.DataFrame:
    """Train on the original FC/BC coefficient vectors, test on the predicted ones.

    Parameters
    ----------
    model
        A two-sided coupled model (:func:`build_coupled_model`).
    params
        ``(nu, gamma)`` grid of the SVM.
    k
        Neighbours of the imputation.
    imputations
        Strategies to test.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`PREDICTED_COLUMNS`: per strategy, the four (actual, predicted)
        counts of Table 7.15 (classes FC, BC) with the test set's accuracy and AUC.
    """
    n = model.vectors.shape[0]
    X = np.vstack([model.coefficients(model.side(s), s) for s in ("FC", "BC")])
    y = np.r_[np.ones(n, bool), np.zeros(n, bool)]
    groups = np.r_[model.pairs["fc_subject"].to_numpy(), model.pairs["bc_subject"].to_numpy()]
    # only the polynomial coefficients are predicted, so only they are classified
    key = FeatureKey(model.degree, model.layout.n_pcs, use_mu=False, use_frames=False)
    point, _ = select_nested({key: X}, y, groups, params)
    nu, gamma = point.nu, point.gamma
    related = model.related
    rows = []
    for imputation in imputations:
        predicted = {
            s: predict_side(
                model.vectors, model.layout, s, k=k, imputation=imputation, related=related
            )
            for s in ("FC", "BC")
        }
        X_test = np.vstack([model.coefficients(predicted[s], s) for s in ("FC", "BC")])
        decision = fit_decision(X, y, X_test, nu, gamma)
        acc = float(np.mean((decision > 0) == y))
        auc = auc_score(y, decision)
        for (actual, pred), count in confusion_counts(y, decision).items():
            rows.append(
                {
                    "table": "7.15",
                    "test_set": "predicted",
                    "imputation": imputation,
                    "actual": "FC" if actual else "BC",
                    "predicted": "FC" if pred else "BC",
                    "count": count,
                    "n_test": int(y.size),
                    "accuracy": acc,
                    "auc": auc,
                    "nu": nu,
                    "nu_used": feasible_nu(nu, y),
                    "gamma": gamma,
                }
            )
    return pd.DataFrame(rows, columns=list(PREDICTED_COLUMNS))


def exp1_combined_confusion(confusion: pd.DataFrame, dataset: str = "convo") -> pd.DataFrame:
    """Table 7.16: experiment 1's confusion counts of a data set summed over subjects, in
    the layout of :func:`experiment3`'s rows (``test_set = "exp1 original"``)."""
    part = confusion[confusion["dataset"] == dataset]
    summed = part.groupby(["actual", "predicted"], sort=False)["count"].sum().reset_index()
    n_test = int(summed["count"].sum())
    correct = int(summed.loc[summed["actual"] == summed["predicted"], "count"].sum())
    out = summed.assign(
        table="7.16",
        test_set="exp1 original",
        imputation="",
        n_test=n_test,
        accuracy=correct / n_test if n_test else np.nan,
        auc=np.nan,
        nu=np.nan,
        nu_used=np.nan,
        gamma=np.nan,
    )
    return out.loc[:, list(PREDICTED_COLUMNS)]
