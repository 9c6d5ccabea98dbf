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


def annotation(wildcards):
    """The one annotated frame of a sequence (28 named landmarks)."""
    return DATA / "annotations" / wildcards.dataset / f"{wildcards.sequence}.csv"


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
        "annotation": DATA / "annotations" / seq.dataset / f"{seq.sequence}.csv",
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
    inputs = {}
    for dataset in ("psych", "convo"):
        subjects = sorted({s.subject for s in MANIFEST.select(dataset)})
        inputs[f"{dataset}_aams"] = [
            WORK / "model" / dataset / f"aam_without_{subject}.npz"
            for subject in subjects
        ]
        inputs[f"{dataset}_registered"] = registered_chunks(dataset)
        inputs[f"{dataset}_annotations"] = dataset_annotations(dataset)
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
