"""The workflow on data roots that look like what capture rigs and public data sets write
(issue #33): hyphenated and lower-case subject IDs, ``Take001_0001.obj`` frame names, JPEG
textures, metres, psych only, a single subject, no annotations (tests/foreign_roots.py).

Each root goes the way a user's goes: ``fourdface manifest --init``, the labels filled in,
``fourdface manifest ROOT --check``, then Snakemake with nothing set but ``data_root``.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from foreign_roots import (
    COMBINED,
    SUBJECT_IDS,
    Variant,
    check_root,
    generated_root,
    init_root,
    job_counts,
    make_foreign,
    planned_outputs,
    planned_root,
    snakemake,
    tiny_config,
)

from fourdface.config import load_config
from fourdface.io.manifest import MM_PER_UNIT, Manifest, Sequence, chunks, obj_files, read_manifest
from fourdface.io.obj import read_obj

# name of the root folder (the manifest's name, so the run folder's) -> variant
VARIANTS = {
    # hyphens, lower case, Take names, JPEG, metres, annotated; psych and convo
    "rig-capture": Variant(units="m"),
    "psych-only": Variant(datasets=("psych",)),
    "one-subject": Variant(only_subject="B"),
    "no-annotations": Variant(annotations=False),
}


@pytest.fixture(scope="module")
def planned_source(tmp_path_factory) -> Path:
    """The `tiny` preset's data root in the generator's layout, without meshes."""
    return planned_root(tiny_config(), tmp_path_factory.mktemp("planned") / "source")


def generator_frame(source: Path, seq: Sequence, frame: int) -> Path:
    """The generator's OBJ of frame ``frame`` of the foreign psych sequence ``seq``."""
    subject = {v: k for k, v in SUBJECT_IDS.items()}[seq.subject]
    name = subject + seq.sequence[len(seq.subject) :]
    return source / "psych" / name / f"frame_{frame:05d}.obj"


def foreign(source: Path, root: Path, variant: Variant, fps: int) -> None:
    """``root`` made from ``source`` as ``variant`` says, initialised and checked."""
    labels = make_foreign(source, root, variant)
    written = init_root(root, labels, fps=fps)
    assert written.units == variant.units, "manifest --init guessed the units wrongly"
    status, output = check_root(root)
    assert status == 0, output


@pytest.mark.parametrize("name", list(VARIANTS))
def test_foreign_root_is_initialised_checked_and_planned(
    planned_source, tmp_path, name: str
) -> None:
    variant, source = VARIANTS[name], planned_source
    root = tmp_path / name
    foreign(source, root, variant, fps=tiny_config()["synth"]["fps"])
    manifest = read_manifest(root)
    kept = {SUBJECT_IDS[s] for s in read_manifest(planned_source).subjects}
    if variant.only_subject:
        kept = {SUBJECT_IDS[variant.only_subject]}
    assert set(manifest.subjects) == kept
    assert all(s.subject in SUBJECT_IDS.values() for s in manifest.sequences)
    for seq in manifest.sequences:
        names = [f.name for f in obj_files(root / seq.path)]
        take = names[0][: len("Take001")]
        assert names == [f"{take}_{k:04d}.obj" for k in range(1, seq.n_frames + 1)]
    # the last frame: its MTL and JPEG found through the rewritten names, in the root's units
    seq = manifest.select("psych")[-1]
    frame = read_obj(obj_files(root / seq.path)[-1], load_texture=False)
    assert frame.texture_path.suffix == ".jpg"
    original = read_obj(generator_frame(source, seq, seq.n_frames - 1), load_texture=False)
    np.testing.assert_allclose(frame.vertices * MM_PER_UNIT[variant.units], original.vertices)
    if "convo" not in variant.datasets or variant.only_subject:
        assert not manifest.select("convo")
    labels = pd.read_csv(root / "psych" / "labels.csv", dtype=str, keep_default_na=False)
    assert labels["validated"].isin(["True", "False"]).all()

    result = snakemake(tmp_path / "work", "-n", "all", "--config", f"data_root={root}")
    log = result.stdout + result.stderr
    assert result.returncode == 0, log
    counts = job_counts(result.stdout)
    chunk_frames = load_config()["chunk_frames"]  # the `default` preset's
    n_chunks = sum(len(chunks(s.n_frames, chunk_frames)) for s in manifest.sequences)
    assert counts["clean_chunk"] == n_chunks
    automatic = 0 if variant.annotations else len(manifest.sequences)
    assert counts.get("initialise_landmarks", 0) == automatic
    # the registration mask from a subject the data has, chosen without a setting
    assert counts["registration_mask"] == 1
    if not manifest.select("convo"):
        assert not {"experiment3", "experiment4"} & set(counts)  # they need conversations
    if len(manifest.subjects) < 2:
        assert "experiment1" not in counts  # leave one subject out needs two
    # every output in the run folder of this data root, none in the default run's
    outputs = planned_outputs(result.stdout)
    assert outputs
    assert all(p.startswith(f"runs/{name}-default-seed0-") for p in outputs), outputs[:5]


def smile_frames(smiles: pd.DataFrame) -> set[tuple[str, int]]:
    """(sequence, frame) of every frame inside a smile of a smile table (stop exclusive)."""
    return {
        (seq, k)
        for seq, start, stop in zip(
            smiles["sequence"], smiles["start"], smiles["stop"], strict=True
        )
        for k in range(start, stop)
    }


def check_run(manifest: Manifest, source: Path, work: Path, results: Path) -> None:
    """What a run of a foreign root to experiment 1 must have made: every frame cleaned,
    in mm (the extent of the generator's mm original, ``source``), the automatic
    annotations, the smile frames registered, one b-vector per smile frame in every AAM
    without a subject, and experiment 1's row of each psych subject."""
    for seq in manifest.sequences:
        qc = pd.read_csv(work / "clean" / seq.dataset / seq.sequence / "qc.csv")
        assert len(qc) == seq.n_frames and qc["ok"].all(), f"{seq.key}: a frame not cleaned"
        assert (work / "annotations" / seq.dataset / f"{seq.sequence}.csv").is_file()
    # cleaned frames in mm: the first psych frame's extent is the generated original's
    seq = manifest.select("psych")[0]
    original = generator_frame(source, seq, 0)
    cleaned = work / "clean" / "psych" / seq.sequence / "0000" / "frame_00000.obj"
    extent = np.ptp(read_obj(cleaned).vertices, axis=0)
    expected = np.ptp(read_obj(original).vertices, axis=0)
    np.testing.assert_allclose(extent, expected, rtol=0.1)

    for dataset in ("psych", "convo"):
        smiles = pd.read_csv(work / "model" / dataset / "smiles.csv")
        wanted = smile_frames(smiles)
        for subject in sorted({s.subject for s in manifest.select(dataset)}):
            path = work / "model" / dataset / f"bvectors_without_{subject}.csv"
            rows = pd.read_csv(path, usecols=["sequence", "frame"])
            found = set(zip(rows["sequence"], rows["frame"], strict=True))
            assert len(rows) == len(wanted) and found == wanted, f"{path}: not one row a frame"
        for seq in manifest.select(dataset):
            frames = {k for s, k in wanted if s == seq.sequence} or set(range(seq.n_frames))
            folder = work / "register" / dataset / seq.sequence
            registered = {int(p.stem[len("frame_") :]) for p in folder.glob("*/frame_*.npz")}
            assert registered == frames, f"{seq.key}: registered frames"
    table = pd.read_csv(results / "exp1_classification.csv")
    psych = table[table["dataset"] == "psych"]
    assert set(psych["subject"]) == {*manifest.subjects, "mean"}


@pytest.mark.slow
def test_combined_foreign_root_runs_to_experiment1(tmp_path) -> None:
    """Hyphenated lower-case IDs, Take names, JPEG, metres and no annotations at once, run
    from the raw frames to experiment 1's table: 65-119 s on a shared 2-core machine."""
    started = time.monotonic()
    config = tiny_config(
        psych_validated={"A": [1, 0, 1, 0], "B": [1, 0, 1, 0], "C": [1, 0, 1, 0]},
        psych_duration_s={"mean": 2.0, "sd": 0.3, "min": 1.6, "max": 2.5},
        conversations=1,
        conversation_s=6.0,
    )
    source = generated_root(config, tmp_path / "generated")
    root = tmp_path / "rig-capture"
    foreign(source, root, COMBINED, fps=config["synth"]["fps"])
    manifest = read_manifest(root)
    assert manifest.units == "m"
    assert manifest.subjects == ["P-03", "P-07", "p-12"]

    workdir = tmp_path / "work"
    args = ["--cores", "2", "experiment1", "--config", f"data_root={root}", "preset=tiny"]
    result = snakemake(workdir, *args, timeout=3600)
    assert result.returncode == 0, (result.stdout + result.stderr)[-6000:]
    # the run's outputs in its own folder, nothing in the default run's
    assert not {"results", "work", "logs", "data"} & {p.name for p in workdir.iterdir()}
    (run,) = (workdir / "runs").iterdir()
    assert run.name.startswith("rig-capture-tiny-seed0-")
    assert str(root) in (run / "run.yaml").read_text()
    check_run(manifest, source, run / "work", run / "results")
    print(f"foreign root to experiment 1: {time.monotonic() - started:.0f} s")
