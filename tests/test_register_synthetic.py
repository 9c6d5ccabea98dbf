"""Dense registration of synthetic captures, measured against their ground truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from synthetic_config import micro_raw

from fourdface.config import Settings, resolve_config, synth_config
from fourdface.io.obj import read_obj
from fourdface.io.truth import read_canonical
from fourdface.mesh import count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.register import auto_mask, register_frame
from fourdface.register.evaluate import canonical_of, frame_errors
from fourdface.stages.clean import preprocess_frame
from fourdface.stages.synth import synth_frame
from fourdface.synth import chart, face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest

pytestmark = pytest.mark.slow  # three synthetic captures, cleaned: ~30 s

VERTICES = 1500
# (sequence, frame): the reference frame of subject A, then another subject's smile
FRAMES = [("A_D_closed_01", 0), ("C_D_open_01", 0), ("C_D_open_01", 5)]


@pytest.fixture(scope="module")
def captures(tmp_path_factory) -> dict:
    """Raw + cleaned synthetic frames with their truth and true landmarks."""
    raw_config = micro_raw()
    raw_config["presets"]["micro"]["synth"]["vertices"] = VERTICES
    config = resolve_config(raw_config, "micro")
    settings = Settings.from_mapping(config)
    manifest = plan_manifest(synth_config(config))
    out = tmp_path_factory.mktemp("captures")
    frames = {}
    for name, k in FRAMES:
        seq = manifest.get("psych", name)
        identity = identity_for(seq.subject, config["seed"])
        expression = expression_track(
            synth_config(config), sequence_scenario(synth_config(config), seq)
        ).at(k)
        folder = out / name
        folder.mkdir(exist_ok=True)
        synth_frame(synth_config(config), seq, identity, expression, k, folder, folder)
        raw = folder / f"frame_{k:05d}.obj"
        cleaned = folder / f"clean_{k:05d}.obj"
        preprocess_frame(raw, cleaned, clean=settings.clean, utm=settings.utm)
        frames[(name, k)] = {
            "raw": read_obj(raw, load_texture=False),
            "cleaned": read_obj(cleaned),
            "canonical": read_canonical(folder / f"frame_{k:05d}.npz"),
            "landmarks": face.landmarks(identity, expression),
        }
    return frames


@pytest.fixture(scope="module")
def mask_and_st(captures):
    ref = captures[FRAMES[0]]
    cleaned = ref["cleaned"]
    mask = auto_mask(cleaned.vertices, cleaned.faces, ref["landmarks"], 0.35)
    st = canonical_of(cleaned.vertices, ref["raw"].vertices, ref["canonical"])
    return mask, st[mask.source_vertices]


def test_auto_mask_keeps_the_face_and_nothing_else(mask_and_st) -> None:
    mask, st = mask_and_st
    counts = count_topology(CaptureMesh(mask.vertices, mask.faces))
    assert counts.components == 1 and counts.face_components == 1
    assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
    assert np.isfinite(st).all()
    s, t = st[:, 0], st[:, 1]
    # ears, chest and neck out; the hairline too; eyes, nose, mouth and chin in
    assert np.abs(s).max() < chart.S_EAR - 0.18
    assert t.min() > chart.T_THROAT and t.max() < chart.T_HAIRLINE
    assert t.min() < chart.T_CHIN and t.max() > chart.T_BROW
    truth_face = chart.face_region(st)
    assert truth_face.mean() > 0.9


def _register(captures, mask, key):
    frame = captures[key]
    cleaned = frame["cleaned"]
    return register_frame(
        mask,
        cleaned.vertices,
        cleaned.faces,
        frame["landmarks"],
        uv=cleaned.vertex_uv(),
        utm=cleaned.texture,
        texture_size=128,
    )


def test_registration_is_accurate_given_true_landmarks(captures, mask_and_st) -> None:
    mask, st = mask_and_st
    results = {}
    for key in FRAMES:
        registered = _register(captures, mask, key)
        frame = captures[key]
        errors = frame_errors(
            registered.vertices,
            mask.faces,
            st,
            frame["cleaned"].vertices,
            frame["cleaned"].faces,
            frame["raw"].vertices,
            frame["canonical"],
            frame["landmarks"],
        )
        results[key] = (registered, errors.summary())
    # registered frames of different subjects share the mask's topology
    shapes = {r.vertices.shape for r, _ in results.values()}
    assert shapes == {(len(mask), 3)}
    for registered, summary in results.values():
        assert summary["to_surface_max_mm"] < 1e-6  # snapping leaves every vertex on it
        # measured 1.8-1.9 % (mean) and 4.9-5.6 % (95th percentile) inter-subject at this
        # resolution: TPS error grows away from the 28 landmarks (module notes of evaluate)
        assert summary["error_pct_iod"] < 2.5
        assert summary["error_p95_pct_iod"] < 7.5
        assert registered.texture.shape == (128, 128, 3)
        assert sum(registered.snapped.case_counts().values()) == len(mask)
    # the reference registered to itself with its own landmarks barely moves
    assert results[FRAMES[0]][1]["error_pct_iod"] < 0.8  # measured 0.43 %


def test_registered_texture_shows_the_frame(captures, mask_and_st) -> None:
    """The registered texture, sampled at the mask's vertices, is the UTM at their uv."""
    mask, _ = mask_and_st
    registered = _register(captures, mask, FRAMES[1])
    utm = captures[FRAMES[1]]["cleaned"].texture
    size, side = registered.texture.shape[0], utm.shape[0]

    def sample(image, uv, n):
        rows = np.clip(((1 - uv[:, 1]) * n).astype(int), 0, n - 1)
        cols = np.clip((uv[:, 0] * n).astype(int), 0, n - 1)
        return image[rows, cols].astype(float)

    centroids = mask.uv[mask.faces].mean(axis=1)
    frame_uv = registered.uv[mask.faces].mean(axis=1)
    difference = np.abs(sample(registered.texture, centroids, size) - sample(utm, frame_uv, side))
    assert np.median(difference) < 10


def test_input_errors_are_named(captures, mask_and_st, tmp_path: Path) -> None:
    from fourdface.errors import CaptureFormatError

    mask, _ = mask_and_st
    cleaned = captures[FRAMES[1]]["cleaned"]
    with pytest.raises(CaptureFormatError, match="28"):
        register_frame(mask, cleaned.vertices, cleaned.faces, np.zeros((20, 3)))
    with pytest.raises(CaptureFormatError, match="does not exist"):
        read_canonical(tmp_path / "missing.npz")
