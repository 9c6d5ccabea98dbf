"""Sequence curves (thesis 6.4): polynomial features and their inverse, B-splines,
onset/apex/offset fits."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import Polynomial

from fourdface.errors import FourDFaceError
from fourdface.model.curves import (
    ShortSequenceError,
    bspline_fit,
    curves_from_features,
    end_oscillation,
    evaluate_splines,
    feature_names,
    fit_polynomials,
    frame_positions,
    piecewise_fit,
    polynomial_features,
    smile_phases,
    unfeature,
    values_per_pc,
)


def smile(n_frames: int = 80, peak: float = 5.0) -> np.ndarray:
    """A neutral-peak-neutral curve: rise, hold, fall (3 PCs of different sizes)."""
    t = np.linspace(0.0, 1.0, n_frames)
    rise = 1.0 / (1.0 + np.exp(-(t - 0.25) * 30.0))
    fall = 1.0 / (1.0 + np.exp((t - 0.75) * 30.0))
    curve = peak * rise * fall
    return np.stack([curve, -0.5 * curve + 1.0, 0.2 * np.sin(3 * t)], axis=1)


def test_features_of_a_known_polynomial_recover_its_coefficients():
    coefficients = np.array([[1.0, -2.0, 0.5, 3.0, -1.0], [0.2, 0.0, 1.0, 0.0, 0.0]])
    x = frame_positions(57)
    B = np.stack([Polynomial(c)(x) for c in coefficients], axis=1)
    f = polynomial_features(B, 4, normalise=False)
    assert values_per_pc(4) == 9 and f.shape == (18,)  # 6.6: 9 values per PC at degree 4
    blocks = f.reshape(2, 9)
    assert np.allclose(blocks[:, :5], coefficients, atol=1e-9)
    assert np.array_equal(blocks[:, 5], [57, 57])  # frames
    assert np.allclose(blocks[:, 6:], [[0, 1, 0]] * 2)  # identity normalisation
    assert len(feature_names(2, 4)) == 18 and feature_names(2, 4)[5] == "pc1_frames"


def test_normalised_features_layout_and_zero_mean_shift():
    B = smile()
    f = polynomial_features(B, 6).reshape(3, 11)
    assert np.allclose(f[:, 8], B.mean(axis=0))  # mu
    assert np.allclose(f[:, 9], B.std(axis=0))  # sigma
    assert np.allclose(f[:, 10], 0.0, atol=1e-12)  # the mean shift after z-scoring
    assert polynomial_features(B, 6, use_mu=False, use_frames=False).shape == (3 * 8,)


@pytest.mark.parametrize(
    ("use_mu", "use_frames", "normalise"),
    [(True, True, True), (True, False, True), (False, True, False), (True, True, False)],
)
def test_unfeature_reproduces_the_fitted_b_matrix(use_mu, use_frames, normalise):
    B = smile(n_frames=63)
    f = polynomial_features(B, 7, use_mu=use_mu, use_frames=use_frames, normalise=normalise)
    fitted = fit_polynomials(B, 7, normalise=normalise).evaluate()
    back = unfeature(
        f, 7, use_mu=use_mu, use_frames=use_frames, n_frames=None if use_frames else 63
    )
    assert back.shape == B.shape
    assert np.allclose(back, fitted, atol=1e-9)
    assert np.abs(back - B).max() < 0.15 * np.ptp(B)  # and it is a fit of B


def test_unfeature_of_a_vector_without_mu_stays_in_z_units():
    B = smile(n_frames=40)
    f = polynomial_features(B, 5, use_mu=False)
    z = unfeature(f, 5, use_mu=False)
    assert np.allclose(z.mean(axis=0), 0.0, atol=0.05)
    restored = unfeature(f, 5, use_mu=False, mu=B.mean(0), sigma=B.std(0))
    assert np.allclose(restored, fit_polynomials(B, 5).evaluate(), atol=1e-9)


def test_feature_layout_errors():
    with pytest.raises(FourDFaceError, match="PC blocks"):
        curves_from_features(np.zeros(10), 4)
    with pytest.raises(FourDFaceError, match="n_frames"):
        unfeature(np.zeros(8), 4, use_frames=False)


def test_short_sequences_are_a_clear_error():
    with pytest.raises(ShortSequenceError, match=r"5-frame sequence.*degree-14"):
        polynomial_features(np.zeros((5, 3)), 14)
    with pytest.raises(ShortSequenceError, match="30-control-point"):
        bspline_fit(np.zeros((20, 1)), 30)
    # a phase of one frame leaves the piecewise fit undetermined: an error, not NaN
    with pytest.raises(ShortSequenceError, match="a phase has too few frames"):
        piecewise_fit(np.sin(np.linspace(0.0, 3.0, 40))[:, None], (1, 20, 25, 38))


def test_bspline_fit_is_closer_than_the_polynomial_at_the_ends():
    B = smile(n_frames=150)
    splines = bspline_fit(B, 30)
    assert all(len(s.c) == 30 for s in splines)
    fitted = evaluate_splines(splines, 150)
    poly = fit_polynomials(B, 14, normalise=False).evaluate()
    assert np.abs(fitted - B).max() < 0.02 * np.ptp(B[:, 0])
    assert end_oscillation(B, fitted)[0] < end_oscillation(B, poly)[0]


def test_piecewise_fit_uses_the_smile_phases():
    B = smile(n_frames=120)
    onset, apex, apex_end, end = smile_phases(B[:, 0])
    assert 10 < onset < apex < 45 and 75 < apex_end < end < 110
    splines = piecewise_fit(B)
    assert all(len(s.c) == 11 for s in splines)  # 5 quadratics, joined continuously
    fitted = evaluate_splines(splines, 120)
    assert np.sqrt(((fitted - B) ** 2).mean()) < 0.03 * np.ptp(B[:, 0])
    poly = fit_polynomials(B, 10, normalise=False).evaluate()  # as many parameters
    assert np.sqrt(((fitted - B) ** 2).mean()) < np.sqrt(((poly - B) ** 2).mean())
