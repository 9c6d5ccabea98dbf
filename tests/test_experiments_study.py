"""Study design and ratings analysis (7.4, 7.5, 7.8) on ratings simulated to known effects."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd
import pytest

from fourdface.experiments.study import (
    STUDY_COLUMNS,
    analyse_levels,
    analyse_similarity,
    balanced_groups,
    complete_participants,
    durstenfeld_shuffle,
    repeated_measures_anova,
    simulate_ratings,
    stimulus_design,
    study_trials,
    valid_trials,
)
from fourdface.io.texture import read_texture

LEVELS = [30, 70, 100, 130, 170]


def _psych_units() -> pd.DataFrame:
    """The thesis's 42 validated psych smiles (Table 3.1's counts per subject and type)."""
    counts = {"A": [3, 4, 2, 0], "B": [5, 2, 2, 0], "C": [5, 5, 1, 1], "D": [2, 3, 3, 4]}
    types = ["D_closed", "D_open", "ND_closed", "ND_open"]
    rows = [
        (f"{s}_{t}_{i}", s, t)
        for s, c in counts.items()
        for t, n in zip(types, c, strict=True)
        for i in range(n)
    ]
    return pd.DataFrame(rows, columns=["smile", "subject", "smile_type"])


def test_durstenfeld_shuffle_is_a_uniform_permutation() -> None:
    rng = np.random.default_rng(0)
    seen = Counter(tuple(durstenfeld_shuffle("abc", rng)) for _ in range(6000))
    assert len(seen) == 6
    assert all(abs(n - 1000) < 120 for n in seen.values())
    assert sorted(durstenfeld_shuffle(range(10), rng)) == list(range(10))


def test_psych_design_matches_the_thesis_group_sizes() -> None:
    design = stimulus_design(_psych_units(), dataset="psych", n_groups=4, amplitudes=LEVELS, seed=1)
    sizes = design.groupby("group").size().sort_values().tolist()
    assert sizes == [70, 70, 77, 77]  # 7.4: 294 videos, 2 x 77 and 2 x 70
    assert len(design) == 294
    for _, g in design.groupby("group"):
        assert sorted(g["position"]) == list(range(1, len(g) + 1))
        per_smile = g.groupby("smile").size()
        assert (per_smile == 7).all()  # 5 amplitude levels + original + predicted
    # balance: each subject/type stratum split as evenly as possible
    smiles = design.drop_duplicates("smile")
    counts = smiles.groupby(["subject", "smile_type", "group"]).size().unstack(fill_value=0)
    assert (counts.max(axis=1) - counts.min(axis=1) <= 1).all()
    # seeded: same seed, same orders; another seed, other orders
    again = stimulus_design(_psych_units(), dataset="psych", n_groups=4, amplitudes=LEVELS, seed=1)
    pd.testing.assert_frame_equal(design, again)
    other = stimulus_design(_psych_units(), dataset="psych", n_groups=4, amplitudes=LEVELS, seed=2)
    assert not design["stimulus"].equals(other["stimulus"])


def test_balanced_groups_sizes() -> None:
    groups = balanced_groups(_psych_units(), 4, ["subject", "smile_type"])
    assert sorted(Counter(groups).values()) == [10, 10, 11, 11]


def _simulated(effect: np.ndarray, n_participants: int, seed: int) -> pd.DataFrame:
    """Ratings with a per-level effect, a participant offset and trial noise."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n_participants):
        offset = rng.normal(0, 0.2)
        for li, level in enumerate(LEVELS):
            for trial in range(10):
                r = np.clip(np.rint(2.5 + effect[li] + offset + rng.normal(0, 0.7)), 1, 4)
                rows.append([f"p{p}", p % 4 + 1, f"s{trial}_{level}", level, r, 5.0])
    return pd.DataFrame(
        rows, columns=["participant", "group", "stimulus", "level", "rating", "seconds"]
    )


def test_levels_effect_is_detected() -> None:
    effect = np.array([0.8, 0.8, 0.7, 0.0, -0.9])  # the thesis's shape: 170 % unrealistic
    table, groups = analyse_levels(_simulated(effect, 40, 0), min_seconds=3.0)
    anova = table[table["level"] == "anova"].iloc[0]
    assert anova["df"] == 4 and anova["df_error"] == 4 * 39
    assert anova["p"] < 1e-6
    by_level = table.set_index("level")
    assert by_level.loc["30", "t"] > 5 and by_level.loc["30", "p_bonferroni"] < 0.01
    assert by_level.loc["170", "t"] < -5
    assert by_level.loc["130", "p_bonferroni"] > 0.01 or abs(by_level.loc["130", "t"]) < 4
    assert set(groups["group"]) == {1, 2, 3, 4} and len(groups) == 20


def test_no_effect_gives_no_anova_effect() -> None:
    ps = [
        analyse_levels(_simulated(np.zeros(5), 30, s), 3.0)[0]
        .query("level == 'anova'")["p"]
        .iloc[0]
        for s in range(20)
    ]
    assert np.mean(np.array(ps) < 0.05) <= 0.2


def test_rm_anova_matches_a_textbook_example() -> None:
    # 3 participants x 3 levels: SS_levels = 122/9, SS_error = 10/9, F = (61/9) / (10/36)
    means = pd.DataFrame([[1.0, 2.0, 3.0], [2.0, 3.0, 5.0], [3.0, 5.0, 7.0]])
    out = repeated_measures_anova(means)
    assert out["F"] == pytest.approx(24.4)
    assert (out["df_effect"], out["df_error"]) == (2, 4)


def test_short_trials_are_discarded_and_bad_ratings_rejected() -> None:
    ratings = pd.DataFrame(
        {
            "participant": ["a", "a", "b"],
            "group": [1, 1, 2],
            "stimulus": ["x", "y", "x"],
            "level": ["original"] * 3,
            "rating": [3, 4, np.nan],
            "seconds": [1.34, 5.0, 5.0],
        }
    )
    assert valid_trials(ratings, 1.667)["stimulus"].tolist() == ["y"]
    with pytest.raises(ValueError, match="1-4"):
        valid_trials(ratings.assign(rating=[3, 5, 2]), 1.0)


def test_similarity_analysis() -> None:
    rng = np.random.default_rng(3)
    rows = [
        [
            f"p{p}",
            p % 2 + 1,
            f"s{t}",
            "predicted",
            np.clip(np.rint(rng.normal(3.2, 0.6)), 1, 4),
            4.0,
        ]
        for p in range(28)
        for t in range(11)
    ]
    ratings = pd.DataFrame(
        rows, columns=["participant", "group", "stimulus", "level", "rating", "seconds"]
    )
    table = analyse_similarity(ratings, 1.667).set_index("group")
    assert table.loc["all", "t"] > 5 and table.loc["all", "df"] == 27
    assert table.loc["1", "n_participants"] + table.loc["2", "n_participants"] == 28
    assert table.loc["groups", "df"] == 26  # t-test of two groups (7.8.2: t(26))
    four = analyse_similarity(
        ratings.assign(group=ratings["participant"].str[1:].astype(int) % 4), 1.0
    )
    comparison = four.set_index("group").loc["groups"]
    assert (comparison["df"], comparison["df_error"]) == (3, 24)


def _participant_files(ratings: pd.DataFrame, folder) -> None:
    """One CSV per participant, as the experiment downloads them."""
    folder.mkdir(parents=True, exist_ok=True)
    for person, rows in ratings.groupby("participant"):
        rows.drop(columns="simulated").to_csv(folder / f"fourdface_{person}.csv", index=False)


def test_ratings_command_reads_many_files_and_discards(tmp_path, capsys) -> None:
    from fourdface.cli import main

    ratings = simulate_ratings(_tiny_design(), seed=2, participants=6, incomplete=1)
    _participant_files(ratings[ratings["dataset"] == "psych"], tmp_path / "a")
    _participant_files(ratings[ratings["dataset"] == "convo"], tmp_path / "b")
    args = [str(tmp_path / "a"), str(tmp_path / "b" / "*.csv"), "-o", str(tmp_path / "out")]
    assert main(["ratings", *args]) == 0
    out = tmp_path / "out"
    assert "38 participants (2 incomplete, discarded)" in capsys.readouterr().out
    discarded = pd.read_csv(out / "discarded.csv").iloc[0]
    e2 = ratings[ratings["experiment"] == 2].drop_duplicates(["participant", "position"])
    short = ratings["seconds"] < ratings.groupby(["dataset", "experiment"])[
        "video_seconds"
    ].transform("min")
    kept = ratings[~ratings["participant"].str.endswith("-07")]
    short = kept[short.loc[kept.index]].drop_duplicates(["participant", "position"])
    assert discarded["short_trials"] == len(short) > 0 and len(e2) > 0
    levels = pd.read_csv(out / "table7_9_psych_expression.csv")
    assert levels["level"].astype(str).tolist() == ["30", "70", "100", "130", "170", "anova"]
    assert (levels["n_participants"] == 24).all()  # 6 per group; the incomplete one dropped
    groups = pd.read_csv(out / "table7_11_psych_expression_groups.csv")
    assert groups["group"].astype(str).tolist() == ["1", "2", "3", "4", "combined average"]
    assert pd.read_csv(out / "table7_13_convo_expression.csv")["n_participants"].iloc[0] == 12
    similarity = pd.read_csv(out / "table7_18_convo_similarity.csv").set_index("group")
    assert similarity.loc["groups", "df"] == 10  # two groups of 6: t(10)
    details = pd.read_csv(out / "fig7_5_psych_expression_details.csv")
    assert (details["min"] <= details["mean"]).all() and (details["mean"] <= details["max"]).all()
    demographics = pd.read_csv(out / "table7_7_8_demographics.csv")
    assert demographics.groupby("item")["psych"].sum().eq(24).all()
    for figure in ("fig7_3_psych_levels", "fig7_4_psych_expression_groups", "fig7_9_convo_levels"):
        image = read_texture(out / f"{figure}.png")
        assert image.shape[1] > image.shape[0] > 300 and image.std() > 10
    # the simulated file as a whole is analysed alike, every output labelled SIMULATED
    ratings.to_csv(tmp_path / "simulated.csv", index=False)
    assert main(["ratings", str(tmp_path / "simulated.csv"), "-o", str(tmp_path / "sim")]) == 0
    assert (tmp_path / "sim" / "SIMULATED_table7_9_psych_expression.csv").is_file()


def test_ratings_reader_names_the_bad_file(tmp_path) -> None:
    from fourdface.errors import FourDFaceError
    from fourdface.io.study import read_ratings

    pd.DataFrame({"participant": ["a"], "rating": [3]}).to_csv(tmp_path / "x.csv", index=False)
    with pytest.raises(FourDFaceError, match=r"x\.csv.*no column group"):
        read_ratings([tmp_path])
    with pytest.raises(FourDFaceError, match="no ratings file"):
        read_ratings([str(tmp_path / "none*.csv")])


def _tiny_design() -> pd.DataFrame:
    psych = _psych_units()
    convo = pd.DataFrame(
        {"smile": [f"bc{i}" for i in range(22)], "subject": list("ABCD") * 5 + ["A", "B"]}
    ).assign(smile_type="BC")
    return pd.concat(
        [
            stimulus_design(psych, dataset="psych", n_groups=4, amplitudes=LEVELS, seed=0),
            stimulus_design(convo, dataset="convo", n_groups=2, amplitudes=LEVELS, seed=1),
        ],
        ignore_index=True,
    )


def test_study_trials_pair_experiment_4_videos() -> None:
    design = _tiny_design()
    trials = study_trials(design)
    for (dataset, group), block in trials.groupby(["dataset", "group"]):
        rows = design[(design["dataset"] == dataset) & (design["group"] == group)]
        e2, e4 = (rows["experiment"] == 2).sum(), (rows["experiment"] == 4).sum()
        assert len(block) == e2 + e4 // 2  # one similarity trial per smile (7.8.1: 10-11)
        assert block["position"].tolist() == list(range(1, len(block) + 1))
        # the design's shuffled order is kept: exp-2 videos in the same relative order
        order = rows[rows["experiment"] == 2].sort_values("position")["stimulus"].tolist()
        assert block[block["experiment"] == 2]["stimulus"].tolist() == order
    e4 = trials[trials["experiment"] == 4]
    assert (e4["level"] == "predicted").all() and e4["video"].str.endswith("_e4.mp4").all()
    with pytest.raises(ValueError, match="original and a predicted"):
        study_trials(design[design["level"] != "original"])


def test_simulated_ratings_have_the_study_shape_and_the_thesis_means() -> None:
    design = _tiny_design()
    ratings = simulate_ratings(design, seed=0, incomplete=2)
    assert list(ratings.columns) == [*STUDY_COLUMNS, "simulated"]
    assert ratings["simulated"].all() and ratings["participant"].str.startswith("SIMULATED-").all()
    assert ratings["rating"].between(1, 4).all()
    people = ratings.groupby("participant")["group"].first()
    psych = people[people.index.str.contains("psych")]
    # Table 7.6's participants per group, and 2 incomplete ones in group 1
    assert psych.value_counts().sort_index().tolist() == [18 + 2, 16, 21, 17]
    done = complete_participants(ratings)
    assert done["participant"].nunique() == 72 + 28
    e2 = done[(done["dataset"] == "psych") & (done["experiment"] == 2)]
    assert set(e2["question"]) == {"expression", "image"}
    table, _ = analyse_levels(e2[e2["question"] == "expression"], min_seconds=3.0)
    by_level = table.set_index("level")["mean"]
    assert by_level["70"] > by_level["130"] > by_level["170"]  # Table 7.9's shape
    assert abs(by_level["170"] - 1.63) < 0.3 and abs(by_level["30"] - 3.18) < 0.3
    assert table.iloc[0]["n_participants"] == 72  # the incomplete participants dropped
    similarity = ratings[(ratings["dataset"] == "convo") & (ratings["experiment"] == 4)]
    assert analyse_similarity(similarity, 1.667).set_index("group").loc["all", "mean"] > 2.5
    again = simulate_ratings(design, seed=0, incomplete=2)
    pd.testing.assert_frame_equal(ratings, again)
