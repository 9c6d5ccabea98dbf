"""Experiment 1 (7.3): Duchenne vs non-Duchenne and frontchannel vs backchannel smiles.

For each target subject, the b-vectors of every frame in the AAM built from the other
subjects' frames (issue #7's ``bvectors_without_<subject>.csv``) give each smile's
polynomial features; a nu-SVM (RBF) trained on the other subjects' smiles scores the
target's (:mod:`fourdface.experiments.classify`). Psych: the validated posed smiles,
positive class Duchenne. Convo: the FC and BC smiles that form interactions (the thesis's
22 + 22, 7.1), positive class frontchannel.

Outputs (Tables 7.2-7.5): the classification table, one row per data set and subject with
the number of sequences, AUC, raw accuracy and the chosen grid point, plus a ``mean``
row per data set (the thesis reports 98.75 % psych, 97.54 % convo); and the confusion
table, one row per data set, subject, actual and predicted class with its count.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping

import numpy as np
import pandas as pd
from joblib import Parallel, delayed

from fourdface.experiments.classify import (
    FeatureKey,
    classify_subject,
    confusion_counts,
    feature_keys,
    svm_params,
)
from fourdface.experiments.features import (
    BVectors,
    Featuriser,
    feature_matrix,
    smile_curves,
)
from fourdface.experiments.params import Exp1Params

logger = logging.getLogger(__name__)

CLASSES: dict[str, tuple[str, str]] = {"psych": ("D", "ND"), "convo": ("FC", "BC")}
"""Positive and negative class names of each data set."""

CLASSIFICATION_COLUMNS: tuple[str, ...] = (
    "dataset",
    "subject",
    "n_sequences",
    "auc",
    "accuracy",
    "degree",
    "n_pcs",
    "nu",
    "nu_used",
    "gamma",
    "use_mu",
    "use_frames",
    "selection",
    "selection_auc",
)
CONFUSION_COLUMNS: tuple[str, ...] = ("dataset", "subject", "actual", "predicted", "count")


def smile_labels(smiles: pd.DataFrame, dataset: str) -> np.ndarray:
    """``True`` for the positive class: Duchenne (psych) or frontchannel (convo)."""
    if dataset == "psych":
        if smiles["duchenne"].isna().any():
            raise ValueError("psych smiles without a Duchenne label cannot be classified")
        return smiles["duchenne"].astype(bool).to_numpy()
    return (smiles["role"] == "FC").to_numpy()


def usable_keys(keys: list[FeatureKey], curves: list[np.ndarray], what: str) -> list[FeatureKey]:
    """The grid's feature keys the data allow: no more PCs than the AAM kept, no degree
    the shortest smile cannot determine (``n_frames >= degree + 1``); the rest is logged.

    Raises
    ------
    ValueError
        If no key is usable.
    """
    n_pcs = min(B.shape[1] for B in curves)
    shortest = min(B.shape[0] for B in curves)
    usable = [k for k in keys if k.n_pcs <= n_pcs and k.degree + 1 <= shortest]
    if len(usable) < len(keys):
        logger.info(
            "%s: %d of %d grid feature combinations skipped (the AAM keeps %d PCs, the "
            "shortest smile has %d frames)",
            what,
            len(keys) - len(usable),
            len(keys),
            n_pcs,
            shortest,
        )
    if not usable:
        raise ValueError(
            f"{what}: no grid point fits the data (the AAM keeps {n_pcs} PCs, the shortest "
            f"smile has {shortest} frames)"
        )
    return usable


def classify_dataset(
    dataset: str,
    smiles: pd.DataFrame,
    bvectors_without: Mapping[str, BVectors],
    grid: Exp1Params,
    *,
    selection: str = "nested",
    featuriser: Featuriser | None = None,
    n_jobs: int = 1,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Experiment 1 on one data set.

    Parameters
    ----------
    dataset
        ``"psych"`` or ``"convo"``.
    smiles
        The smiles to classify (smile table rows of that data set).
    bvectors_without
        Target subject -> b-vectors of every sequence in the AAM built without it.
    grid
        The grid (config ``exp1``).
    selection
        ``"nested"`` (honest) or ``"per_subject"`` (the thesis's, optimistic).
    featuriser
        Stand-in for :func:`fourdface.model.curves.polynomial_features`.
    n_jobs
        Test subjects classified in parallel (joblib processes).

    Returns
    -------
    tuple of pandas.DataFrame
        The classification rows (:data:`CLASSIFICATION_COLUMNS`, the subjects and a
        ``mean`` row) and the confusion rows (:data:`CONFUSION_COLUMNS`).
    """
    smiles = smiles.reset_index(drop=True)
    y = smile_labels(smiles, dataset)
    groups = smiles["subject"].to_numpy()
    keys = feature_keys(grid)
    params = svm_params(grid)
    pos, neg = CLASSES[dataset]
    subjects = sorted(set(groups))
    feature_sets = []
    for subject in subjects:
        if subject not in bvectors_without:
            raise KeyError(f"{dataset}: no b-vectors of the AAM without subject {subject}")
        curves = smile_curves(
            smiles, bvectors_without[subject], source=f"bvectors_without_{subject}"
        )
        feature_sets.append(
            {
                k: feature_matrix(
                    curves,
                    k.degree,
                    k.n_pcs,
                    use_mu=k.use_mu,
                    use_frames=k.use_frames,
                    featuriser=featuriser,
                )
                for k in usable_keys(keys, curves, f"{dataset} without {subject}")
            }
        )
    results = Parallel(n_jobs=n_jobs)(
        delayed(classify_subject)(f, y, groups, s, params, selection=selection)
        for f, s in zip(feature_sets, subjects, strict=True)
    )
    rows, confusion = [], []
    for subject, result in zip(subjects, results, strict=True):
        logger.info(
            "%s subject %s: AUC %.3f, accuracy %.3f at %s",
            dataset,
            subject,
            result.auc,
            result.accuracy,
            result.point,
        )
        rows.append(
            {
                "dataset": dataset,
                "subject": subject,
                "n_sequences": int(result.y.size),
                "auc": result.auc,
                "accuracy": result.accuracy,
                **result.point.as_dict(),
                "nu_used": result.nu_used,
                "selection": selection if selection == "nested" else "per_subject (optimistic)",
                "selection_auc": result.selection_auc,
            }
        )
        for (actual, predicted), count in confusion_counts(result.y, result.decision).items():
            confusion.append(
                {
                    "dataset": dataset,
                    "subject": subject,
                    "actual": pos if actual else neg,
                    "predicted": pos if predicted else neg,
                    "count": count,
                }
            )
    table = pd.DataFrame(rows, columns=list(CLASSIFICATION_COLUMNS))
    mean = {
        "dataset": dataset,
        "subject": "mean",
        "n_sequences": int(table["n_sequences"].sum()),
        "auc": float(np.nanmean(table["auc"])) if table["auc"].notna().any() else np.nan,
        "accuracy": float(table["accuracy"].mean()),
        "selection": rows[0]["selection"] if rows else selection,
    }
    table = pd.concat([table, pd.DataFrame([mean])], ignore_index=True)
    table = table.astype({"n_sequences": "Int64", "degree": "Int64", "n_pcs": "Int64"})
    return table.loc[:, list(CLASSIFICATION_COLUMNS)], pd.DataFrame(
        confusion, columns=list(CONFUSION_COLUMNS)
    )


def experiment1(
    smiles: Mapping[str, pd.DataFrame],
    bvectors: Mapping[str, Mapping[str, BVectors]],
    grid: Exp1Params,
    *,
    selection: str = "nested",
    featuriser: Featuriser | None = None,
    n_jobs: int = 1,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Experiment 1 on several data sets.

    Parameters
    ----------
    smiles
        Data set -> the smiles to classify.
    bvectors
        Data set -> target subject -> the b-vectors of the AAM built without it
        (``bvectors_without_<subject>.csv``).
    grid, selection, featuriser, n_jobs
        As :func:`classify_dataset`.

    Returns
    -------
    tuple of pandas.DataFrame
        Classification and confusion tables of all data sets, concatenated.
    """
    tables, confusions = [], []
    for dataset, table in smiles.items():
        t, c = classify_dataset(
            dataset,
            table,
            bvectors[dataset],
            grid,
            selection=selection,
            featuriser=featuriser,
            n_jobs=n_jobs,
        )
        tables.append(t)
        confusions.append(c)
    return pd.concat(tables, ignore_index=True), pd.concat(confusions, ignore_index=True)
