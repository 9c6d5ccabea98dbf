"""Experiments 3 and 4 and Table 7.1 on synthetic interactions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from fourdface.experiments.exp3 import (
    PREDICTED_COLUMNS,
    build_coupled_model,
    build_one_sided_model,
    exp1_combined_confusion,
    experiment3,
)
from fourdface.experiments.exp4 import curve_figure_data, plot_curves, predicted_vs_original
from fourdface.experiments.tables import TABLE7_1_COLUMNS, table7_1
from fourdface.io.smiles import SMILE_COLUMNS

DEGREE, N_PCS = 4, 3
PARAMS = [(0.3, 0.1), (0.5, 0.05)]


def _interactions(n: int = 24, seed: int = 0):
    """FC smiles: long, a bump plus a speech-like wobble on PC2; BC smiles: short bumps
    whose PC3 follows the FC's amplitude (the relation the coupled model can use)."""
    rng = np.random.default_rng(seed)
    smiles, pairs, bvectors = [], [], {}
    subjects = ["A", "B", "C", "D"]
    for i in range(n):
        fc_subject, bc_subject = subjects[i % 4], subjects[(i + 1) % 4]
        amp = rng.uniform(0.5, 2.0)
        n_fc, n_bc = int(rng.integers(25, 40)), int(rng.integers(12, 22))
        t_fc, t_bc = np.linspace(0, np.pi, n_fc), np.linspace(0, np.pi, n_bc)
        fc = np.stack(
            [amp * np.sin(t_fc), np.sin(5 * t_fc) + 0.3 * amp, amp * np.sin(t_fc) ** 3], axis=1
        )
        bc = np.stack([np.sin(t_bc) ** 2, 0.2 * np.sin(t_bc), amp * np.sin(t_bc)], axis=1)
        for role, subject, B in (("FC", fc_subject, fc), ("BC", bc_subject, bc)):
            seq = f"conv{i}_{role}"
            B = B + 0.03 * rng.normal(size=B.shape)
            pad = 5
            frames = np.arange(len(B) + 2 * pad)
            full = np.vstack([np.zeros((pad, 3)), B, np.zeros((pad, 3))])
            bvectors[("convo", seq)] = (frames, full)
            smiles.append(
                ["convo", seq, subject, f"{seq}_s01", pad, pad + len(B), None, role, True]
            )
        pairs.append(
            {
                "interaction": f"i{i}",
                "conversation": f"conv{i}",
                "fc_smile": f"conv{i}_FC_s01",
                "fc_sequence": f"conv{i}_FC",
                "fc_subject": fc_subject,
                "bc_smile": f"conv{i}_BC_s01",
                "bc_sequence": f"conv{i}_BC",
                "bc_subject": bc_subject,
                "offset": int(rng.integers(0, 30)),
            }
        )
    return pd.DataFrame(smiles, columns=list(SMILE_COLUMNS)), pd.DataFrame(pairs), bvectors


@pytest.fixture(scope="module")
def model():
    smiles, pairs, bvectors = _interactions()
    return (
        smiles,
        bvectors,
        build_coupled_model(smiles, pairs, bvectors, degree=DEGREE, n_pcs=N_PCS),
    )


def test_coupled_model_layout(model) -> None:
    _, _, m = model
    per_pc = DEGREE + 1 + 1 + 2 + 1
    assert m.vectors.shape == (24, 2 * N_PCS * per_pc + 1)
    np.testing.assert_array_equal(m.vectors[:, m.layout.offset_index], m.pairs["offset"])
    assert (m.side("FC")[:, DEGREE + 1] >= 25).all()  # the FC frame count entries
    assert (m.side("BC")[:, DEGREE + 1] < 22).all()


def test_interactions_that_share_a_smile_are_related(model) -> None:
    _, _, m = model
    assert not m.related.any()  # every smile in one interaction only
    pairs = m.pairs.copy()
    pairs.loc[1, "fc_smile"] = pairs.loc[0, "fc_smile"]  # one FC smile answered twice
    related = replace(m, pairs=pairs).related
    assert related[0, 1] and related[1, 0] and related.sum() == 2


def test_experiment3_classifies_predicted_sequences(model) -> None:
    _, _, m = model
    table = experiment3(m, PARAMS, k=5)
    assert list(table.columns) == list(PREDICTED_COLUMNS)
    assert set(table["imputation"]) == {"pc_by_pc", "all_pcs"}
    for _, rows in table.groupby("imputation"):
        assert len(rows) == 4 and rows["count"].sum() == 48
        assert rows.groupby("actual")["count"].sum().to_dict() == {"BC": 24, "FC": 24}
        correct = rows.loc[rows["actual"] == rows["predicted"], "count"].sum()
        assert rows["accuracy"].iloc[0] == pytest.approx(correct / 48)
        assert 0 <= rows["auc"].iloc[0] <= 1
    assert table["accuracy"].min() > 0.85


def test_exp1_combined_confusion_is_table_7_16() -> None:
    confusion = pd.DataFrame(
        {
            "dataset": ["convo"] * 8,
            "subject": ["A"] * 4 + ["B"] * 4,
            "actual": ["FC", "FC", "BC", "BC"] * 2,
            "predicted": ["FC", "BC", "FC", "BC"] * 2,
            "count": [13, 1, 0, 8, 3, 0, 1, 2],
        }
    )
    out = exp1_combined_confusion(confusion)
    assert out["count"].tolist() == [16, 1, 1, 10]
    assert out["accuracy"].iloc[0] == pytest.approx(26 / 28)
    assert list(out.columns) == list(PREDICTED_COLUMNS)


def test_predicted_bc_curves_resemble_the_originals(model, tmp_path) -> None:
    smiles, bvectors, m = model
    table, predicted = predicted_vs_original(m, "BC", smiles, k=5)
    assert len(table) == 24 * N_PCS
    assert table["curve_rms"].ge(0).all()
    # PC1 of every BC smile is the same bump: the prediction follows it closely
    pc1 = table[table["pc"] == 1]
    assert pc1["curve_correlation"].median() > 0.9
    data = curve_figure_data(m, "BC", predicted, smiles, bvectors, 0)
    assert set(data["pc"]) == {1, 2, 3}
    assert (
        len(data)
        == 3 * (smiles.loc[smiles["smile"] == m.pairs["bc_smile"][0]].eval("stop - start").iloc[0])
    )
    plot_curves(data).savefig(tmp_path / "curves.png", dpi=100)
    assert (tmp_path / "curves.png").stat().st_size > 1000


def test_one_sided_psych_model() -> None:
    smiles, _, bvectors = _interactions(12)
    psych = smiles[smiles["role"] == "FC"].assign(dataset="psych", role="psych")
    bv = {("psych", s): v for (_, s), v in bvectors.items()}
    m = build_one_sided_model(psych, bv, degree=3, n_pcs=2)
    assert m.vectors.shape == (12, 2 * (3 + 1 + 4))
    table, _ = predicted_vs_original(m, "psych", psych, k=5, dataset="psych")
    assert len(table) == 24 and set(table["role"]) == {"psych"}


def test_table7_1() -> None:
    fps = 10
    convo = pd.DataFrame({"role": ["FC", "FC", "BC"], "start": [0, 10, 5], "stop": [20, 40, 15]})
    psych = pd.DataFrame({"start": [0, 0], "stop": [50, 70]})
    table = table7_1(psych, convo, fps)
    assert list(table.columns) == list(TABLE7_1_COLUMNS)
    assert table["group"].tolist() == ["frontchannel", "backchannel", "D/ND"]
    fc = table.iloc[0]
    assert (fc["n_sequences"], fc["n_frames"]) == (2, 50)
    assert fc["mean_s"] == pytest.approx(2.5)
    assert fc["sd_s"] == pytest.approx(np.std([2.0, 3.0], ddof=1))
    assert (fc["min_s"], fc["max_s"]) == (2.0, 3.0)
    assert np.isnan(table.iloc[1]["sd_s"])
    # a data root with one data set: its rows alone
    assert table7_1(psych, None, fps)["group"].tolist() == ["D/ND"]
    pd.testing.assert_frame_equal(table7_1(None, convo, fps), table.iloc[:2])
