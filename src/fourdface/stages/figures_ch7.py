"""File-to-file entry points of the chapter 7 figures (``workflow/rules/figures.smk``; their
inputs: :mod:`fourdface.figure_table`): each reads workflow outputs, draws with
:mod:`fourdface.figures.ch7`, and writes the PNG and the CSV of the data it shows."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import FourDFaceError
from fourdface.experiments.exp3 import build_coupled_model
from fourdface.experiments.params import Exp3Params
from fourdface.experiments.smiles import interaction_smiles
from fourdface.experiments.study import (
    analyse_levels,
    complete_participants,
    simulate_ratings,
    study_trials,
    valid_trials,
)
from fourdface.figures.ch7 import (
    coupled_row_labels,
    coupled_vectors_figure,
    group_details_figure,
    group_levels_figure,
    levels_figure,
    registration_mask_figure,
    trial_page_figure,
    trial_questions,
)
from fourdface.io.bvectors import read_bvectors
from fourdface.io.cleaned import cleaned_frame_sources
from fourdface.io.figures import save_figure
from fourdface.io.landmarks import LANDMARK_NAMES, inter_ocular_distance, read_landmark_track
from fourdface.io.mask import read_mask
from fourdface.io.obj import read_obj
from fourdface.io.smiles import read_interactions, read_smile_table
from fourdface.io.study import (
    read_ratings_file,
    read_study_design,
    stimulus_sources,
    write_ratings_file,
)
from fourdface.mesh.geometry import doubled_areas
from fourdface.mesh.surface import closest_surface_points
from fourdface.model.coupled import knn_impute
from fourdface.render.offscreen import OrthoCamera, render_view

PathLike = str | Path
MASK_VIEW_PX = (420, 520)
"""``(width, height)`` of each render of the registration mask."""
MASK_YAWS_DEG = (0.0, 35.0)


def _surface_uv(vertices, faces, uv, points) -> npt.NDArray[np.float64]:
    """uv ``(k, 2)`` of the surface points of a mesh closest to ``points (k, 3)``."""
    found, _ = closest_surface_points(points, vertices, faces)
    return found.uv(uv, faces)


def fig7_1_registration_mask(
    mask_obj: PathLike, clean_qc: PathLike, annotation: PathLike, png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 7.1: the registration mask, textured from the reference frame it was cut from
    (front and three-quarter, its landmarks in red), and its uv layout.

    Parameters
    ----------
    mask_obj
        The mask (rule ``registration_mask``; ``<stem>_landmarks.csv`` and
        ``<stem>_source.npy`` beside it).
    clean_qc, annotation
        The reference sequence's cleaning ``qc.csv`` and annotated frame: the frame whose
        texture the mask shows (a hand-made mask is shown untextured).

    Returns
    -------
    pandas.DataFrame
        ``quantity, value``: the mask's vertices, faces, surface area (mm^2), width and
        height (mm), inter-ocular distance (mm) and the reference frame.
    """
    mask_obj = Path(mask_obj)
    mask = read_mask(mask_obj)
    frames, _, _ = read_landmark_track(annotation)
    frame = int(frames[0])
    if mask.source_vertices is not None:
        reference = read_obj(cleaned_frame_sources(clean_qc).loc[frame, "path"])
        corner_uv = reference.vertex_uv()[mask.source_vertices][mask.faces]
        texture = reference.texture
    else:
        corner_uv = mask.uv[mask.faces]
        texture = np.full((2, 2, 3), 200, dtype=np.uint8)
    views = []
    for yaw in MASK_YAWS_DEG:
        camera = OrthoCamera.framing(mask.vertices, MASK_VIEW_PX, yaw)
        image, _ = render_view(mask.vertices, mask.faces, corner_uv, texture, camera)
        title = "registration mask, front" if yaw == 0 else f"turned {yaw:g} degrees"
        views.append((image, camera.project(mask.landmarks), title))
    landmark_uv = _surface_uv(mask.vertices, mask.faces, mask.uv, mask.landmarks)
    fig = registration_mask_figure(views, mask.uv, mask.faces, landmark_uv)
    area = 0.5 * doubled_areas(mask.vertices, mask.faces)
    extent = mask.vertices.max(axis=0) - mask.vertices.min(axis=0)
    table = pd.DataFrame(
        [
            ("vertices", len(mask.vertices)),
            ("faces", len(mask.faces)),
            ("surface_area_mm2", float(area.sum())),
            ("width_mm", float(extent[0])),
            ("height_mm", float(extent[1])),
            ("iod_mm", float(inter_ocular_distance(mask.landmarks))),
            ("reference_frame", frame),
            ("landmarks", len(LANDMARK_NAMES)),
        ],
        columns=["quantity", "value"],
    )
    return save_figure(fig, png, table, csv)


def fig7_10_coupled_vectors(
    convo_smiles: PathLike,
    interactions: PathLike,
    convo_bvectors: PathLike,
    exp3: Exp3Params,
    png: PathLike,
    csv: PathLike,
    *,
    missing: tuple[int, str, int] = (1, "BC", 2),
) -> pd.DataFrame:
    """Fig. 7.10: the coupled model of the conversations (experiment 3's degree and PCs)
    with one block removed (the thesis's: PC 2 of column 2, here of its backchannel) and
    that block's kNN imputation (``exp3.k`` neighbours).

    Returns
    -------
    pandas.DataFrame
        Long table ``column, interaction, block, row, value, z, missing, imputed``.
    """
    smiles = read_smile_table(convo_smiles)
    pairs = read_interactions(interactions)
    model = build_coupled_model(
        interaction_smiles(smiles, pairs),
        pairs,
        read_bvectors(convo_bvectors),
        degree=exp3.degree,
        n_pcs=exp3.n_pcs,
        source=str(convo_bvectors),
    )
    column, side, pc = missing
    n = len(model.vectors)
    if n < 2:
        raise FourDFaceError(f"{interactions}: {n} interaction(s); Fig. 7.10 needs two or more")
    column = min(column, n - 1)
    pc = min(pc, model.layout.n_pcs)
    idx = model.layout.coefficient_indices(side, pc - 1)
    query = model.vectors[column].copy()
    query[idx] = np.nan
    keep = ~(model.related[column] | (np.arange(n) == column))
    imputed = knn_impute(query, model.vectors[keep], exp3.k)[idx]
    labels = [f"{a}>{b}" for a, b in zip(pairs["fc_smile"], pairs["bc_smile"], strict=True)]
    fig = coupled_vectors_figure(model.vectors, model.layout, labels, (column, side, pc), imputed)
    block_of = np.empty(model.layout.n_rows, dtype=object)
    for label, start, stop in coupled_row_labels(model.layout):
        block_of[start:stop] = label
    sd = model.vectors.std(axis=0)
    z = (model.vectors - model.vectors.mean(axis=0)) / np.where(sd > 0, sd, 1.0)
    removed = dict(zip(idx.tolist(), imputed.tolist(), strict=True))
    rows = [
        {
            "column": c + 1,
            "interaction": labels[c],
            "block": block_of[r],
            "row": r,
            "value": model.vectors[c, r],
            "z": z[c, r],
            "missing": c == column and r in removed,
            "imputed": removed.get(r, np.nan) if c == column else np.nan,
        }
        for c in range(n)
        for r in range(model.layout.n_rows)
    ]
    return save_figure(fig, png, pd.DataFrame(rows), csv)


def video_peak_frame(path: PathLike) -> tuple[int, npt.NDArray[np.uint8]]:
    """The frame of a video that differs most from its first (a smile's peak).

    Returns
    -------
    tuple
        Its index and ``(h, w, 3) uint8`` image.
    """
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    first = best = None
    best_index, best_score = 0, -1.0
    for i, raw in enumerate(reader):
        image = np.frombuffer(raw, dtype=np.uint8).reshape(height, width, 3)
        if first is None:
            first = image.astype(np.int16)
        score = float(np.abs(image.astype(np.int16) - first).mean())
        if score > best_score:
            best_index, best_score, best = i, score, image.copy()
    if best is None:
        raise FourDFaceError(f"{path}: the video has no frames")
    return best_index, best


def simulated_ratings(design: PathLike, seed: int, output: PathLike) -> pd.DataFrame:
    """Write a SIMULATED ratings file of the studies of ``design`` (``study_design.csv``;
    :func:`fourdface.experiments.study.simulate_ratings`): what the ratings figures are
    drawn from until a study is run. Never a result."""
    table = simulate_ratings(read_study_design(design), seed)
    write_ratings_file(output, table)
    return table


def experiment2_ratings(
    ratings: pd.DataFrame, dataset: str, question: str
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Experiment 2's analysis of one data set and question (7.5.1, 7.5.2).

    The participants who completed their group, trials shorter than the shortest video
    discarded (:func:`~fourdface.experiments.study.analyse_levels`).

    Returns
    -------
    tuple of pandas.DataFrame
        Per level (Tables 7.9/7.10, 7.13/7.14, with the ANOVA row), per group and level
        (Tables 7.11/7.12), and per group and level the ``n_participants, min, max, mean,
        sd`` of the participants' mean ratings (Figs. 7.5/7.7).
    """
    done = complete_participants(ratings[ratings["dataset"] == dataset])
    part = done[(done["experiment"] == 2) & (done["question"] == question)]
    if part.empty:
        raise FourDFaceError(f"the ratings hold no experiment 2 {question} rating of {dataset}")
    shortest = float(part["video_seconds"].min()) if "video_seconds" in part else 0.0
    levels, groups = analyse_levels(part, shortest)
    means = valid_trials(part, shortest).groupby(["group", "participant", "level"])["rating"]
    details = (
        means.mean()
        .groupby(["group", "level"])
        .agg(n_participants="count", min="min", max="max", mean="mean", sd="std")
        .reset_index()
    )
    return levels, groups, details


def fig7_ratings(
    ratings_csv: PathLike, dataset: str, outputs: Mapping[str, PathLike]
) -> dict[str, pd.DataFrame]:
    """The ratings figures of experiment 2 for one data set, from a ratings file
    (:data:`~fourdface.experiments.study.STUDY_COLUMNS`; a simulated one says so on
    every figure).

    Parameters
    ----------
    ratings_csv
        The study's data file.
    dataset
        ``"psych"``: Figs. 7.3 (levels), 7.4 and 7.6 (groups), 7.5 and 7.7 (group
        details); ``"convo"``: Fig. 7.9 (levels; the thesis reports no per-group result).
    outputs
        ``{"fig7_3": (png, csv), ...}``: the figures to write, keys ``levels``,
        ``groups_expression``, ``details_expression``, ``groups_image``,
        ``details_image``, each a pair of paths.

    Returns
    -------
    dict
        The table written beside each figure, by key.
    """
    ratings = read_ratings_file(ratings_csv)
    simulated = bool(ratings.get("simulated", pd.Series([False])).any())
    analysed = {q: experiment2_ratings(ratings, dataset, q) for q in ("expression", "image")}
    written = {}
    for key, (png, csv) in outputs.items():
        if key == "levels":
            tables = {q: a[0] for q, a in analysed.items()}
            fig = levels_figure(tables, dataset, simulated=simulated)
            table = pd.concat([t.assign(question=q) for q, t in tables.items()])
        else:
            kind, question = key.split("_")
            table = analysed[question][1 if kind == "groups" else 2]
            draw = group_levels_figure if kind == "groups" else group_details_figure
            fig = draw(table, question, simulated=simulated)
        written[key] = save_figure(fig, png, table.assign(simulated=simulated), csv)
    return written


STIMULUS_CAPTIONS: dict[tuple[str, int], str] = {
    ("psych", 2): "the smile at {level} % amplitude",
    ("convo", 2): "frontchannel (left) beside the backchannel at {level} % amplitude (right)",
    ("psych", 4): "original (left) beside predicted (right)",
    ("convo", 4): "original interaction (top) above the predicted one (bottom)",
}
"""What each kind of stimulus video shows (:mod:`fourdface.stages.study`'s layouts)."""
INSTRUCTIONS: dict[int, str] = {
    2: "Watch the video, then rate the smile (convo: the smile on the right).",
    4: "Watch the video, then rate how similar the two smiles are.",
}


def study_trial(
    design: pd.DataFrame,
    dataset: str,
    experiment: int,
    *,
    stimulus: str | None = None,
    level: str | None = None,
) -> pd.Series:
    """A trial of the study (:func:`~fourdface.experiments.study.study_trials`): the one
    showing ``stimulus``, else the first of group 1 of ``dataset`` in ``experiment`` (at
    amplitude ``level`` for experiment 2). Its ``n_trials`` is its group's trial count.

    Raises
    ------
    FourDFaceError
        If the design has no such trial.
    """
    trials = study_trials(design)
    trials["n_trials"] = trials.groupby(["dataset", "group"])["position"].transform("size")
    if stimulus is not None:
        rows = trials[trials["stimulus"] == stimulus]
    else:
        rows = trials[(trials["dataset"] == dataset) & (trials["experiment"] == experiment)]
        if level is not None:
            rows = rows[rows["level"].astype(str) == str(level)]
    if rows.empty:
        what = stimulus or f"{dataset} experiment {experiment} level {level}"
        raise FourDFaceError(f"the study design has no trial of {what}")
    return rows.sort_values(["group", "position"]).iloc[0]


def fig7_study_trial(
    design_csv: PathLike,
    videos: PathLike,
    dataset: str,
    experiment: int,
    png: PathLike,
    csv: PathLike,
    *,
    stimulus: str | None = None,
    level: str | None = None,
) -> pd.DataFrame:
    """Figs. 7.2, 7.8, 7.15, 7.16: a trial page as a rater sees it: the trial's video
    (:func:`study_trial`; under ``videos``, ``results/videos``, where
    :func:`fourdface.io.study.stimulus_sources` says) still at the frame farthest
    from its first (the smile's peak), above the experiment's questions.

    Returns
    -------
    pandas.DataFrame
        One row: ``dataset, group, position, n_trials, stimulus, video, frame, width,
        height``.
    """
    trial = study_trial(
        read_study_design(design_csv),
        dataset,
        experiment,
        stimulus=stimulus,
        level=level,
    )
    source = stimulus_sources(pd.DataFrame([trial]), videos)[trial["video"]]
    frame, image = video_peak_frame(source)
    caption = STIMULUS_CAPTIONS[(dataset, experiment)].format(level=trial["level"])
    heading = (
        f"{dataset.capitalize()} group {trial['group']} - "
        f"trial {trial['position']} of {trial['n_trials']}"
    )
    fig = trial_page_figure(
        [(image, caption)], trial_questions(experiment), heading, INSTRUCTIONS[experiment]
    )
    row = {
        **{k: trial[k] for k in ("dataset", "group", "position", "n_trials", "stimulus")},
        "video": Path(source).relative_to(videos).as_posix(),
        "frame": frame,
        "width": image.shape[1],
        "height": image.shape[0],
    }
    return save_figure(fig, png, pd.DataFrame([row]), csv)
