"""Experiment 1 on the psych smiles of some b-vectors, for the benchmark scripts
(``exp1_signal.py``, ``exp1_jitter.py``); not a benchmark of its own."""

from __future__ import annotations

import pandas as pd

from fourdface.experiments.exp1 import classify_dataset


def psych_subjects(smiles: pd.DataFrame, bvectors: dict, config: dict, cores: int) -> pd.DataFrame:
    """Experiment 1's rows of the psych test subjects (the ``mean`` row left out), with
    ``config``'s grid and selection; ``bvectors`` as
    :func:`~fourdface.experiments.exp1.classify_dataset` takes them."""
    table, _ = classify_dataset(
        "psych",
        smiles,
        bvectors,
        config["exp1"],
        selection=config["exp1"]["selection"],
        n_jobs=cores,
    )
    return table[table["subject"] != "mean"]


def score_cells(subjects: pd.DataFrame) -> str:
    """Markdown cells ``mean AUC | mean accuracy | AUC per subject`` of those rows."""
    return (
        f"{subjects['auc'].mean():.3f} | {subjects['accuracy'].mean():.3f} "
        f"| {' / '.join(f'{a:.2f}' for a in subjects['auc'])}"
    )
