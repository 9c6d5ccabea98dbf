"""Experiment 1 end to end on synthetic b-vectors: files in, the thesis tables out."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fourdface.experiments.classify import permute_within
from fourdface.experiments.exp1 import (
    CLASSIFICATION_COLUMNS,
    CONFUSION_COLUMNS,
    classify_dataset,
    experiment1,
    permutation_test,
    smile_labels,
)
from fourdface.experiments.params import Exp1Params
from fourdface.io.bvectors import read_bvectors, write_bvectors
from fourdface.io.smiles import SMILE_COLUMNS

GRID = Exp1Params(
    degrees=(3,), n_pcs=(2, 3), use_mu=(True,), use_frames=(False,), nu=(0.3, 0.5), gamma=(0.1,)
)
SUBJECTS = ["A", "B", "C", "D"]


def _smiles() -> pd.DataFrame:
    rows = []
    for j, s in enumerate(SUBJECTS):
        for i, duchenne in enumerate([True, True, True, False, False]):
            seq = f"{s}_{i}"
            n = 20 + 5 * ((i + j) % 3)  # lengths say nothing about the class
            rows.append(["psych", seq, s, seq, 0, n, duchenne, "psych", True])
    return pd.DataFrame(rows, columns=list(SMILE_COLUMNS))


def _bvectors(smiles: pd.DataFrame, difference: float, seed: int) -> dict:
    """Smile curves: PC1 a bump; PC2 a bump whose height (AU6-like) depends on the class."""
    rng = np.random.default_rng(seed)
    table = {}
    for row in smiles.itertuples():
        t = np.linspace(0, np.pi, row.stop)
        bump = np.sin(t)
        au6 = 1.0 + (difference if row.duchenne else 0.0) + 0.1 * rng.normal()
        B = np.stack(
            [
                3.0 * bump,
                au6 * bump**2,
                rng.normal(size=row.stop),
            ],
            axis=1,
        )
        B += 0.05 * rng.normal(size=B.shape)
        table[(row.dataset, row.sequence)] = (np.arange(row.stop), B)
    return table


def _files(tmp_path, smiles, difference: float) -> dict:
    paths = {}
    for i, s in enumerate(SUBJECTS):
        paths[s] = read_bvectors(
            write_bvectors(tmp_path / f"bvectors_without_{s}.csv", _bvectors(smiles, difference, i))
        )
    return {"psych": paths}


def test_planted_difference_is_found_and_tables_are_consistent(tmp_path) -> None:
    smiles = _smiles()
    table, confusion = experiment1({"psych": smiles}, _files(tmp_path, smiles, 1.0), GRID)
    assert list(table.columns) == list(CLASSIFICATION_COLUMNS)
    assert list(confusion.columns) == list(CONFUSION_COLUMNS)
    assert table["subject"].tolist() == [*SUBJECTS, "mean"]
    per_subject = table[table["subject"] != "mean"]
    assert (per_subject["n_sequences"] == 5).all()
    assert per_subject["auc"].between(0, 1).all()
    mean = table[table["subject"] == "mean"].iloc[0]
    assert mean["auc"] == pytest.approx(per_subject["auc"].mean())
    assert mean["n_sequences"] == 20
    assert mean["auc"] > 0.9
    # confusion: 4 rows per subject, counts sum to its sequences, consistent with accuracy
    for s, rows in confusion.groupby("subject"):
        assert len(rows) == 4 and rows["count"].sum() == 5
        correct = rows.loc[rows["actual"] == rows["predicted"], "count"].sum()
        acc = table.loc[table["subject"] == s, "accuracy"].iloc[0]
        assert correct / 5 == pytest.approx(acc)
        assert rows.loc[rows["actual"] == "D", "count"].sum() == 3
    assert set(per_subject["nu"]) <= {0.3, 0.5}
    assert (per_subject["nu_used"] <= 2 * 6 / 15).all()  # 6 ND of 15 training smiles


def test_without_the_difference_auc_falls(tmp_path) -> None:
    smiles = _smiles()
    table, _ = experiment1({"psych": smiles}, _files(tmp_path, smiles, 0.0), GRID)
    planted, _ = experiment1({"psych": smiles}, _files(tmp_path, smiles, 1.0), GRID)
    mean = table.loc[table["subject"] == "mean", "auc"].iloc[0]
    assert mean < planted.loc[planted["subject"] == "mean", "auc"].iloc[0]
    assert mean < 0.85


def test_per_subject_selection_is_labelled_optimistic(tmp_path) -> None:
    smiles = _smiles()
    table, _ = experiment1(
        {"psych": smiles}, _files(tmp_path, smiles, 1.0), GRID, selection="per_subject"
    )
    assert set(table["selection"]) == {"per_subject (optimistic)"}


def test_missing_bvectors_name_the_sequence(tmp_path) -> None:
    smiles = _smiles()
    files = _files(tmp_path, smiles, 1.0)
    extra = smiles.iloc[:1].assign(sequence="Z_9", smile="Z_9")
    with pytest.raises(Exception, match="Z_9"):
        experiment1({"psych": pd.concat([smiles, extra])}, files, GRID)


def test_permutation_test_is_classify_dataset_on_the_shuffled_labels(tmp_path) -> None:
    smiles = _smiles()
    bvectors = _files(tmp_path, smiles, 0.5)["psych"]
    for selection in ("nested", "per_subject"):
        result = permutation_test("psych", smiles, bvectors, GRID, [1, 2, 7], selection=selection)
        assert result.subjects == tuple(SUBJECTS)
        assert result.auc.shape == result.accuracy.shape == (4, len(SUBJECTS))
        for row, k in enumerate([0, 1, 2, 7]):
            y = smile_labels(smiles, "psych")
            if k:
                y = permute_within(y, smiles["subject"].to_numpy(), np.random.default_rng(k))
            table, _ = classify_dataset(
                "psych", smiles.assign(duchenne=y), bvectors, GRID, selection=selection
            )
            per_subject = table[table["subject"] != "mean"]
            np.testing.assert_array_equal(result.auc[row], per_subject["auc"].to_numpy(float))
            np.testing.assert_array_equal(result.accuracy[row], per_subject["accuracy"])
            assert result.mean_auc[row] == table["auc"].iloc[-1]
        null = result.null
        assert result.observed == result.mean_auc[0] and null.shape == (3,)
        assert result.p == (1 + np.sum(null >= result.observed)) / 4
    # the same numbers from parallel processes
    again = permutation_test("psych", smiles, bvectors, GRID, [1, 2, 7], n_jobs=2)
    first = permutation_test("psych", smiles, bvectors, GRID, [1, 2, 7])
    np.testing.assert_array_equal(again.auc, first.auc)


def test_permute_within_is_the_table_shuffle_of_the_benchmark() -> None:
    smiles = _smiles().sample(frac=1.0, random_state=0).reset_index(drop=True)
    for k in range(1, 6):
        rng = np.random.default_rng(k)
        shuffled = smiles.copy()  # the groupby shuffle of benchmarks/exp1_permutation.py
        for _, rows in shuffled.groupby("subject").groups.items():
            shuffled.loc[rows, "duchenne"] = rng.permutation(
                shuffled.loc[rows, "duchenne"].to_numpy()
            )
        y = permute_within(
            smiles["duchenne"].to_numpy(), smiles["subject"].to_numpy(), np.random.default_rng(k)
        )
        np.testing.assert_array_equal(y, shuffled["duchenne"].to_numpy(bool))
