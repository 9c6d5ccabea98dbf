"""The canonical face chart shared by every synthetic subject: named rows and columns,
the regions that are not skin, and the 28 landmarks' chart coordinates.

A point ``st = (s, t)`` of the square ``[-1, 1]^2`` names the same material point of the
skin on every subject and in every expression (:mod:`fourdface.synth.face` places it in
space for an identity and an expression). ``s`` is horizontal, ``t`` vertical; ``s < 0`` is
the subject's right side (on the left of a frontal camera's image); ``s = 0`` is the
midline and ``s = +-1`` lies just behind the ears (110 degrees round the head). ``t = -1``
is the upper chest, ``t = +1`` the top of the forehead (hairline). Key rows: upper chest
``T_CHEST = -1``, base of the neck ``T_NECK_BASE``, throat ``T_THROAT``, chin ``T_CHIN``,
mouth slit ``T_MOUTH``, nose tip ``T_NOSE_TIP``, eye line ``T_EYE``, hairline
``T_HAIRLINE = 1``. The landmarks sit at fixed chart points, :data:`LANDMARK_ST`.

Two chart regions are not skin: the *eye slits* (:func:`eyeball_region`), whose points lie
on the eyeballs, and the *mouth lens* (:func:`mouth_region`), a thin lens between the
inner lip contours whose points span the mouth opening. :func:`face_region` is the face
area used for evaluation. The landmark tools (:mod:`fourdface.landmarks`) use this chart as
their template.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fourdface.io.landmarks import LANDMARK_NAMES

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

THETA_MAX = float(np.deg2rad(110.0))
"""Angle round the head (radians from the midline) at ``s = +-1``."""

T_CHEST = -1.0
T_NECK_BASE = -0.80
T_THROAT = -0.52
T_MENTON = -0.42
T_CHIN = -0.31
T_MOUTH = -0.072
T_SUBNASALE = 0.101
T_ALAR = 0.125
T_NOSE_TIP = 0.165
T_EYE = 0.457
T_NASION = 0.525
T_BROW = 0.585
T_HAIRLINE = 1.0

S_EYE = 0.296  # eye centre
W_EYE = 0.144  # half-width of the eye slit (inner corner S_EYE - W_EYE, outer S_EYE + W_EYE)
_EYE_TILT = 0.008  # outer corner this much higher than the eye line (inner this much lower)
_EYE_UP = 0.043  # height of the upper lid margin above the eye axis
_EYE_LO = 0.030  # depth of the lower lid margin below it
_EYE_POWER = 1.25  # margin shape (1 - u^2)^p: C1 where the margins meet at the corners
_EYE_BONE_UP = 0.10  # eye_*_upper: on the supraorbital rim, this far above T_EYE
_EYE_BONE_LO = 0.085  # eye_*_lower: on the infraorbital rim, this far below T_EYE

S_ALAR = 0.135  # outermost point of the nostril wings
S_MOUTH_INNER = 0.215  # ends of the mouth lens (inner lip corners)
S_MOUTH_OUTER = 0.228  # outer lip corners (cheilion)
LENS_HALF_HEIGHT = 0.022  # half-height of the mouth lens at the midline
S_BOW = 0.055  # Cupid's bow peaks
_VERMILION_UP = 0.062  # upper vermilion border above T_MOUTH at the midline
_VERMILION_LO = 0.072  # lower vermilion border below T_MOUTH at the midline

NASOLABIAL_SEGMENT = ((0.155, 0.125), (0.285, -0.1))
"""Chart ``(|s|, t)`` of the upper and lower ends of the nasolabial folds."""

S_EAR = 0.875
T_EAR = 0.40
S_NOSTRIL, T_NOSTRIL = 0.034, 0.127  # nostril centres
NOSTRIL_AXES = (0.019, 0.012)  # nostril semi-axes (chart units)


def vermilion_upper(s: FloatArray) -> FloatArray:
    """Height of the upper vermilion border above ``T_MOUTH`` (chart units), shape ``s``."""
    s = np.asarray(s, dtype=np.float64)
    u = np.maximum(1.0 - (s / S_MOUTH_OUTER) ** 2, 0.0)
    bow = 1.0 + 0.12 * (_g1(s - S_BOW, 0.03) + _g1(s + S_BOW, 0.03)) - 0.08
    return _VERMILION_UP * u**0.6 * bow


def vermilion_lower(s: FloatArray) -> FloatArray:
    """Depth of the lower vermilion border below ``T_MOUTH`` (chart units), shape ``s``."""
    s = np.asarray(s, dtype=np.float64)
    return _VERMILION_LO * np.maximum(1.0 - (s / S_MOUTH_OUTER) ** 2, 0.0) ** 0.7


def lens_half_height(s: FloatArray) -> FloatArray:
    """Half-height of the mouth lens at ``s`` (chart units): C1, zero beyond the corners."""
    s = np.asarray(s, dtype=np.float64)
    return LENS_HALF_HEIGHT * np.maximum(1.0 - (s / S_MOUTH_INNER) ** 2, 0.0) ** 2


def eye_margins(s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The lid margins of the neutral eye slit above and below ``s``.

    Parameters
    ----------
    s
        Chart abscissae, any shape (both eyes: the slit of the eye on that side).

    Returns
    -------
    u, upper, lower
        ``u``: position across the slit, -1 at the inner corner, +1 at the outer corner;
        ``upper``/``lower``: chart ``t`` of the upper and lower lid margins (equal outside
        ``|u| < 1``, where there is no slit).
    """
    u = (np.abs(s) - S_EYE) / W_EYE
    axis = T_EYE + _EYE_TILT * u
    q = np.maximum(1.0 - u * u, 0.0) ** _EYE_POWER
    return u, axis + _EYE_UP * q * (1.0 - 0.15 * u), axis - _EYE_LO * q * (1.0 + 0.1 * u)


def eyeball_region(st: npt.ArrayLike) -> BoolArray:
    """Chart points of the eye slits: they lie on the eyeballs, not on skin.

    Parameters
    ----------
    st
        Shape ``(N, 2)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``, bool.
    """
    s, t = _split(st)
    out = np.zeros(s.size, dtype=bool)
    idx = _box(s, t, (S_EYE - W_EYE, S_EYE + W_EYE, T_EYE - 0.05, T_EYE + 0.06))
    u, upper, lower = eye_margins(s[idx])
    out[idx] = (np.abs(u) < 1.0) & (t[idx] < upper) & (t[idx] > lower)
    return out


def mouth_region(st: npt.ArrayLike) -> BoolArray:
    """Chart points of the mouth lens, strictly between the inner lip contours.

    Parameters
    ----------
    st
        Shape ``(N, 2)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``, bool.
    """
    s, t = _split(st)
    return np.abs(t - T_MOUTH) < lens_half_height(s)


def nostril_region(st: npt.ArrayLike) -> BoolArray:
    """Chart points inside the nostril openings (no surface in a capture).

    Parameters
    ----------
    st
        Shape ``(N, 2)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``, bool.
    """
    s, t = _split(st)
    return _nostril_rho2(s, t) < 0.55


def face_region(st: npt.ArrayLike) -> BoolArray:
    """The face area used for evaluation (the registration mask region).

    It is the chart region bounded by a rounded rectangle that runs from just below the
    hairline (``t = 0.90``) to the jaw line and chin, and sideways to the front of the
    ears (``|s| <= 0.62``, about 55 degrees round the head, past the outer eye corners
    and the cheekbones). Eyes and mouth are included (see :func:`hole_mask` for where a
    capture has no surface).

    Parameters
    ----------
    st
        Shape ``(N, 2)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``, bool.
    """
    s, t = _split(st)
    box = (s / 0.62) ** 4 + ((t - 0.245) / 0.655) ** 4 <= 1.0
    return box & (t >= jaw_line(s) + 0.03)


def jaw_line(s: FloatArray) -> FloatArray:
    """Chart ``t`` of the head/neck boundary (under the chin, along the jaw), shape ``s``."""
    s2 = np.asarray(s, dtype=np.float64) ** 2
    return -0.47 + 0.33 * s2 + 0.22 * s2 * s2


def _landmark_st() -> FloatArray:
    """Canonical coordinates of the 28 landmarks, in scheme order."""
    out = {}
    for side, sign in (("r", -1.0), ("l", 1.0)):
        inner, outer = S_EYE - W_EYE, S_EYE + W_EYE
        out[f"eye_{side}_outer"] = (sign * outer, T_EYE + _EYE_TILT)
        out[f"eye_{side}_inner"] = (sign * inner, T_EYE - _EYE_TILT)
        out[f"eye_{side}_upper"] = (sign * S_EYE, T_EYE + _EYE_BONE_UP)
        out[f"eye_{side}_lower"] = (sign * S_EYE, T_EYE - _EYE_BONE_LO)
        out[f"nose_alar_{side}"] = (sign * S_ALAR, T_ALAR)
        out[f"lip_corner_{side}"] = (sign * S_MOUTH_OUTER, T_MOUTH)
        out[f"lip_inner_corner_{side}"] = (sign * S_MOUTH_INNER, T_MOUTH)
        bow = np.array([sign * S_BOW])
        out[f"lip_upper_{side}"] = (sign * S_BOW, T_MOUTH + vermilion_upper(bow)[0])
        out[f"lip_lower_{side}"] = (sign * S_BOW, T_MOUTH - vermilion_lower(bow)[0])
        out[f"lip_inner_upper_{side}"] = (sign * S_BOW, T_MOUTH + lens_half_height(bow)[0])
        out[f"lip_inner_lower_{side}"] = (sign * S_BOW, T_MOUTH - lens_half_height(bow)[0])
    mid = np.zeros(1)
    out["nose_tip"] = (0.0, T_NOSE_TIP)
    out["lip_upper_mid"] = (0.0, T_MOUTH + vermilion_upper(mid)[0])
    out["lip_lower_mid"] = (0.0, T_MOUTH - vermilion_lower(mid)[0])
    out["lip_inner_upper_mid"] = (0.0, T_MOUTH + LENS_HALF_HEIGHT)
    out["lip_inner_lower_mid"] = (0.0, T_MOUTH - LENS_HALF_HEIGHT)
    out["chin"] = (0.0, T_CHIN)
    return np.array([out[name] for name in LANDMARK_NAMES], dtype=np.float64)


def _nostril_rho2(s: FloatArray, t: FloatArray) -> FloatArray:
    """Squared normalised distance from the nearer nostril centre (1 on its rim)."""
    a, b = NOSTRIL_AXES
    return ((np.abs(s) - S_NOSTRIL) / a) ** 2 + ((t - T_NOSTRIL) / b) ** 2


# --------------------------------------------------------------------------------------
# Small helpers (shared with fourdface.synth.face and fourdface.synth.motion)
# --------------------------------------------------------------------------------------


def _split(st: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    arr = np.asarray(st, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"st must have shape (N, 2), got {arr.shape}")
    return arr[:, 0], arr[:, 1]


def _box(
    s: FloatArray, t: FloatArray, box: tuple[float, float, float, float]
) -> npt.NDArray[np.intp]:
    """Indices of points with ``lo <= |s| <= hi`` and ``bottom <= t <= top``."""
    lo, hi, bottom, top = box
    a = np.abs(s)
    return np.flatnonzero((a >= lo) & (a <= hi) & (t >= bottom) & (t <= top))


def _k(x2: FloatArray) -> FloatArray:
    """Compact bell of a squared normalised distance: ``(1 - x2/12)^6``, zero for x2 >= 12.

    Close to ``exp(-x2 / 2)`` near the centre, C5 at its rim (``x = 3.46`` sigma), so every
    feature built from it is exactly smooth and exactly zero outside its box.
    """
    y = np.maximum(1.0 - x2 * (1.0 / 12.0), 0.0)
    y2 = y * y
    return y2 * y2 * y2


def _g1(x: FloatArray, sigma: float) -> FloatArray:
    return _k((x / sigma) ** 2)


def _smoothstep(x: FloatArray) -> FloatArray:
    """C1 ramp from 0 (x <= 0) to 1 (x >= 1)."""
    x = np.minimum(np.maximum(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def _g2(s: FloatArray, t: FloatArray, s0: float, t0: float, ss: float, st: float) -> FloatArray:
    return _k(((s - s0) / ss) ** 2 + ((t - t0) / st) ** 2)


def _pair(s: FloatArray, t: FloatArray, s0: float, t0: float, ss: float, st: float) -> FloatArray:
    """A bell on each side of the midline, at ``s = +-s0`` (smooth across it)."""
    return _g2(s, t, s0, t0, ss, st) + _g2(s, t, -s0, t0, ss, st)


def _capsule(
    s: FloatArray, t: FloatArray, a: tuple[float, float], b: tuple[float, float], width: float
) -> FloatArray:
    """Bell-profile ridge of unit height along the chart segment from ``a`` to ``b``."""
    ab = np.array(b) - np.array(a)
    ps, pt = s - a[0], t - a[1]
    lam = np.clip((ps * ab[0] + pt * ab[1]) / (ab @ ab), 0.0, 1.0)
    return _k(((ps - lam * ab[0]) ** 2 + (pt - lam * ab[1]) ** 2) / width**2)


def _nasolabial(s: FloatArray, t: FloatArray) -> FloatArray:
    """Unit-depth profile of the nasolabial folds (alae to beside the lip corners)."""
    return _capsule(np.abs(s), t, *NASOLABIAL_SEGMENT, 0.014)


LANDMARK_ST: FloatArray = _landmark_st()
"""Canonical coordinates of the 28 landmarks, shape ``(28, 2)``, in the order of
:data:`fourdface.io.landmarks.LANDMARK_NAMES`; the same on every subject."""
