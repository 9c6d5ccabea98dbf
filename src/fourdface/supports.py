"""What a data root supports: the registration mask's subject and the workflow's products.

A data root need not hold everything the thesis had. The workflow plans from the manifest
and from whether the annotation files exist (no file is read, so planning stays quick at
any size) and builds what the data supports:

- a data set is *used* where the manifest has its sequences and the root its smile
  annotations: ``psych/labels.csv`` for the posed smiles, both ELAN files of every
  conversation for the conversations (they say which frames are smiles; registration,
  the models and the experiments need them);
- experiment 1 classifies a used data set leaving one subject out, so it needs that data
  set's smiles from at least 2 subjects (the AAM of each target subject is built from
  the others'); its table has the rows of the data sets it classifies;
- experiment 3 needs the conversations and experiment 1's conversation rows (its Table
  7.16); Table 7.1 has the rows of the data sets used; experiments 2 and 4 and the
  perceptual studies' design need both data sets (each combines the posed smiles with
  the conversations' interactions);
- each figure needs the data set it draws (:data:`NEEDS`).

:func:`data_support` decides; the workflow (``workflow/rules/common.smk``) asks it
which targets to build and prints, once, what it skipped and why.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

from fourdface import layout
from fourdface.errors import ConfigError
from fourdface.io.manifest import DATASETS, Manifest

MIN_EXP1_SUBJECTS = 2
"""Subjects with smiles a data set needs for leave-one-subject-out classification."""

PSYCH, CONVO, EXP1_PSYCH, EXP1_CONVO = "psych", "convo", "experiment1:psych", "experiment1:convo"

_BOTH = (PSYCH, CONVO)
_ANY = ("any",)
NEEDS: dict[str, tuple[str, ...]] = {
    # experiments and tables (rule names); "any": at least one used data set
    "experiment1": ("experiment1",),
    "experiment1 psych rows": (EXP1_PSYCH,),
    "experiment1 convo rows": (EXP1_CONVO,),
    "experiment3": (CONVO, EXP1_CONVO),
    "table7_1": _ANY,
    "experiment2": _BOTH,
    "experiment4": _BOTH,
    "study_design": _BOTH,
    # figures (file stems); those not named here need only a sequence
    "fig3_12_synthetic_smiles": (PSYCH,),
    # of the mask subject's registered frames (fourdface.stages.figures_ch5)
    **{
        f"fig5_{name}": ("mask",)
        for name in (
            "3_tracked_frames",
            "7_triangulated_uv",
            "8_tracked_mesh",
            "18_annotated_registered",
            "19_textured_wireframe",
            "20_snapping_cases",
            "22_reference_subject",
            "23_other_subject",
        )
    },
    "fig5_17_tracked_smile": _BOTH,
    "fig5_21_registered_frames": _ANY,
    **{
        f"fig6_{name}": (PSYCH,)
        for name in (
            "1_unprojection",
            "2_mode1",
            "4_smile_bvectors",
            "5_polynomial_fit",
            "6_modified_fit",
            "7_bspline_fit",
            "10_duration_levels",
            "11_amplitude_levels",
            "12_peak_frames",
        )
    },
    "fig6_3_aam_mean": (CONVO,),
    "fig6_8_interaction_bvectors": (CONVO,),
    **{
        f"fig7_{name}": _BOTH
        for name in (
            "2_psych_modified_trial",
            "3_psych_ratings",
            "4_expression_per_group",
            "5_expression_details",
            "6_image_per_group",
            "7_image_details",
            "8_convo_modified_trial",
            "9_convo_ratings",
            "11_14_predicted_curves",
            "15_psych_predicted_trial",
            "16_convo_predicted_trial",
        )
    },
    "fig7_10_coupled_vectors": (CONVO,),
}
"""What each product needs: data sets used (``psych``, ``convo``), ``any`` of them,
experiment 1's rows of a data set (``experiment1:<dataset>``) or of any (``experiment1``),
or ``mask``: a used sequence of the mask subject.
"""

EXPERIMENTS = (
    "experiment1 psych rows",
    "experiment1 convo rows",
    "table7_1",
    "experiment2",
    "experiment3",
    "experiment4",
    "study_design",
)
"""The experiments and tables :meth:`DataSupport.skipped` reports on."""


@dataclass(frozen=True)
class DataSupport:
    """What one data root supports (:func:`data_support`).

    Attributes
    ----------
    used
        The data sets the workflow uses beyond cleaning (sequences and annotations), in
        ``psych, convo`` order.
    experiment1
        The data sets experiment 1 classifies.
    mask_subject
        The subject the registration mask is cut from (:func:`mask_subject`).
    reasons
        Each unmet need (``psych``, ``convo``, ``experiment1:<dataset>``, ``mask``) ->
        why, one phrase naming what is missing and where.
    """

    used: tuple[str, ...]
    experiment1: tuple[str, ...]
    mask_subject: str
    reasons: dict[str, str]

    def used_manifest(self, manifest: Manifest) -> Manifest:
        """``manifest`` with the sequences of the used data sets only (all where none
        is used, so that rules can still be written)."""
        kept = [s for s in manifest.sequences if s.dataset in self.used]
        return replace(manifest, sequences=kept or list(manifest.sequences))

    def _reason(self, need: str) -> str | None:
        if need == "any":
            return None if self.used else f"{self.reasons[PSYCH]}; {self.reasons[CONVO]}"
        if need == "experiment1":
            if self.experiment1:
                return None
            return "; ".join(self.reasons[f"experiment1:{d}"] for d in (PSYCH, CONVO))
        return self.reasons.get(need)

    def why_not(self, product: str) -> str | None:
        """Why ``product`` (a :data:`NEEDS` key, or any other name) cannot be built; None
        where it can. Names not in :data:`NEEDS` need only a sequence."""
        for need in NEEDS.get(product, ()):
            reason = self._reason(need)
            if reason is not None:
                return reason
        return None

    def supports(self, product: str) -> bool:
        """Whether ``product`` can be built (:meth:`why_not` is None)."""
        return self.why_not(product) is None

    def skipped(self, figures: Iterable[str] = ()) -> list[str]:
        """What the data root does not support, one line per reason: the experiments
        (:data:`EXPERIMENTS`) and ``figures`` (file stems) it skips, then why
        (``"experiment3, fig6_3_aam_mean: no conversations (convo sequences) in this
        data root"``), in product order."""
        by_reason: dict[str, list[str]] = {}
        for product in dict.fromkeys([*EXPERIMENTS, *figures]):
            reason = self.why_not(product)
            if reason is not None:
                by_reason.setdefault(reason, []).append(product)
        return [f"{', '.join(names)}: {reason}" for reason, names in by_reason.items()]


def _annotation_reason(manifest: Manifest, root: Path, dataset: str) -> str | None:
    """Why a data set with sequences is not used (its annotation files are missing)."""
    if dataset == PSYCH:
        labels = layout.PSYCH_LABELS.path(root)
        if labels.exists():
            return None
        return f"no posed-smile labels ({labels} is missing)"
    conversations = sorted({s.conversation for s in manifest.select(CONVO)}, key=str)
    missing = [
        path
        for c in conversations
        for side in ("C1", "C2")
        if not (path := layout.CONVERSATION_EAF.path(root, conv=c, side=side)).exists()
    ]
    if not missing:
        return None
    return (
        f"no ELAN annotation of the conversations ({len(missing)} of "
        f"{2 * len(conversations)} files missing, e.g. {missing[0]})"
    )


def data_support(
    manifest: Manifest, root: str | Path | None = None, mask: str | None = None
) -> DataSupport:
    """What the data root of ``manifest`` supports (the rules of this module's docstring).

    Parameters
    ----------
    manifest
        The data root's manifest.
    root
        The data root, whose annotation files are looked for (their presence only);
        ``None`` where they are planned, not yet written (the synthetic data set).
    mask
        ``register.mask_subject``: a subject, or ``None`` to choose one
        (:func:`mask_subject`).

    Raises
    ------
    ConfigError
        If ``mask`` names a subject without a sequence (:func:`mask_subject`).
    """
    reasons: dict[str, str] = {}
    used = []
    names = {
        PSYCH: "no posed smiles (psych sequences)",
        CONVO: "no conversations (convo sequences)",
    }
    for dataset in (PSYCH, CONVO):
        if not manifest.select(dataset):
            reasons[dataset] = f"{names[dataset]} in this data root"
            continue
        why = None if root is None else _annotation_reason(manifest, Path(root), dataset)
        if why is None:
            used.append(dataset)
        else:
            reasons[dataset] = why
    experiment1 = []
    for dataset in (PSYCH, CONVO):
        if dataset not in used:
            reasons[f"experiment1:{dataset}"] = reasons[dataset]
            continue
        subjects = list(dict.fromkeys(s.subject for s in manifest.select(dataset)))
        if len(subjects) < MIN_EXP1_SUBJECTS:
            reasons[f"experiment1:{dataset}"] = (
                f"leaving one subject out needs {dataset} sequences of at least "
                f"{MIN_EXP1_SUBJECTS} subjects; this data root has {len(subjects)} "
                f"({', '.join(subjects)})"
            )
        else:
            experiment1.append(dataset)
    subject = mask_subject(manifest, mask, used)
    if not any(s.dataset in used for s in manifest.select(subject=subject)):
        reasons["mask"] = (
            f"the mask subject {subject} has no sequence of a data set the workflow uses"
            if used
            else f"{reasons[PSYCH]}; {reasons[CONVO]}"
        )
    return DataSupport(tuple(used), tuple(experiment1), subject, reasons)


def mask_subject(
    manifest: Manifest, configured: str | None = None, used: Iterable[str] = DATASETS
) -> str:
    """The subject whose annotated frame the registration mask is cut from (7.2).

    ``configured`` (``register.mask_subject``) where set; else (``null``) the first
    subject of the manifest's ``subjects`` list that has a psych sequence, else the first
    that has any sequence (the thesis's subject A, the first, on the synthetic data),
    counting only the sequences of the ``used`` data sets where there are any.

    Raises
    ------
    ConfigError
        If ``configured`` has no sequence in the manifest; the message lists the
        subjects that have one and how to set the key.
    """
    with_sequences = [s for s in manifest.subjects if manifest.select(subject=s)]
    if configured is None:
        pool = [s for s in manifest.sequences if s.dataset in set(used)] or manifest.sequences
        psych = {s.subject for s in pool if s.dataset == PSYCH}
        anything = {s.subject for s in pool}
        return next(s for s in manifest.subjects if s in (psych or anything))
    if configured not in with_sequences:
        raise ConfigError(
            f"register.mask_subject: subject {configured!r} has no sequence in this data "
            f"root; its subjects are {', '.join(with_sequences)}. Set one with "
            f"--config 'register={{mask_subject: {with_sequences[0]}}}' or under register: "
            "in your configuration file, or leave it null (the default) for the first "
            "subject with a psych sequence."
        )
    return configured


def product(entry: layout.Entry) -> str:
    """The :data:`NEEDS` name of a results file: its rule where that is one of the
    experiments (``experiment4`` for Figs. 7.11-7.14's file), else its file stem."""
    return entry.writer if entry.writer in NEEDS else Path(entry.template).stem
