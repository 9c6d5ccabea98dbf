"""File-to-file entry points of the thesis's chapter 6 figures (``workflow/rules/figures.smk``;
their inputs: :mod:`fourdface.figure_table`), drawn from the workflow's AAMs, b-vectors,
registered frames, smile and interaction tables (drawing in :mod:`fourdface.figures.ch6`).

Each writes a PNG and, beside it, the CSV of what it shows, and returns that table.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.errors import FourDFaceError
from fourdface.figures.ch6 import (
    bspline_curves,
    bspline_figure,
    bvector_figure,
    image_panels,
    interaction_curves,
    interaction_figure,
    level_curves,
    level_name,
    levels_figure,
    mode_b_vectors,
    peak_frame,
    polynomial_fit_figure,
    render_meshes,
    smile_sign,
)
from fourdface.io.aam import read_aam
from fourdface.io.bvectors import read_bvectors
from fourdface.io.figures import save_figure
from fourdface.io.registered import read_map, read_shape, registered_frame_paths
from fourdface.io.smiles import read_interactions, read_smile_table
from fourdface.io.tables import write_table
from fourdface.model.curves import bspline_fit, compare_fits
from fourdface.model.manipulate import amplitude_levels
from fourdface.model.procrustes import similarity_to

PathLike = str | Path

FRAMES_PER_CONTROL_POINT = 3
"""Fewest frames per B-spline control point of Fig. 6.7 (the thesis: 30 for 252 frames)."""


def one_sequence(path: PathLike) -> tuple[tuple[str, str], np.ndarray, np.ndarray]:
    """``(dataset, sequence), frames (F,), B (F, k)`` of a b-vector CSV of one sequence
    (rule ``aam_per_sequence``)."""
    table = read_bvectors(path)
    if len(table) != 1:
        raise FourDFaceError(f"{path}: expected the b-vectors of one sequence, got {len(table)}")
    ((key, (frames, B)),) = table.items()
    return key, frames, B


def _label(key: tuple[str, str]) -> str:
    return f"{key[0]}/{key[1]}"


def fig6_1_unprojection(
    model: PathLike,
    bvectors: PathLike,
    registered: Sequence[PathLike],
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 6.1: a registered frame (the smile's peak, PC 1's largest deviation from the
    first frame) beside its unprojection from its b-vector (its own intensity restored).

    Returns
    -------
    pandas.DataFrame
        One row: ``dataset, sequence, frame, modes, vertex_mm, vertex_max_mm,
        texture_rms`` (:meth:`~fourdface.model.aam.AAM.reconstruction_errors`).
    """
    aam = read_aam(model)
    key, frames, B = one_sequence(bvectors)
    peak = peak_frame(B[:, 0])
    frame = int(frames[peak])
    paths = {f: (npz, pngf) for f, npz, pngf in registered_frame_paths(registered)}
    if frame not in paths:
        raise FourDFaceError(f"frame {frame} of {_label(key)} has no registered frame")
    shape, texture = read_shape(paths[frame][0]), read_map(paths[frame][1])
    aligned = similarity_to(shape, aam.reference).apply(shape)
    alpha, beta = aam.intensity(texture[None])
    vertices, maps = aam.unproject(B[peak][None], alpha=alpha, beta=beta)
    images = render_meshes(
        aam.faces, aam.uv, aam.valid, np.stack([aligned, vertices[0]]), np.stack([texture, maps[0]])
    )
    errors = aam.reconstruction_errors(shape[None], texture[None], [aam.n_params])
    table = pd.concat(
        [pd.DataFrame({"dataset": [key[0]], "sequence": [key[1]], "frame": [frame]}), errors],
        axis=1,
    )
    row = table.iloc[0]
    fig = image_panels(
        images,
        ["(a) registered frame", f"(b) unprojected frame ({aam.n_params} modes)"],
        title=f"{_label(key)} frame {frame}: {row['vertex_mm']:.2f} mm mean vertex distance",
        panel_in=2.6,
    )
    return save_figure(fig, png, table, csv)


def fig6_2_mode(model: PathLike, png: PathLike, csv: PathLike, *, mode: int = 1) -> pd.DataFrame:
    """Fig. 6.2: the AAM's mode ``mode`` from -3 to +3 standard deviations (unprojected).

    Returns
    -------
    pandas.DataFrame
        Per step: ``mode, sd, b`` (the b-vector value), ``vertex_mm`` and
        ``vertex_max_mm`` (mean and largest distance from the mean shape).
    """
    aam = read_aam(model)
    steps = list(range(-3, 4))
    b = mode_b_vectors(aam.standard_deviations, mode, steps)
    vertices, maps = aam.unproject(b)
    images = render_meshes(aam.faces, aam.uv, aam.valid, vertices, maps)
    distance = np.linalg.norm(vertices - vertices[steps.index(0)], axis=2)
    table = pd.DataFrame(
        {
            "mode": mode,
            "sd": steps,
            "b": b[:, mode - 1],
            "vertex_mm": distance.mean(axis=1),
            "vertex_max_mm": distance.max(axis=1),
        }
    )
    fig = image_panels(
        images,
        [f"{s:+d} SD" if s else "mean" for s in steps],
        title=f"AAM mode {mode}, -3 to +3 standard deviations",
    )
    return save_figure(fig, png, table, csv)


def fig6_3_mean(model: PathLike, png: PathLike, csv: PathLike) -> pd.DataFrame:
    """Fig. 6.3: the AAM's mean (b = 0), front and turned 30 degrees.

    Returns
    -------
    pandas.DataFrame
        Per combined mode: ``mode, variance, share`` (of the total variance kept and
        discarded), ``cumulative``.
    """
    aam = read_aam(model)
    vertices, maps = aam.unproject(np.zeros((1, 1)))
    images = [
        render_meshes(aam.faces, aam.uv, aam.valid, vertices, maps, yaw_deg=yaw)[0]
        for yaw in (0.0, 30.0)
    ]
    variances = aam.combined.variances
    share = variances / aam.combined.total_variance
    table = pd.DataFrame(
        {
            "mode": np.arange(1, len(variances) + 1),
            "variance": variances,
            "share": share,
            "cumulative": np.cumsum(share),
        }
    )
    fig = image_panels(images, ["front", "turned 30 degrees"], title="AAM mean", panel_in=2.6)
    return save_figure(fig, png, table, csv)


def fig6_4_bvectors(bvectors: PathLike, png: PathLike, csv: PathLike) -> pd.DataFrame:
    """Fig. 6.4: PC 1's b-vector value of each frame of a smile.

    Returns
    -------
    pandas.DataFrame
        ``dataset, sequence, frame, b1``.
    """
    key, frames, B = one_sequence(bvectors)
    table = pd.DataFrame({"dataset": key[0], "sequence": key[1], "frame": frames, "b1": B[:, 0]})
    fig = bvector_figure(frames, B[:, :1], title=f"b-vector values of {_label(key)}")
    return save_figure(fig, png, table, csv)


def fig6_5_polynomial_fit(
    bvectors: PathLike,
    png: PathLike,
    csv: PathLike,
    errors: PathLike,
    *,
    degree: int,
    n_pcs: int,
    control_points: int,
) -> pd.DataFrame:
    """Fig. 6.5: PC 1 with its polynomial, B-spline and piecewise fits
    (:func:`~fourdface.model.curves.compare_fits` of the first ``n_pcs`` PCs, all in
    ``csv``); their errors in ``errors``.

    Returns
    -------
    pandas.DataFrame
        The fit errors.
    """
    key, _, B = one_sequence(bvectors)
    curves, table = compare_fits(B[:, :n_pcs], degree, control_points)
    curves.insert(0, "sequence", key[1])
    n_cp = int(table.loc[table["fit"] == "bspline", "parameters"].iloc[0])
    fig = polynomial_fit_figure(
        curves[curves["pc"] == 1], degree=degree, control_points=n_cp, title=_label(key)
    )
    save_figure(fig, png, curves, csv)
    write_table(errors, table)
    return table


def fig6_6_modified_fit(
    bvectors: PathLike,
    png: PathLike,
    csv: PathLike,
    *,
    degree: int,
    levels: Sequence[float] = (30, 170),
) -> pd.DataFrame:
    """Fig. 6.6: PC 1's b-vectors, their polynomial fit and the fit at the amplitude
    ``levels`` (default the thesis's "70% decreased" and "70% increased")."""
    return _levels(bvectors, png, csv, degree, amplitudes=levels, with_data=True)


def fig6_10_durations(
    bvectors: PathLike, png: PathLike, csv: PathLike, *, degree: int, levels: Sequence[float]
) -> pd.DataFrame:
    """Fig. 6.10: PC 1's polynomial fit at the duration ``levels`` and the original."""
    return _levels(bvectors, png, csv, degree, durations=levels)


def fig6_11_amplitudes(
    bvectors: PathLike, png: PathLike, csv: PathLike, *, degree: int, levels: Sequence[float]
) -> pd.DataFrame:
    """Fig. 6.11: PC 1's polynomial fit at the amplitude ``levels`` and the original."""
    return _levels(bvectors, png, csv, degree, amplitudes=levels)


def _levels(
    bvectors, png, csv, degree, *, amplitudes=(), durations=(), with_data=False
) -> pd.DataFrame:
    key, _, B = one_sequence(bvectors)
    curve = B[:, 0]
    table = level_curves(curve, degree, amplitudes=amplitudes, durations=durations)
    table.insert(0, "sequence", key[1])
    kind = "amplitude" if amplitudes else "duration"
    fig = levels_figure(
        table,
        data=curve if with_data else None,
        sign=smile_sign(curve),
        title=f"{_label(key)}: {kind} levels of the degree-{min(degree, len(curve) - 1)} fit",
    )
    return save_figure(fig, png, table, csv)


def fig6_7_bspline(
    bvectors: PathLike, png: PathLike, csv: PathLike, *, control_points: int
) -> pd.DataFrame:
    """Fig. 6.7: PC 1's least-squares cubic B-spline with ``control_points`` equispaced
    control points, at most one per :data:`FRAMES_PER_CONTROL_POINT` frames (with as many
    as there are frames the spline interpolates and its control points swing wildly).

    Returns
    -------
    pandas.DataFrame
        ``kind`` (``curve``/``control_point``), ``frame``, ``bvector`` (data, empty for
        control points), ``value`` (the spline or the control point).
    """
    key, _, B = one_sequence(bvectors)
    n_cp = min(control_points, max(4, len(B) // FRAMES_PER_CONTROL_POINT))
    (spline,) = bspline_fit(B[:, :1], n_cp)
    curves, control = bspline_curves(B[:, 0], spline)
    table = pd.concat(
        [
            curves.rename(columns={"bspline": "value"}).assign(kind="curve"),
            control.rename(columns={"control_point": "value"}).assign(kind="control_point"),
        ],
        ignore_index=True,
    )[["kind", "frame", "bvector", "value"]]
    fig = bspline_figure(
        curves, control, title=f"{_label(key)}: B-spline fit ({n_cp} control points)"
    )
    return save_figure(fig, png, table, csv)


def fig6_8_interactions(
    interactions: PathLike,
    smiles: PathLike,
    bvectors: PathLike,
    png: PathLike,
    csv: PathLike,
    *,
    n: int = 4,
) -> pd.DataFrame:
    """Fig. 6.8: PC 1's b-vectors of the frontchannel and the backchannel smile of the
    first ``n`` smile interactions (:func:`~fourdface.figures.ch6.interaction_curves`)."""

    pairs = read_interactions(interactions)
    if pairs.empty:
        raise FourDFaceError(f"{interactions}: no smile interaction to draw")
    table = interaction_curves(pairs, read_smile_table(smiles), read_bvectors(bvectors), n=n)
    return save_figure(interaction_figure(table), png, table, csv)


def fig6_12_peak_frames(
    model: PathLike,
    bvectors: PathLike,
    png: PathLike,
    csv: PathLike,
    *,
    degree: int,
    n_pcs: int,
    levels: Sequence[float],
) -> pd.DataFrame:
    """Fig. 6.12: the peak frame (PC 1's largest deviation from the start, the same frame
    at every level) of the sequence at each amplitude level, as experiment 2 synthesises
    it (:func:`~fourdface.model.manipulate.amplitude_levels`, unprojected from the
    sequence's own AAM).

    Returns
    -------
    pandas.DataFrame
        Per level: ``level, frame`` (the peak), ``b1 .. b<n_pcs>`` at the peak,
        ``vertex_mm`` (mean distance from the original level's peak mesh).
    """
    aam = read_aam(model)
    key, frames, B = one_sequence(bvectors)
    levels = sorted({100.0, *map(float, levels)})
    synthesised = amplitude_levels(B, degree, n_pcs, levels)
    peak = peak_frame(synthesised[100.0][:, 0])
    b = np.stack([synthesised[level][peak] for level in levels])
    vertices, maps = aam.unproject(b)
    images = render_meshes(aam.faces, aam.uv, aam.valid, vertices, maps)
    distance = np.linalg.norm(vertices - vertices[levels.index(100.0)], axis=2).mean(axis=1)
    table = pd.DataFrame({"level": levels, "frame": int(frames[peak])})
    for j in range(n_pcs):
        table[f"b{j + 1}"] = b[:, j]
    table["vertex_mm"] = distance
    letters = "abcdefghijklmnopqrstuvwxyz"
    fig = image_panels(
        images,
        [f"({letters[i]}) {level_name(level)}" for i, level in enumerate(levels)],
        title=f"{_label(key)}: peak frame {int(frames[peak])} at each amplitude level",
    )
    return save_figure(fig, png, table, csv)
