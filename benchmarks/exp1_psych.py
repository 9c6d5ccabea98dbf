"""Experiment 1 on the psych smiles of some b-vectors, for the benchmark scripts
(``exp1_signal.py``, ``exp1_jitter.py``, ``exp1_permutation.py``), and its permutation
test (:func:`psych_permutations`); not a benchmark of its own."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.config import load_config
from fourdface.experiments.exp1 import PermutationTest, classify_dataset, permutation_test
from fourdface.experiments.params import Exp1Params
from fourdface.experiments.smiles import interaction_smiles
from fourdface.io.bvectors import read_bvectors
from fourdface.io.smiles import read_interactions, read_smile_table


def load_run(work: Path, dataset: str = "psych") -> tuple[dict, pd.DataFrame, dict]:
    """A workflow run's configuration, smiles of one data set and b-vectors without each
    subject.

    ``work`` is the run's ``work/<preset>`` folder; its ``config/config.yaml`` lies two
    folders up. Returns ``(config, smiles, bvectors)``, ``bvectors`` as
    :func:`psych_subjects` takes them.
    """
    config = load_config(work.resolve().parents[1] / "config" / "config.yaml")
    return (config, *read_model(work / "model" / dataset, dataset))


def read_model(model: Path, dataset: str = "psych") -> tuple[pd.DataFrame, dict]:
    """Experiment 1's smiles of one data set and the b-vectors without each subject in a
    folder of ``smiles.csv`` and ``bvectors_without_<subject>.csv`` (and, for convo,
    ``interactions.csv``): a run's ``model/<dataset>`` or a kept copy of it."""
    smiles = read_smile_table(model / "smiles.csv")
    if dataset == "convo":  # experiment 1's convo smiles: those forming interactions (7.1)
        smiles = interaction_smiles(smiles, read_interactions(model / "interactions.csv"))
    smiles = smiles[smiles["dataset"] == dataset].reset_index(drop=True)
    subjects = sorted(smiles["subject"].unique())
    return smiles, {s: read_bvectors(model / f"bvectors_without_{s}.csv") for s in subjects}


def psych_subjects(
    smiles: pd.DataFrame, bvectors: dict, config: dict, cores: int, dataset: str = "psych"
) -> pd.DataFrame:
    """Experiment 1's rows of the psych test subjects (the ``mean`` row left out), with
    ``config``'s grid and selection; ``bvectors`` as
    :func:`~fourdface.experiments.exp1.classify_dataset` takes them (``dataset``
    ``"convo"``: the FC/BC classification of convo smiles, those of :func:`read_model`)."""
    table, _ = classify_dataset(
        dataset,
        smiles,
        bvectors,
        Exp1Params.from_mapping(config["exp1"]),
        selection=config["exp1"]["selection"],
        n_jobs=cores,
    )
    return table[table["subject"] != "mean"]


def psych_permutations(
    smiles: pd.DataFrame,
    bvectors: dict,
    config: dict,
    permutations: Iterable[int],
    cores: int,
    selection: str | None = None,
    dataset: str = "psych",
) -> PermutationTest:
    """Experiment 1's label-permutation test of the psych smiles, ``config``'s grid and
    (unless ``selection`` is given) selection; ``bvectors`` as :func:`psych_subjects`
    takes them (``dataset`` ``"convo"``: the FC/BC labels of convo smiles). Permutation
    ``k`` shuffles the Duchenne labels within each subject by
    ``np.random.default_rng(k)``; the permutations run in parallel on ``cores``.

    The result's ``observed`` is the mean AUC of :func:`psych_subjects`' rows, ``null``
    the permutations' mean AUCs and ``p`` the one-sided ``(1 + #{null >= observed}) /
    (1 + N)`` (:class:`~fourdface.experiments.exp1.PermutationTest`).
    """
    return permutation_test(
        dataset,
        smiles,
        bvectors,
        Exp1Params.from_mapping(config["exp1"]),
        permutations,
        selection=selection or config["exp1"]["selection"],
        n_jobs=cores,
    )


def permutation_cells(auc: np.ndarray, accuracy: np.ndarray) -> str:
    """:func:`score_cells` of one row of a permutation test's ``auc`` and ``accuracy``."""
    return (
        f"{np.nanmean(auc):.3f} | {np.mean(accuracy):.3f} | {' / '.join(f'{a:.2f}' for a in auc)}"
    )


def score_cells(subjects: pd.DataFrame) -> str:
    """Markdown cells ``mean AUC | mean accuracy | AUC per subject`` of those rows."""
    return (
        f"{subjects['auc'].mean():.3f} | {subjects['accuracy'].mean():.3f} "
        f"| {' / '.join(f'{a:.2f}' for a in subjects['auc'])}"
    )
