"""Sequence curves: a sequence's b-vectors as one fixed-length entity (thesis 6.4).

``B`` is the sequence's b-vector matrix, here ``(n_frames, n_pcs)``: row ``i`` is frame
``i``'s b-vector, column ``j`` the curve of PC ``j`` (the thesis's eq. 6.3 writes the
transpose). Frame ``i`` of ``m`` sits at ``x_i = -1 + 2 i / (m - 1)``, so every sequence,
whatever its length, is a curve over the same domain ``[-1, 1]`` (the well-conditioned
window of :meth:`numpy.polynomial.Polynomial.fit`).

Normalisation (6.4.2, eqs. 6.4-6.5). Each PC's curve is standard-score normalised,
``z = (b - mu) / sigma``, then "shifted to the mean", ``z - mean(z)``. After the z-score the
curve's mean is already zero, so **the mean shift is zero** (to round-off) and changes
nothing; it stays in the feature vector only so the layout is the thesis's (6.6: degree 4
gives 9 values per PC). ``normalise=False`` (experiment 2) fits the raw curve and records
the identity normalisation ``mu = 0, sigma = 1, shift = 0``.

Feature vector of a sequence (:func:`polynomial_features`): per PC, in PC order,
``[c_0 .. c_d, n_frames, mu, sigma, shift]``; ``use_frames=False`` drops ``n_frames``,
``use_mu=False`` drops ``mu`` and ``sigma`` (the thesis's "poly mu values", Table 7.2: the
values that undo the normalisation). :func:`unfeature` inverts it to a ``B`` matrix.

Also the least-squares cubic B-spline with equispaced knots (6.4.3, 30 control points) and a
piecewise cubic whose knots are the smile's onset / apex / offset boundaries (7.9's
suggestion). A sequence too short for the fit raises :class:`ShortSequenceError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd
from numpy.polynomial import Polynomial
from scipy.interpolate import BSpline, make_lsq_spline

from fourdface.errors import FourDFaceError


class ShortSequenceError(FourDFaceError, ValueError):
    """A sequence has fewer frames than the fit has parameters."""


def frame_positions(n_frames: int) -> npt.NDArray[np.float64]:
    """``(n_frames,)`` positions of the frames on the curve domain ``[-1, 1]``."""
    if n_frames < 1:
        raise ShortSequenceError("a sequence needs at least one frame")
    return np.linspace(-1.0, 1.0, n_frames) if n_frames > 1 else np.zeros(1)


def _as_matrix(B: npt.ArrayLike) -> npt.NDArray[np.float64]:
    arr = np.asarray(B, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise FourDFaceError(f"B must be (n_frames, n_pcs), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise FourDFaceError("B has non-finite values")
    return arr


@dataclass(frozen=True)
class Normalisation:
    """Per-PC standard score and mean shift (eqs. 6.4-6.5); each ``(n_pcs,)``."""

    mu: npt.NDArray[np.float64]
    sigma: npt.NDArray[np.float64]
    shift: npt.NDArray[np.float64]

    @classmethod
    def of(cls, B: npt.ArrayLike, normalise: bool = True) -> Normalisation:
        arr = _as_matrix(B)
        k = arr.shape[1]
        if not normalise:
            return cls(np.zeros(k), np.ones(k), np.zeros(k))
        mu = arr.mean(axis=0)
        sigma = arr.std(axis=0)
        sigma = np.where(sigma > 0, sigma, 1.0)  # a constant curve: z = 0
        shift = ((arr - mu) / sigma).mean(axis=0)  # zero to round-off (see module doc)
        return cls(mu, sigma, shift)

    def apply(self, B: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return (_as_matrix(B) - self.mu) / self.sigma - self.shift

    def undo(self, Z: npt.ArrayLike) -> npt.NDArray[np.float64]:
        return (_as_matrix(Z) + self.shift) * self.sigma + self.mu


@dataclass(frozen=True)
class SequenceCurves:
    """Polynomial curves of a sequence's PCs in b-vector units.

    Attributes
    ----------
    coefficients
        ``(n_pcs, degree + 1)`` power-series coefficients over the window ``[-1, 1]`` of
        the *normalised* curves (lowest order first).
    normalisation
        What maps the normalised curves back to b-vector units.
    n_frames
        Length of the sequence the curves describe.
    """

    coefficients: npt.NDArray[np.float64]
    normalisation: Normalisation
    n_frames: int

    @property
    def degree(self) -> int:
        return self.coefficients.shape[1] - 1

    @property
    def n_pcs(self) -> int:
        return self.coefficients.shape[0]

    def evaluate(
        self, n_frames: int | None = None, positions: npt.ArrayLike | None = None
    ) -> npt.NDArray[np.float64]:
        """The ``B`` matrix ``(n, n_pcs)`` the curves give at ``n_frames`` equispaced frames
        over ``[-1, 1]`` (default: the fitted length) or at explicit ``positions``."""
        x = frame_positions(n_frames or self.n_frames) if positions is None else positions
        x = np.asarray(x, dtype=np.float64)
        z = np.stack([Polynomial(c)(x) for c in self.coefficients], axis=1)
        return self.normalisation.undo(z)

    def b_polynomials(self) -> list[Polynomial]:
        """Per PC, the curve in b-vector units as one :class:`Polynomial` over ``[-1, 1]``."""
        n = self.normalisation
        return [
            Polynomial(c) * s + (h * s + m)
            for c, m, s, h in zip(self.coefficients, n.mu, n.sigma, n.shift, strict=False)
        ]


def fit_polynomials(B: npt.ArrayLike, degree: int, *, normalise: bool = True) -> SequenceCurves:
    """Fit one polynomial of ``degree`` to each PC curve of ``B`` (thesis 6.4.2).

    Parameters
    ----------
    B
        ``(n_frames, n_pcs)`` b-vectors of a sequence.
    degree
        Polynomial degree ``d``; needs ``n_frames >= d + 1``.
    normalise
        Z-score + mean shift each curve before the fit (6.4.2); off in experiment 2.

    Returns
    -------
    SequenceCurves

    Raises
    ------
    ShortSequenceError
        If the sequence has fewer frames than the polynomial has coefficients.
    """
    arr = _as_matrix(B)
    m = arr.shape[0]
    if degree < 0:
        raise FourDFaceError(f"polynomial degree must be >= 0, got {degree}")
    if m < degree + 1:
        raise ShortSequenceError(
            f"a {m}-frame sequence cannot determine a degree-{degree} polynomial "
            f"({degree + 1} coefficients); use a lower degree or a longer sequence"
        )
    norm = Normalisation.of(arr, normalise)
    z = norm.apply(arr)
    x = frame_positions(m)
    coefficients = np.stack(
        [Polynomial.fit(x, z[:, j], degree, domain=[-1, 1]).coef for j in range(z.shape[1])]
    )
    return SequenceCurves(coefficients, norm, m)


def values_per_pc(degree: int, *, use_mu: bool = True, use_frames: bool = True) -> int:
    """Length of one PC's block of the feature vector."""
    return degree + 1 + int(use_frames) + 2 * int(use_mu) + 1


def feature_names(
    n_pcs: int, degree: int, *, use_mu: bool = True, use_frames: bool = True
) -> list[str]:
    """Names of the feature vector's entries, e.g. ``pc1_c0 .. pc1_c4, pc1_frames, pc1_mu,
    pc1_sigma, pc1_shift, pc2_c0, ...``."""
    names = []
    for j in range(1, n_pcs + 1):
        names += [f"pc{j}_c{i}" for i in range(degree + 1)]
        names += [f"pc{j}_frames"] if use_frames else []
        names += [f"pc{j}_mu", f"pc{j}_sigma"] if use_mu else []
        names += [f"pc{j}_shift"]
    return names


def polynomial_features(
    B: npt.ArrayLike,
    degree: int,
    *,
    use_mu: bool = True,
    use_frames: bool = True,
    normalise: bool = True,
) -> npt.NDArray[np.float64]:
    """The feature vector of a sequence (thesis 6.4.2, layout of 6.6).

    Parameters
    ----------
    B
        ``(n_frames, n_pcs)`` b-vectors (the PCs to use: pass ``B[:, :n]``).
    degree
        Polynomial degree.
    use_mu
        Include each PC's ``mu`` and ``sigma``.
    use_frames
        Include the number of frames (repeated in each PC's block, as in 6.6).
    normalise
        Z-score + mean shift before the fit.

    Returns
    -------
    numpy.ndarray
        ``(n_pcs * values_per_pc(degree, ...),)``: per PC ``[c_0..c_d, n_frames, mu, sigma,
        shift]`` (the optional entries left out when disabled). See :func:`feature_names`.
    """
    curves = fit_polynomials(B, degree, normalise=normalise)
    n = curves.normalisation
    blocks = []
    for j in range(curves.n_pcs):
        block = list(curves.coefficients[j])
        block += [float(curves.n_frames)] if use_frames else []
        block += [n.mu[j], n.sigma[j]] if use_mu else []
        block += [n.shift[j]]
        blocks.append(block)
    return np.asarray(blocks, dtype=np.float64).ravel()


def curves_from_features(
    features: npt.ArrayLike,
    degree: int,
    *,
    use_mu: bool = True,
    use_frames: bool = True,
    n_frames: int | None = None,
    mu: npt.ArrayLike | None = None,
    sigma: npt.ArrayLike | None = None,
) -> SequenceCurves:
    """The :class:`SequenceCurves` a feature vector describes (inverse of the layout).

    Parameters
    ----------
    features
        A vector of :func:`polynomial_features` (or a predicted one of the same layout).
    degree, use_mu, use_frames
        The layout it was made with.
    n_frames
        Length of the sequence; required when the vector has no frame count, and
        overrides it otherwise. A predicted (non-integer) count is rounded, at least 1.
    mu, sigma
        ``(n_pcs,)`` normalisation to use when the vector has none; default 0 and 1 (the
        curve stays in z-score units).
    """
    f = np.asarray(features, dtype=np.float64).ravel()
    width = values_per_pc(degree, use_mu=use_mu, use_frames=use_frames)
    if len(f) % width:
        raise FourDFaceError(
            f"a feature vector of {len(f)} values is not a whole number of "
            f"{width}-value PC blocks (degree {degree}, use_mu={use_mu}, use_frames={use_frames})"
        )
    blocks = f.reshape(-1, width)
    k = len(blocks)
    coefficients = blocks[:, : degree + 1]
    column = degree + 1
    frames = None
    if use_frames:
        frames = blocks[:, column]
        column += 1
    if use_mu:
        mus, sigmas = blocks[:, column], blocks[:, column + 1]
        column += 2
    else:
        mus = np.zeros(k) if mu is None else np.asarray(mu, dtype=np.float64)
        sigmas = np.ones(k) if sigma is None else np.asarray(sigma, dtype=np.float64)
    shift = blocks[:, column]
    if n_frames is None:
        if frames is None:
            raise FourDFaceError("the feature vector has no frame count: pass n_frames")
        n_frames = int(np.rint(np.mean(frames)))
    return SequenceCurves(coefficients, Normalisation(mus, sigmas, shift), max(1, round(n_frames)))


def unfeature(
    features: npt.ArrayLike,
    degree: int,
    *,
    use_mu: bool = True,
    use_frames: bool = True,
    n_frames: int | None = None,
    mu: npt.ArrayLike | None = None,
    sigma: npt.ArrayLike | None = None,
) -> npt.NDArray[np.float64]:
    """The ``B`` matrix ``(n_frames, n_pcs)`` of a feature vector (see
    :func:`curves_from_features` for the parameters): the fitted curves sampled at the
    sequence's frames, in b-vector units."""
    curves = curves_from_features(
        features,
        degree,
        use_mu=use_mu,
        use_frames=use_frames,
        n_frames=n_frames,
        mu=mu,
        sigma=sigma,
    )
    return curves.evaluate()


# ------------------------------------------------------------------- B-splines
def bspline_fit(B: npt.ArrayLike, control_points: int = 30, *, degree: int = 3) -> list[BSpline]:
    """Least-squares B-spline of each PC curve with equispaced knots (thesis 6.4.3).

    Parameters
    ----------
    B
        ``(n_frames, n_pcs)`` b-vectors.
    control_points
        Number of B-spline coefficients (control points) per curve (thesis: 30).
    degree
        Spline degree (3: cubic).

    Returns
    -------
    list of scipy.interpolate.BSpline
        One per PC, over ``[-1, 1]``; its ``c`` holds the control points.

    Raises
    ------
    ShortSequenceError
        If the sequence has fewer frames than control points (the least-squares problem
        would be underdetermined).
    """
    arr = _as_matrix(B)
    m = arr.shape[0]
    if control_points < degree + 1:
        raise FourDFaceError(f"a degree-{degree} spline needs >= {degree + 1} control points")
    if m < control_points:
        raise ShortSequenceError(
            f"a {m}-frame sequence cannot determine a {control_points}-control-point "
            "B-spline; use fewer control points (curves.bspline_control_points)"
        )
    x = frame_positions(m)
    interior = np.linspace(-1.0, 1.0, control_points - degree + 1)[1:-1]
    knots = np.r_[[-1.0] * (degree + 1), interior, [1.0] * (degree + 1)]
    return [make_lsq_spline(x, arr[:, j], knots, k=degree) for j in range(arr.shape[1])]


def evaluate_splines(splines: list[BSpline], n_frames: int) -> npt.NDArray[np.float64]:
    """``(n_frames, n_pcs)`` values of :func:`bspline_fit`'s splines at equispaced frames."""
    x = frame_positions(n_frames)
    return np.stack([s(x) for s in splines], axis=1)


# ------------------------------------------------------------- onset/apex/offset
def smile_phases(
    curve: npt.ArrayLike, low: float = 0.1, high: float = 0.85
) -> tuple[int, int, int, int]:
    """Onset / apex / offset boundaries of an expression curve (thesis 7.9's suggestion).

    With ``d`` the curve's deviation from its rest level (the mean of its first and last
    frames) and ``D`` its largest value: the onset runs from the first frame where
    ``d >= low D`` to the first where ``d >= high D`` (the apex starts), the apex to the
    last frame where ``d >= high D``, the offset to the last where ``d >= low D``.

    Parameters
    ----------
    curve
        ``(n_frames,)`` values, e.g. PC 1's b-vectors.
    low, high
        Shares of the peak deviation where the expression starts and the apex starts.

    Returns
    -------
    tuple
        ``(onset_start, apex_start, apex_stop, offset_stop)`` frame indices, ascending.
    """
    y = np.asarray(curve, dtype=np.float64).ravel()
    m = len(y)
    if m < 3:
        raise ShortSequenceError(f"a {m}-frame sequence has no onset, apex and offset")
    deviation = np.abs(y - 0.5 * (y[0] + y[-1]))
    peak = deviation.max()
    if peak <= 0:
        return 0, m // 3, 2 * m // 3, m - 1
    above_low = np.nonzero(deviation >= low * peak)[0]
    above_high = np.nonzero(deviation >= high * peak)[0]
    bounds = [int(above_low[0]), int(above_high[0]), int(above_high[-1]), int(above_low[-1])]
    return tuple(int(b) for b in np.maximum.accumulate(bounds))


def piecewise_fit(
    B: npt.ArrayLike,
    phases: tuple[int, ...] | None = None,
    *,
    degree: int = 2,
) -> list[BSpline]:
    """Per PC, one low-order polynomial per phase (before, onset, apex, offset, after),
    joined continuously at the boundaries: a least-squares spline whose knots are the
    phase boundaries, each of multiplicity ``degree`` (so only the value is continuous
    there and each phase keeps its own shape: a smooth C2 spline cannot turn from a
    neutral rest into a fast onset).

    Parameters
    ----------
    B
        ``(n_frames, n_pcs)`` b-vectors.
    phases
        Boundary frames shared by all PCs; default :func:`smile_phases` of PC 1 (the
        expression's start, apex start, apex end, end).
    degree
        Polynomial degree of each piece (2: quadratic).

    Returns
    -------
    list of scipy.interpolate.BSpline
        One per PC, over ``[-1, 1]``: ``degree + 1 + degree * (distinct interior
        boundaries)`` coefficients each (11 for quadratics with four boundaries).
    """
    arr = _as_matrix(B)
    m = arr.shape[0]
    bounds = smile_phases(arr[:, 0]) if phases is None else phases
    x = frame_positions(m)
    interior = np.unique(x[np.asarray(bounds, dtype=np.int64)])
    interior = interior[(interior > -1.0) & (interior < 1.0)]
    knots = np.r_[[-1.0] * (degree + 1), np.repeat(interior, degree), [1.0] * (degree + 1)]
    n_coef = len(knots) - degree - 1
    if m < n_coef:
        raise ShortSequenceError(
            f"a {m}-frame sequence cannot determine a {n_coef}-coefficient piecewise fit"
        )
    try:
        fits = [make_lsq_spline(x, arr[:, j], knots, k=degree) for j in range(arr.shape[1])]
    except (ValueError, np.linalg.LinAlgError) as exc:
        # too few frames inside one phase (Schoenberg-Whitney conditions fail)
        raise ShortSequenceError(f"piecewise fit: a phase has too few frames ({exc})") from exc
    if not all(np.isfinite(fit.c).all() for fit in fits):  # scipy may not check them itself
        raise ShortSequenceError("piecewise fit: a phase has too few frames (non-finite fit)")
    return fits


# --------------------------------------------------------------- fit quality
def end_oscillation(
    data: npt.ArrayLike, fitted: npt.ArrayLike, share: float = 0.1
) -> npt.NDArray[np.float64]:
    """Runge-type error at the sequence ends: per PC, the largest ``|fit - data|`` over
    the first and last ``share`` of the frames, as a share of the data's range.

    Parameters
    ----------
    data, fitted
        ``(n_frames, n_pcs)`` b-vectors and their fit.
    share
        Share of the frames at each end.

    Returns
    -------
    numpy.ndarray
        ``(n_pcs,)``.
    """
    y, f = _as_matrix(data), _as_matrix(fitted)
    n = max(1, round(share * len(y)))
    ends = np.r_[np.arange(n), np.arange(len(y) - n, len(y))]
    span = np.ptp(y, axis=0)
    return np.abs(f[ends] - y[ends]).max(axis=0) / np.where(span > 0, span, 1.0)


def compare_fits(
    B: npt.ArrayLike, degree: int, control_points: int = 30, *, share: float = 0.1
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The three curve fits of a sequence side by side (Figs. 6.5, 6.7; 7.9's piecewise).

    Parameters
    ----------
    B
        ``(n_frames, n_pcs)`` b-vectors.
    degree
        Degree of the single polynomial (6.4.2), fitted without normalisation.
    control_points
        Control points of the B-spline (6.4.3); fewer when the sequence is shorter.
    share
        Share of the frames at each end where :func:`end_oscillation` looks.

    Returns
    -------
    curves : pandas.DataFrame
        Tidy: ``pc, frame, bvector, polynomial, bspline, piecewise``.
    errors : pandas.DataFrame
        Per PC and fit: ``pc, fit, parameters, rms, max_abs, end_oscillation`` (the last as
        a share of the PC's range over the sequence).
    """
    arr = _as_matrix(B)
    m = arr.shape[0]
    fits = {
        "polynomial": (fit_polynomials(arr, degree, normalise=False).evaluate(), degree + 1),
        "bspline": (
            evaluate_splines(bspline_fit(arr, min(control_points, m)), m),
            min(control_points, m),
        ),
    }
    pieces = piecewise_fit(arr)
    fits["piecewise"] = (evaluate_splines(pieces, m), len(pieces[0].c))
    rows = []
    for name, (fitted, n_par) in fits.items():
        residual = fitted - arr
        oscillation = end_oscillation(arr, fitted, share)
        for j in range(arr.shape[1]):
            rows.append(
                {
                    "pc": j + 1,
                    "fit": name,
                    "parameters": n_par,
                    "rms": float(np.sqrt((residual[:, j] ** 2).mean())),
                    "max_abs": float(np.abs(residual[:, j]).max()),
                    "end_oscillation": float(oscillation[j]),
                }
            )
    curves = pd.DataFrame(
        {
            "pc": np.repeat(np.arange(1, arr.shape[1] + 1), m),
            "frame": np.tile(np.arange(m), arr.shape[1]),
            "bvector": arr.T.ravel(),
            **{name: fitted.T.ravel() for name, (fitted, _) in fits.items()},
        }
    )
    return curves, pd.DataFrame(rows)
