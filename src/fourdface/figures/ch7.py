"""Figures of chapter 7 (the experiments): the registration mask (7.1), the stimuli as a
rater sees them (7.2, 7.8, 7.15, 7.16), the ratings of the perceptual studies (7.3-7.7,
7.9; drawn from whatever ratings file is given: a simulated one until a study is run),
and the coupled model's feature vectors (7.10). Figures 7.11-7.14 are drawn by
:func:`fourdface.experiments.exp4.plot_curves`.

Every function takes arrays and tables and returns a :class:`matplotlib.figure.Figure`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.colors import TwoSlopeNorm
from matplotlib.figure import Figure

from fourdface.experiments.study import MIDPOINT, QUESTIONS, SCALES, questions_of
from fourdface.model.coupled import CoupledLayout

SIMULATED_NOTE = "SIMULATED RATINGS (no study data): illustrates the analysis, not a result"
"""Stamped on every ratings figure drawn from a simulated ratings file."""


# --- 7.1 -------------------------------------------------------------------------------


def registration_mask_figure(
    views: Sequence[tuple[npt.NDArray[np.uint8], npt.NDArray[np.float64], str]],
    uv: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    landmark_uv: npt.NDArray[np.float64],
) -> Figure:
    """Fig. 7.1: renders of the registration mask with its landmarks, and its uv layout.

    Parameters
    ----------
    views
        Per render: the ``(h, w, 3) uint8`` image, the ``(28, 2)`` pixel positions
        (column, row) of the mask's landmarks in it, and a title.
    uv
        ``(n, 2)`` the mask's per-vertex uv in ``[0, 1]^2`` (v up).
    faces
        ``(m, 3)`` the mask's triangles.
    landmark_uv
        ``(28, 2)`` uv of the landmarks.
    """
    fig = Figure(figsize=(3.4 * (len(views) + 1), 4.4))
    axes = fig.subplots(1, len(views) + 1)
    for ax, (image, px, title) in zip(axes, views, strict=False):
        ax.imshow(image)
        ax.scatter(px[:, 0], px[:, 1], s=9, c="red", edgecolors="white", linewidths=0.3)
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    ax = axes[-1]
    ax.triplot(uv[:, 0], uv[:, 1], faces, lw=0.25, color="0.35")
    ax.scatter(landmark_uv[:, 0], landmark_uv[:, 1], s=9, c="red", zorder=3)
    ax.set_aspect("equal")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("u")
    ax.set_ylabel("v")
    ax.set_title(f"its uv layout ({len(faces)} triangles):\nthe registered texture map", fontsize=9)
    fig.tight_layout()
    return fig


# --- the stimuli as a rater sees them (7.2, 7.8, 7.15, 7.16) ---------------------------


def trial_questions(experiment: int) -> list[tuple[str, tuple[str, ...]]]:
    """The questions of an experiment's trial page with their 4-point scales
    (:data:`~fourdface.experiments.study.QUESTIONS`, ``SCALES``)."""
    return [(QUESTIONS[q], SCALES[q]) for q in questions_of(experiment)]


def trial_page_figure(
    panels: Sequence[tuple[npt.NDArray[np.uint8], str]],
    questions: Sequence[tuple[str, Sequence[str]]],
    heading: str,
    instruction: str,
) -> Figure:
    """A trial page of the web study as a rater sees it: the video(s), still at the
    frame shown, above the rating question(s) with their 4-point scales.

    Parameters
    ----------
    panels
        The videos of the trial side by side: a ``(h, w, 3) uint8`` frame and a caption.
    questions
        The questions under the videos, each with its scale's labels
        (:func:`trial_questions`).
    heading, instruction
        The page's heading (group and trial) and the sentence above the videos.
    """
    n = len(panels)
    rows = 2 + len(questions)
    fig = Figure(figsize=(max(6.0, 3.6 * n), 1.3 + 3.4 + 1.0 * len(questions)))
    fig.patch.set_facecolor("white")
    grid = fig.add_gridspec(rows, n, height_ratios=[0.35, 3.4, *[1.0] * len(questions)])
    top = fig.add_subplot(grid[0, :])
    top.axis("off")
    top.text(0.5, 0.75, heading, ha="center", va="center", fontsize=11, weight="bold")
    top.text(0.5, 0.1, instruction, ha="center", va="center", fontsize=9)
    for j, (image, caption) in enumerate(panels):
        ax = fig.add_subplot(grid[1, j])
        ax.imshow(image)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel(caption, fontsize=9)
    for i, (question, scale) in enumerate(questions):
        ax = fig.add_subplot(grid[2 + i, :])
        ax.axis("off")
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.text(0.5, 0.85, question, ha="center", va="center", fontsize=9)
        for k, anchor in enumerate(scale):
            x = (k + 0.5) / len(scale)
            ax.scatter([x], [0.45], s=60, facecolors="white", edgecolors="0.2")
            label = anchor.replace(") ", ")\n", 1)  # "(1)" above its words
            ax.text(x, 0.05, label, ha="center", va="center", fontsize=7)
    fig.tight_layout()
    return fig


# --- the ratings of experiment 2 (7.3-7.7, 7.9) -----------------------------------------

QUESTION_TITLES: dict[str, str] = {"expression": "Expression realism", "image": "Image quality"}


def _stamp(fig: Figure, simulated: bool) -> None:
    if simulated:
        fig.text(0.5, 0.005, SIMULATED_NOTE, ha="center", va="bottom", fontsize=8, color="darkred")


def _level_axis(ax, levels: Sequence[float]) -> None:
    ax.axhline(MIDPOINT, color="red", lw=1, label="scale midpoint")
    ax.set_xticks(list(levels), [f"{v:g} %" for v in levels])
    ax.set_xlabel("modification level (amplitude)")
    ax.set_ylim(1, 4)
    ax.set_ylabel("rating (1-4)")


def levels_figure(levels: dict[str, pd.DataFrame], dataset: str, *, simulated: bool) -> Figure:
    """Figs. 7.3 (psych) and 7.9 (convo): mean rating +- sd per modification level, one
    panel per question, the scale midpoint in red.

    Parameters
    ----------
    levels
        Per question (``"expression"``, ``"image"``) the per-level table of
        :func:`fourdface.experiments.study.analyse_levels` (``level, mean, sd, ...``; its
        ``anova`` row gives F in ``t``).
    dataset
        For the titles.
    simulated
        Stamp the figure as drawn from simulated ratings.
    """
    fig = Figure(figsize=(5.2 * len(levels), 4.2))
    axes = np.atleast_1d(fig.subplots(1, len(levels), sharey=True))
    for ax, (question, table) in zip(axes, levels.items(), strict=True):
        per = table[table["level"] != "anova"]
        x = per["level"].astype(float).to_numpy()
        ax.errorbar(x, per["mean"], yerr=per["sd"], fmt="o-", capsize=4, label="mean +- sd")
        _level_axis(ax, x)
        anova = table[table["level"] == "anova"].iloc[0]
        ax.set_title(
            f"{dataset}: {QUESTION_TITLES.get(question, question)}\n"
            f"F({anova['df']:.0f}, {anova['df_error']:.0f}) = {anova['t']:.2f}, "
            f"{int(anova['n_participants'])} participants",
            fontsize=9,
        )
        ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout(rect=(0, 0.04 if simulated else 0, 1, 1))
    _stamp(fig, simulated)
    return fig


def group_levels_figure(groups: pd.DataFrame, question: str, *, simulated: bool) -> Figure:
    """Figs. 7.4 and 7.6: each group's mean rating per modification level (and the
    participants' combined mean).

    Parameters
    ----------
    groups
        ``group, level, n_participants, mean`` per group and level (the second table of
        :func:`~fourdface.experiments.study.analyse_levels`).
    """
    fig = Figure(figsize=(6.4, 4.4))
    ax = fig.subplots()
    table = groups.assign(level=groups["level"].astype(float))
    for g, part in table.groupby("group"):
        part = part.sort_values("level")
        n = int(part["n_participants"].iloc[0])
        ax.plot(part["level"], part["mean"], "o-", label=f"group {g} ({n})")
    weighted = (
        table.assign(total=table["mean"] * table["n_participants"])
        .groupby("level")[["total", "n_participants"]]
        .sum()
    )
    combined = weighted["total"] / weighted["n_participants"]
    ax.plot(combined.index, combined.to_numpy(), "k--", lw=2, label="combined average")
    _level_axis(ax, sorted(table["level"].unique()))
    ax.set_title(f"{QUESTION_TITLES.get(question, question)}: rating per level and group")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout(rect=(0, 0.04 if simulated else 0, 1, 1))
    _stamp(fig, simulated)
    return fig


def group_details_figure(details: pd.DataFrame, question: str, *, simulated: bool) -> Figure:
    """Figs. 7.5 and 7.7: per group, a table of the participants' mean ratings per level
    (minimum, maximum, mean, sd), as the thesis's sub-tables (a)-(d).

    Parameters
    ----------
    details
        ``group, level, n_participants, min, max, mean, sd``.
    """
    groups = sorted(details["group"].unique())
    columns = 2 if len(groups) > 1 else 1
    rows = -(-len(groups) // columns)
    fig = Figure(figsize=(5.4 * columns, 2.3 * rows + 0.6))
    axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
    for ax in axes:
        ax.axis("off")
    for k, (ax, g) in enumerate(zip(axes, groups, strict=False)):
        part = details[details["group"] == g]
        part = part.assign(order=part["level"].astype(float)).sort_values("order")
        cells = [
            [f"{float(r.level):g}%", f"{r.min:.2f}", f"{r.max:.2f}", f"{r.mean:.4f}", f"{r.sd:.4f}"]
            for r in part.itertuples(index=False)
        ]
        table = ax.table(
            cells,
            colLabels=["Modification", "Min.", "Max.", "Mean", "S.D."],
            loc="center",
            cellLoc="center",
        )
        table.auto_set_font_size(False)
        table.set_fontsize(8)
        n = int(part["n_participants"].iloc[0])
        ax.set_title(f"({chr(ord('a') + k)}) Group {g} - {n} participants", fontsize=9)
    fig.suptitle(f"{QUESTION_TITLES.get(question, question)}: result details per group")
    fig.tight_layout(rect=(0, 0.04 if simulated else 0, 1, 0.95))
    _stamp(fig, simulated)
    return fig


# --- 7.10 ------------------------------------------------------------------------------


def coupled_row_labels(layout: CoupledLayout) -> list[tuple[str, int, int]]:
    """The blocks of a coupled feature vector, top to bottom: ``(label, start, stop)``
    row ranges (per side and PC, and the offset; Fig. 7.10's cells)."""
    blocks = []
    sides = ("FC", "BC") if layout.two_sided else ("",)
    for side in sides:
        base = layout.side_slice(side or "FC").start
        for p in range(layout.n_pcs):
            start = base + p * layout.pc_length
            blocks.append((f"{side} PC {p + 1}".strip(), start, start + layout.pc_length))
        if side == "FC":
            blocks.append(("Offset", layout.offset_index, layout.offset_index + 1))
    return blocks


def coupled_vectors_figure(
    vectors: npt.NDArray[np.float64],
    layout: CoupledLayout,
    columns: Sequence[str],
    missing: tuple[int, str, int],
    imputed: npt.NDArray[np.float64],
) -> Figure:
    """Fig. 7.10: the coupled model's feature vectors, one column per interaction, with
    the block about to be imputed left blank, and that block's original and imputed
    polynomial coefficients.

    Parameters
    ----------
    vectors
        ``(n_columns, layout.n_rows)`` coupled feature vectors.
    layout
        Their layout.
    columns
        ``(n_columns,)`` column labels.
    missing
        ``(column, side, pc)``: the blank block (``pc`` from 1).
    imputed
        ``(layout.n_coefficients,)`` the kNN imputation of the blank block's coefficients.
    """
    column, side, pc = missing
    # Each row standardised over the columns, so rows of different units share a scale.
    mean = vectors.mean(axis=0)
    sd = vectors.std(axis=0)
    z = (vectors - mean) / np.where(sd > 0, sd, 1.0)
    idx = layout.coefficient_indices(side, pc - 1)
    block = layout.side_slice(side).start + (pc - 1) * layout.pc_length
    shown = z.T.copy()
    shown[block : block + layout.pc_length, column] = np.nan
    fig = Figure(figsize=(11, 6.5))
    left, right = fig.subplots(1, 2, width_ratios=[2.2, 1])
    limit = max(float(np.nanmax(np.abs(shown))), 1e-9)
    image = left.imshow(
        np.ma.masked_invalid(shown),
        aspect="auto",
        cmap="coolwarm",
        norm=TwoSlopeNorm(0.0, -limit, limit),
        interpolation="nearest",
    )
    blocks = coupled_row_labels(layout)
    for _, start, _ in blocks:
        left.axhline(start - 0.5, color="black", lw=0.8)
    left.set_yticks([0.5 * (a + b - 1) for _, a, b in blocks], [lab for lab, _, _ in blocks])
    left.set_xticks(range(len(columns)), columns, rotation=90, fontsize=7)
    left.set_xlabel("interaction (one coupled feature vector per column)")
    left.add_patch(
        _blank_rectangle(column, block, layout.pc_length),
    )
    left.set_title(
        f"Coupled model: {len(columns)} columns x {layout.n_rows} rows\n"
        f"(row z-scores; blank: {side} PC {pc} of column {column + 1}, to be imputed)",
        fontsize=9,
    )
    fig.colorbar(image, ax=left, fraction=0.04, label="row z-score")
    k = np.arange(layout.n_coefficients)
    right.plot(k, vectors[column, idx], "o-", label="original (removed)")
    right.plot(k, imputed, "s--", label="kNN imputation")
    right.set_xlabel("polynomial coefficient")
    right.set_ylabel("value")
    right.set_title(f"{side} PC {pc} of column {column + 1}", fontsize=9)
    right.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _blank_rectangle(column: int, row: int, height: int):
    from matplotlib.patches import Rectangle

    return Rectangle(
        (column - 0.5, row - 0.5), 1, height, fill=False, hatch="///", edgecolor="black", lw=1.0
    )
