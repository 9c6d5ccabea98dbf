"""The drawing functions of chapters 3 and 7 and the contact sheet, on small data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.experiments.study import stimulus_design
from fourdface.figures.ch3 import apex_frame, smile_pair
from fourdface.figures.ch7 import (
    SIMULATED_NOTE,
    coupled_row_labels,
    coupled_vectors_figure,
    group_levels_figure,
    registration_mask_figure,
    trial_page_figure,
    trial_questions,
)
from fourdface.figures.sheet import figure_label, figure_number, thesis_order, thumbnail
from fourdface.io.texture import read_texture, write_texture
from fourdface.model.coupled import CoupledLayout
from fourdface.render.video import write_video
from fourdface.stages.figures import contact_sheet
from fourdface.stages.figures_ch7 import (
    experiment2_ratings,
    fig7_ratings,
    simulated_ratings,
    study_trial,
    video_peak_frame,
)


def test_figure_numbers_and_thesis_order() -> None:
    assert figure_number("results/figures/fig7_11_14_predicted_curves.png") == (7, 11, 14)
    assert figure_number("fig4_2_texture_seams.png") == (4, 2, 2)
    assert figure_label("fig7_11_14_predicted_curves.png") == "7.11-7.14"
    assert figure_label("fig3_12_synthetic_smiles.png") == "3.12"
    names = ["fig7_10_a.png", "fig4_20_b.png", "fig7_2_c.png", "fig3_12_d.png", "fig4_5_e.png"]
    assert [p.name for p in thesis_order(names)] == [
        "fig3_12_d.png",
        "fig4_5_e.png",
        "fig4_20_b.png",
        "fig7_2_c.png",
        "fig7_10_a.png",
    ]
    with pytest.raises(ValueError, match="figC_N"):
        figure_number("contact_sheet.png")


def test_thumbnail_fits_the_box_and_keeps_the_aspect() -> None:
    image = np.zeros((400, 1000, 3), dtype=np.uint8)
    small = thumbnail(image, (200, 200))
    assert small.shape == (80, 200, 3)
    tiny = np.zeros((10, 20, 3), dtype=np.uint8)
    assert thumbnail(tiny, (200, 200)) is tiny


def test_contact_sheet_lists_every_figure_in_thesis_order(tmp_path) -> None:
    paths = []
    for name, colour in (("fig7_1_a", 200), ("fig3_12_b", 50), ("fig7_11_14_c", 120)):
        image = np.full((300, 500, 3), colour, dtype=np.uint8)
        paths.append(write_texture(tmp_path / f"{name}.png", image))
    table = contact_sheet(paths, tmp_path / "sheet.png", tmp_path / "sheet.csv")
    assert table["figure"].tolist() == ["3.12", "7.1", "7.11-7.14"]
    assert table["width"].tolist() == [500, 500, 500]
    assert pd.read_csv(tmp_path / "sheet.csv")["file"].tolist() == [
        "fig3_12_b.png",
        "fig7_1_a.png",
        "fig7_11_14_c.png",
    ]
    sheet = read_texture(tmp_path / "sheet.png")
    # three grey levels of the thumbnails are on the sheet
    for colour in (50, 120, 200):
        assert (np.abs(sheet.astype(int) - colour).max(axis=2) == 0).sum() > 1000


def test_coupled_row_labels_cover_every_row_once() -> None:
    layout = CoupledLayout(n_pcs=3, pc_length=12, n_coefficients=8)
    blocks = coupled_row_labels(layout)
    assert [b[0] for b in blocks] == [
        "FC PC 1",
        "FC PC 2",
        "FC PC 3",
        "Offset",
        "BC PC 1",
        "BC PC 2",
        "BC PC 3",
    ]
    covered = np.concatenate([np.arange(a, b) for _, a, b in blocks])
    assert np.array_equal(np.sort(covered), np.arange(layout.n_rows))
    one_sided = CoupledLayout(n_pcs=2, pc_length=5, n_coefficients=3, two_sided=False)
    assert [b[0] for b in coupled_row_labels(one_sided)] == ["PC 1", "PC 2"]


def test_coupled_vectors_figure_blanks_the_imputed_block() -> None:
    layout = CoupledLayout(n_pcs=2, pc_length=4, n_coefficients=3)
    rng = np.random.default_rng(0)
    vectors = rng.normal(size=(5, layout.n_rows))
    fig = coupled_vectors_figure(
        vectors, layout, [f"i{j}" for j in range(5)], (1, "BC", 2), np.zeros(3)
    )
    heat = fig.axes[0].images[0].get_array()
    block = layout.side_slice("BC").start + layout.pc_length
    assert heat.mask[block : block + layout.pc_length, 1].all()
    assert heat.mask.sum() == layout.pc_length
    assert heat.shape == (layout.n_rows, 5)


def test_trial_page_and_mask_figures_draw_their_panels() -> None:
    frame = np.zeros((64, 48, 3), dtype=np.uint8)
    page = trial_page_figure(
        [(frame, "original"), (frame, "predicted")], trial_questions(2), "Group 1", "Rate it."
    )
    texts = [t.get_text() for ax in page.axes for t in ax.texts]
    assert "(4)\nHighly realistic" in texts and "Group 1" in texts
    assert sum(len(ax.images) for ax in page.axes) == 2
    uv = np.array([[0, 0], [1, 0], [0, 1]], dtype=float)
    px = np.zeros((28, 2))
    fig = registration_mask_figure(
        [(frame, px, "front")], uv, np.array([[0, 1, 2]]), np.full((28, 2), 0.5)
    )
    assert len(fig.axes) == 2


def test_video_peak_frame_is_the_frame_farthest_from_the_first(tmp_path) -> None:
    levels = [0, 40, 90, 200, 60]
    frames = [np.full((16, 16, 3), v, dtype=np.uint8) for v in levels]
    write_video(tmp_path / "v.mp4", frames, fps=10)
    index, image = video_peak_frame(tmp_path / "v.mp4")
    assert index == 3
    assert abs(int(image.mean()) - 200) < 10


def test_synthetic_smile_choices() -> None:
    frames = pd.DataFrame({"frame": [0, 1, 2, 3], "au12": [0.0, 0.4, 0.9, 0.2]})
    assert apex_frame(frames) == 2
    labels = pd.DataFrame(
        {
            "subject": ["A"] * 4,
            "sequence": ["a1", "a2", "a3", "a4"],
            "validated": [True, True, True, False],
            "duchenne": [True, True, False, False],
            "open_mouth": [True, False, False, False],
        }
    )
    assert smile_pair(labels, "A") == ("a2", "a3")
    with pytest.raises(CaptureFormatError, match="non-Duchenne"):
        smile_pair(labels[labels["duchenne"]], "A")


def _simulated_ratings(tmp_path):
    units = pd.DataFrame(
        {
            "smile": [f"s{i}" for i in range(8)],
            "subject": list("AABBCCDD"),
            "smile_type": ["D", "ND"] * 4,
        }
    )
    design = pd.concat(
        [
            stimulus_design(
                units, dataset="psych", n_groups=4, amplitudes=[30, 70, 100, 130, 170], seed=1
            ),
            stimulus_design(
                units, dataset="convo", n_groups=2, amplitudes=[30, 70, 100, 130, 170], seed=2
            ),
        ]
    )
    design.to_csv(tmp_path / "design.csv", index=False)
    return simulated_ratings(tmp_path / "design.csv", 3, tmp_path / "ratings.csv")


def test_experiment2_ratings_per_group_details_bound_the_means(tmp_path) -> None:
    ratings = _simulated_ratings(tmp_path)
    assert ratings["participant"].str.startswith("SIMULATED-").all()
    levels, groups, details = experiment2_ratings(ratings, "psych", "expression")
    assert set(levels["level"]) == {"30", "70", "100", "130", "170", "anova"}
    assert set(details["group"]) == {1, 2, 3, 4}
    assert (details["min"] <= details["mean"]).all() and (details["mean"] <= details["max"]).all()
    # the group means are the same numbers by both routes
    merged = groups.merge(details, on=["group", "level"], suffixes=("_g", "_d"))
    assert np.allclose(merged["mean_g"], merged["mean_d"])
    with pytest.raises(FourDFaceError, match="no experiment 2 similarity"):
        experiment2_ratings(ratings, "psych", "similarity")


def test_ratings_figures_are_stamped_simulated(tmp_path) -> None:
    _simulated_ratings(tmp_path)
    outputs = {
        key: (tmp_path / f"{key}.png", tmp_path / f"{key}.csv")
        for key in ("levels", "groups_image", "details_expression")
    }
    written = fig7_ratings(tmp_path / "ratings.csv", "psych", outputs)
    assert set(written) == set(outputs)
    for png, csv in outputs.values():
        assert png.is_file() and pd.read_csv(csv)["simulated"].all()
    levels = written["levels"]
    assert set(levels["question"]) == {"expression", "image"}
    fig = group_levels_figure(written["groups_image"], "image", simulated=True)
    assert SIMULATED_NOTE in [t.get_text() for t in fig.texts]


def test_study_trial_is_the_first_of_group_1_or_the_named_stimulus(tmp_path) -> None:
    _simulated_ratings(tmp_path)
    design = pd.read_csv(tmp_path / "design.csv", dtype={"level": str})
    trial = study_trial(design, "convo", 2, level="130")
    assert (trial["dataset"], trial["group"], trial["level"]) == ("convo", 1, "130")
    first = design[
        (design["dataset"] == "convo") & (design["group"] == 1) & (design["level"] == "130")
    ]["position"].min()
    assert (
        trial["stimulus"]
        == design.set_index(["dataset", "group", "position"]).loc[("convo", 1, first), "stimulus"]
    )
    named = study_trial(design, "psych", 2, stimulus="psych_s3_e2_70")
    assert named["smile"] == "s3" and 1 <= named["position"] <= named["n_trials"]
    predicted = study_trial(design, "psych", 4)
    assert predicted["stimulus"].endswith("_e4") and predicted["video"].endswith("_e4.mp4")
    with pytest.raises(FourDFaceError, match="no trial"):
        study_trial(design, "psych", 2, level="55")
