"""The thesis figures the workflow draws, as one table: per figure its file, the kind of
job that draws it, its report category and resources, and the plan of its inputs and
params from the manifest.

``workflow/rules/figures.smk`` has one wildcard rule per kind of job (:data:`KINDS`), its
``{figure}`` the figure's name (``figC_N_<slug>``, the stem of
``results/figures/<name>.png`` and ``.csv``, :data:`fourdface.layout.FIGURE`); each rule
takes the figure's inputs, params, resources and report category from this table
(:class:`FigurePlan`). A figure's report caption is ``workflow/report/<name>.rst``.

Usage::

    plan = FigurePlan(manifest, used, support, settings, data, work, results, ...)
    plan.job("fig5_3_tracked_frames").input     # {"clean_qc": ..., "registered": [...]}
    names("thesis_figure")                      # the figures rule thesis_figure draws
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fourdface import layout
from fourdface.config import Settings, TrackSettings
from fourdface.io.manifest import Manifest, chunks
from fourdface.io.manifest import Sequence as ManifestSequence
from fourdface.supports import DataSupport

PathLike = str | Path

KINDS: dict[str, str] = {
    "thesis_figure": "a function of fourdface.stages.figures_chC (scripts/thesis_figure.py)",
    "study_trial": "a trial of the web study as a rater sees it (scripts/fig7_study_trial.py)",
    "ratings": "experiment 2's ratings, from the simulated ratings (scripts/fig7_ratings.py)",
    "figure_script": "a script of its own, workflow/scripts/<name>.py (Figs. 3.12, 4.20)",
    "polynomial_fit": "Fig. 6.5, with its fit errors beside its data",
    "experiment4": "Figs. 7.11-7.14, written by rule experiment4 with its table",
}
"""The kinds of figure job, by the rule that draws them."""


@dataclass(frozen=True)
class Figure:
    """One thesis figure: ``name`` (``figC_N_<slug>``), the ``kind`` of job that draws
    it (:data:`KINDS`), its report ``category`` and ``subcategory``, its job's
    ``mem_mb`` and ``runtime`` (minutes); ``synthetic``: drawn on synthetic data only
    (it needs the ground truth); ``function``: the entry point of a ``thesis_figure``
    (:func:`fourdface.stages.figures.draw_figure`) where it is not ``name``."""

    name: str
    kind: str = "thesis_figure"
    category: str = "Figures"
    subcategory: str | None = None
    mem_mb: int = 2000
    runtime: int = 10
    synthetic: bool = False
    function: str = ""

    @property
    def entry_point(self) -> str:
        """The name :func:`fourdface.stages.figures.draw_figure` draws it by."""
        return self.function or self.name


def _ch6(name: str, mem_mb: int = 1000, function: str = "") -> Figure:
    return Figure(name, subcategory="Chapter 6", mem_mb=mem_mb, runtime=5, function=function)


def _ch7(name: str, kind: str, category: str) -> Figure:
    return Figure(name, kind, category, mem_mb=1000, runtime=5)


_RATINGS = "Experiment 2 (simulated ratings)"

FIGURES: tuple[Figure, ...] = (
    Figure(
        "fig3_12_synthetic_smiles",
        "figure_script",
        "Synthetic data",
        mem_mb=1000,
        runtime=5,
        synthetic=True,
    ),
    Figure(
        "fig4_20_unified_texture_map", "figure_script", "Pre-processing", mem_mb=1000, runtime=5
    ),
    Figure("fig4_2_texture_seams"),
    Figure("fig4_5_atlas_layouts"),
    Figure("fig4_6_duplicate_vertices"),
    Figure("fig4_7_atlas_and_utm"),
    Figure("fig4_10_non_manifold_edge"),
    Figure("fig4_11_non_manifold_vertex"),
    Figure("fig4_14_regular_holes"),
    Figure("fig4_15_holes_with_faces"),
    Figure("fig4_16_pinched_holes"),
    Figure("fig4_19_scaled_uv"),
    Figure("fig4_25_flattening_failure"),
    Figure("fig5_3_tracked_frames"),
    Figure("fig5_7_triangulated_uv"),
    Figure("fig5_8_tracked_mesh"),
    Figure("fig5_14_n_ring_neighbourhood"),
    Figure("fig5_15_descriptor"),
    Figure("fig5_16_local_search"),
    Figure("fig5_17_tracked_smile", category="Tracking", runtime=30, synthetic=True),
    Figure("fig5_18_annotated_registered"),
    Figure("fig5_19_textured_wireframe"),
    Figure("fig5_20_snapping_cases"),
    Figure("fig5_21_registered_frames", category="Registration"),
    Figure("fig5_22_reference_subject", function="fig5_22_subject_frames"),
    Figure("fig5_23_other_subject", function="fig5_22_subject_frames"),
    _ch6("fig6_1_unprojection", 2000),
    _ch6("fig6_2_mode1", 2000, "fig6_2_mode"),
    _ch6("fig6_3_aam_mean", 2000, "fig6_3_mean"),
    _ch6("fig6_4_smile_bvectors", function="fig6_4_bvectors"),
    Figure("fig6_5_polynomial_fit", "polynomial_fit", "Modelling", mem_mb=1000, runtime=5),
    _ch6("fig6_6_modified_fit"),
    _ch6("fig6_7_bspline_fit", function="fig6_7_bspline"),
    _ch6("fig6_8_interaction_bvectors", function="fig6_8_interactions"),
    _ch6("fig6_10_duration_levels", function="fig6_10_durations"),
    _ch6("fig6_11_amplitude_levels", function="fig6_11_amplitudes"),
    _ch6("fig6_12_peak_frames", 2000),
    _ch7("fig7_1_registration_mask", "thesis_figure", "Experiments"),
    _ch7("fig7_2_psych_modified_trial", "study_trial", "Experiment 2"),
    _ch7("fig7_3_psych_ratings", "ratings", _RATINGS),
    _ch7("fig7_4_expression_per_group", "ratings", _RATINGS),
    _ch7("fig7_5_expression_details", "ratings", _RATINGS),
    _ch7("fig7_6_image_per_group", "ratings", _RATINGS),
    _ch7("fig7_7_image_details", "ratings", _RATINGS),
    _ch7("fig7_8_convo_modified_trial", "study_trial", "Experiment 2"),
    _ch7("fig7_9_convo_ratings", "ratings", _RATINGS),
    _ch7("fig7_10_coupled_vectors", "thesis_figure", "Experiment 3"),
    _ch7("fig7_11_14_predicted_curves", "experiment4", "Experiments"),
    _ch7("fig7_15_psych_predicted_trial", "study_trial", "Experiment 4"),
    _ch7("fig7_16_convo_predicted_trial", "study_trial", "Experiment 4"),
)
"""Every thesis figure the workflow draws, in the order of the thesis's chapters (the
contact sheet sorts them by number)."""

BY_NAME: dict[str, Figure] = {f.name: f for f in FIGURES}

RATINGS_PANELS: dict[str, tuple[str, str]] = {
    "fig7_3_psych_ratings": ("psych", "levels"),
    "fig7_4_expression_per_group": ("psych", "groups_expression"),
    "fig7_5_expression_details": ("psych", "details_expression"),
    "fig7_6_image_per_group": ("psych", "groups_image"),
    "fig7_7_image_details": ("psych", "details_image"),
    "fig7_9_convo_ratings": ("convo", "levels"),
}
"""Per ratings figure: its data set and its panel of
:func:`fourdface.stages.figures_ch7.fig7_ratings`."""

REPORT_CAPTIONS = Path("report")
"""Where the figures' captions are, relative to ``workflow/``: ``<name>.rst``."""

SUBJECT_STAGES = (0.0, 0.5, 1.0, 0.25)
"""Where in each sequence Figs. 5.22-5.23 take their frame (share of its frames):
beginning, middle, end, ..."""

LANDMARK = "lip_corner_r"
"""The landmark of Figs. 5.14-5.16."""


def pattern(kind: str, synthetic: bool = True) -> str:
    """The ``{figure}`` wildcard's pattern of one kind's rule: its figures' names."""
    return "|".join(names(kind, synthetic))


def category(wildcards: Any) -> str:
    """The report category of the job's ``{figure}``."""
    return BY_NAME[wildcards.figure].category


def subcategory(wildcards: Any) -> str | None:
    """The report subcategory of the job's ``{figure}`` (None: none)."""
    return BY_NAME[wildcards.figure].subcategory


def mem_mb(wildcards: Any) -> int:
    """The memory of the job of ``{figure}``, MB."""
    return BY_NAME[wildcards.figure].mem_mb


def runtime(wildcards: Any) -> int:
    """The run time of the job of ``{figure}``, minutes."""
    return BY_NAME[wildcards.figure].runtime


def entry_point(wildcards: Any) -> str:
    """The entry point that draws the job's ``{figure}`` (:attr:`Figure.entry_point`)."""
    return BY_NAME[wildcards.figure].entry_point


def names(kind: str, synthetic: bool = True) -> list[str]:
    """The figures of one kind (all kinds: ``""``), those needing the synthetic truth
    only where ``synthetic``."""
    return [
        f.name for f in FIGURES if (not kind or f.kind == kind) and (synthetic or not f.synthetic)
    ]


def caption(name: str) -> str:
    """A figure's report caption, relative to ``workflow/rules/``."""
    return str(Path("..") / REPORT_CAPTIONS / f"{name}.rst")


@dataclass(frozen=True)
class FigureJob:
    """A figure job's named inputs (a path or list of paths each) and params."""

    input: dict[str, Any] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class FigurePlan:
    """The inputs and params of every figure job, planned from the manifest.

    ``manifest`` plans the job graph; ``used`` holds the sequences of the data sets used
    (:meth:`fourdface.supports.DataSupport.used_manifest`); ``annotation`` is a
    sequence's annotated-frame file and ``landmarks`` the landmarks it is registered with
    (``workflow/rules/common.smk``); ``mask_frame`` the registration mask's inputs
    (its frame's clean chunk ``clean``, the cleaning QC ``qc``, its ``annotation``).
    """

    manifest: Manifest
    used: Manifest
    support: DataSupport
    settings: Settings
    data: Path
    work: Path
    results: Path
    annotation: Callable[[ManifestSequence], PathLike]
    landmarks: Callable[[ManifestSequence], PathLike]
    mask_frame: Mapping[str, Any]

    # --- helpers -----------------------------------------------------------------------

    @property
    def chunk_frames(self) -> int:
        return self.settings.chunk_frames

    def _work(self, entry: layout.Entry, seq: ManifestSequence | None = None, **wc: Any) -> str:
        names = {"dataset": seq.dataset, "sequence": seq.sequence} if seq else {}
        return str(entry.path(self.work, **names, **wc))

    def _chunks(self, entry: layout.Entry, seq: ManifestSequence) -> list[str]:
        return [self._work(entry, seq, chunk=c) for c in chunks(seq.n_frames, self.chunk_frames)]

    def _bvectors(self, dataset: str, model: str, scope: str = "") -> str:
        return str(layout.BVECTORS.path(self.work, dataset=dataset, model=model, scope=scope))

    def _model(self, dataset: str, model: str, scope: str = "") -> str:
        return str(layout.AAM.path(self.work, dataset=dataset, model=model, scope=scope))

    def _smiles(self, dataset: str) -> str:
        return str(layout.SMILES.path(self.work, dataset=dataset))

    def _first_psych(self) -> ManifestSequence | None:
        return next(iter(self.manifest.select("psych")), None)

    # --- the plan ----------------------------------------------------------------------

    def job(self, name: str) -> FigureJob:
        """The inputs and params of figure ``name``'s job."""
        return getattr(self, f"_{name.split('_')[0]}")(name)

    def inputs(self, wildcards: Any) -> dict[str, Any]:
        """The named inputs of the job of ``{figure}`` (a rule's input function)."""
        return self.job(wildcards.figure).input

    def params(self, wildcards: Any) -> dict[str, Any]:
        """The params of the job of ``{figure}``."""
        return self.job(wildcards.figure).params

    def _fig3(self, name: str) -> FigureJob:
        """Fig. 3.12: the psych frames and ground truth of the first subject."""
        seqs = self.manifest.select("psych", self.manifest.subjects[0])
        return FigureJob(
            {
                "labels": str(layout.PSYCH_LABELS.path(self.data)),
                "manifest": str(layout.MANIFEST.path(self.data)),
                "frames": [str(self.data / s.path) for s in seqs],
                "truth": [
                    str(layout.TRUTH.path(self.data, dataset=s.dataset, sequence=s.sequence))
                    for s in seqs
                ],
            },
            {"data_root": self.data, "subject": self.manifest.subjects[0]},
        )

    def _fig4(self, name: str) -> FigureJob:
        """Chapter 4: the first sequence's raw frame folder, its first chunk of cleaned
        frames and its cleaning QC; raw frames are read times the manifest's
        ``mm_per_unit``, so their positions are the cleaned frames' mm."""
        seq = self.manifest.sequences[0]
        raw = {"raw": str(self.data / seq.path)}
        chunk = {"chunk": self._work(layout.CLEAN_CHUNK, seq, chunk="0000")}
        cleaned = {**chunk, "qc": self._work(layout.CLEAN_QC, seq)}
        scale = {"mm_per_unit": self.manifest.mm_per_unit}
        if name == "fig4_20_unified_texture_map":
            return FigureJob({**raw, **chunk}, {"data_root": self.data, "sequence": seq, **scale})
        if name == "fig4_5_atlas_layouts":
            return FigureJob(raw)
        if name == "fig4_7_atlas_and_utm":
            return FigureJob({**raw, **cleaned})
        if name == "fig4_25_flattening_failure":
            return FigureJob(cleaned)
        if name == "fig4_19_scaled_uv":
            return FigureJob({**raw, **cleaned}, {**scale, "clean": self.settings.clean})
        return FigureJob({**raw, **cleaned}, scale)

    def _fig5(self, name: str) -> FigureJob:
        if name == "fig5_17_tracked_smile":
            return self._tracked_smile()
        if name == "fig5_21_registered_frames":
            return self._registered_frames()
        # planned on the data sets used, from the mask subject's sequences (where it has
        # none there, the figures are skipped: they are planned on the whole manifest)
        manifest = self.used if self.support.supports("fig5_3_tracked_frames") else self.manifest
        return _chapter5(
            manifest,
            self.work,
            self.chunk_frames,
            self.support.mask_subject,
            self.annotation,
            self.settings.track,
        )[name]

    def _tracked_smile(self) -> FigureJob:
        """Fig. 5.17: the first psych smile's tracks and the longest conversation
        capture's, its truth and its optical-flow track."""
        smile = self.manifest.select("psych")[0]
        convo = max(self.manifest.select("convo"), key=lambda s: s.n_frames)
        return FigureJob(
            {
                "smile_qc": self._work(layout.CLEAN_QC, smile),
                "smile_chunks": self._chunks(layout.CLEAN_CHUNK, smile),
                "smile_tracks": self._work(layout.TRACK, smile),
                "convo_tracks": self._work(layout.TRACK, convo),
                "convo_truth": str(
                    layout.TRUTH.path(self.data, dataset=convo.dataset, sequence=convo.sequence)
                ),
                "convo_flow": self._work(layout.TRACK_FLOW, convo),
            },
            {"fps": self.manifest.fps},
        )

    def _registered_frames(self) -> FigureJob:
        """Fig. 5.21: per subject, the first registered and cleaned chunk of its first
        psych sequence (else of its first sequence) of the data sets used."""
        used = self.used
        sequences = [
            (used.select("psych", s) or used.select(subject=s))[0]
            for s in used.subjects
            if used.select(subject=s)
        ]
        return FigureJob(
            {
                "registered": [
                    self._work(layout.REGISTER_CHUNK, s, chunk="0000") for s in sequences
                ],
                "clean_qcs": [self._work(layout.CLEAN_QC, s) for s in sequences],
                "landmarks": [str(self.landmarks(s)) for s in sequences],
                "mask_obj": self._work(layout.MASK),
            }
        )

    def _fig6(self, name: str) -> FigureJob:
        """Chapter 6: figures of one smile use the first psych sequence and its own AAM
        (as experiment 2 does); those of conversations the AAM of every convo smile frame."""
        exp2, smile = self.settings.exp2, self._first_psych()
        own = {}
        if smile is not None:
            own = {
                "model": self._model("psych", smile.sequence, "per_sequence/"),
                "bvectors": self._bvectors("psych", smile.sequence, "per_sequence/"),
                "registered": self._chunks(layout.REGISTER_CHUNK, smile),
            }
        bvectors = {k: v for k, v in own.items() if k == "bvectors"}
        degree = {"degree": exp2.degree}
        jobs = {
            "fig6_1_unprojection": FigureJob(own),
            "fig6_2_mode1": FigureJob({k: v for k, v in own.items() if k == "model"}),
            "fig6_3_aam_mean": FigureJob({"model": self._model("convo", "all")}),
            "fig6_4_smile_bvectors": FigureJob(bvectors),
            "fig6_5_polynomial_fit": FigureJob(
                bvectors,
                {
                    **degree,
                    "n_pcs": exp2.n_pcs,
                    "control_points": self.settings.curves.bspline_control_points,
                },
            ),
            "fig6_6_modified_fit": FigureJob(bvectors, {**degree, "levels": [30, 170]}),
            "fig6_7_bspline_fit": FigureJob(
                bvectors, {"control_points": self.settings.curves.bspline_control_points}
            ),
            "fig6_8_interaction_bvectors": FigureJob(
                {
                    "interactions": str(layout.INTERACTIONS.path(self.work)),
                    "smiles": self._smiles("convo"),
                    "bvectors": self._bvectors("convo", "all"),
                }
            ),
            "fig6_10_duration_levels": FigureJob(
                bvectors, {**degree, "levels": list(exp2.durations)}
            ),
            "fig6_11_amplitude_levels": FigureJob(
                bvectors, {**degree, "levels": list(exp2.amplitudes)}
            ),
            "fig6_12_peak_frames": FigureJob(
                {k: v for k, v in own.items() if k != "registered"},
                {**degree, "n_pcs": exp2.n_pcs, "levels": list(exp2.amplitudes)},
            ),
        }
        return jobs[name]

    def shown_level(self) -> int:
        """The amplitude level the screenshots of experiment 2 show: 130 % (else the
        largest)."""
        levels = self.settings.exp2.amplitudes
        return 130 if 130 in levels else max(levels)

    def _fig7(self, name: str) -> FigureJob:
        """Chapter 7: the registration mask, the coupled model, the web study's trials
        and the (simulated) ratings."""
        design = {"design": str(layout.STUDY_DESIGN.path(self.results))}
        videos = self.results / "videos"
        level = self.shown_level()
        trial = {"videos": videos, "stimulus": None, "level": None}
        if name == "fig7_1_registration_mask":
            return FigureJob(
                {
                    **{("clean_qc" if k == "qc" else k): v for k, v in self.mask_frame.items()},
                    "mask_obj": self._work(layout.MASK),
                    "mask_landmarks": self._work(layout.MASK_LANDMARKS),
                    "mask_source": self._work(layout.MASK_SOURCE),
                }
            )
        if name == "fig7_10_coupled_vectors":
            return FigureJob(
                {
                    "convo_smiles": self._smiles("convo"),
                    "interactions": str(layout.INTERACTIONS.path(self.work)),
                    "convo_bvectors": self._bvectors("convo", "all"),
                },
                {"exp3": self.settings.exp3},
            )
        if name == "fig7_2_psych_modified_trial":
            smile = self._first_psych()
            sequence = smile.sequence if smile else ""
            video = layout.AMPLITUDE_VIDEO.path(
                self.results, dataset="psych", sequence=sequence, level=level
            )
            return FigureJob(
                {"video": str(video), **design},
                {
                    **trial,
                    "dataset": "psych",
                    "experiment": 2,
                    "stimulus": f"psych_{sequence}_e2_{level}",
                },
            )
        if name == "fig7_8_convo_modified_trial":
            return FigureJob(
                {"video": str(videos / "convo" / "interactions"), **design},
                {**trial, "dataset": "convo", "experiment": 2, "level": str(level)},
            )
        if name in ("fig7_15_psych_predicted_trial", "fig7_16_convo_predicted_trial"):
            dataset = name.split("_")[2]
            return FigureJob(
                {"video": str(videos / dataset / "predicted"), **design},
                {**trial, "dataset": dataset, "experiment": 4},
            )
        dataset, panel = RATINGS_PANELS[name]
        return FigureJob(
            {"ratings": str(layout.SIMULATED_RATINGS.path(self.results))},
            {"dataset": dataset, "panel": panel},
        )


def _chapter5(
    manifest: Manifest,
    work: PathLike,
    chunk_frames: int,
    mask_subject: str,
    annotation: Callable[[ManifestSequence], PathLike],
    track: TrackSettings,
) -> dict[str, FigureJob]:
    """The inputs and params of the chapter 5 figures drawn from one subject's (or two
    subjects') registered captures (5.3-5.23 but 5.17 and 5.21), by figure.

    Parameters
    ----------
    manifest
        The sequences planned on (the data sets used, or the whole manifest).
    work
        The work tree.
    chunk_frames
        Frames per chunk.
    mask_subject
        The subject the registration mask is cut from: the reference.
    annotation
        The annotated-frame file of a sequence (the data root's or the automatic one).
    track
        The tracker's settings (Figs. 5.14-5.16 show its neighbourhood, descriptor and
        search).
    """
    # the subjects with a capture (a preset may list subjects without one)
    subjects = [s for s in manifest.subjects if manifest.select(subject=s)]
    others = [s for s in subjects if s != mask_subject]
    other = others[0] if others else mask_subject

    def sequences(subject: str) -> list[ManifestSequence]:
        return manifest.select("psych", subject) or manifest.select(subject=subject)

    def of(seq: ManifestSequence) -> dict[str, str]:
        return {"dataset": seq.dataset, "sequence": seq.sequence}

    def clean(seq: ManifestSequence) -> dict[str, Any]:
        return {
            "clean_qc": str(layout.CLEAN_QC.path(work, **of(seq))),
            "clean_chunks": [
                str(layout.CLEAN_CHUNK.path(work, **of(seq), chunk=c))
                for c in chunks(seq.n_frames, chunk_frames)
            ],
        }

    def cleans(seqs: list[ManifestSequence]) -> dict[str, list[str]]:
        each = [clean(s) for s in seqs]
        return {
            "clean_qcs": [c["clean_qc"] for c in each],
            "clean_chunks": [path for c in each for path in c["clean_chunks"]],
        }

    def registered(seq: ManifestSequence, frame: int | None = None) -> list[str]:
        wanted = chunks(seq.n_frames, chunk_frames)
        if frame is not None:
            wanted = [f"{frame // chunk_frames:04d}"]
        return [str(layout.REGISTER_CHUNK.path(work, **of(seq), chunk=c)) for c in wanted]

    mask = {
        "mask_obj": str(layout.MASK.path(work)),
        "mask_landmarks": str(layout.MASK_LANDMARKS.path(work)),
    }
    reference = sequences(mask_subject)[0]
    sequence_inputs = {**clean(reference), "registered": registered(reference), **mask}
    annotated = {**clean(reference), "annotation": str(annotation(reference))}
    pair = [sequences(s)[0] for s in (mask_subject, other)]
    plan = {
        "fig5_3_tracked_frames": FigureJob(sequence_inputs),
        "fig5_7_triangulated_uv": FigureJob(sequence_inputs),
        "fig5_8_tracked_mesh": FigureJob(sequence_inputs),
        "fig5_18_annotated_registered": FigureJob(
            {
                **cleans(pair),
                "annotations": [str(annotation(s)) for s in pair],
                "registered": [registered(s, s.annotated_frame)[0] for s in pair],
                **mask,
            },
            {"subjects": [mask_subject, other]},
        ),
        "fig5_19_textured_wireframe": FigureJob(
            {"registered": [registered(sequences(s)[0], 0)[0] for s in subjects], **mask},
            {"subjects": subjects},
        ),
        "fig5_20_snapping_cases": FigureJob(
            {**clean(pair[1]), "annotation": str(annotation(pair[1])), **mask}
        ),
    }
    for name in ("fig5_14_n_ring_neighbourhood", "fig5_15_descriptor", "fig5_16_local_search"):
        plan[name] = FigureJob(annotated, {"landmark": LANDMARK, "track": track})
    for name, subject in (
        ("fig5_22_reference_subject", mask_subject),
        ("fig5_23_other_subject", other),
    ):
        columns = [
            (s, round(f * (s.n_frames - 1)))
            for s, f in zip(sequences(subject)[:4], SUBJECT_STAGES, strict=False)
        ]
        plan[name] = FigureJob(
            {
                **cleans([s for s, _ in columns]),
                "tracks": [str(layout.TRACK.path(work, **of(s))) for s, _ in columns],
                "registered": [registered(s, k)[0] for s, k in columns],
                **mask,
            },
            {"subject": subject, "frames": [k for _, k in columns]},
        )
    return plan
