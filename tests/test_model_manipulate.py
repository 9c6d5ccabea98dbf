"""Sequence manipulation (thesis 6.5.1): amplitude (start aligned) and duration."""

from __future__ import annotations

import numpy as np
import pytest
from test_model_aam import low_rank_frames
from test_model_curves import smile

from fourdface.errors import FourDFaceError
from fourdface.model.aam import AAM, ArrayFrames
from fourdface.model.curves import fit_polynomials
from fourdface.model.manipulate import (
    change_duration,
    scale_amplitude,
    synthesise,
    unproject_sequence,
)


@pytest.mark.parametrize("normalise", [False, True])
def test_amplitude_levels_keep_the_start_and_scale_the_deviation(normalise):
    B = smile(n_frames=90)
    curves = fit_polynomials(B, 14, normalise=normalise)
    fitted = curves.evaluate()
    assert np.array_equal(scale_amplitude(curves, 100).evaluate(), fitted)
    for level in (30, 70, 130, 170):
        modified = scale_amplitude(curves, level).evaluate()
        assert modified.shape == fitted.shape
        assert np.allclose(modified[0], fitted[0], atol=1e-9)  # start aligned
        assert np.allclose(modified - fitted[0], (fitted - fitted[0]) * level / 100, atol=1e-9)
    peak = np.argmax(fitted[:, 0])
    assert np.argmax(scale_amplitude(curves, 170).evaluate()[:, 0]) == peak


@pytest.mark.parametrize(("percent", "length"), [(70, 63), (130, 117), (30, 27), (170, 153)])
def test_duration_resamples_the_same_curve(percent, length):
    B = smile(n_frames=90)
    curves = fit_polynomials(B, 14)
    changed = change_duration(curves, percent)
    assert changed.n_frames == length
    resampled = changed.evaluate()
    assert resampled.shape == (length, 3)
    # same shape of curve: the original fit read at the new frames' positions
    positions = np.linspace(0, 89, length)
    original = np.stack([np.interp(positions, np.arange(90), c) for c in curves.evaluate().T], 1)
    assert np.abs(resampled - original).max() < 0.01 * np.ptp(B[:, 0])
    assert np.allclose(resampled[[0, -1]], curves.evaluate()[[0, -1]])


def test_bad_levels_are_errors():
    curves = fit_polynomials(smile(), 4)
    with pytest.raises(FourDFaceError, match="duration"):
        change_duration(curves, 0)
    with pytest.raises(FourDFaceError, match="amplitude"):
        scale_amplitude(curves, -5)


def test_modified_curves_unproject_to_new_frames():
    shapes, maps = low_rank_frames(n_frames=30, n_vertices=80, side=12, pose=False)
    model, b = AAM.build(ArrayFrames(shapes, maps))
    curves = fit_polynomials(b[:, :2], 5, normalise=False)
    full = synthesise(scale_amplitude(curves, 100), b)
    assert full.shape == b.shape
    assert np.allclose(full[:, 2:], b[:, 2:].mean(axis=0))
    vertices, textures = unproject_sequence(model, synthesise(change_duration(curves, 130), b))
    assert vertices.shape == (39, 80, 3) and textures.shape == (39, 12, 12, 3)
    louder = unproject_sequence(model, synthesise(scale_amplitude(curves, 170), b))[0]
    original = unproject_sequence(model, full)[0]
    assert np.allclose(louder[0], original[0], atol=1e-3)  # start aligned in the mesh too
    assert np.abs(louder - original).max() > 0.1
