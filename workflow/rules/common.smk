# Configuration, the data root's manifest, and the paths every rule shares.

import os
import sys
from pathlib import Path

from fourdface import layout
from fourdface.config import Settings, default_values, resolve_config
from fourdface.io.check import check_data_root, format_report
from fourdface.io.manifest import ID_PATTERN, chunks, read_manifest
from fourdface.runs import write_run_record
from fourdface.supports import data_support, product
from fourdface.synth import plan_manifest

# Validate the configuration and merge the preset (`--config preset=NAME`) over the base,
# then type it once (fourdface.config.Settings): rules pass its typed sections as params
# (frozen dataclasses, so Snakemake sees a changed parameter in their repr).
CFG = resolve_config(config, source="config/config.yaml + --config")
# The run's folders (fourdface.runs): the default run's top-level ones, or runs/<name>/,
# named against this working directory's configuration file.
_DEFAULTS = Path("config/config.yaml")
SETTINGS = Settings.from_mapping(CFG, default_values(_DEFAULTS if _DEFAULTS.is_file() else None))
PRESET = SETTINGS.preset
DATA = SETTINGS.data_root
WORK = SETTINGS.work_dir
RESULTS = SETTINGS.results_dir
LOGS = SETTINGS.logs_dir
BENCH = LOGS / "benchmark"
if workflow.is_main_process:
    RUN = SETTINGS.run
    print(
        f"fourdface: run {RUN.name or 'default'}: results in {RESULTS}/, work in {WORK}/, "
        f"logs in {LOGS}/",
        file=sys.stderr,
    )
    if not workflow.dryrun:
        write_run_record(RUN, CFG)
SYNTHETIC = SETTINGS.synthetic
# The job graph comes from the manifest alone (planned from the config for synthetic data).
# A real data root is checked first (headers and listings, no whole mesh: seconds at the
# thesis's size; not again in each cluster job): every problem, then stop, no traceback.
if not SYNTHETIC and workflow.is_main_process:
    PROBLEMS = check_data_root(DATA)
    if PROBLEMS:
        raise SystemExit(format_report(PROBLEMS, DATA, None))
MANIFEST = plan_manifest(SETTINGS.synth) if SYNTHETIC else read_manifest(DATA)
CHUNK = SETTINGS.chunk_frames
# The software of every rule: environment.yml, built by `snakemake --use-conda` (without
# it, rules run in the environment snakemake runs in). The library itself is this
# checkout's src/, which jobs find through PYTHONPATH unless the caller set one.
CONDA_ENV = "../../environment.yml"
# (this file is workflow/rules/common.smk, whichever Snakefile included it)
SRC = Path(str(workflow.current_basedir)).parents[1] / "src"
os.environ.setdefault("PYTHONPATH", str(SRC))


# Identifiers are what fourdface.io.manifest accepts (ID_PATTERN), so whatever a manifest
# holds plans; the AAMs ({model}) are all, without_{subject} or, with {scope}
# per_sequence/, a sequence.
wildcard_constraints:
    dataset="psych|convo",
    sequence=ID_PATTERN,
    chunk=r"\d{4}",
    subject=ID_PATTERN,
    conv=ID_PATTERN,
    side="C1|C2",
    scope="(per_sequence/)?",
    model=ID_PATTERN,


def data(entry, **wildcards):
    """A data-root file of fourdface.layout, with the given wildcards filled."""
    return entry.path(DATA, **wildcards)


def work(entry, **wildcards):
    """A work-tree file of fourdface.layout, with the given wildcards filled."""
    return entry.path(WORK, **wildcards)


def result(entry, **wildcards):
    """A results file of fourdface.layout, with the given wildcards filled."""
    return entry.path(RESULTS, **wildcards)


def of(seq):
    """The {dataset} and {sequence} wildcards of a manifest entry."""
    return {"dataset": seq.dataset, "sequence": seq.sequence}


def sequence_of(wildcards):
    """The manifest entry of the job's {dataset}/{sequence}."""
    return MANIFEST.get(wildcards.dataset, wildcards.sequence)


def raw_frames(wildcards):
    """Folder of a sequence's raw per-frame OBJ files."""
    return DATA / sequence_of(wildcards).path


def given_annotation(seq):
    """The data root's annotation of a sequence, None where it has none (or it is not
    used: ``track.initialisation: auto``): a real root's as rule import_annotation wrote
    it into the work tree (checked, in mm), the synthetic root's (mm) itself."""
    path = data(layout.ANNOTATION, **of(seq))
    if SETTINGS.track.initialisation != "annotation":
        return None
    if SYNTHETIC:
        return path
    return work(layout.IMPORTED_ANNOTATION, **of(seq)) if path.exists() else None


def annotation_file(seq):
    """The one annotated frame of a sequence (28 named landmarks): the data root's, or
    the automatic initialisation's (rule initialise_landmarks)."""
    return given_annotation(seq) or work(layout.INIT_LANDMARKS, **of(seq))


def annotation(wildcards):
    return annotation_file(sequence_of(wildcards))


def initialisation_inputs(wildcards):
    """The sequence's cleaned frames and, as the reference, the first annotated sequence
    of the same subject (else of any subject; else none: the template face)."""
    seq = sequence_of(wildcards)
    inputs = {"qc": work(layout.CLEAN_QC, **of(seq)), "chunks": cleaned_chunks(wildcards)}
    annotated = [s for s in MANIFEST.sequences if given_annotation(s) is not None]
    annotated.sort(key=lambda s: s.subject != seq.subject)
    if annotated:
        ref = annotated[0]
        inputs["reference_qc"] = work(layout.CLEAN_QC, **of(ref))
        inputs["reference_chunks"] = per_chunk(work(layout.CLEAN_CHUNK), [ref])
        inputs["reference_annotation"] = given_annotation(ref)
    return inputs


def sequence_chunks(dataset, sequence):
    """Chunk identifiers of a sequence."""
    return chunks(MANIFEST.get(dataset, sequence).n_frames, CHUNK)


def per_chunk(template, sequences):
    """`template` (with {dataset}, {sequence}, {chunk}) for every chunk of `sequences`."""
    return [
        str(template).format(dataset=s.dataset, sequence=s.sequence, chunk=c)
        for s in sequences
        for c in chunks(s.n_frames, CHUNK)
    ]


def per_sequence(template, sequences):
    """`template` (with {dataset}, {sequence}) for every sequence of `sequences`."""
    return [
        str(template).format(dataset=s.dataset, sequence=s.sequence) for s in sequences
    ]


def cleaned_chunks(wildcards):
    """The cleaned chunk folders of the job's {dataset}/{sequence}."""
    return per_chunk(work(layout.CLEAN_CHUNK), [sequence_of(wildcards)])


# What this data root supports (fourdface.supports): the data sets used beyond cleaning
# (sequences and their smile annotations), experiment 1's data sets, the mask subject.
SUPPORT = data_support(MANIFEST, None if SYNTHETIC else DATA, SETTINGS.register.mask_subject)
# The sequences of the data sets used (all where none is).
USED = SUPPORT.used_manifest(MANIFEST)


def report_skipped(figures):
    """Print once, in the main process, what this data root does not support and why."""
    lines = SUPPORT.skipped(Path(f).stem for f in figures)
    if lines and workflow.is_main_process:
        print(
            "fourdface: this data root supports part of the workflow; skipped:",
            *(f"  {line}" for line in lines),
            sep="\n",
            file=sys.stderr,
        )


def supported(paths):
    """The figure files among ``paths`` that this data root supports."""
    return [p for p in paths if SUPPORT.supports(Path(p).stem)]


def mask_sequence():
    """The sequence whose annotated frame becomes the automatic registration mask (7.2):
    the first psych sequence of the mask subject, else its first."""
    return subject_sequences(SUPPORT.mask_subject)[0]


def mask_inputs(wildcards):
    seq = mask_sequence()
    chunk = f"{seq.annotated_frame // CHUNK:04d}"
    inputs = {
        "clean": work(layout.CLEAN_CHUNK, **of(seq), chunk=chunk),
        "qc": work(layout.CLEAN_QC, **of(seq)),
        "annotation": annotation_file(seq),
    }
    if SETTINGS.register.mask != "auto":
        inputs["hand_made"] = SETTINGS.register.mask
    return inputs


def registered_chunks(dataset, exclude_subject=None):
    sequences = [
        s
        for s in MANIFEST.select(dataset)
        if exclude_subject is None or s.subject != exclude_subject
    ]
    return per_chunk(work(layout.REGISTER_CHUNK), sequences)


def dataset_annotations(dataset):
    """The annotations that say which frames are smiles: labels.csv or the ELAN files."""
    if dataset == "psych":
        return [data(layout.PSYCH_LABELS)]
    conversations = sorted({s.conversation for s in MANIFEST.select("convo")})
    return [
        data(layout.CONVERSATION_EAF, conv=c, side=side)
        for c in conversations
        for side in ("C1", "C2")
    ]


def experiment1_inputs(wildcards):
    """Per data set it classifies (psych, convo): the smile table (convo: and the
    interactions) and, per target subject, the b-vectors of every sequence in the AAM
    built without that subject (7.3)."""
    inputs = {f"{d}_smiles": smiles_table(d) for d in SUPPORT.experiment1}
    if "convo" in SUPPORT.experiment1:
        inputs["interactions"] = rules.interactions.output[0]
    for dataset in SUPPORT.experiment1:
        subjects = sorted({s.subject for s in MANIFEST.select(dataset)})
        inputs[f"{dataset}_bvectors"] = [
            aam_output("bvectors", dataset, f"without_{subject}") for subject in subjects
        ]
    return inputs


def table7_1_inputs(wildcards):
    """The manifest and the smile tables of the data sets used (with the interactions
    where the conversations are)."""
    inputs = {"manifest": data(layout.MANIFEST)}
    inputs |= {f"{d}_smiles": smiles_table(d) for d in SUPPORT.used}
    if "convo" in SUPPORT.used:
        inputs["interactions"] = rules.interactions.output[0]
    return inputs


def all_sequence_inputs(wildcards):
    """Smile tables, interactions and the b-vectors of the AAM of all sequences of each
    data set (experiments 2 and 4)."""
    return {
        "psych_smiles": smiles_table("psych"),
        "convo_smiles": smiles_table("convo"),
        "interactions": rules.interactions.output[0],
        "psych_bvectors": aam_output("bvectors", "psych", "all"),
        "convo_bvectors": aam_output("bvectors", "convo", "all"),
    }


def synthetic_data_root(wildcards):
    """Every file and folder of the synthetic data root."""
    files = [data(layout.MANIFEST), data(layout.PSYCH_LABELS)]
    for seq in MANIFEST.sequences:
        files += [
            DATA / seq.path,
            data(layout.ANNOTATION, **of(seq)),
            data(layout.TRUTH, **of(seq)),
        ]
    return files + dataset_annotations("convo")


def landmarks_file(dataset, sequence):
    """The landmarks a sequence is registered with: its track (`register.method: dense`:
    its annotated frame's alone), or the synthetic truth."""
    if SETTINGS.register.landmarks == "truth":
        if not SYNTHETIC:
            raise ValueError("register.landmarks: 'truth' needs the synthetic data set")
        return data(layout.TRUTH, dataset=dataset, sequence=sequence)  # its landmarks.csv
    if SETTINGS.register.method == "dense":
        return annotation_file(MANIFEST.get(dataset, sequence))
    return work(layout.TRACK, dataset=dataset, sequence=sequence)


def register_landmarks(wildcards):
    return landmarks_file(wildcards.dataset, wildcards.sequence)


def uses_subject_annotations():
    """Whether annotated frames are registered with their subject's averaged annotation."""
    return (
        SETTINGS.register.method == "dense"
        and SETTINGS.register.landmarks == "track"
        and SETTINGS.register.annotation == "subject"
    )


def subject_sequences(subject):
    """A subject's annotated sequences, the one its annotations are averaged on first: the
    first psych sequence (the registration mask's, for the mask subject)."""
    sequences = MANIFEST.select(subject=subject)
    first = (MANIFEST.select("psych", subject) or sequences)[:1]
    return first + [s for s in sequences if s not in first]


def subject_annotation_inputs(wildcards):
    """Per sequence of the subject: its cleaning QC table, the chunk of its annotated frame
    and its annotation."""
    sequences = subject_sequences(wildcards.subject)
    return {
        "qc": [work(layout.CLEAN_QC, **of(s)) for s in sequences],
        "chunks": [
            work(layout.CLEAN_CHUNK, **of(s), chunk=f"{s.annotated_frame // CHUNK:04d}")
            for s in sequences
        ],
        "annotations": [annotation_file(s) for s in sequences],
    }


def subject_annotations_of(wildcards):
    """The averaged annotations of the job's subject (`register.annotation: subject`)."""
    if not uses_subject_annotations():
        return []
    return work(layout.SUBJECT_ANNOTATIONS, subject=sequence_of(wildcards).subject)


def registered_smiles(wildcards):
    """The smile table whose frames are registered (`register.frames: smiles`), else none."""
    if SETTINGS.register.frames == "smiles":
        return smiles_table(wildcards.dataset)
    return []


def registration_eval_inputs(wildcards):
    """Registered chunks, cleaning QC, raw frames and truth of every sequence of a dataset."""
    sequences = MANIFEST.select(wildcards.dataset)
    ref = mask_sequence()
    return {
        "registered": registered_chunks(wildcards.dataset),
        "clean_qc": per_sequence(work(layout.CLEAN_QC), sequences),
        "raw": [DATA / s.path for s in sequences],
        "truth": per_sequence(data(layout.TRUTH), sequences),
        "mask": work(layout.MASK),
        "reference_qc": work(layout.CLEAN_QC, **of(ref)),
        "reference_raw": DATA / ref.path,
        "reference_truth": data(layout.TRUTH, **of(ref)),
    }


def smiles_table(dataset):
    """The smile table of a data set (rule smile_table)."""
    return rules.smile_table.output[0].format(dataset=dataset)


def aam_output(name, dataset, model, scope=""):
    """Output ``name`` (model, bvectors) of rule aam for one {dataset}, {model}, {scope}."""
    return getattr(rules.aam.output, name).format(dataset=dataset, scope=scope, model=model)


def aam_inputs(wildcards):
    """An AAM of smile frames: the registered chunks (of the data set, or with {scope}
    per_sequence/ of sequence {model}), the data set's smile table, the mask."""
    if wildcards.scope:
        registered = registered_sequence_chunks(wildcards.dataset, wildcards.model)
    else:
        registered = registered_chunks(wildcards.dataset)
    return {
        "registered": registered,
        "smiles": smiles_table(wildcards.dataset),
        "mask": rules.registration_mask.output.mask,
    }


def registered_sequence_chunks(dataset, sequence):
    """The registered chunk folders of one sequence."""
    return per_chunk(work(layout.REGISTER_CHUNK), [MANIFEST.get(dataset, sequence)])


def registration_mask_inputs(wildcards):
    """:func:`mask_inputs`, plus the reference's true landmarks when registering with them."""
    inputs = mask_inputs(wildcards)
    if uses_subject_annotations():
        inputs["subject_annotations"] = work(
            layout.SUBJECT_ANNOTATIONS, subject=mask_sequence().subject
        )
    if SETTINGS.register.landmarks == "truth":
        seq = mask_sequence()
        inputs["truth"] = landmarks_file(seq.dataset, seq.sequence)
    return inputs


def track_eval_inputs(wildcards):
    """Every track of a dataset and its ground truth (synthetic data only)."""
    sequences = MANIFEST.select(wildcards.dataset)
    return {
        "tracks": per_sequence(work(layout.TRACK), sequences),
        "truth": per_sequence(data(layout.TRUTH), sequences),
    }


def all_targets(wildcards):
    """Every table and figure of the workflow that this data root supports (and, on
    synthetic data, the evaluations against the ground truth)."""
    files = [
        layout.EXP1_CLASSIFICATION,
        layout.EXP1_CONFUSION,
        layout.TABLE7_1,
        layout.EXP2_SUMMARY,
        layout.EXP3_CLASSIFICATION,
        layout.EXP4_SIMILARITY,
        layout.STUDY_DESIGN,
        layout.EXP4_CURVES_PNG,
    ]
    targets = [result(f) for f in files if SUPPORT.supports(product(f))]
    figures = [
        "fig4_20_unified_texture_map",
        "fig5_21_registered_frames",
        "fig6_5_polynomial_fit",
    ]
    if SYNTHETIC:
        figures += ["fig3_12_synthetic_smiles", "fig5_17_tracked_smile"]
    targets += [result(layout.FIGURE, figure=f) for f in figures if SUPPORT.supports(f)]
    if SYNTHETIC:
        for dataset in ("psych", "convo"):
            if MANIFEST.select(dataset):
                targets.append(result(layout.TRACKING_SUMMARY, dataset=dataset))
            if dataset in SUPPORT.used:
                targets.append(result(layout.REGISTRATION_SUMMARY, dataset=dataset))
    return targets
