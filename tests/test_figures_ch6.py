"""Thesis chapter 6 figures (fourdface.figures.ch6, fourdface.stages.figures_ch6) on a small
AAM of a bump that rises and falls (a neutral-peak-neutral "smile") made here."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure

from fourdface.errors import FourDFaceError
from fourdface.figures.ch6 import (
    bspline_curves,
    image_panels,
    interaction_curves,
    interaction_figure,
    level_curves,
    level_name,
    levels_figure,
    mode_b_vectors,
    peak_frame,
    render_meshes,
    smile_sign,
)
from fourdface.io.aam import write_aam
from fourdface.io.bvectors import write_bvectors
from fourdface.io.manifest import frame_name
from fourdface.model.aam import AAM, ArrayFrames
from fourdface.model.curves import bspline_fit
from fourdface.stages import figures_ch6

BACKGROUND = (40, 40, 40)


def grid_mesh(n: int = 10):
    """A square patch (mm) with one uv per vertex."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + 1, a + n], 1), np.stack([a + 1, a + n + 1, a + n], 1)])
    return uv, faces


def smile_frames(n_frames: int = 24, n: int = 10, side: int = 16):
    """Shapes and textures of a bump whose height and redness follow a smile's curve."""
    uv, faces = grid_mesh(n)
    t = np.linspace(0.0, 1.0, n_frames)
    intensity = np.sin(np.pi * np.clip((t - 0.2) / 0.6, 0, 1)) ** 2  # neutral-peak-neutral
    rng = np.random.default_rng(0)
    bump = np.exp(-((uv[:, 0] - 0.5) ** 2 + (uv[:, 1] - 0.3) ** 2) * 10)
    shapes = np.zeros((n_frames, len(uv), 3))
    shapes[..., 0] = uv[:, 0] * 100 - 50
    shapes[..., 1] = uv[:, 1] * 120 - 60
    shapes[..., 2] = 15.0 * intensity[:, None] * bump + rng.normal(0, 0.05, (n_frames, len(uv)))
    maps = np.full((n_frames, side, side, 3), 120.0)
    maps[:, side // 2 :, :, 0] += 80.0 * intensity[:, None, None]
    maps += rng.normal(0, 1.0, maps.shape)
    return shapes, np.clip(maps, 0, 255).astype(np.uint8), uv, faces, intensity


@pytest.fixture(scope="module")
def smile(tmp_path_factory):
    """The AAM, its b-vectors CSV and a registered chunk folder of the smile."""
    shapes, maps, uv, faces, intensity = smile_frames()
    model, b = AAM.build(ArrayFrames(shapes, maps), energy=0.99, faces=faces, uv=uv)
    root = tmp_path_factory.mktemp("smile")
    model_path = write_aam(root / "aam.npz", model)
    frames = np.arange(len(shapes))
    bvectors = write_bvectors(root / "bvectors.csv", {("psych", "s01"): (frames, b)})
    chunk = root / "register" / "psych" / "s01" / "0000"
    chunk.mkdir(parents=True)
    for f in frames:
        np.savez(chunk / f"{frame_name(f)}.npz", vertices=shapes[f].astype(np.float32))
        cv2.imwrite(str(chunk / f"{frame_name(f)}.png"), maps[f][..., ::-1])
    pd.DataFrame({"frame": frames, "ok": True}).to_csv(chunk / "qc.csv", index=False)
    return {
        "model": model_path,
        "bvectors": bvectors,
        "chunk": chunk,
        "b": b,
        "intensity": intensity,
        "aam": model,
    }


def covered(image: np.ndarray) -> np.ndarray:
    return ~np.all(image == BACKGROUND, axis=-1)


# ------------------------------------------------------------------ drawing functions
def test_mode_b_vectors_step_one_mode_by_its_standard_deviation():
    b = mode_b_vectors([2.0, 0.5, 0.1], mode=2, steps=[-3, 0, 3])
    assert np.allclose(b, [[0, -1.5, 0], [0, 0, 0], [0, 1.5, 0]])
    with pytest.raises(FourDFaceError, match="mode 4"):
        mode_b_vectors([1.0, 1.0], mode=4)


def test_peak_and_sign_of_a_falling_smile():
    curve = 1.0 - np.sin(np.linspace(0, np.pi, 21)) * 3.0  # falls to its peak at frame 10
    assert peak_frame(curve) == 10
    assert smile_sign(curve) == -1.0 and smile_sign(-curve) == 1.0


def test_level_names_are_the_thesis_words():
    assert [level_name(x) for x in (30, 70, 100, 130, 170)] == [
        "70% decreased",
        "30% decreased",
        "original",
        "30% increased",
        "70% increased",
    ]
    assert level_name(70, "duration") == "30% shorter"


def test_amplitude_levels_scale_the_fit_with_the_start_aligned():
    curve = np.sin(np.linspace(0, np.pi, 30)) ** 2 * 4.0 + 1.0
    table = level_curves(curve, 6, amplitudes=[30, 170])
    assert sorted(table["level"].unique()) == [30, 100, 170]
    by = {lv: g["value"].to_numpy() for lv, g in table.groupby("level")}
    assert np.allclose(by[100], curve, atol=0.05)  # the fit follows the smooth curve
    for level in (30, 170):
        assert by[level][0] == pytest.approx(by[100][0])  # start aligned
        assert np.allclose(by[level] - by[level][0], level / 100 * (by[100] - by[100][0]))


def test_duration_levels_resample_the_same_curve():
    curve = np.sin(np.linspace(0, np.pi, 30)) ** 2
    table = level_curves(curve, 6, durations=[50, 200])
    lengths = table.groupby("level")["frame"].count().to_dict()
    assert lengths == {50: 15, 100: 30, 200: 60}
    by = {lv: g["value"].to_numpy() for lv, g in table.groupby("level")}
    assert by[50].max() == pytest.approx(by[200].max(), abs=0.01)  # same peak, other speed
    assert by[200][0] == pytest.approx(by[100][0]) and by[200][-1] == pytest.approx(by[100][-1])
    with pytest.raises(FourDFaceError, match="no amplitude or duration"):
        level_curves(curve, 6)


def test_levels_figure_draws_one_line_per_level_and_inverts_on_request():
    curve = -(np.sin(np.linspace(0, np.pi, 20)) ** 2)
    table = level_curves(curve, 5, amplitudes=[30, 70, 130, 170])
    fig = levels_figure(table, data=curve, sign=smile_sign(curve))
    ax = fig.axes[0]
    assert len(ax.lines) == 1 + 5
    assert "inverted" in ax.get_ylabel()
    peaks = [line.get_ydata().max() for line in ax.lines[1:]]  # levels 30 .. 170
    assert np.allclose(peaks, [0.3, 0.7, 1.0, 1.3, 1.7], atol=0.05)  # the falling smile rises


def test_bspline_control_points_lie_along_the_curve():
    curve = np.sin(np.linspace(0, np.pi, 40)) ** 2
    (spline,) = bspline_fit(curve[:, None], 12)
    curves, control = bspline_curves(curve, spline)
    assert len(control) == 12
    assert control["frame"].iloc[0] == 0 and control["frame"].iloc[-1] == pytest.approx(39)
    assert np.abs(curves["bspline"] - curves["bvector"]).max() < 0.01
    near = np.interp(control["frame"], curves["frame"], curves["bvector"])
    assert np.abs(control["control_point"] - near).max() < 0.1


def test_interaction_curves_put_the_backchannel_at_its_offset():
    smiles = pd.DataFrame(
        {
            "smile": ["f1", "b1"],
            "dataset": "convo",
            "sequence": ["c1", "c2"],
            "start": [10, 14],
            "stop": [20, 22],
            "role": ["FC", "BC"],
        }
    )
    pairs = pd.DataFrame(
        {
            "interaction": ["f1__b1"],
            "conversation": ["c"],
            "fc_smile": ["f1"],
            "bc_smile": ["b1"],
            "offset": [4],
        }
    )
    frames = np.arange(30)
    B = np.stack([frames * 1.0, -frames * 1.0], axis=1)
    bvectors = {("convo", "c1"): (frames, B), ("convo", "c2"): (frames, B * 2)}
    table = interaction_curves(pairs, smiles, bvectors)
    fc, bc = (table[table["role"] == r] for r in ("FC", "BC"))
    assert list(fc["time"]) == list(range(10)) and list(bc["time"]) == list(range(4, 12))
    assert list(bc["value"]) == [2.0 * f for f in range(14, 22)]
    assert np.allclose(bc["centred"], np.arange(14, 22) * 2.0 - 35.0)
    fig = interaction_figure(table)
    assert len(fig.axes) == 1 and len(fig.axes[0].lines) == 2
    with pytest.raises(FourDFaceError, match="no b-vectors of convo/c2"):
        interaction_curves(pairs, smiles, {("convo", "c1"): (frames, B)})


def test_render_meshes_share_one_camera(smile):
    aam = smile["aam"]
    vertices, maps = aam.unproject(mode_b_vectors(aam.standard_deviations, 1, [0, 0]))
    big = vertices.copy()
    big[1] *= 1.5
    images = render_meshes(aam.faces, aam.uv, aam.valid, big, maps, size=(64, 64))
    assert images.shape == (2, 64, 64, 3)
    assert covered(images[1]).sum() > 1.8 * covered(images[0]).sum()
    fig = image_panels(list(images), ["a", "b"], title="t")
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    with pytest.raises(FourDFaceError, match="2 images but 1 labels"):
        image_panels(list(images), ["a"])


# --------------------------------------------------------------------- entry points
def test_fig6_2_mode_is_symmetric_about_the_mean(smile, tmp_path):
    table = figures_ch6.fig6_2_mode(smile["model"], tmp_path / "f.png", tmp_path / "f.csv")
    assert (tmp_path / "f.png").stat().st_size > 0
    assert list(pd.read_csv(tmp_path / "f.csv")["sd"]) == list(range(-3, 4))
    d = table["vertex_mm"].to_numpy()
    assert d[3] == 0.0 and np.allclose(d, d[::-1], rtol=1e-3) and d[0] > d[1] > d[2] > 0


def test_fig6_1_unprojection_of_a_training_frame_is_close(smile, tmp_path):
    table = figures_ch6.fig6_1_unprojection(
        smile["model"], smile["bvectors"], [smile["chunk"]], tmp_path / "f.png", tmp_path / "f.csv"
    )
    row = table.iloc[0]
    assert row["frame"] == peak_frame(smile["b"][:, 0])
    assert abs(row["frame"] - 11.5) <= 2  # the bump's peak
    assert row["vertex_mm"] < 0.5 and row["texture_rms"] < 5


def test_fig6_3_mean_and_its_mode_shares(smile, tmp_path):
    table = figures_ch6.fig6_3_mean(smile["model"], tmp_path / "f.png", tmp_path / "f.csv")
    assert table["cumulative"].iloc[-1] >= 0.99 - 1e-9 and (np.diff(table["variance"]) <= 0).all()


def test_curve_figures_write_their_data(smile, tmp_path):
    b = smile["b"]
    out = {n: (tmp_path / f"{n}.png", tmp_path / f"{n}.csv") for n in ("4", "6", "7", "10", "11")}
    t4 = figures_ch6.fig6_4_bvectors(smile["bvectors"], *out["4"])
    assert np.allclose(t4["b1"], b[:, 0], rtol=1e-6)
    t6 = figures_ch6.fig6_6_modified_fit(smile["bvectors"], *out["6"], degree=14)
    assert sorted(t6["level"].unique()) == [30, 100, 170]
    t7 = figures_ch6.fig6_7_bspline(smile["bvectors"], *out["7"], control_points=30)
    assert (t7["kind"] == "control_point").sum() == len(b) // 3  # 24 frames: 8, not 30
    t10 = figures_ch6.fig6_10_durations(smile["bvectors"], *out["10"], degree=14, levels=[70])
    assert t10.groupby("level")["frame"].count().to_dict() == {70: 17, 100: 24}
    t11 = figures_ch6.fig6_11_amplitudes(smile["bvectors"], *out["11"], degree=14, levels=[30, 170])
    assert set(t11["modification"]) == {"amplitude"}
    for png, csv in out.values():
        assert png.stat().st_size > 0 and len(pd.read_csv(csv)) > 0


def test_fig6_5_writes_the_fits_and_their_errors(smile, tmp_path):
    errors = figures_ch6.fig6_5_polynomial_fit(
        smile["bvectors"],
        tmp_path / "f.png",
        tmp_path / "f.csv",
        tmp_path / "e.csv",
        degree=14,
        n_pcs=2,
        control_points=30,
    )
    assert set(errors["fit"]) == {"polynomial", "bspline", "piecewise"}
    assert set(pd.read_csv(tmp_path / "f.csv")["pc"]) == {1, 2}


def test_fig6_12_peak_frames_grow_with_the_amplitude(smile, tmp_path):
    table = figures_ch6.fig6_12_peak_frames(
        smile["model"],
        smile["bvectors"],
        tmp_path / "f.png",
        tmp_path / "f.csv",
        degree=14,
        n_pcs=1,
        levels=[30, 70, 130, 170],
    )
    assert list(table["level"]) == [30, 70, 100, 130, 170]
    assert table["frame"].nunique() == 1  # the same peak frame at every level
    d = table["vertex_mm"].to_numpy()
    assert d[2] == 0.0 and d[0] > d[1] > 0 and d[4] > d[3] > 0
