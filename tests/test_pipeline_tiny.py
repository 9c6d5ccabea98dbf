"""The whole workflow, end to end, on the `tiny` preset: every table of chapter 7, every
thesis figure and the report."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from tiny_run import TINY, TINY_TARGETS, report


@pytest.mark.slow
def test_every_experiment_table_is_well_formed(tiny_run) -> None:
    results = tiny_run / TINY.results
    manifest = pd.read_csv(tiny_run / TINY.data / "psych/labels.csv")

    exp1 = pd.read_csv(results / "exp1_classification.csv")
    subjects = exp1[exp1["subject"] != "mean"]
    assert set(subjects["dataset"]) == {"psych", "convo"}
    assert set(subjects.loc[subjects["dataset"] == "psych", "subject"]) == set("ABCD")
    assert subjects["auc"].between(0, 1).all() and subjects["accuracy"].between(0, 1).all()
    assert (exp1["selection"] == "nested").all()
    means = exp1[exp1["subject"] == "mean"].set_index("dataset")
    for dataset, part in subjects.groupby("dataset"):
        assert means.loc[dataset, "n_sequences"] == part["n_sequences"].sum()
    # feasible nu: nu <= 2 min(n+, n-) / n on every training fold
    assert (subjects["nu_used"] <= subjects["nu"]).all()

    confusion = pd.read_csv(results / "exp1_confusion.csv")
    counts = confusion.groupby(["dataset", "subject"])["count"].sum()
    expected = subjects.set_index(["dataset", "subject"])["n_sequences"]
    pd.testing.assert_series_equal(counts.sort_index(), expected.sort_index(), check_names=False)
    psych = confusion[confusion["dataset"] == "psych"].groupby("actual")["count"].sum()
    assert psych["D"] == manifest["duchenne"].sum() == psych["ND"]  # 8/8 in tiny

    table = pd.read_csv(results / "tables/table7_1_sequences.csv").set_index("group")
    assert table.loc["D/ND", "n_sequences"] == len(manifest)
    assert table.loc["frontchannel", "n_sequences"] == table.loc["backchannel", "n_sequences"]

    exp3 = pd.read_csv(results / "exp3_predicted_classification.csv")
    predicted = exp3[exp3["table"] == 7.15]
    for _, part in predicted.groupby("imputation"):
        assert part["count"].sum() == part["n_test"].iloc[0]
        assert part["accuracy"].between(0, 1).all() and part["auc"].between(0, 1).all()

    exp2 = pd.read_csv(results / "exp2_amplitude_summary.csv")
    assert set(exp2["level"]) == {30, 70, 100, 130, 170}
    assert np.allclose(exp2.loc[exp2["level"] == 100, "rms_from_original_sd"], 0.0)

    exp4 = pd.read_csv(results / "exp4_predicted_similarity.csv")
    assert exp4["curve_correlation"].between(-1, 1).all() and (exp4["curve_rms"] >= 0).all()

    design = pd.read_csv(results / "stimuli/study_design.csv")
    sizes = design.groupby(["dataset", "group"]).size()
    assert sizes["psych"].nunique() == 1 and len(sizes["psych"]) == 4  # balanced groups
    assert len(sizes["convo"]) == 2

    tracking = pd.read_csv(results / "eval/tracking_psych_summary.csv")
    overall = tracking[(tracking["metric"] == "mean_pct_iod") & (tracking["group"] == "all")]
    # tiny meshes (~10 mm edges) track coarsely: measured 5.2 % IOD from the simulated
    # annotation (itself 2.5 % off), 6.8 % before the tracker's anchor (3.5 % off)
    assert overall["value"].iloc[0] < 10.0


@pytest.mark.slow
def test_every_figure_is_drawn_and_in_the_report(tiny_run) -> None:
    figures = tiny_run / TINY.results / "figures"
    sheet = pd.read_csv(figures / "contact_sheet.csv")
    drawn = sorted(p.name for p in figures.glob("fig*.png"))
    # the sheet shows every figure the workflow drew, in thesis order, each once
    assert sorted(sheet["file"]) == drawn
    numbers = [tuple(int(n) for n in re.findall(r"\d+", f.split("-")[0])) for f in sheet["figure"]]
    assert numbers == sorted(numbers)
    for chapter in (3, 4, 5, 6, 7):
        assert any(f.startswith(f"{chapter}.") for f in sheet["figure"]), chapter
    for name in drawn:  # the data of each figure lies beside it
        assert (figures / name).with_suffix(".csv").is_file(), name
    ratings = pd.read_csv(tiny_run / TINY.results / "stimuli" / "SIMULATED_ratings.csv")
    assert ratings["simulated"].all() and ratings["participant"].str.startswith("SIMULATED").all()

    html = report(tiny_run, TINY_TARGETS, tiny_run / "report.html")
    missing = [name for name in [*drawn, "contact_sheet.png"] if f"filename={name};" not in html]
    assert not missing, f"not in the report: {missing}"
    assert "filename=exp1_classification.csv;" in html  # the tables are in it too
