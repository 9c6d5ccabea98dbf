"""A subject's annotations averaged through the dense maps, against the synthetic truth."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_config import default_size_micro

from fourdface import layout
from fourdface.config import Settings, synth_config
from fourdface.io.cleaned import cleaned_frame_sources, read_frame_surface
from fourdface.io.landmarks import inter_ocular_distance, read_landmark_track, write_landmark_track
from fourdface.register.consensus import subject_consensus, trimmed_mean
from fourdface.stages.clean import preprocess_chunk, sequence_qc
from fourdface.stages.register import subject_annotations
from fourdface.stages.synth import synth_frame
from fourdface.synth import face
from fourdface.synth.generate import annotate, expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest, stream

pytestmark = pytest.mark.slow  # five annotated frames of subject A, cleaned: ~15 s


@pytest.fixture(scope="module")
def captures(tmp_path_factory) -> dict:
    """The annotated frame of five psych captures of subject A (each in its own head pose),
    cleaned, with a simulated annotation (2.49 % IOD off) and the true landmarks."""
    config = default_size_micro([2, 1, 2, 0])
    settings = Settings.from_mapping(config)
    sequences = plan_manifest(synth_config(config)).select("psych", "A")
    identity = identity_for("A", config["seed"])
    out = tmp_path_factory.mktemp("captures")
    qcs, annotations, truth = [], [], []
    for seq in sequences:
        expression = expression_track(
            synth_config(config), sequence_scenario(synth_config(config), seq)
        ).at(seq.annotated_frame)
        raw_dir, clean_dir = out / seq.sequence / "raw", out / seq.sequence / "clean"
        raw_dir.mkdir(parents=True)
        synth_frame(
            synth_config(config), seq, identity, expression, seq.annotated_frame, raw_dir, raw_dir
        )
        raw = raw_dir / f"frame_{seq.annotated_frame:05d}.obj"
        chunk = clean_dir / f"{seq.annotated_frame // 10:04d}"
        preprocess_chunk([raw], seq.annotated_frame, chunk, clean=settings.clean, utm=settings.utm)
        qcs.append(clean_dir / "qc.csv")
        sequence_qc([chunk]).to_csv(qcs[-1], index=False)
        rng = stream(config["seed"], "psych", seq.sequence, "annotator")
        # independent errors only: the consensus's own property
        noise = config["synth"]["annotator"]["sequence_pct_iod"]
        noisy = annotate(identity, expression, rng, noise)
        annotations.append(out / f"{seq.sequence}_annotation.csv")
        write_landmark_track(annotations[-1], [seq.annotated_frame], noisy[None])
        truth.append(face.landmarks(identity, expression))
    return {"sequences": sequences, "qc": qcs, "annotations": annotations, "truth": truth}


def _error_pct(points: np.ndarray, truth: list[np.ndarray]) -> np.ndarray:
    """Mean landmark error of each capture, % of its IOD."""
    t = np.stack(truth)
    return np.linalg.norm(points - t, axis=2).mean(axis=1) / inter_ocular_distance(t) * 100


def test_the_subject_consensus_halves_the_annotation_error(captures) -> None:
    frames, own = [], []
    for qc, annotation, seq in zip(
        captures["qc"], captures["annotations"], captures["sequences"], strict=True
    ):
        frames.append(
            read_frame_surface(cleaned_frame_sources(qc).loc[seq.annotated_frame, "path"])
        )
        own.append(read_landmark_track(annotation)[1][0])
    found = subject_consensus(frames, own)
    assert found.used.all() and (found.residual < 0.5).all()
    before = _error_pct(np.stack(own), captures["truth"])
    after = _error_pct(found.landmarks, captures["truth"])
    # five captures: the random error falls by about sqrt(5); the maps add their own
    assert 2.0 < before.mean() < 3.0
    assert after.mean() < 0.65 * before.mean()
    assert (after < before).all()
    # carried onto the reference frame, each annotation keeps its own error
    carried = _error_pct(found.carried, [captures["truth"][0]] * len(frames))
    np.testing.assert_allclose(carried, before, atol=0.5)


def test_the_subject_annotations_stage_writes_every_sequence(captures, tmp_path) -> None:
    sequences = captures["sequences"]
    table = subject_annotations(
        captures["qc"], captures["annotations"], sequences, tmp_path, dense=None
    )
    assert table["used"].all() and len(table) == len(sequences)
    assert (table["moved_pct_iod"] > 0).all()
    for seq, truth in zip(sequences, captures["truth"], strict=True):
        frames, points, _ = read_landmark_track(
            layout.subject_annotation(tmp_path, seq.dataset, seq.sequence)
        )
        assert frames.tolist() == [seq.annotated_frame]
        assert _error_pct(points, [truth]).item() < 2.0


def test_the_trimmed_mean_ignores_a_failed_map() -> None:
    rng = np.random.default_rng(0)
    truth = rng.normal(size=(28, 3)) * 30
    points = truth + rng.normal(scale=0.5, size=(9, 28, 3))
    points[3] += 40.0  # one capture mapped to the wrong place
    assert np.abs(trimmed_mean(points) - truth).max() < 1.0
    assert np.abs(points.mean(0) - truth).min() > 4.0  # what the plain mean gives
