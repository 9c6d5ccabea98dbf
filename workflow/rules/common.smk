# Configuration, the data root's manifest, and the paths every rule shares.

import os
from pathlib import Path

from fourdface.config import data_root, is_synthetic, resolve_config, work_dir
from fourdface.io.manifest import chunks, read_manifest
from fourdface.synth import plan_manifest

# Validate the configuration and merge the preset (`--config preset=NAME`) over the base.
CFG = resolve_config(config, source="config/config.yaml + --config")
PRESET = CFG["preset"]
DATA = data_root(CFG)
WORK = work_dir(CFG)
RESULTS = Path(CFG["results_dir"])
LOGS = Path("logs") / PRESET
BENCH = LOGS / "benchmark"
SYNTHETIC = is_synthetic(CFG)
# The job graph comes from the manifest alone (planned from the config for synthetic data).
MANIFEST = plan_manifest(CFG) if SYNTHETIC else read_manifest(DATA)
CHUNK = CFG["chunk_frames"]
# The software of every rule: environment.yml, built by `snakemake --use-conda` (without
# it, rules run in the environment snakemake runs in). The library itself is this
# checkout's src/, which jobs find through PYTHONPATH unless the caller set one.
CONDA_ENV = "../../environment.yml"
os.environ.setdefault("PYTHONPATH", str(Path(workflow.basedir).parent / "src"))


wildcard_constraints:
    dataset="psych|convo",
    sequence="[A-Za-z0-9][A-Za-z0-9_-]*",
    chunk=r"\d{4}",
    subject="[A-Za-z0-9]+",
    conv=r"[A-Za-z0-9]+_\d+",
    side="C1|C2",


def sequence_of(wildcards):
    """The manifest entry of the job's {dataset}/{sequence}."""
    return MANIFEST.get(wildcards.dataset, wildcards.sequence)


def raw_frames(wildcards):
    """Folder of a sequence's raw per-frame OBJ files."""
    return DATA / sequence_of(wildcards).path


def given_annotation(seq):
    """The data root's annotation of a sequence, None where it has none (or it is not
    used: ``track.initialisation: auto``)."""
    path = DATA / "annotations" / seq.dataset / f"{seq.sequence}.csv"
    if CFG["track"]["initialisation"] == "annotation" and (SYNTHETIC or path.exists()):
        return path
    return None


def annotation_file(seq):
    """The one annotated frame of a sequence (28 named landmarks): the data root's, or
    the automatic initialisation's (rule initialise_landmarks)."""
    return given_annotation(seq) or WORK / "annotations" / seq.dataset / f"{seq.sequence}.csv"


def annotation(wildcards):
    return annotation_file(sequence_of(wildcards))


def initialisation_inputs(wildcards):
    """The sequence's cleaned frames and, as the reference, the first annotated sequence
    of the same subject (else of any subject; else none: the template face)."""
    seq = sequence_of(wildcards)
    clean = WORK / "clean" / seq.dataset / seq.sequence
    inputs = {"qc": clean / "qc.csv", "chunks": cleaned_chunks(wildcards)}
    annotated = [s for s in MANIFEST.sequences if given_annotation(s) is not None]
    annotated.sort(key=lambda s: s.subject != seq.subject)
    if annotated:
        ref = annotated[0]
        ref_clean = WORK / "clean" / ref.dataset / ref.sequence
        inputs["reference_qc"] = ref_clean / "qc.csv"
        inputs["reference_chunks"] = per_chunk(
            WORK / "clean" / "{dataset}" / "{sequence}" / "{chunk}", [ref]
        )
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
    return expand(
        WORK / "clean" / wildcards.dataset / wildcards.sequence / "{chunk}",
        chunk=sequence_chunks(wildcards.dataset, wildcards.sequence),
    )


def mask_sequence():
    """The sequence whose annotated frame becomes the automatic registration mask (7.2)."""
    subject = CFG["register"]["mask_subject"]
    candidates = MANIFEST.select("psych", subject) or MANIFEST.select(subject=subject)
    if not candidates:
        raise ValueError(f"register.mask_subject: no sequence of subject {subject!r}")
    return candidates[0]


def mask_inputs(wildcards):
    seq = mask_sequence()
    chunk = f"{seq.annotated_frame // CHUNK:04d}"
    inputs = {
        "clean": WORK / "clean" / seq.dataset / seq.sequence / chunk,
        "qc": WORK / "clean" / seq.dataset / seq.sequence / "qc.csv",
        "annotation": annotation_file(seq),
    }
    if CFG["register"]["mask"] != "auto":
        inputs["hand_made"] = CFG["register"]["mask"]
    return inputs


def registered_chunks(dataset, exclude_subject=None):
    sequences = [
        s
        for s in MANIFEST.select(dataset)
        if exclude_subject is None or s.subject != exclude_subject
    ]
    return per_chunk(
        WORK / "register" / "{dataset}" / "{sequence}" / "{chunk}", sequences
    )


def dataset_annotations(dataset):
    """The annotations that say which frames are smiles: labels.csv or the ELAN files."""
    if dataset == "psych":
        return [DATA / "psych" / "labels.csv"]
    conversations = sorted({s.conversation for s in MANIFEST.select("convo")})
    return [
        DATA / "convo" / c / f"{c}_{side}.eaf"
        for c in conversations
        for side in ("C1", "C2")
    ]


def experiment1_inputs(wildcards):
    """Smile tables, interactions and, per target subject, the b-vectors of every
    sequence in the AAM built without that subject (7.3)."""
    inputs = {
        "psych_smiles": WORK / "model" / "psych" / "smiles.csv",
        "convo_smiles": WORK / "model" / "convo" / "smiles.csv",
        "interactions": WORK / "model" / "convo" / "interactions.csv",
    }
    for dataset in ("psych", "convo"):
        subjects = sorted({s.subject for s in MANIFEST.select(dataset)})
        inputs[f"{dataset}_bvectors"] = [
            WORK / "model" / dataset / f"bvectors_without_{subject}.csv"
            for subject in subjects
        ]
    return inputs


def synthetic_data_root(wildcards):
    """Every file and folder of the synthetic data root."""
    files = [DATA / "manifest.yaml", DATA / "psych" / "labels.csv"]
    for seq in MANIFEST.sequences:
        files += [
            DATA / seq.path,
            DATA / "annotations" / seq.dataset / f"{seq.sequence}.csv",
            DATA / "truth" / seq.dataset / seq.sequence,
        ]
    return files + dataset_annotations("convo")


def synthetic_smile_inputs(wildcards):
    """The psych frames and ground truth of the first subject, with the labels."""
    seqs = MANIFEST.select("psych", MANIFEST.subjects[0])
    return {
        "labels": DATA / "psych" / "labels.csv",
        "manifest": DATA / "manifest.yaml",
        "frames": [DATA / s.path for s in seqs],
        "truth": [DATA / "truth" / "psych" / s.sequence for s in seqs],
    }


def utm_figure_inputs(wildcards):
    """The first sequence's raw frames and its first chunk of cleaned frames."""
    seq = MANIFEST.sequences[0]
    return {
        "raw": DATA / seq.path,
        "chunk": WORK / "clean" / seq.dataset / seq.sequence / "0000",
    }


def landmarks_file(dataset, sequence):
    """The landmarks a sequence is registered with: its track (`register.method: dense`:
    its annotated frame's alone), or the synthetic truth."""
    if CFG["register"]["landmarks"] == "truth":
        if not SYNTHETIC:
            raise ValueError("register.landmarks: 'truth' needs the synthetic data set")
        return DATA / "truth" / dataset / sequence  # a folder: its landmarks.csv
    if CFG["register"]["method"] == "dense":
        return annotation_file(MANIFEST.get(dataset, sequence))
    return WORK / "track" / dataset / f"{sequence}.csv"


def register_landmarks(wildcards):
    return landmarks_file(wildcards.dataset, wildcards.sequence)


def registration_eval_inputs(wildcards):
    """Registered chunks, cleaning QC, raw frames and truth of every sequence of a dataset."""
    sequences = MANIFEST.select(wildcards.dataset)
    ref = mask_sequence()
    return {
        "registered": registered_chunks(wildcards.dataset),
        "clean_qc": per_sequence(
            WORK / "clean" / "{dataset}" / "{sequence}" / "qc.csv", sequences
        ),
        "raw": [DATA / s.path for s in sequences],
        "truth": [DATA / "truth" / s.dataset / s.sequence for s in sequences],
        "mask": WORK / "register" / "mask.obj",
        "reference_qc": WORK / "clean" / ref.dataset / ref.sequence / "qc.csv",
        "reference_raw": DATA / ref.path,
        "reference_truth": DATA / "truth" / ref.dataset / ref.sequence,
    }


def registration_figure_inputs(wildcards):
    """Per subject: its first psych sequence's first registered and cleaned chunk."""
    sequences = [MANIFEST.select("psych", s)[0] for s in MANIFEST.subjects]
    return {
        "registered": per_sequence(
            WORK / "register" / "{dataset}" / "{sequence}" / "0000", sequences
        ),
        "clean_qc": per_sequence(
            WORK / "clean" / "{dataset}" / "{sequence}" / "qc.csv", sequences
        ),
        "landmarks": [landmarks_file(s.dataset, s.sequence) for s in sequences],
        "mask": WORK / "register" / "mask.obj",
    }


def aam_inputs(wildcards):
    """An AAM of a data set's smile frames: every registered chunk, the smile table, the mask."""
    return {
        "registered": registered_chunks(wildcards.dataset),
        "smiles": WORK / "model" / wildcards.dataset / "smiles.csv",
        "mask": WORK / "register" / "mask.obj",
    }


def registered_sequence_chunks(dataset, sequence):
    """The registered chunk folders of one sequence."""
    return per_chunk(
        WORK / "register" / "{dataset}" / "{sequence}" / "{chunk}",
        [MANIFEST.get(dataset, sequence)],
    )


def sequence_aam_inputs(wildcards):
    """A per-sequence AAM: that sequence's registered chunks, the smile table, the mask."""
    return {
        "registered": registered_sequence_chunks(wildcards.dataset, wildcards.sequence),
        "smiles": WORK / "model" / wildcards.dataset / "smiles.csv",
        "mask": WORK / "register" / "mask.obj",
    }


def fig6_5_inputs(wildcards):
    """Fig. 6.5: the b-vectors of the first psych sequence, from its own AAM (as in 7.5)."""
    seq = MANIFEST.select("psych")[0]
    return {
        "bvectors": WORK
        / "model"
        / seq.dataset
        / "per_sequence"
        / f"bvectors_{seq.sequence}.csv"
    }


def registration_mask_inputs(wildcards):
    """:func:`mask_inputs`, plus the reference's true landmarks when registering with them."""
    inputs = mask_inputs(wildcards)
    if CFG["register"]["landmarks"] == "truth":
        seq = mask_sequence()
        inputs["truth"] = landmarks_file(seq.dataset, seq.sequence)
    return inputs


def track_eval_inputs(wildcards):
    """Every track of a dataset and its ground truth (synthetic data only)."""
    sequences = MANIFEST.select(wildcards.dataset)
    return {
        "tracks": per_sequence(WORK / "track" / "{dataset}" / "{sequence}.csv", sequences),
        "truth": per_sequence(DATA / "truth" / "{dataset}" / "{sequence}", sequences),
    }


def longest_sequence(dataset):
    """The sequence of a dataset with the most frames."""
    return max(MANIFEST.select(dataset), key=lambda s: s.n_frames)


def tracking_figure_inputs(wildcards):
    """The first psych smile's tracks and the longest conversation capture's."""
    smile = MANIFEST.select("psych")[0]
    convo = longest_sequence("convo")
    clean = WORK / "clean"
    return {
        "smile_qc": clean / smile.dataset / smile.sequence / "qc.csv",
        "smile_chunks": per_chunk(clean / "{dataset}" / "{sequence}" / "{chunk}", [smile]),
        "smile_tracks": WORK / "track" / smile.dataset / f"{smile.sequence}.csv",
        "convo_qc": clean / convo.dataset / convo.sequence / "qc.csv",
        "convo_chunks": per_chunk(clean / "{dataset}" / "{sequence}" / "{chunk}", [convo]),
        "convo_tracks": WORK / "track" / convo.dataset / f"{convo.sequence}.csv",
        "convo_truth": DATA / "truth" / convo.dataset / convo.sequence,
        "convo_annotation": annotation_file(convo),
    }


def all_targets(wildcards):
    """Every table and figure of the workflow (and, on synthetic data, the evaluations
    against the ground truth)."""
    tables = [
        "exp1_classification.csv",
        "exp1_confusion.csv",
        "tables/table7_1_sequences.csv",
        "exp2_amplitude_summary.csv",
        "exp3_predicted_classification.csv",
        "exp4_predicted_similarity.csv",
        "stimuli/study_design.csv",
        "figures/fig4_20_unified_texture_map.png",
        "figures/fig5_21_registered_frames.png",
        "figures/fig6_5_polynomial_fit.png",
        "figures/fig7_11_14_predicted_curves.png",
    ]
    if SYNTHETIC:
        tables += ["figures/fig3_12_synthetic_smiles.png", "figures/fig5_17_tracked_smile.png"]
        for dataset in ("psych", "convo"):
            tables += [
                f"eval/tracking_{dataset}_summary.csv",
                f"eval/registration_{dataset}_summary.csv",
            ]
    return [RESULTS / t for t in tables]
