"""Where every file of the three trees lives: the data root, the work tree, the results.

Each file (or folder) the workflow reads or writes is one :class:`Entry`: a path template
relative to its tree's root, with ``{dataset}``, ``{sequence}``, ``{chunk}``, ``{subject}``,
``{conv}``, ``{side}`` wildcards, the rule that writes it and the rules that read it. The
rule files (``workflow/rules/common.smk``) take their templates from here and wire each
other through ``rules.<name>.output``; the stage modules (:mod:`fourdface.stages`) read and
write through these names; the domain packages never see a work-tree path.

Usage::

    from fourdface import layout
    layout.CLEAN_QC.path(work)                         # work/clean/{dataset}/{sequence}/qc.csv
    layout.CLEAN_QC.path(work, dataset="psych", sequence="A_01")
    layout.CLEAN_CHUNK.expand(work, [{"dataset": "psych", "sequence": "A_01", "chunk": "0000"}])

Inside a chunk folder the frames are ``frame_NNNNN.*`` (:func:`fourdface.io.manifest.
frame_name`) with the chunk's ``qc.csv`` (:data:`QC_NAME`); a sequence's clean folder holds
its chunk folders and the sequence's ``qc.csv``, whose ``source_chunk``/``source_frame``
columns name the cleaned file standing for each frame (4.7,
:func:`fourdface.io.cleaned.cleaned_frame_sources`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from fourdface.errors import FourDFaceError
from fourdface.io.manifest import frame_name

_WILDCARD = re.compile(r"\{(\w+)\}")


@dataclass(frozen=True)
class Entry:
    """One file or folder of a tree.

    ``template`` is relative to the tree's root (``tree``: ``data``, ``work`` or
    ``results``); ``writer`` the rule that writes it; ``readers`` the rules (or library
    readers) that read it; ``folder`` whether it is a folder of files.
    """

    template: str
    tree: str
    writer: str
    readers: tuple[str, ...] = ()
    folder: bool = False
    note: str = ""

    @property
    def wildcards(self) -> tuple[str, ...]:
        """The template's wildcard names, in order."""
        return tuple(dict.fromkeys(_WILDCARD.findall(self.template)))

    def path(self, root: str | Path, **wildcards: object) -> Path:
        """``root / template`` with the given wildcards filled; the others stay ``{name}``
        (a Snakemake pattern).

        Raises
        ------
        KeyError
            A wildcard the template does not have.
        """
        unknown = set(wildcards) - set(self.wildcards)
        if unknown:
            raise KeyError(f"{self.template}: no wildcard(s) {sorted(unknown)}")
        text = _WILDCARD.sub(
            lambda m: str(wildcards[m[1]]) if m[1] in wildcards else m[0], self.template
        )
        return Path(root) / text

    def expand(self, root: str | Path, rows: Iterable[Mapping[str, object]]) -> list[str]:
        """The path of every row of wildcard values (each row names every wildcard)."""
        return [str(self.path(root, **dict(row))) for row in rows]


def _entry(tree: str) -> Callable[..., Entry]:
    """The constructor of one tree's entries: ``(template, writer, readers=(), *,
    folder=False, note="")``."""

    def make(
        template: str,
        writer: str,
        readers: tuple[str, ...] = (),
        *,
        folder: bool = False,
        note: str = "",
    ) -> Entry:
        return Entry(template, tree, writer, readers, folder=folder, note=note)

    return make


_data, _work, _results = _entry("data"), _entry("work"), _entry("results")


# --- the data root (real captures, or the synthetic data set the synth rules write) -------

MANIFEST = _data(
    "manifest.yaml", "synth_manifest", ("the job graph", "smile_table", "interactions")
)
PSYCH_LABELS = _data("psych/labels.csv", "synth_manifest", ("smile_table",))
CONVERSATION_EAF = _data("convo/{conv}/{conv}_{side}.eaf", "synth_conversation", ("smile_table",))
PSYCH_FRAMES = _data(
    "psych/{sequence}",
    "synth_psych_sequence",
    ("clean_chunk",),
    folder=True,
    note="the raw frames of a real data root are where its manifest's `path` says",
)
CONVO_FRAMES = _data(
    "convo/{conv}/{conv}_{side}", "synth_convo_side", ("clean_chunk",), folder=True
)
ANNOTATION = _data(
    "annotations/{dataset}/{sequence}.csv",
    "synth_psych_sequence, synth_convo_side",
    ("import_annotation", "track_sequence", "register_chunk", "registration_mask"),
    note="the one annotated frame of a sequence (28 named landmarks), in the root's units; "
    "a real root's is read by import_annotation alone, the synthetic one's (mm) directly",
)
TRUTH = _data(
    "truth/{dataset}/{sequence}",
    "synth_psych_sequence, synth_convo_side",
    ("track_eval", "registration_eval", "fig3_12_synthetic_smiles"),
    folder=True,
    note="synthetic data only: the ground truth (landmarks.csv, ...)",
)

# --- the work tree (one per preset) ---------------------------------------------------------

CLEAN_CHUNK = _work(
    "clean/{dataset}/{sequence}/{chunk}",
    "clean_chunk",
    ("clean_qc", "track_sequence", "initialise_landmarks", "register_chunk"),
    folder=True,
    note="cleaned frame_NNNNN.obj/.mtl/.png (UTM) and the chunk's qc.csv",
)
CLEAN_QC = _work(
    "clean/{dataset}/{sequence}/qc.csv",
    "clean_qc",
    ("track_sequence", "initialise_landmarks", "register_chunk", "registration_eval", "figures"),
    note="per frame: ok, reason, source_frame/source_chunk (4.7 replacement)",
)
INIT_LANDMARKS = _work(
    "annotations/{dataset}/{sequence}.csv",
    "initialise_landmarks",
    ("track_sequence", "register_chunk"),
    note="the automatic annotation of a sequence without one (issue #10)",
)
INIT_RECORD = _work("annotations/{dataset}/{sequence}_init.csv", "initialise_landmarks", ())
IMPORTED_ANNOTATION = _work(
    "imported/annotations/{dataset}/{sequence}.csv",
    "import_annotation",
    ("track_sequence", "register_chunk", "registration_mask", "initialise_landmarks"),
    note="a real data root's annotation, checked and in mm (its `units` converted)",
)
TRACK = _work(
    "track/{dataset}/{sequence}.csv",
    "track_sequence",
    ("register_chunk", "track_eval", "thesis_figure"),
    note="frame, landmark, x, y, z, u, v, score, source_frame",
)
TRACK_FLOW = _work(
    "track_flow/{dataset}/{sequence}.csv",
    "track_flow",
    ("thesis_figure",),
    note="the 2D optical-flow baseline's track (5.5), same columns as the track",
)
SUBJECT_ANNOTATIONS = _work(
    "register/annotations/{subject}",
    "subject_annotations",
    ("registration_mask", "register_chunk"),
    folder=True,
    note="{dataset}/{sequence}.csv: each capture's annotated frame's landmarks, the mean of "
    "its subject's annotations carried through the dense maps; qc.csv: per capture, whether "
    "it took part and how far its landmarks moved",
)
MASK = _work(
    "register/mask.obj", "registration_mask", ("register_chunk", "aam", "registration_eval")
)
MASK_LANDMARKS = _work("register/mask_landmarks.csv", "registration_mask", ("register_chunk",))
MASK_COVERAGE = _work("register/mask_coverage.png", "registration_mask", ())
MASK_SOURCE = _work("register/mask_source.npy", "registration_mask", ())
REGISTER_CHUNK = _work(
    "register/{dataset}/{sequence}/{chunk}",
    "register_chunk",
    ("aam", "amplitude_videos", "registration_eval", "thesis_figure"),
    folder=True,
    note="registered frame_NNNNN.npz/.png and the chunk's qc.csv",
)
SMILES = _work(
    "model/{dataset}/smiles.csv",
    "smile_table",
    ("aam", "interactions", "table7_1", "experiment1-4", "study_design"),
)
INTERACTIONS = _work(
    "model/convo/interactions.csv", "interactions", ("table7_1", "experiment1-4", "study_design")
)
AAM = _work(
    "model/{dataset}/{scope}aam_{model}.npz",
    "aam",
    ("amplitude_videos",),
    note="{model}: all (every sequence, experiments 2-4), without_{subject} (experiment 1) "
    "or, with {scope} per_sequence/, a sequence's own (experiment 2's stimuli); {scope} is "
    "empty otherwise",
)
BVECTORS = _work(
    "model/{dataset}/{scope}bvectors_{model}.csv",
    "aam",
    ("experiment1-4", "amplitude_videos", "fig6_5_polynomial_fit"),
    note="dataset, sequence, frame, b1..bk of every smile frame the model projects",
)

# --- the results -------------------------------------------------------------------------

TRACKING_ERRORS = _results("eval/tracking_{dataset}.csv", "track_eval")
TRACKING_SUMMARY = _results("eval/tracking_{dataset}_summary.csv", "track_eval")
REGISTRATION_ERRORS = _results("eval/registration_{dataset}.csv", "registration_eval")
REGISTRATION_SUMMARY = _results("eval/registration_{dataset}_summary.csv", "registration_eval")
REGISTERED_VIDEO = _results("videos/{dataset}/{sequence}_registered.mp4", "amplitude_videos")
AMPLITUDE_VIDEO = _results(
    "videos/{dataset}/{sequence}_amplitude{level}.mp4",
    "amplitude_videos",
    note="one per exp2.amplitudes level (%)",
)
PEAK_FRAMES = _results("videos/{dataset}/{sequence}_peak_frames.png", "amplitude_videos")
TABLE7_1 = _results("tables/table7_1_sequences.csv", "table7_1")
EXP1_CLASSIFICATION = _results("exp1_classification.csv", "experiment1")
EXP1_CONFUSION = _results("exp1_confusion.csv", "experiment1", ("experiment3",))
EXP2_MEASURES = _results("exp2_amplitude_measures.csv", "experiment2")
EXP2_SUMMARY = _results("exp2_amplitude_summary.csv", "experiment2")
EXP3_CLASSIFICATION = _results("exp3_predicted_classification.csv", "experiment3")
EXP4_SIMILARITY = _results("exp4_predicted_similarity.csv", "experiment4")
EXP4_CURVES_CSV = _results("figures/fig7_11_14_predicted_curves.csv", "experiment4")
EXP4_CURVES_PNG = _results("figures/fig7_11_14_predicted_curves.png", "experiment4")
FIGURE = _results(
    "figures/{figure}.png",
    "the figure rules (fourdface.figure_table)",
    ("contact_sheet",),
    note="{figure}: a thesis figure's name, figC_N_<slug> (fourdface.figure_table.FIGURES)",
)
FIGURE_DATA = _results(
    "figures/{figure}.csv",
    "the figure rules (fourdface.figure_table)",
    note="the data a figure shows, beside it",
)
FIG6_5_ERRORS = _results("figures/fig6_5_fit_errors.csv", "fig6_5_polynomial_fit")
CONTACT_SHEET = _results("figures/contact_sheet.png", "contact_sheet")
CONTACT_SHEET_DATA = _results("figures/contact_sheet.csv", "contact_sheet")
STUDY_DESIGN = _results("stimuli/study_design.csv", "study_design")
SIMULATED_RATINGS = _results(
    "stimuli/SIMULATED_ratings.csv",
    "simulated_ratings",
    ("fig7_ratings",),
    note="no perceptual study has been run: simulated ratings (participants SIMULATED-...)",
)

#: The true landmarks' file in a :data:`TRUTH` folder (frame, landmark, x, y, z; mm).
TRUTH_LANDMARKS_NAME = "landmarks.csv"
#: The per-frame record in a :data:`TRUTH` folder (v lines, faces, defects, expression).
TRUTH_FRAMES_NAME = "frames.csv"

#: Name of the QC table in every chunk folder (clean and register) and sequence clean folder.
QC_NAME = "qc.csv"


def subject_annotation(folder: str | Path, dataset: str, sequence: str) -> Path:
    """A capture's landmarks in a :data:`SUBJECT_ANNOTATIONS` folder."""
    return Path(folder) / dataset / f"{sequence}.csv"


def qc_file(folder: str | Path) -> Path:
    """The QC table of a chunk folder (or of a sequence's clean folder)."""
    return Path(folder) / QC_NAME


def frame_file(folder: str | Path, frame: int, suffix: str) -> Path:
    """``folder/frame_NNNNN<suffix>``: a frame's file in a chunk folder."""
    return Path(folder) / f"{frame_name(frame)}{suffix}"


def check_chunk_folders(folder: str | Path, chunks: Iterable[str]) -> None:
    """Refuse to write ``chunks`` into ``folder`` when it holds other chunk folders.

    A sequence folder written by hand (``fourdface clean`` or ``register`` on a folder)
    holds one ``NNNN`` folder per chunk; a chunk left by an earlier, longer run would be
    read as part of this one by whatever globs the chunks.

    Raises
    ------
    FourDFaceError
        ``folder`` holds a four-digit folder not among ``chunks``, named.
    """
    folder, wanted = Path(folder), set(chunks)
    if not folder.is_dir():
        return
    stale = sorted(
        p.name for p in folder.iterdir() if p.is_dir() and re.fullmatch(r"\d{4}", p.name)
    )
    stale = [name for name in stale if name not in wanted]
    if stale:
        raise FourDFaceError(
            f"{folder}: holds chunk folder(s) {', '.join(stale)} of an earlier, longer run; "
            "remove them or write to another folder"
        )


def truth_landmarks(truth_dir: str | Path) -> Path:
    """The true landmarks of every frame in a synthetic sequence's :data:`TRUTH` folder."""
    return Path(truth_dir) / TRUTH_LANDMARKS_NAME


def truth_frames(truth_dir: str | Path) -> Path:
    """The per-frame record of a synthetic sequence's :data:`TRUTH` folder (beside it, each
    frame's canonical chart coordinates: :func:`frame_file` ``(truth_dir, k, ".npz")``)."""
    return Path(truth_dir) / TRUTH_FRAMES_NAME


def entries() -> dict[str, Entry]:
    """Every entry of this module by name, in the order above."""
    return {k: v for k, v in globals().items() if isinstance(v, Entry)}


def describe() -> str:
    """A Markdown table of every entry (docs/layout.md is made of it)."""
    rows = ["| tree | path | written by | read by | note |", "|---|---|---|---|---|"]
    for entry in entries().values():
        path = entry.template + ("/" if entry.folder else "")
        readers = ", ".join(entry.readers)
        rows.append(f"| {entry.tree} | `{path}` | {entry.writer} | {readers} | {entry.note} |")
    return "\n".join(rows)
