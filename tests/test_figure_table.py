"""The figure table: every thesis figure once, with a caption, a kind and a drawing
function that takes what its job plans."""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path

from fourdface import figure_table
from fourdface.config import TrackSettings, load_settings
from fourdface.figure_table import BY_NAME, FIGURES, KINDS, FigurePlan
from fourdface.io.manifest import Manifest, Sequence
from fourdface.stages.figures_ch4 import entry_point
from fourdface.supports import data_support
from fourdface.synth import plan_manifest

REPORT = Path(__file__).parents[1] / "workflow" / "report"


def _function(name: str):
    figure = BY_NAME[name]
    module = importlib.import_module(f"fourdface.stages.figures_ch{name[3]}")
    if name.startswith("fig4_"):
        return entry_point(figure.entry_point)
    return getattr(module, figure.entry_point)


def test_every_figure_once_with_its_caption_and_kind() -> None:
    assert len(BY_NAME) == len(FIGURES)
    assert {f.kind for f in FIGURES} <= set(KINDS)
    for figure in FIGURES:
        assert (REPORT / f"{figure.name}.rst").is_file(), figure.name
    assert figure_table.names("", synthetic=False) == [
        f.name
        for f in FIGURES
        if f.name not in ("fig3_12_synthetic_smiles", "fig5_17_tracked_smile")
    ]


def test_each_job_plans_what_its_drawing_function_takes() -> None:
    settings = load_settings(preset="tiny")
    manifest = plan_manifest(settings.synth)
    support = data_support(manifest)
    plan = FigurePlan(
        manifest,
        support.used_manifest(manifest),
        support,
        settings,
        Path("data"),
        Path("work"),
        Path("results"),
        annotation=lambda s: Path("ann") / f"{s.sequence}.csv",
        landmarks=lambda s: Path("lm") / f"{s.sequence}.csv",
        mask_frame={"clean": "c", "qc": "q", "annotation": "a"},
    )
    for name in figure_table.names("thesis_figure"):
        job = plan.job(name)
        taken = set(inspect.signature(_function(name)).parameters)
        # a job may plan inputs the function does not read (they order the job graph)
        assert set(job.params) <= taken, name
        assert {"png", "csv"} <= taken, name
    assert plan.job("fig5_14_n_ring_neighbourhood").params["track"] == settings.track
    assert isinstance(settings.track, TrackSettings)
    assert plan.job("fig7_3_psych_ratings").params == {"dataset": "psych", "panel": "levels"}


def test_chapter5_plans_every_figure_from_the_manifest() -> None:
    def seq(subject: str, k: int, n: int, annotated: int = 0) -> Sequence:
        name = f"{subject}_{k:02d}"
        return Sequence("psych", name, subject, n, f"psych/{name}", annotated)

    manifest = Manifest(
        fps=10,
        subjects=["A", "B"],
        sequences=[seq("A", 1, 30), seq("A", 2, 130, annotated=120), seq("B", 1, 21)],
    )
    plan = figure_table._chapter5(
        manifest, "w", 100, "B", lambda s: Path("ann") / f"{s.sequence}.csv", TrackSettings()
    )
    assert len(plan) == 11
    # the mask subject (B) is the reference; the other subject (A) is registered to it
    assert plan["fig5_3_tracked_frames"].input["clean_qc"] == "w/clean/psych/B_01/qc.csv"
    assert plan["fig5_18_annotated_registered"].params["subjects"] == ["B", "A"]
    assert plan["fig5_20_snapping_cases"].input["annotation"] == "ann/A_01.csv"
    other = plan["fig5_23_other_subject"]
    assert other.params["frames"] == [0, 64]  # beginning, middle
    assert other.input["registered"] == [
        "w/register/psych/A_01/0000",
        "w/register/psych/A_02/0000",
    ]
    assert other.input["tracks"] == ["w/track/psych/A_01.csv", "w/track/psych/A_02.csv"]
    assert len(other.input["clean_chunks"]) == 3  # 30 frames: 1 chunk, 130: 2
    assert plan["fig5_18_annotated_registered"].input["registered"][1] == (
        "w/register/psych/A_01/0000"
    )
