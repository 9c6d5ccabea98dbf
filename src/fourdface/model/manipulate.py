"""Sequence manipulation (thesis 6.5.1): amplitude and duration of a fitted curve.

Both act on :class:`fourdface.model.curves.SequenceCurves` (per-PC polynomials of a
sequence's b-vectors over the domain ``[-1, 1]``):

- **amplitude** ``a`` %: each PC's polynomial ``p`` is multiplied by ``s = a / 100`` (the
  thesis multiplies the coefficients) and shifted so the modified curve starts where the
  original does, ``p_a(x) = s p(x) + (1 - s) p(-1)``: at 100 % it is the fitted curve;
  at every level frame 0 is the original's fitted frame 0 (the neutral start aligned);
- **duration** ``d`` %: the same curve sampled at ``round(n d / 100)`` equispaced frames, so
  the expression runs slower (``d > 100``) or faster, with the model interpolating frames
  in between (e.g. "frame 1.5").

:func:`synthesise` turns modified curves back into b-vectors of every AAM mode (those not
modelled by a curve keep the sequence's mean value) and :func:`unproject_sequence` into
meshes and texture maps.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.model.aam import AAM
from fourdface.model.curves import SequenceCurves, fit_polynomials


def scale_amplitude(curves: SequenceCurves, percent: float) -> SequenceCurves:
    """The curves at ``percent`` % amplitude, start aligned (6.5.1).

    Parameters
    ----------
    curves
        Fitted curves of a sequence.
    percent
        Amplitude level, % of the original (experiment 2: 30, 70, 100, 130, 170).

    Returns
    -------
    SequenceCurves
        Same normalisation and length; the normalised coefficients are scaled by
        ``percent / 100`` and the constant term corrected so the value at frame 0 is
        unchanged.
    """
    if percent < 0:
        raise FourDFaceError(f"amplitude must be >= 0 %, got {percent}")
    s = percent / 100.0
    c = curves.coefficients * s
    start = curves.coefficients @ ((-1.0) ** np.arange(curves.degree + 1))  # p(-1) per PC
    c[:, 0] += (1.0 - s) * start
    return replace(curves, coefficients=c)


def change_duration(curves: SequenceCurves, percent: float) -> SequenceCurves:
    """The curves resampled to ``percent`` % of the sequence's length (6.5.1).

    Parameters
    ----------
    curves
        Fitted curves.
    percent
        Duration level, % of the original length (6.5.1: 30, 70, 130, 170).

    Returns
    -------
    SequenceCurves
        The same curves over ``round(n_frames * percent / 100)`` frames (at least 2).
    """
    if percent <= 0:
        raise FourDFaceError(f"duration must be > 0 %, got {percent}")
    n = max(2, round(curves.n_frames * percent / 100.0))
    return replace(curves, n_frames=n)


def synthesise(
    curves: SequenceCurves, original: npt.ArrayLike | None = None, n_params: int | None = None
) -> npt.NDArray[np.float64]:
    """Full b-vectors ``(n_frames, n_params)`` of (modified) curves.

    Parameters
    ----------
    curves
        Curves of the first ``curves.n_pcs`` modes.
    original
        ``(m, K)`` original b-vectors of the sequence; the modes after ``n_pcs`` take their
        mean over the sequence (so identity and mouth detail the curves do not model stay
        the sequence's own). ``None``: those modes are 0 (the AAM mean).
    n_params
        Length of the b-vectors (default ``original``'s width, else ``n_pcs``).
    """
    B = curves.evaluate()
    if original is None:
        k = n_params or curves.n_pcs
        rest = np.zeros(max(k - curves.n_pcs, 0))
    else:
        orig = np.asarray(original, dtype=np.float64)
        k = n_params or orig.shape[1]
        rest = orig[:, curves.n_pcs : k].mean(axis=0)
    if k < curves.n_pcs:
        raise FourDFaceError(f"{curves.n_pcs} curves but b-vectors of length {k}")
    return np.hstack([B, np.broadcast_to(rest, (len(B), len(rest)))])


def unproject_sequence(
    aam: AAM, B: npt.ArrayLike
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """Meshes ``(F, n, 3)`` (mm) and texture maps ``(F, s, s, 3) uint8`` of b-vectors."""
    vertices, maps = aam.unproject(np.atleast_2d(np.asarray(B, dtype=np.float64)))
    return vertices, maps


def amplitude_levels(
    B: npt.ArrayLike,
    degree: int,
    n_pcs: int,
    levels: list[float],
    *,
    normalise: bool = False,
) -> dict[float, npt.NDArray[np.float64]]:
    """Full b-vectors of a sequence at each amplitude level (experiment 2, 7.5).

    Parameters
    ----------
    B
        ``(n_frames, K)`` b-vectors of the sequence.
    degree, n_pcs
        Polynomial degree and number of PCs fitted (7.5: 14 and 3); a sequence of fewer
        than ``degree + 1`` frames is fitted at ``n_frames - 1``, as experiment 2's
        measures are.
    levels
        Amplitude levels, % (7.5: 30, 70, 100, 130, 170).
    normalise
        Z-score before fitting (7.5: no).

    Returns
    -------
    dict
        ``level -> (n_frames, K)`` b-vectors (PCs after ``n_pcs``: the sequence's mean).
    """
    arr = np.asarray(B, dtype=np.float64)
    curves = fit_polynomials(arr[:, :n_pcs], min(degree, len(arr) - 1), normalise=normalise)
    return {level: synthesise(scale_amplitude(curves, level), arr) for level in levels}
