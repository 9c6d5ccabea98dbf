"""Registration between subjects (``register.spline``) against the synthetic truth."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_config import default_size_micro

from fourdface.config import Settings, synth_config
from fourdface.io.cleaned import read_frame_surface
from fourdface.io.landmarks import inter_ocular_distance
from fourdface.io.obj import read_obj
from fourdface.io.truth import read_canonical
from fourdface.register import auto_mask
from fourdface.register.evaluate import ChartPositions, canonical_of
from fourdface.register.frames import register_frame
from fourdface.stages.clean import preprocess_chunk
from fourdface.stages.synth import synth_frame
from fourdface.synth import face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest

pytestmark = pytest.mark.slow  # two synthetic frames at the default preset's size, cleaned

MASK_SEQUENCE, OTHER_SEQUENCE = "A_D_open_01", "C_D_open_01"
ANNOTATION_NOISE_MM = 0.8
"""Per-coordinate spread of the landmarks' simulated error, on the mask's and on the
other frame's: 1.3 mm, about 1.4 % IOD per landmark, as the workflow's subject-mean
annotations (``benchmarks/README.md``)."""


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> dict:
    """The annotated (first) frame of two subjects' smiles, cleaned, with their truth."""
    config = default_size_micro([0, 1, 0, 0])
    manifest = plan_manifest(synth_config(config))
    settings = Settings.from_mapping(config)
    out = tmp_path_factory.mktemp("between")
    frames = {}
    for name in (MASK_SEQUENCE, OTHER_SEQUENCE):
        seq = manifest.get("psych", name)
        identity = identity_for(seq.subject, config["seed"])
        track = expression_track(synth_config(config), sequence_scenario(synth_config(config), seq))
        raw_dir, truth_dir = out / name / "raw", out / name / "truth"
        raw_dir.mkdir(parents=True)
        truth_dir.mkdir()
        synth_frame(synth_config(config), seq, identity, track.at(0), 0, raw_dir, truth_dir)
        chunk = out / name / "clean"
        preprocess_chunk(
            [raw_dir / "frame_00000.obj"], 0, chunk, clean=settings.clean, utm=settings.utm
        )
        frames[name] = {
            "frame": read_frame_surface(chunk / "frame_00000.obj"),
            "raw": read_obj(raw_dir / "frame_00000.obj", load_texture=False),
            "canonical": read_canonical(truth_dir / "frame_00000.npz"),
            "landmarks": face.landmarks(identity, track.at(0)),
        }
    return frames


def _errors(pair: dict, noise_mm: float, spline: str) -> np.ndarray:
    """% IOD correspondence error of each mask vertex on the other subject's frame."""
    ref, other = pair[MASK_SEQUENCE], pair[OTHER_SEQUENCE]
    rng = np.random.default_rng(7)
    mask_landmarks = ref["landmarks"] + rng.normal(0.0, noise_mm, (28, 3))
    landmarks = other["landmarks"] + rng.normal(0.0, noise_mm, (28, 3))
    frame = ref["frame"]
    mask = auto_mask(frame.vertices, frame.faces, mask_landmarks, 0.35)
    st = canonical_of(frame.vertices, ref["raw"].vertices, ref["canonical"])[mask.source_vertices]
    target = other["frame"]
    registered = register_frame(mask, target.vertices, target.faces, landmarks, spline=spline)
    truth = ChartPositions(other["raw"].vertices, other["canonical"])(st)
    error = np.linalg.norm(registered.vertices - truth, axis=1)
    return 100.0 * error[np.isfinite(error)] / inter_ocular_distance(other["landmarks"])


def test_biharmonic_spline_between_subjects(pair) -> None:
    exact = {s: _errors(pair, 0.0, s) for s in ("thin_plate", "biharmonic")}
    noisy = {s: _errors(pair, ANNOTATION_NOISE_MM, s) for s in ("thin_plate", "biharmonic")}
    # with the true landmarks both are at the floor of 28 landmarks between two faces
    # (measured: 1.65 / 5.6 % mean / p95 thin plate, 1.56 / 4.5 % biharmonic)
    assert exact["biharmonic"].mean() < 1.8
    assert exact["biharmonic"].mean() <= exact["thin_plate"].mean() + 0.05
    assert np.percentile(exact["biharmonic"], 95) < 5.0
    assert np.percentile(exact["biharmonic"], 95) <= np.percentile(exact["thin_plate"], 95)
    # from noisy landmarks r^2 log r carries their error out onto the cheeks and the jaw
    # (measured: 4.2 / 12.7 % thin plate, 2.5 / 5.7 % biharmonic; over four draws of the
    # noise the biharmonic's mean is 0.60-0.73 times the thin plate's, its p95 0.45-0.65)
    assert noisy["biharmonic"].mean() < 0.8 * noisy["thin_plate"].mean()
    assert np.percentile(noisy["biharmonic"], 95) < 0.7 * np.percentile(noisy["thin_plate"], 95)
    assert noisy["biharmonic"].mean() < 2.8
    assert np.percentile(noisy["biharmonic"], 95) < 6.5


def test_unknown_spline_is_refused(pair) -> None:
    with pytest.raises(ValueError, match="spline"):
        _errors(pair, 0.0, "cubic")
