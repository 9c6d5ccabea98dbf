"""Figures of thesis chapter 6: the 3D AAM, sequence curves and their modification.

Arrays and tables in, a :class:`matplotlib.figure.Figure` out (or, for the mesh renders,
``(h, w, 3) uint8`` images that :func:`image_panels` lays out). The data of each curve
figure comes from a function here too (``*_curves``), so the CSV beside a figure holds
exactly what it plots. The file-to-file entry points are in
:mod:`fourdface.stages.figures_ch6`.

Curves are plotted against the frame number (the thesis's convention from Fig. 6.4 on).
Where the thesis inverted a curve "for a more intuitive example" (Figs. 6.6, 6.10, 6.11)
the plot multiplies the b-vector values by :func:`smile_sign` (the sign that makes the
smile rise) and says so on the axis; the CSVs hold the values unflipped.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib import colormaps
from matplotlib.figure import Figure
from scipy.interpolate import BSpline

from fourdface.errors import FourDFaceError
from fourdface.model.curves import fit_polynomials, frame_positions
from fourdface.model.manipulate import change_duration, scale_amplitude
from fourdface.render.scene import Camera, SceneRenderer
from fourdface.utm.render import dilate

RENDER_SIZE = (320, 320)
"""``(width, height)`` of one mesh render, pixels."""


def level_name(percent: float, modification: str = "amplitude") -> str:
    """The thesis's name of a modification level in %: ``"70% decreased"``,
    ``"original"``, ``"30% increased"`` (amplitude) or ``"30% shorter"``, ``"70% longer"``
    (duration)."""
    change = percent - 100
    if change == 0:
        return "original"
    words = ("decreased", "increased") if modification == "amplitude" else ("shorter", "longer")
    return f"{abs(change):g}% {words[int(change > 0)]}"


# ------------------------------------------------------------------------ renders
def render_meshes(
    faces: npt.ArrayLike,
    uv: npt.ArrayLike,
    valid: npt.ArrayLike,
    vertices: npt.ArrayLike,
    maps: npt.ArrayLike,
    *,
    size: tuple[int, int] = RENDER_SIZE,
    yaw_deg: float = 0.0,
    rings: int = 3,
) -> npt.NDArray[np.uint8]:
    """Render registered meshes with one camera that frames them all (fixed light).

    Parameters
    ----------
    faces, uv
        The mask's ``(m, 3)`` triangles and ``(n, 2)`` per-vertex uv.
    valid
        ``(s, s) bool`` texels the registration covers; ``rings`` rings of texels around
        them are filled from their neighbours so no black seam shows.
    vertices
        ``(F, n, 3)`` meshes, mm, in one frame of reference (e.g. the AAM's).
    maps
        ``(F, s, s, 3) uint8`` registered texture maps.
    size
        ``(width, height)`` of each image.
    yaw_deg
        Turn of the view about the vertical axis.

    Returns
    -------
    numpy.ndarray
        ``(F, height, width, 3) uint8``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(maps, dtype=np.uint8)
    if v.ndim != 3 or t.ndim != 4 or len(v) != len(t):
        raise FourDFaceError(f"render_meshes: {v.shape} meshes and {t.shape} texture maps")
    covered = np.asarray(valid, dtype=bool)
    camera = Camera.fit(v, size, yaw_deg=yaw_deg)
    with SceneRenderer(faces, uv, camera) as renderer:
        return np.stack(
            [renderer.render(x, dilate(m, covered, rings)) for x, m in zip(v, t, strict=True)]
        )


def image_panels(
    images: Sequence[npt.ArrayLike],
    labels: Sequence[str],
    *,
    title: str = "",
    columns: int | None = None,
    panel_in: float = 2.2,
) -> Figure:
    """Images side by side (wrapping after ``columns``), each with its label below."""
    if len(images) != len(labels) or len(images) == 0:
        raise FourDFaceError(f"{len(images)} images but {len(labels)} labels")
    columns = min(columns or len(images), len(images))
    rows = -(-len(images) // columns)
    height = panel_in * rows + 0.3 * bool(title) + 0.2
    fig = Figure(figsize=(panel_in * columns, height), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False)
    for ax in axes.ravel()[len(images) :]:
        ax.axis("off")
    for ax, image, label in zip(axes.ravel(), images, labels, strict=False):
        ax.imshow(np.asarray(image))
        ax.set(xticks=[], yticks=[])
        ax.set_frame_on(False)
        ax.set_xlabel(label, fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    return fig


def mode_b_vectors(
    standard_deviations: npt.ArrayLike, mode: int = 1, steps: Sequence[float] = range(-3, 4)
) -> npt.NDArray[np.float64]:
    """``(len(steps), k)`` b-vectors ``s * sqrt(lambda_mode) e_mode`` (Fig. 6.2: mode 1 at
    -3 .. +3 standard deviations from the mean, the usual ``b_i = +-3 sqrt(lambda_i)``)."""
    sd = np.asarray(standard_deviations, dtype=np.float64)
    if not 1 <= mode <= len(sd):
        raise FourDFaceError(f"mode {mode} of a model with {len(sd)} modes")
    b = np.zeros((len(steps), len(sd)))
    b[:, mode - 1] = np.asarray(steps, dtype=np.float64) * sd[mode - 1]
    return b


def peak_frame(curve: npt.ArrayLike) -> int:
    """Index of a curve's largest deviation from its first value (a smile's peak)."""
    y = np.asarray(curve, dtype=np.float64).ravel()
    return int(np.argmax(np.abs(y - y[0])))


def smile_sign(curve: npt.ArrayLike) -> float:
    """``+1`` or ``-1``: the sign that makes a curve's largest deviation from its first
    value positive (a b-vector's sign is arbitrary; the thesis inverts such curves so the
    smile rises, Figs. 6.6, 6.11)."""
    y = np.asarray(curve, dtype=np.float64).ravel()
    return -1.0 if y[peak_frame(y)] < y[0] else 1.0


# ------------------------------------------------------------------ curve figures
def bvector_figure(
    frames: npt.ArrayLike, values: npt.ArrayLike, *, title: str = "", first_pc: int = 1
) -> Figure:
    """b-vector values per frame (Figs. 6.4, 6.8): one line per column of ``values``
    ``(F, p)`` (PCs ``first_pc`` ..), frame number on the x axis."""
    y = np.asarray(values, dtype=np.float64)
    y = y[:, None] if y.ndim == 1 else y
    fig = Figure(figsize=(6, 3.4))
    ax = fig.subplots()
    for j in range(y.shape[1]):
        ax.plot(frames, y[:, j], ".-", ms=4, lw=1, label=f"PC{first_pc + j}")
    ax.set(xlabel="frame", ylabel="b-vector value", title=title)
    ax.axhline(0.0, color="0.8", lw=0.5, zorder=0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def polynomial_fit_figure(
    pc1: pd.DataFrame, *, degree: int, control_points: int, title: str = ""
) -> Figure:
    """Fig. 6.5: PC 1's b-vectors with the three fits of
    :func:`~fourdface.model.curves.compare_fits` (its rows of ``pc == 1``: columns
    ``frame, bvector, polynomial, bspline, piecewise``)."""
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.plot(pc1["frame"], pc1["bvector"], "k.", ms=4, label="b-vector (PC 1)")
    ax.plot(pc1["frame"], pc1["polynomial"], label=f"polynomial, degree {degree}")
    ax.plot(
        pc1["frame"],
        pc1["bspline"],
        "--",
        label=f"cubic B-spline, {control_points} control points",
    )
    ax.plot(pc1["frame"], pc1["piecewise"], ":", label="onset/apex/offset quadratics")
    ax.set(xlabel="frame", ylabel="b-vector value", title=title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def bspline_curves(curve: npt.ArrayLike, spline: BSpline) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Fig. 6.7's data: a curve ``(F,)`` with its B-spline fit (over the frame domain
    ``[-1, 1]`` of :func:`~fourdface.model.curves.bspline_fit`), and the spline's control
    points at their Greville abscissae (where each coefficient pulls hardest).

    Returns
    -------
    curves : pandas.DataFrame
        ``frame, bvector, bspline``.
    control : pandas.DataFrame
        ``frame`` (fractional), ``control_point``.
    """
    y = np.asarray(curve, dtype=np.float64).ravel()
    m = len(y)
    x = frame_positions(m)
    k, t = spline.k, spline.t
    greville = np.array([t[i + 1 : i + k + 1].mean() for i in range(len(spline.c))])
    to_frame = (greville + 1.0) * (m - 1) / 2.0
    curves = pd.DataFrame({"frame": np.arange(m), "bvector": y, "bspline": spline(x)})
    return curves, pd.DataFrame({"frame": to_frame, "control_point": spline.c})


def bspline_figure(curves: pd.DataFrame, control: pd.DataFrame, *, title: str = "") -> Figure:
    """Fig. 6.7: PC 1's b-vectors, the least-squares cubic B-spline and its control points
    (tables of :func:`bspline_curves`)."""
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.plot(curves["frame"], curves["bvector"], "k.", ms=4, label="b-vector (PC 1)")
    ax.plot(curves["frame"], curves["bspline"], label="cubic B-spline")
    ax.plot(
        control["frame"],
        control["control_point"],
        "s--",
        color="0.6",
        ms=3,
        lw=0.6,
        label=f"{len(control)} control points",
    )
    ax.set(xlabel="frame", ylabel="b-vector value", title=title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def level_curves(
    curve: npt.ArrayLike,
    degree: int,
    *,
    amplitudes: Sequence[float] = (),
    durations: Sequence[float] = (),
) -> pd.DataFrame:
    """The polynomial fit of a b-vector curve at modified amplitudes and durations (6.5.1,
    Figs. 6.6, 6.10, 6.11), with the original fit (level 100) in both.

    Parameters
    ----------
    curve
        ``(F,)`` b-vector values of one PC (no normalisation, as in experiment 2); fitted
        at ``min(degree, F - 1)``.
    degree
        Polynomial degree (config ``exp2.degree``).
    amplitudes, durations
        Levels, % of the original (:func:`~fourdface.model.manipulate.scale_amplitude`,
        start aligned; :func:`~fourdface.model.manipulate.change_duration`).

    Returns
    -------
    pandas.DataFrame
        Tidy ``modification`` (``amplitude``/``duration``), ``level``, ``frame``, ``value``;
        a duration level has ``round(F level / 100)`` frames.
    """
    y = np.asarray(curve, dtype=np.float64).ravel()
    fitted = fit_polynomials(y, min(degree, len(y) - 1), normalise=False)
    rows = []
    for kind, levels, modify in (
        ("amplitude", amplitudes, scale_amplitude),
        ("duration", durations, change_duration),
    ):
        if not levels:
            continue
        for level in sorted({100.0, *map(float, levels)}):
            values = modify(fitted, level).evaluate()[:, 0]
            rows.append(
                pd.DataFrame(
                    {
                        "modification": kind,
                        "level": level,
                        "frame": np.arange(len(values)),
                        "value": values,
                    }
                )
            )
    if not rows:
        raise FourDFaceError("level_curves: no amplitude or duration level")
    return pd.concat(rows, ignore_index=True)


def levels_figure(
    curves: pd.DataFrame,
    *,
    data: npt.ArrayLike | None = None,
    sign: float = 1.0,
    title: str = "",
) -> Figure:
    """Figs. 6.6, 6.10, 6.11: the original polynomial fit (level 100, black) and the
    modified ones (rows of :func:`level_curves` of one modification), optionally with the
    b-vector data, all multiplied by ``sign`` (:func:`smile_sign`)."""
    fig = Figure(figsize=(7, 4))
    ax = fig.subplots()
    if data is not None:
        y = sign * np.asarray(data, dtype=np.float64)
        ax.plot(np.arange(len(y)), y, "k.", ms=3, alpha=0.5, label="b-vector (PC 1)")
    levels = sorted(curves["level"].unique())
    spread = max(abs(level - 100) for level in levels) or 1.0
    colours = colormaps["coolwarm"]
    for level in levels:
        rows = curves[curves["level"] == level]
        original = level == 100
        name = level_name(level, rows["modification"].iloc[0])
        ax.plot(
            rows["frame"],
            sign * rows["value"],
            color="k" if original else colours(0.5 + 0.5 * (level - 100) / spread),
            lw=1.8 if original else 1.2,
            label=f"{name} ({level:g}%)" if not original else "original fit",
        )
    flipped = " (inverted)" if sign < 0 else ""
    ax.set(xlabel="frame", ylabel=f"b-vector value, PC 1{flipped}", title=title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def interaction_curves(
    interactions: pd.DataFrame,
    smiles: pd.DataFrame,
    bvectors: Mapping[tuple[str, str], tuple[npt.ArrayLike, npt.ArrayLike]],
    *,
    n: int = 4,
    pc: int = 1,
) -> pd.DataFrame:
    """Fig. 6.8's data: PC ``pc``'s b-vectors of both smiles of the first ``n`` interactions.

    Parameters
    ----------
    interactions
        Interaction table (``interaction, fc_smile, bc_smile, offset, ...``).
    smiles
        The convo smile table (``smile, dataset, sequence, start, stop, role``).
    bvectors
        ``(dataset, sequence) -> (frames (F,), B (F, k))`` (e.g. the AAM of every convo
        smile frame).

    Returns
    -------
    pandas.DataFrame
        ``interaction, conversation, offset, role (FC/BC), smile, frame`` (of its
        sequence), ``time`` (frames from the frontchannel smile's start: the backchannel's
        start is at its ``offset``), ``value`` and ``centred`` (less the smile's mean: PC 1
        of a model of several subjects is mostly who smiles, 6.4.2 normalises it away). A
        frame that failed registration has no row.
    """
    by_smile = smiles.set_index("smile")
    rows = []
    for pair in interactions.head(n).itertuples(index=False):
        fc_start = int(by_smile.loc[pair.fc_smile, "start"])
        for role, smile in (("FC", pair.fc_smile), ("BC", pair.bc_smile)):
            s = by_smile.loc[smile]
            key = (str(s["dataset"]), str(s["sequence"]))
            if key not in bvectors:
                raise FourDFaceError(f"no b-vectors of {key[0]}/{key[1]} (smile {smile})")
            frames, B = (np.asarray(a) for a in bvectors[key])
            inside = (frames >= s["start"]) & (frames < s["stop"])
            values = B[inside, pc - 1]
            rows.append(
                pd.DataFrame(
                    {
                        "interaction": pair.interaction,
                        "conversation": pair.conversation,
                        "offset": pair.offset,
                        "role": role,
                        "smile": smile,
                        "frame": frames[inside],
                        "time": frames[inside] - fc_start,
                        "value": values,
                        "centred": values - values.mean() if len(values) else values,
                    }
                )
            )
    if not rows:
        raise FourDFaceError("no interaction to draw")
    return pd.concat(rows, ignore_index=True)


def interaction_figure(curves: pd.DataFrame, *, pc: int = 1) -> Figure:
    """Fig. 6.8: one panel per interaction (rows of :func:`interaction_curves`), the
    frontchannel and the backchannel smile's b-vectors, each less its mean, on the
    interaction's timeline."""
    names = list(dict.fromkeys(curves["interaction"]))
    columns = min(2, len(names))
    rows = -(-len(names) // columns)
    fig = Figure(figsize=(4.2 * columns, 2.8 * rows), layout="constrained")
    axes = fig.subplots(rows, columns, squeeze=False)
    for ax in axes.ravel()[len(names) :]:
        ax.axis("off")
    for ax, name in zip(axes.ravel(), names, strict=False):
        for role, colour in (("FC", "tab:blue"), ("BC", "tab:red")):
            part = curves[(curves["interaction"] == name) & (curves["role"] == role)]
            label = f"{role} {part['smile'].iloc[0]}" if len(part) else role
            ax.plot(part["time"], part["centred"], ".-", color=colour, ms=3, lw=1, label=label)
        first = curves[curves["interaction"] == name].iloc[0]
        ax.set_title(f"{first['conversation']}, offset {first['offset']} frames", fontsize=8)
        ax.set_xlabel("frames from the frontchannel smile's start", fontsize=8)
        ax.set_ylabel(f"PC {pc} b-vector less its mean", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7)
    return fig
