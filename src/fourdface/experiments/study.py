"""The perceptual studies of experiments 2 and 4 (7.4, 7.5, 7.8): design and analysis.

Design (7.4). Psych: every validated smile is shown at each amplitude level (experiment 2,
30/70/100/130/170 %) and as original and predicted (experiment 4); the smiles are split
over 4 groups, convo interactions over 2, balanced by subject and smile type (a stratified
round-robin deal: smiles sorted by subject and type are dealt to the groups in turn, the
start rotating per stratum), so every group sees a similar number of each subject's smiles
of each type. Each group's trials come in an order shuffled by the Durstenfeld-Knuth
algorithm (7.5) from a seeded generator.

Analysis of a ratings file in the study's shape (one row per trial: ``participant, group,
stimulus, level, rating, seconds``; ratings 1-4): trials watched for less than the
shortest video are discarded (7.8.1); ratings are averaged within participant and level;
experiment 2's levels are compared by a one-way repeated-measures ANOVA (7.5.1:
F(4, 284)) and each level's participant means by a one-sample t-test against the scale
midpoint 2.5, Bonferroni corrected (Tables 7.9-7.10); the group x level means give Tables
7.11-7.12. Experiment 4's similarity ratings: per group the participants' mean ratings
(Tables 7.17-7.18), a t-test of all participants against 2.5, and the groups compared by
a one-way ANOVA (7.8.1: F(3, 68)) or, for two groups, a t-test (7.8.2: t(26)).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats

MIDPOINT = 2.5
"""Midpoint of the 4-point rating scale."""

RATING_COLUMNS: tuple[str, ...] = ("participant", "group", "stimulus", "level", "rating", "seconds")
STUDY_COLUMNS: tuple[str, ...] = (
    *RATING_COLUMNS,
    "question",
    "dataset",
    "experiment",
    "position",
    "n_trials",
    "video_seconds",
    "gender",
    "age_range",
    "nationality",
)
"""Columns of a study's data file (one row per rating; the experiment writes these):
:data:`RATING_COLUMNS`, the rating's ``question`` (:data:`QUESTIONS`), the trial's data set,
experiment (2 or 4) and ``position`` in the participant's order, ``n_trials`` of the
participant's group, the length of the trial's video (s), and the self-reported
demographics (Tables 7.7, 7.8; empty where the participant opted out)."""

QUESTIONS: dict[str, str] = {
    "expression": "How realistic is the facial expression?",
    "image": "How realistic is the image quality of the video?",
    "similarity": "How similar is the predicted expression to the original (both are labelled)?",
}
"""The rating questions: experiment 2's two (7.5), experiment 4's one (7.8)."""

SCALES: dict[str, tuple[str, ...]] = {
    "expression": (
        "(1) Not at all realistic",
        "(2) Somewhat unrealistic",
        "(3) Somewhat realistic",
        "(4) Highly realistic",
    ),
    "similarity": (
        "(1) Very dissimilar",
        "(2) Somewhat dissimilar",
        "(3) Somewhat similar",
        "(4) Very similar",
    ),
}
SCALES["image"] = SCALES["expression"]

GROUP_ROTATION: tuple[tuple[str, int], ...] = (
    ("convo", 1),
    ("psych", 1),
    ("convo", 2),
    ("psych", 2),
    ("psych", 3),
    ("psych", 4),
)
"""The order in which participants were assigned to groups (7.5)."""

GENDERS: tuple[str, ...] = ("Male", "Female")
AGE_RANGES: tuple[str, ...] = ("18-25", "26-33", "34-40", "41-48", "49-60", "60+")
"""Table 7.7's age ranges."""
NATIONALITIES: tuple[str, ...] = (
    "Great Britain",
    "United States",
    "Germany",
    "Poland",
    "China",
    "Canada",
    "Italy",
    "Bulgaria",
    "Pakistan",
    "Estonia",
    "Brunei",
    "New Zealand",
    "Czech Republic",
    "Greece",
    "Taiwan",
    "France",
    "Switzerland",
    "Nigeria",
)
"""Table 7.8's nationalities (the experiment also offers "Other" and opting out)."""
DESIGN_COLUMNS: tuple[str, ...] = (
    "dataset",
    "group",
    "position",
    "stimulus",
    "experiment",
    "smile",
    "subject",
    "smile_type",
    "level",
)


def durstenfeld_shuffle(items: Sequence, rng: np.random.Generator) -> list:
    """Durstenfeld's in-place version of the Fisher-Yates (Knuth) shuffle.

    For ``i`` from ``n - 1`` down to 1, swap item ``i`` with item ``j``, ``j`` uniform in
    ``[0, i]``; every permutation is equally likely.
    """
    out = list(items)
    for i in range(len(out) - 1, 0, -1):
        j = int(rng.integers(0, i + 1))
        out[i], out[j] = out[j], out[i]
    return out


def balanced_groups(units: pd.DataFrame, n_groups: int, by: Sequence[str]) -> np.ndarray:
    """Deal units to ``n_groups`` groups, balanced over the strata of ``by``.

    Returns
    -------
    numpy.ndarray
        ``(len(units),)`` group numbers ``1..n_groups``, in the order of ``units``. Within
        each stratum the units go to the groups in turn, and each stratum starts at the
        group after the one where the previous stratum stopped, so group sizes differ by at
        most one overall and each stratum's counts differ by at most one between groups.
    """
    groups = np.zeros(len(units), dtype=np.int64)
    order = units.reset_index(drop=True).sort_values(list(by), kind="stable")
    nxt = 0
    for _, stratum in order.groupby(list(by), sort=True):
        for idx in stratum.index:
            groups[idx] = nxt % n_groups + 1
            nxt += 1
    return groups


def stimulus_design(
    units: pd.DataFrame,
    *,
    dataset: str,
    n_groups: int,
    amplitudes: Sequence[float],
    seed: int,
) -> pd.DataFrame:
    """The stimulus manifest of one data set's study (experiments 2 and 4).

    Parameters
    ----------
    units
        One row per smile (psych) or interaction (convo) with columns ``smile, subject,
        smile_type`` (convo: the backchannel smile, whose subject, and e.g. ``"BC"``).
    dataset
        Written into the rows and the stimulus ids.
    n_groups
        4 for psych, 2 for convo (7.4).
    amplitudes
        Experiment 2's levels, % (config ``exp2.amplitudes``).
    seed
        Seed of the trial orders.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`DESIGN_COLUMNS`: per group, its trials in shuffled order
        (``position`` from 1); ``experiment`` 2 (``level`` the amplitude %) or 4
        (``level`` ``original`` or ``predicted``).
    """
    units = units.reset_index(drop=True)
    groups = balanced_groups(units, n_groups, ["subject", "smile_type"])
    rng = np.random.default_rng(seed)
    rows = []
    for g in range(1, n_groups + 1):
        trials = []
        for unit in units[groups == g].itertuples(index=False):
            levels = [(2, f"{a:g}") for a in amplitudes] + [(4, "original"), (4, "predicted")]
            for experiment, level in levels:
                trials.append(
                    {
                        "dataset": dataset,
                        "group": g,
                        "stimulus": f"{dataset}_{unit.smile}_e{experiment}_{level}",
                        "experiment": experiment,
                        "smile": unit.smile,
                        "subject": unit.subject,
                        "smile_type": unit.smile_type,
                        "level": level,
                    }
                )
        for position, trial in enumerate(durstenfeld_shuffle(trials, rng), start=1):
            rows.append({**trial, "position": position})
    return pd.DataFrame(rows, columns=list(DESIGN_COLUMNS))


TRIAL_COLUMNS: tuple[str, ...] = (*DESIGN_COLUMNS, "video")


def study_trials(design: pd.DataFrame) -> pd.DataFrame:
    """The trials a participant of each group takes, in the design's shuffled order.

    An experiment-2 video is one trial (rated for expression and image realism); a
    smile's two experiment-4 videos, original and predicted, are one trial (rated for
    similarity: 7.8.1's 10 or 11 trials per participant), at the position of whichever of
    the two the shuffle put first, showing one video of the two side by side.

    Parameters
    ----------
    design
        Rows of :func:`stimulus_design` (:data:`DESIGN_COLUMNS`), one or more data sets.

    Returns
    -------
    pandas.DataFrame
        :data:`TRIAL_COLUMNS`, per data set and group ``position`` 1..n; ``stimulus`` the
        design's id (experiment 4: ``<dataset>_<smile>_e4``, ``level`` ``predicted``) and
        ``video`` its file name, ``<stimulus>.mp4``.
    """
    missing = [c for c in DESIGN_COLUMNS if c not in design.columns]
    if missing:
        raise ValueError(f"study design lacks column(s) {', '.join(missing)}")
    rows = design.sort_values(["dataset", "group", "position"], kind="stable")
    e4 = rows["experiment"] == 4
    pairs = rows[e4].groupby(["dataset", "group", "smile"], sort=False)
    incomplete = pairs["level"].agg(lambda v: sorted(v) != ["original", "predicted"])
    if incomplete.any():
        raise ValueError(
            "experiment 4 needs an original and a predicted video per smile; not so for "
            + ", ".join(f"{d} group {g} {s}" for d, g, s in incomplete[incomplete].index)
        )
    first = rows[e4].drop_duplicates(["dataset", "group", "smile"]).copy()
    first["stimulus"] = first["dataset"] + "_" + first["smile"].astype(str) + "_e4"
    first["level"] = "predicted"
    trials = pd.concat([rows[~e4], first]).sort_values(
        ["dataset", "group", "position"], kind="stable"
    )
    trials["position"] = trials.groupby(["dataset", "group"]).cumcount() + 1
    trials["video"] = trials["stimulus"] + ".mp4"
    return trials.reset_index(drop=True)[list(TRIAL_COLUMNS)]


def questions_of(experiment: int) -> tuple[str, ...]:
    """The rating questions of an experiment's trials (keys of :data:`QUESTIONS`)."""
    return ("expression", "image") if int(experiment) == 2 else ("similarity",)


# Reference values of the simulation: the thesis's mean ratings (Tables 7.11, 7.12: psych
# per group and level; 7.13, 7.14: convo per level; 7.17, 7.18: similarity per group).
_THESIS_MEANS = {
    ("psych", "expression"): {
        1: (3.0444, 3.3316, 3.0229, 2.4049, 1.5535),
        2: (3.2159, 3.2599, 2.8343, 2.1548, 1.3977),
        3: (3.2836, 3.3056, 3.0827, 2.6922, 1.8675),
        4: (3.1889, 3.4754, 3.1706, 2.5797, 1.6578),
    },
    ("psych", "image"): {
        1: (3.0934, 3.2441, 3.0037, 2.3716, 1.6452),
        2: (3.1335, 3.1070, 2.8627, 2.5620, 2.0000),
        3: (3.3275, 3.2749, 3.1416, 2.9827, 2.4229),
        4: (3.3007, 3.2235, 3.1706, 2.8749, 2.1214),
    },
    ("convo", "expression"): {1: (2.95, 3.14, 3.00, 2.83, 2.40)},
    ("convo", "image"): {1: (2.98, 3.04, 2.99, 2.84, 2.43)},
    ("psych", "similarity"): {1: (3.18,), 2: (3.32,), 3: (3.41,), 4: (3.52,)},
    ("convo", "similarity"): {1: (2.92,), 2: (2.87,)},
}
_THESIS_LEVELS = (30.0, 70.0, 100.0, 130.0, 170.0)
_THESIS_PARTICIPANTS = {"psych": (18, 16, 21, 17), "convo": (18, 10)}  # Table 7.6
# Table 7.7 (gender, age range) and Table 7.8 (nationality) counts, psych and convo.
_THESIS_DEMOGRAPHICS = {
    "gender": {"psych": (45, 26), "convo": (17, 11)},
    "age_range": {"psych": (33, 16, 3, 5, 10, 4), "convo": (12, 5, 4, 3, 4, 0)},
    "nationality": {
        "psych": (28, 21, 7, 7, 1, 1, 1, 1, 1, 0, 1, 0, 0, 0, 0, 1, 1, 0),
        "convo": (10, 5, 1, 2, 3, 1, 0, 0, 0, 1, 0, 1, 1, 1, 1, 0, 0, 1),
    },
}
_CHOICES = {"gender": GENDERS, "age_range": AGE_RANGES, "nationality": NATIONALITIES}


def _thesis_mean(dataset: str, question: str, group: int, level: str) -> float:
    """The thesis's mean rating nearest to a simulated trial (its group and level)."""
    table = _THESIS_MEANS[(dataset, question)]
    means = table[(group - 1) % len(table) + 1]
    if question == "similarity":
        return means[0]
    return float(np.interp(float(level), _THESIS_LEVELS, means))


def simulate_ratings(
    design: pd.DataFrame,
    seed: int,
    *,
    participants: int | None = None,
    incomplete: int = 0,
    video_seconds: tuple[float, float] = (3.0, 6.0),
    short_trials: float = 0.015,
) -> pd.DataFrame:
    """A SIMULATED data file of the studies, for drawing their tables and figures where no
    study has been run: never a result.

    Every simulated participant takes their group's trials (:func:`study_trials`) in
    order; a rating is the thesis's mean for the trial's data set, question, group and
    level (Tables 7.11-7.14, 7.17, 7.18; other levels interpolated, other groups
    cycling through the thesis's), plus a participant offset (sd 0.35) and trial noise
    (sd 0.7), rounded and clipped to 1-4. Time on trial is the video's length plus a
    log-normal pause, except a share ``short_trials`` of trials cut short (which the
    analysis discards, 7.8.1). Demographics are drawn from Tables 7.7 and 7.8's
    proportions; one participant in 72 opts out.

    Parameters
    ----------
    design
        The stimulus design (:func:`stimulus_design`, ``study_design.csv``).
    seed
        Seed of every draw.
    participants
        Participants per group; ``None``: Table 7.6's (groups beyond the thesis's cycle).
    incomplete
        Further participants per data set who stop halfway through (discarded by the
        analysis, as the thesis kept completers only).
    video_seconds
        Range of the simulated videos' lengths, s (each stimulus drawn once).
    short_trials
        Share of trials ended before the video did.

    Returns
    -------
    pandas.DataFrame
        :data:`STUDY_COLUMNS` plus ``simulated`` (always ``True``); participant ids start
        with ``SIMULATED-``.
    """
    rng = np.random.default_rng(seed)
    trials = study_trials(design)
    lengths = {
        stimulus: float(rng.uniform(*video_seconds)) for stimulus in trials["stimulus"].unique()
    }
    rows = []
    for (dataset, group), block in trials.groupby(["dataset", "group"], sort=True):
        thesis_n = _THESIS_PARTICIPANTS.get(dataset, (10,))
        n = participants if participants is not None else thesis_n[(group - 1) % len(thesis_n)]
        n_incomplete = (
            incomplete if group == trials.loc[trials["dataset"] == dataset, "group"].min() else 0
        )
        for p in range(n + n_incomplete):
            person = f"SIMULATED-{dataset}-g{group}-{p + 1:02d}"
            demographics = {
                key: str(rng.choice(_CHOICES[key], p=np.divide(c, sum(c))))
                for key, counts in _THESIS_DEMOGRAPHICS.items()
                for c in [counts.get(dataset, counts["psych"])]
            }
            if rng.random() < 1 / 72:
                demographics = dict.fromkeys(demographics, "")
            offset = rng.normal(0, 0.35)
            taken = block if p < n else block.iloc[: len(block) // 2]
            for trial in taken.itertuples(index=False):
                length = lengths[trial.stimulus]
                if rng.random() < short_trials:
                    seconds = float(rng.uniform(0.3, length))
                else:
                    seconds = length + float(rng.lognormal(1.0, 0.5))
                for question in questions_of(trial.experiment):
                    mean = _thesis_mean(dataset, question, int(group), trial.level)
                    rating = np.clip(np.rint(mean + offset + rng.normal(0, 0.7)), 1, 4)
                    rows.append(
                        {
                            "participant": person,
                            "group": int(group),
                            "stimulus": trial.stimulus,
                            "level": trial.level,
                            "rating": int(rating),
                            "seconds": round(seconds, 3),
                            "question": question,
                            "dataset": dataset,
                            "experiment": int(trial.experiment),
                            "position": int(trial.position),
                            "n_trials": len(block),
                            "video_seconds": round(length, 3),
                            **demographics,
                        }
                    )
    out = pd.DataFrame(rows, columns=list(STUDY_COLUMNS))
    out["simulated"] = True
    return out


def valid_trials(ratings: pd.DataFrame, min_seconds: float) -> pd.DataFrame:
    """Drop trials with a missing rating or watched for less than ``min_seconds`` (the
    shortest video, 7.8.1), and check the ratings are on the 1-4 scale.

    Raises
    ------
    ValueError
        If a column is missing or a rating lies outside 1-4.
    """
    missing = [c for c in RATING_COLUMNS if c not in ratings.columns]
    if missing:
        raise ValueError(f"ratings lack column(s) {', '.join(missing)}")
    keep = ratings["rating"].notna() & (ratings["seconds"] >= min_seconds)
    out = ratings[keep]
    if not out["rating"].between(1, 4).all():
        raise ValueError("ratings must lie on the 1-4 scale")
    return out


def complete_participants(ratings: pd.DataFrame) -> pd.DataFrame:
    """Keep only the participants who finished their group's trials (7.5: "only
    participants who completed the study were used").

    A participant is complete when they have a row for every trial position
    ``1..n_trials`` of their group (rows with a missing rating count: those trials are
    input errors, dropped trial by trial by :func:`valid_trials`). Data without the
    ``position`` and ``n_trials`` columns is returned as it is.
    """
    if not {"position", "n_trials"} <= set(ratings.columns):
        return ratings
    done = ratings.groupby("participant").agg(
        positions=("position", "nunique"), n_trials=("n_trials", "max")
    )
    keep = done.index[done["positions"] >= done["n_trials"]]
    return ratings[ratings["participant"].isin(keep)]


def repeated_measures_anova(means: pd.DataFrame) -> dict:
    """One-way repeated-measures ANOVA of a participants x levels table of means.

    Parameters
    ----------
    means
        Rows participants, columns levels, no missing cells.

    Returns
    -------
    dict
        ``F``, ``df_effect = L - 1``, ``df_error = (L - 1)(P - 1)``, ``p``.
    """
    x = means.to_numpy(dtype=float)
    n, k = x.shape
    grand = x.mean()
    ss_levels = n * ((x.mean(axis=0) - grand) ** 2).sum()
    ss_subjects = k * ((x.mean(axis=1) - grand) ** 2).sum()
    ss_error = ((x - grand) ** 2).sum() - ss_levels - ss_subjects
    df1, df2 = k - 1, (k - 1) * (n - 1)
    f = (ss_levels / df1) / (ss_error / df2) if ss_error > 0 else np.inf
    return {"F": float(f), "df_effect": df1, "df_error": df2, "p": float(stats.f.sf(f, df1, df2))}


def _ttest(values: np.ndarray) -> tuple[float, int, float]:
    t = stats.ttest_1samp(values, MIDPOINT)
    return float(t.statistic), int(values.size - 1), float(t.pvalue)


def analyse_levels(ratings: pd.DataFrame, min_seconds: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Experiment 2's analysis of one rating question (realism of expression or image).

    Parameters
    ----------
    ratings
        Trials (:data:`RATING_COLUMNS`) of the amplitude-modified stimuli; ``level`` the
        amplitude %.
    min_seconds
        Length of the shortest video; shorter trials are discarded.

    Returns
    -------
    tuple of pandas.DataFrame
        Per level (Tables 7.9/7.10): ``level, n_participants, mean, sd, t, df, p,
        p_bonferroni``, plus a row ``level = "anova"`` with ``F, df_effect, df_error, p``
        in columns ``t, df, df_error, p`` (see the column names); and per group and level
        the minimum, maximum, mean and sd of participant means (Tables 7.11/7.12, the
        per-group details of Figures 7.5/7.7).
    """
    trials = valid_trials(ratings, min_seconds)
    per = trials.groupby(["participant", "level"])["rating"].mean().unstack("level")
    per = per.dropna()  # participants with every level (the thesis kept completers only)
    levels = sorted(per.columns, key=lambda v: float(v))
    rows = []
    for level in levels:
        t, df, p = _ttest(per[level].to_numpy())
        rows.append(
            {
                "level": str(level),
                "n_participants": int(per.shape[0]),
                "mean": float(per[level].mean()),
                "sd": float(per[level].std(ddof=1)),
                "t": t,
                "df": df,
                "df_error": np.nan,
                "p": p,
                "p_bonferroni": min(1.0, p * len(levels)),
            }
        )
    anova = repeated_measures_anova(per[levels])
    rows.append(
        {
            "level": "anova",
            "n_participants": int(per.shape[0]),
            "mean": np.nan,
            "sd": np.nan,
            "t": anova["F"],
            "df": anova["df_effect"],
            "df_error": anova["df_error"],
            "p": anova["p"],
            "p_bonferroni": np.nan,
        }
    )
    group_of = trials.groupby("participant")["group"].first()
    long = per.stack().rename("rating").reset_index()
    long["group"] = long["participant"].map(group_of)
    groups = (
        long.groupby(["group", "level"])["rating"]
        .agg(n_participants="count", min="min", max="max", mean="mean", sd="std")
        .reset_index()
    )
    return pd.DataFrame(rows), groups


def analyse_similarity(ratings: pd.DataFrame, min_seconds: float) -> pd.DataFrame:
    """Experiment 4's analysis: similarity of predicted to original (Tables 7.17/7.18).

    Returns
    -------
    pandas.DataFrame
        One row per group (``group, n_participants, mean, sd``), a row ``all`` with the
        t-test of every participant's mean against 2.5 (``t, df, p``), and a row
        ``groups`` comparing the groups: one-way ANOVA (``t`` holds F, ``df`` and
        ``df_error`` its degrees of freedom) for more than two groups, else an
        independent-samples t-test.
    """
    trials = valid_trials(ratings, min_seconds)
    per = trials.groupby(["participant", "group"])["rating"].mean().reset_index()
    rows = [
        {"group": str(g), "n_participants": len(part), "mean": part.mean(), "sd": part.std(ddof=1)}
        for g, part in per.groupby("group")["rating"]
    ]
    t, df, p = _ttest(per["rating"].to_numpy())
    rows.append(
        {
            "group": "all",
            "n_participants": len(per),
            "mean": per["rating"].mean(),
            "sd": per["rating"].std(ddof=1),
            "t": t,
            "df": df,
            "p": p,
        }
    )
    samples = [part.to_numpy() for _, part in per.groupby("group")["rating"]]
    if len(samples) > 2:
        f = stats.f_oneway(*samples)
        n = sum(s.size for s in samples)
        comparison = {"t": f.statistic, "df": len(samples) - 1, "df_error": n - len(samples)}
        comparison["p"] = f.pvalue
    elif len(samples) == 2:
        t2 = stats.ttest_ind(*samples)
        comparison = {"t": t2.statistic, "df": sum(s.size for s in samples) - 2, "p": t2.pvalue}
    else:
        comparison = {}
    if comparison:
        rows.append({"group": "groups", "n_participants": len(per), **comparison})
    columns = ["group", "n_participants", "mean", "sd", "t", "df", "df_error", "p"]
    return pd.DataFrame(rows).reindex(columns=columns)


def plot_levels(levels: pd.DataFrame, groups: pd.DataFrame, title: str = "") -> Figure:
    """Figures 7.3/7.9 (left: mean rating +- sd per modification level, the scale midpoint
    in red) and 7.4-7.7 (right: each group's mean per level) as one figure.

    Parameters
    ----------
    levels, groups
        The two tables of :func:`analyse_levels`.
    title
        The rating question, for the titles.
    """
    per = levels[levels["level"] != "anova"]
    x = per["level"].astype(float).to_numpy()
    fig = Figure(figsize=(11, 4))
    left, right = fig.subplots(1, 2, sharey=True)
    left.errorbar(x, per["mean"], yerr=per["sd"], fmt="o-", capsize=4, label="mean +- sd")
    left.set_title(f"{title} per modification level".strip())
    for g, part in groups.groupby("group"):
        part = part.assign(level=part["level"].astype(float)).sort_values("level")
        right.plot(part["level"], part["mean"], "o-", label=f"group {g}")
    right.set_title(f"{title} per level and group".strip())
    for ax in (left, right):
        ax.axhline(MIDPOINT, color="red", lw=1, label="scale midpoint")
        ax.set_xticks(x, [f"{v:g} %" for v in x])
        ax.set_xlabel("modification level (amplitude)")
        ax.set_ylim(1, 4)
        ax.legend(loc="lower left")
    left.set_ylabel("rating (1-4)")
    fig.tight_layout()
    return fig


def shortest_videos(ratings: pd.DataFrame) -> dict[tuple[str, int], float]:
    """The discard threshold of each data set and experiment: its shortest video, s
    (7.8.1: "less than 3.02 seconds (this being the length of the shortest video)").

    Needs the ``dataset, experiment, video_seconds`` columns the experiment writes.
    """
    needed = {"dataset", "experiment", "video_seconds"}
    if not needed <= set(ratings.columns):
        raise ValueError(
            f"the ratings lack {', '.join(sorted(needed - set(ratings.columns)))}: "
            "give the shortest video's length (--min-seconds)"
        )
    table = ratings.groupby(["dataset", "experiment"])["video_seconds"].min()
    return {(str(d), int(e)): float(v) for (d, e), v in table.items()}


def demographics(ratings: pd.DataFrame, opt_out: str = "Prefer not to say") -> pd.DataFrame:
    """Tables 7.7 and 7.8: participants per gender, age range and nationality, per data set.

    Returns
    -------
    pandas.DataFrame
        ``item`` (``gender``, ``age_range``, ``nationality``), ``value`` (an answer, or
        ``opted out`` for the opt-out and empty answers), then one count column per data
        set.
    """
    people = ratings.drop_duplicates("participant")
    rows = []
    for item in ("gender", "age_range", "nationality"):
        if item not in people:
            continue
        answers = people[item].fillna("").astype(str).replace({opt_out: "", "nan": ""})
        answers = answers.where(answers != "", "opted out")
        counts = pd.crosstab(answers, people["dataset"] if "dataset" in people else "all")
        for value, row in counts.iterrows():
            rows.append({"item": item, "value": value, **row.to_dict()})
    return pd.DataFrame(rows)


def analyse_study(
    ratings: pd.DataFrame, min_seconds: float | None = None
) -> tuple[dict[str, pd.DataFrame], dict[str, int]]:
    """Every table of the studies from their data files (7.5, 7.8).

    Incomplete participants are discarded (:func:`complete_participants`), then trials
    with a missing rating or shorter than the data set's and experiment's shortest video
    (or ``min_seconds``) (:func:`valid_trials`).

    Parameters
    ----------
    ratings
        Rows of :data:`STUDY_COLUMNS` (every data set and experiment, many participants).
    min_seconds
        Discard threshold, s; ``None``: :func:`shortest_videos`.

    Returns
    -------
    tuple
        Tables by name (``table7_9_psych_expression`` ... ``table7_18_convo_similarity``,
        ``table7_11_psych_expression_groups`` as group x level means with the combined
        average, ``fig7_5_psych_expression_details`` per group and level, and
        ``table7_7_8_demographics``), and the counts of what was discarded.
    """
    missing = [c for c in ("experiment", "question", "dataset") if c not in ratings.columns]
    if missing:
        raise ValueError(f"ratings lack column(s) {', '.join(missing)}")
    complete = complete_participants(ratings)
    thresholds = (
        shortest_videos(complete)
        if min_seconds is None
        else {
            (str(d), int(e)): float(min_seconds)
            for d, e in complete[["dataset", "experiment"]]
            .drop_duplicates()
            .itertuples(index=False)
        }
    )
    counts = {
        "participants": int(ratings["participant"].nunique()),
        "incomplete_participants": int(
            ratings["participant"].nunique() - complete["participant"].nunique()
        ),
        "trials": 0,
        "short_trials": 0,
        "missing_ratings": 0,
    }
    tables: dict[str, pd.DataFrame] = {}
    numbers = {
        ("psych", "expression"): ("7_9", "7_11", "fig7_5"),
        ("psych", "image"): ("7_10", "7_12", "fig7_7"),
        ("convo", "expression"): ("7_13", "7_13", "table7_13"),
        ("convo", "image"): ("7_14", "7_14", "table7_14"),
    }
    for (dataset, experiment), part in complete.groupby(["dataset", "experiment"], sort=True):
        dataset, experiment = str(dataset), int(experiment)
        threshold = thresholds[(dataset, experiment)]
        trials = part.drop_duplicates(["participant", "position"])
        counts["trials"] += len(trials)
        counts["short_trials"] += int((trials["seconds"] < threshold).sum())
        counts["missing_ratings"] += int(part["rating"].isna().sum())
        if experiment == 4:
            number = "7_17" if dataset == "psych" else "7_18"
            tables[f"table{number}_{dataset}_similarity"] = analyse_similarity(part, threshold)
            continue
        for question, rated in part.groupby("question", sort=True):
            levels, groups = analyse_levels(rated, threshold)
            table, wide, details = numbers.get((dataset, str(question)), ("", "", "table"))
            tables[f"table{table}_{dataset}_{question}"] = levels
            means = groups.pivot(index="group", columns="level", values="mean")
            means = means[sorted(means.columns, key=float)]
            combined = levels[levels["level"] != "anova"].set_index("level")["mean"]
            means.loc["combined average"] = combined.reindex(means.columns).to_numpy()
            tables[f"table{wide}_{dataset}_{question}_groups"] = means.reset_index()
            tables[f"{details}_{dataset}_{question}_details"] = groups
    tables["table7_7_8_demographics"] = demographics(complete)
    return tables, counts


def plot_questions(levels: Mapping[str, pd.DataFrame], title: str = "") -> Figure:
    """Figures 7.3 and 7.9: mean rating +- sd per modification level, one panel per
    question (expression realism, image quality), the scale midpoint in red.

    Parameters
    ----------
    levels
        ``question -> `` the levels table of :func:`analyse_levels`.
    title
        The data set, for the titles.
    """
    names = {"expression": "expression realism", "image": "image quality"}
    fig = Figure(figsize=(5.5 * len(levels), 4))
    axes = fig.subplots(1, len(levels), sharey=True)
    for ax, (question, table) in zip(np.atleast_1d(axes), levels.items(), strict=True):
        per = table[table["level"] != "anova"]
        x = per["level"].astype(float).to_numpy()
        ax.errorbar(x, per["mean"], yerr=per["sd"], fmt="o-", capsize=4, label="mean +- sd")
        ax.axhline(MIDPOINT, color="red", lw=1, label="scale midpoint")
        ax.set_title(f"{title} {names.get(question, question)}".strip())
        ax.set_xticks(x, [f"{v:g} %" for v in x])
        ax.set_xlabel("modification level (amplitude)")
        ax.set_ylim(1, 4)
        ax.legend(loc="lower left")
    np.atleast_1d(axes)[0].set_ylabel("rating (1-4)")
    fig.tight_layout()
    return fig
