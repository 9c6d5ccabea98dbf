"""Automatic landmark initialisation from one annotated reference frame (issue #10)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from synthetic_config import micro_raw

from fourdface.config import resolve_config, synth_config
from fourdface.errors import CaptureFormatError
from fourdface.io.landmarks import N_LANDMARKS, inter_ocular_distance, landmark_groups
from fourdface.io.obj import read_obj
from fourdface.landmarks import LandmarkInitError, initialise_landmarks, landmark_errors_pct_iod
from fourdface.landmarks.init import Similarity, similarity_fit, template_reference
from fourdface.mesh.surface import closest_surface_points
from fourdface.stages.synth import synth_frame
from fourdface.synth import face
from fourdface.synth.generate import expression_track, planned_sequence, sequence_scenario
from fourdface.synth.identity import identity_for


@pytest.fixture(scope="module")
def config() -> dict:
    # finer than the micro preset's 600 vertices, so that the fit has a face to work on
    config = resolve_config(micro_raw(), "micro")
    config["synth"]["vertices"] = 2500
    return config


def _frame(config: dict, sequence: str, k: int, out: Path):
    """Raw frame ``k`` of a synthetic psych sequence and its true landmarks (28, 3) mm."""
    seq = planned_sequence(synth_config(config), "psych", sequence)
    identity = identity_for(seq.subject, config["seed"])
    expression = expression_track(
        synth_config(config), sequence_scenario(synth_config(config), seq)
    ).at(k)
    out.mkdir(parents=True, exist_ok=True)
    synth_frame(synth_config(config), seq, identity, expression, k, out, out)
    mesh = read_obj(out / f"frame_{k:05d}.obj", load_texture=False)
    return mesh, face.landmarks(identity, expression)


@pytest.fixture(scope="module")
def frames(config, tmp_path_factory):
    out = tmp_path_factory.mktemp("frames")
    reference = _frame(config, "A_D_closed_01", 0, out / "a")
    target = _frame(config, "C_D_open_01", 6, out / "c")  # another subject, mid smile
    return reference, target


def test_similarity_fit_recovers_a_known_transform() -> None:
    rng = np.random.default_rng(1)
    points = rng.normal(size=(50, 3)) * 30
    truth = Similarity(
        1.2,
        Rotation.from_euler("xyz", [10, -25, 40], degrees=True).as_matrix(),
        np.array([5.0, -3.0, 12.0]),
    )
    fit = similarity_fit(points, truth.apply(points))
    assert fit.scale == pytest.approx(1.2)
    np.testing.assert_allclose(fit.rotation, truth.rotation, atol=1e-10)
    np.testing.assert_allclose(fit.apply(points), truth.apply(points), atol=1e-9)


def test_a_moved_copy_of_the_reference_gets_its_own_landmarks_back(frames) -> None:
    (mesh, truth), _ = frames
    moved = Similarity(
        1.08,
        Rotation.from_euler("yx", [20, -8], degrees=True).as_matrix(),
        np.array([15.0, -9.0, 30.0]),
    )
    target_vertices = moved.apply(mesh.vertices)
    reference_landmarks = closest_surface_points(truth, mesh.vertices, mesh.faces)[0].xyz(
        mesh.vertices, mesh.faces
    )
    points, diagnostics = initialise_landmarks(
        mesh.vertices, mesh.faces, reference_landmarks, target_vertices, mesh.faces
    )
    expected = moved.apply(reference_landmarks)
    iod = inter_ocular_distance(expected)
    error = np.linalg.norm(points - expected, axis=1)
    assert error.max() < 0.02 * iod, error
    assert diagnostics.scale == pytest.approx(1.08, rel=0.01)
    assert diagnostics.rotation_deg == pytest.approx(21.5, abs=1.5)
    # every returned point lies on the target surface
    _, distance = closest_surface_points(points, target_vertices, mesh.faces)
    assert distance.max() < 1e-6


def test_another_subject_is_initialised_within_a_few_percent_iod(frames) -> None:
    (ref_mesh, ref_truth), (mesh, truth) = frames
    points, diagnostics = initialise_landmarks(
        ref_mesh.vertices, ref_mesh.faces, ref_truth, mesh.vertices, mesh.faces
    )
    assert points.shape == (N_LANDMARKS, 3)
    errors = landmark_errors_pct_iod(points, truth)
    assert set(errors) == {*landmark_groups(), "all"}
    # the rigid alignment alone (no non-rigid fit) must be worse than the whole method,
    # and the whole method must land near the truth: a few % IOD, not a misalignment
    rigid, _ = initialise_landmarks(
        ref_mesh.vertices, ref_mesh.faces, ref_truth, mesh.vertices, mesh.faces, smoothing=()
    )
    assert errors["all"] < 8.0, errors
    assert errors["all"] <= landmark_errors_pct_iod(rigid, truth)["all"] + 0.5
    assert diagnostics.nonrigid_rms_mm < diagnostics.rigid_rms_mm
    record = diagnostics.to_record()
    assert record["init_method"] == "auto" and record["init_seconds"] > 0
    _, distance = closest_surface_points(points, mesh.vertices, mesh.faces)
    assert distance.max() < 1e-6


def test_errors_pct_iod_per_group() -> None:
    truth = np.zeros((N_LANDMARKS, 3))
    truth[:, 0] = np.arange(N_LANDMARKS)
    truth[4, 0] = truth[0, 0] + 100.0  # eye_l_outer 100 mm from eye_r_outer
    moved = truth.copy()
    moved[27, 1] += 5.0  # the chin 5 mm off
    errors = landmark_errors_pct_iod(moved, truth)
    assert errors["chin"] == pytest.approx(5.0)
    assert errors["eyes"] == 0.0
    assert errors["all"] == pytest.approx(5.0 / N_LANDMARKS)


def test_bad_inputs_are_refused(frames) -> None:
    (mesh, truth), _ = frames
    with pytest.raises(CaptureFormatError, match=r"\(27, 3\)"):
        initialise_landmarks(mesh.vertices, mesh.faces, truth[:27], mesh.vertices, mesh.faces)
    with pytest.raises(LandmarkInitError, match="target faces"):
        initialise_landmarks(mesh.vertices, mesh.faces, truth, mesh.vertices, mesh.faces + 10**6)
    with pytest.raises(LandmarkInitError, match="reference vertices"):
        initialise_landmarks(np.zeros((2, 3)), mesh.faces[:1] * 0, truth, mesh.vertices, mesh.faces)


def test_the_template_face_initialises_a_whole_head_frame(frames) -> None:
    vertices, faces, landmarks = template_reference()
    assert faces.max() < len(vertices) and landmarks.shape == (N_LANDMARKS, 3)
    # a face-only reference on a whole raw head: the coarse starts must find the face
    _, (mesh, truth) = frames
    points, _ = initialise_landmarks(vertices, faces, landmarks, mesh.vertices, mesh.faces)
    assert landmark_errors_pct_iod(points, truth)["all"] < 10.0
