"""Procedural head-and-shoulders surfaces of synthetic subjects, with exact material charts.

Every subject's skin is one sheet parametrised by a *canonical chart*: a point ``st = (s, t)``
of the square ``[-1, 1]^2`` names the same material point of the skin on every subject and
in every expression (the same landmark, the same spot on the cheek). Identities differ in
where that point sits in space (their proportions); expressions move it. Registration and
tracking errors can therefore be measured exactly by comparing canonical coordinates.

The subjects (:class:`~fourdface.synth.identity.Identity`) are drawn in
:mod:`fourdface.synth.identity`, and what the action units do to the skin (its slide in the
chart, the bulges, the jaw) is in :mod:`fourdface.synth.motion`; this module holds the
expression of a frame and the surface built from them.

Conventions
-----------
Chart
    The canonical chart, its named rows and columns, its regions and the landmarks' chart
    points (:data:`~fourdface.synth.chart.LANDMARK_ST`) live in :mod:`fourdface.synth.chart`;
    this module places chart points in space for an identity and an expression.
Space
    Millimetres in a head-centred frame: the origin is midway between the ear canals
    (tragion level), ``x`` points to the subject's left, ``y`` up, ``z`` forward (out of
    the face, towards a frontal camera, which looks along ``-z``). With a neutral pose the
    nose tip is near ``z = +110``, the eyes near ``y = +10``, the mouth near ``y = -50``,
    the ears at ``x = +-75``.
Pose
    :attr:`Expression.rotation` (a rotation vector, radians) and
    :attr:`Expression.translation` (mm) move the head rigidly about the origin:
    ``x' = R x + T`` for every point at or above the throat (``t >= T_THROAT``; that is
    the whole face, ears and upper neck). Down the neck the rotation fades smoothly to
    none at the base of the neck (``t <= T_NECK_BASE``); the translation applies
    everywhere. Positive rotation about ``x`` nods the face down, about ``y`` turns it to
    the subject's left, about ``z`` tilts the top of the head towards the subject's right.

Structure of the surface
    The skin is a radial height field round a vertical axis: a chart point maps to an
    angle ``theta`` round the head and a height ``y`` (identity-specific, smooth and
    monotone warps of ``s`` and ``t``), and a radius made of a base cross-section (head,
    neck and shoulders) plus anatomical relief (brow ridges, eye sockets, nose, cheekbones,
    lips, chin, ears, neck). Two chart regions are not skin: the *eye slits*
    (:func:`eyeball_region`), whose points lie on the eyeballs, and the *mouth lens*
    (:func:`mouth_region`), a thin lens between the inner lip contours whose points span
    the mouth opening (a narrow crease when the lips touch, the dark mouth interior when
    they part). The surface is smooth (C1) everywhere except across the borders of these
    two regions.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy.interpolate import PchipInterpolator

from fourdface.io.landmarks import LANDMARK_NAMES
from fourdface.synth.chart import (
    _EYE_TILT,
    LANDMARK_ST,
    LENS_HALF_HEIGHT,
    S_ALAR,
    S_EAR,
    S_EYE,
    S_MOUTH_INNER,
    S_MOUTH_OUTER,
    T_ALAR,
    T_BROW,
    T_CHEST,
    T_CHIN,
    T_EAR,
    T_EYE,
    T_HAIRLINE,
    T_MENTON,
    T_MOUTH,
    T_NASION,
    T_NECK_BASE,
    T_NOSE_TIP,
    T_SUBNASALE,
    T_THROAT,
    THETA_MAX,
    W_EYE,
    _box,
    _capsule,
    _g1,
    _g2,
    _k,
    _nasolabial,
    _nostril_rho2,
    _pair,
    _smoothstep,
    _split,
    eye_margins,
    eyeball_region,
    jaw_line,
    lens_half_height,
    nostril_region,
)
from fourdface.synth.identity import SHAPE_STATS, TEMPLATE, Identity, reference_identity
from fourdface.synth.motion import jaw_motion, skin_bulge, skin_flow

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

_THETA_LINEAR = 0.7  # share of the linear term of the template angle map (denser face)
_LENS_BLEND = 0.06  # how far from the lens its closing warp fades out


# --------------------------------------------------------------------------------------
# Expressions
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CheekRaiser:
    """What the cheek raiser (AU6) does at the intensity ``at_au6``, mm.

    Measured on :func:`reference_identity` (the mean face) with no other action:
    ``cheek_up_mm`` and ``cheek_forward_mm``, the upward (+y) and forward (+z) motion of
    the malar cheek at chart ``(+-0.33, 0.30)`` (where AU12 alone moves the skin by less
    than 0.05 mm); ``lower_lid_up_mm``, the upward motion of the lower lid margin's middle.
    The field has three terms with one coefficient each: the skin slides up in the chart
    (the lift; the outer brows come down by 5/6 of it), the cheeks bulge along the normal,
    and the lower lid rises a share of its way to the eye line (and bunches, 3.75 mm of
    bulge per unit of that share). :meth:`coefficients` solves for the three that give
    these motions at ``at_au6`` (to 0.001 mm), couplings included (the lift also moves
    the cheek back, more than in proportion). Other faces move in proportion to their own
    shape.
    """

    cheek_up_mm: float
    cheek_forward_mm: float
    lower_lid_up_mm: float
    at_au6: float = 1.0

    def coefficients(self) -> tuple[float, float, float]:
        """``(lift, bulge, lid)`` per unit of AU6: chart-t units, mm along the normal,
        share of the lower lid's way to the eye line."""
        target = (self.cheek_up_mm, self.cheek_forward_mm, self.lower_lid_up_mm)
        return tuple(c / self.at_au6 for c in _au6_coefficients(target))


AU6_UNIT = (0.03, 7.0, 0.8)
"""The coefficients ``(lift, bulge, lid)`` of an expression without a :class:`CheekRaiser`
(the face model's own AU6): on the reference face the cheeks rise 3.7 mm and come 5.1 mm
forward, the lower lid rises 3.0 mm."""


@lru_cache(maxsize=64)
def _au6_coefficients(target: tuple[float, float, float]) -> tuple[float, float, float]:
    """Newton steps on :func:`au6_motion` from the linear solve (to 0.001 mm)."""
    response = au6_response() / np.asarray(AU6_UNIT)
    goal = np.asarray(target, dtype=np.float64)
    coefficients = np.linalg.solve(response, goal)
    for _ in range(8):
        miss = goal - au6_motion(tuple(coefficients))
        if np.abs(miss).max() < 1e-3:
            break
        coefficients += np.linalg.solve(response, miss)
    return tuple(float(c) for c in coefficients)


def au6_motion(coefficients: tuple[float, float, float]) -> FloatArray:
    """``(3,)``: the motions :class:`CheekRaiser` names (mm) on the reference face with
    the field's terms at ``(lift, bulge, lid)`` (their coefficients times AU6)."""
    identity = reference_identity()
    lower = float(eye_margins(np.array([S_EYE]))[2][0])
    s, t = _split(np.array([[0.33, 0.30], [-0.33, 0.30], [S_EYE, lower - 0.002]]))
    base = Expression.neutral().amounts()
    lift, bulge, lid = coefficients
    moved = {**base, "au6": 1.0, "au6_lift": lift, "au6_bulge": bulge, "au6_lid": lid}
    d = _positions(identity, s, t, moved) - _positions(identity, s, t, base)
    return np.array([d[:2, 1].mean(), d[:2, 2].mean(), d[2, 1]])


@lru_cache(maxsize=1)
def au6_response() -> FloatArray:
    """``(3, 3)``: :func:`au6_motion` (rows, mm) when one term (column) has its
    :data:`AU6_UNIT` coefficient and the others none."""
    columns = [au6_motion(tuple(np.eye(3)[j] * AU6_UNIT)) for j in range(3)]
    return np.column_stack(columns)


@dataclass(eq=False)
class Expression:
    """Facial action units (intensities in ``[0, 1]``), speech shape and rigid head pose.

    Attributes
    ----------
    au1_2
        Inner + outer brow raiser (AU1+2): brows and forehead skin up to ~8 mm.
    au6
        Cheek raiser (AU6): the cheeks slide up and bulge forward, the lower lids rise
        and bunch (the eye slit narrows from below), the outer brows come down a little,
        crow's feet (albedo); how far at ``au6 = 1`` is ``cheek_raiser``'s.
    au12
        Lip corner puller (AU12): corners up ~7 mm, out ~4 mm and back ~4 mm along the
        zygomatic direction, cheeks bulge, nasolabial folds deepen.
    au25
        Lips part (AU25): upper lip up ~2 mm, lower lip down ~2.5 mm.
    au26
        Jaw drop (AU26): the mandible rotates ~15 degrees about the jaw hinge.
    au45
        Blink (AU45): 1 closes the lids.
    speech
        Shape ``(3,)``: speech articulation ``(jaw, round, spread)`` in ``[0, 1]``: jaw
        opening (up to ~6 degrees), lip rounding/protrusion ("oo") and lip spreading
        ("ee").
    rotation
        Shape ``(3,)``: head rotation vector, radians (see the module's pose convention).
    translation
        Shape ``(3,)``: head translation, mm.
    cheek_raiser
        What ``au6 = 1`` does (:class:`CheekRaiser`); ``None``: the face model's own
        (:data:`AU6_UNIT`).
    """

    au1_2: float = 0.0
    au6: float = 0.0
    au12: float = 0.0
    au25: float = 0.0
    au26: float = 0.0
    au45: float = 0.0
    speech: FloatArray = field(default_factory=lambda: np.zeros(3))
    rotation: FloatArray = field(default_factory=lambda: np.zeros(3))
    translation: FloatArray = field(default_factory=lambda: np.zeros(3))
    cheek_raiser: CheekRaiser | None = None

    @classmethod
    def neutral(cls) -> Expression:
        """No action, no speech, identity pose."""
        return cls()

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Expression):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )

    @property
    def pose(self) -> tuple[FloatArray, FloatArray]:
        """``(rotation (3,), translation (3,))``."""
        return np.asarray(self.rotation, dtype=np.float64), np.asarray(
            self.translation, dtype=np.float64
        )

    def intensities(self) -> dict[str, float]:
        """Action-unit and speech values clipped to ``[0, 1]``, by name."""
        out = {f.name: float(np.clip(getattr(self, f.name), 0.0, 1.0)) for f in _AU_FIELDS}
        jaw, round_, spread = np.clip(np.asarray(self.speech, dtype=np.float64), 0.0, 1.0)
        out.update(jaw=float(jaw), round=float(round_), spread=float(spread))
        return out

    def amounts(self) -> dict[str, float]:
        """:meth:`intensities` and the AU6 field's coefficients at this AU6
        (``au6_lift``, ``au6_bulge``, ``au6_lid``: see :class:`CheekRaiser`)."""
        out = self.intensities()
        raiser = self.cheek_raiser
        lift, bulge, lid = AU6_UNIT if raiser is None else raiser.coefficients()
        a6 = out["au6"]
        out.update(au6_lift=a6 * lift, au6_bulge=a6 * bulge, au6_lid=a6 * lid)
        return out


_AU_FIELDS = tuple(f for f in fields(Expression) if f.name.startswith("au"))


# --------------------------------------------------------------------------------------
# The public surface functions
# --------------------------------------------------------------------------------------


def surface(
    identity: Identity, st: npt.ArrayLike, expression: Expression | None = None
) -> FloatArray:
    """3D positions of material points.

    Parameters
    ----------
    identity
        The subject.
    st
        Canonical chart coordinates, shape ``(N, 2)``, in ``[-1, 1]^2``.
    expression
        Action units, speech and pose; ``None`` is :meth:`Expression.neutral`.

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 3)``, float64, mm, head-centred frame (see the module docstring).
    """
    s, t = _split(st)
    expr = expression if expression is not None else Expression.neutral()
    return _apply_pose(_positions(identity, s, t, expr.amounts()), t, expr)


def _positions(
    identity: Identity, s: FloatArray, t: FloatArray, amounts: dict[str, float]
) -> FloatArray:
    """:func:`surface` before the head pose, from :meth:`Expression.amounts`."""
    out = np.empty((s.size, 3))
    lens = np.abs(t - T_MOUTH) < lens_half_height(s)
    skin = ~lens
    eyeball = eyeball_region(np.column_stack([s[skin], t[skin]]))
    out[skin] = _skin(identity, s[skin], t[skin], amounts, eyeball)
    if lens.any():
        out[lens] = _lens_points(identity, s[lens], t[lens], amounts)
    return out


def hole_mask(
    identity: Identity, st: npt.ArrayLike, expression: Expression | None = None
) -> BoolArray:
    """Where a real active-stereo capture has no surface.

    True on the eyeballs (the whole eye slit: 3dMD eyes are holes or noise; any per-frame
    variability is the caller's), inside the nostrils, and in the mouth lens wherever the
    lips are apart by more than 1 mm (the dark mouth interior). Surfaces hidden from the
    cameras (under the chin, behind the ears) are left to the caller's visibility test.

    Parameters
    ----------
    identity
        The subject.
    st
        Shape ``(N, 2)``.
    expression
        ``None`` is neutral.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``, bool.
    """
    s, t = _split(st)
    expr = expression if expression is not None else Expression.neutral()
    points = np.column_stack([s, t])
    out = eyeball_region(points) | nostril_region(points)
    lens = np.flatnonzero(np.abs(t - T_MOUTH) < lens_half_height(s))
    if lens.size:
        upper, lower = _inner_lips(identity, s[lens], expr.amounts())
        out[lens] = np.linalg.norm(upper - lower, axis=1) > 1.0
    return out


def landmarks(identity: Identity, expression: Expression | None = None) -> FloatArray:
    """The 28 landmarks of the scheme (thesis 5.5.1), shape ``(28, 3)``, mm."""
    return surface(identity, LANDMARK_ST, expression)


def inter_ocular_distance(identity: Identity) -> float:
    """Distance between the outer eye corners of the neutral face, mm."""
    lm = landmarks(identity)
    right, left = LANDMARK_NAMES.index("eye_r_outer"), LANDMARK_NAMES.index("eye_l_outer")
    return float(np.linalg.norm(lm[left] - lm[right]))


# --------------------------------------------------------------------------------------
# Identity profiles: the smooth warps of the chart and the cross-sections
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Profiles:
    """Per-identity interpolants, functions of chart ``t`` (columns in the comments)."""

    head: PchipInterpolator  # y, head half-width, head front half-depth
    neck: PchipInterpolator  # neck half-width, neck front half-depth, neck centre z
    warp: PchipInterpolator  # amplitudes of the four horizontal warp bumps
    ear_y: float  # height of the ear centre before the ear shift


_WARP_S = (S_EYE - W_EYE, S_EYE + W_EYE, S_ALAR, S_MOUTH_OUTER)
_WARP_SIGMA = (0.07, 0.1, 0.06, 0.09)
_WARP_ROWS = (T_EYE, T_EYE, T_SUBNASALE, T_MOUTH)
_WARP_LANDMARKS = (
    (S_EYE - W_EYE, T_EYE - _EYE_TILT),
    (S_EYE + W_EYE, T_EYE + _EYE_TILT),
    (S_ALAR, T_ALAR),
    (S_MOUTH_OUTER, T_MOUTH),
)
_WARP_SPAN = (-0.16, 0.585)  # the warp is the identity outside these rows
_ROW_KNOTS = np.array(
    [
        *(-1.0, -0.92, -0.80, -0.66, -0.52, -0.42, -0.31, -0.16),
        *(-0.072, 0.101, 0.25, 0.457, 0.585, 0.8, 1.0),
    ]
)


def _template_theta(s: FloatArray) -> FloatArray:
    """Angle round the head of chart abscissa ``s`` before identity warps, radians."""
    return THETA_MAX * s * (_THETA_LINEAR + (1.0 - _THETA_LINEAR) * s * s)


def _warp_basis(s: FloatArray, k: int) -> FloatArray:
    """Odd smooth bump pair of warp knot ``k``: the shape of a local widening."""
    s0, sigma = _WARP_S[k], _WARP_SIGMA[k]
    return _g1(s - s0, sigma) - _g1(s + s0, sigma)


def _vertical_knots(p: dict[str, float]) -> tuple[list[float], list[float]]:
    """The anatomical rows (chart t) and their heights (mm) of a parameter set."""
    eye = p["eye_level"]
    nasion = eye + 9.0
    subnasale = nasion - p["nose_length"]
    stomion = subnasale - p["upper_lip_height"]
    menton = stomion - p["lower_face_height"]
    throat = menton - 12.0
    neck_base = throat - p["neck_length"]
    ts = [T_CHEST, T_NECK_BASE, T_THROAT, T_MENTON, T_MOUTH, T_SUBNASALE, T_EYE, T_HAIRLINE]
    ys = [neck_base - 75.0, neck_base, throat, menton, stomion, subnasale, eye]
    return ts, [*ys, nasion + p["forehead_height"]]


def _head_table(p: dict[str, float]) -> FloatArray:
    """Height, head half-width and front half-depth at :data:`_ROW_KNOTS`, (15, 3) mm."""
    ts, ys = _vertical_knots(p)
    y = PchipInterpolator(ts, ys)(_ROW_KNOTS)
    widths = np.array([p["jaw_width"] / 108.0, p["face_width"] / 140.0, p["head_width"] / 150.0])
    # share of the jaw, face and head widths in the head's width at each row
    mix = np.array(
        [[1, 0, 0]] * 7
        + [[0.7, 0.3, 0], [0.4, 0.6, 0], [0, 1, 0], [0, 1, 0], [0, 0.5, 0.5]]
        + [[0, 0, 1]] * 3
    )
    a_head = np.array([48, 48, 48, 49, 50, 52, 55, 59, 62, 66, 70, 73, 73, 71.5, 69.0])
    b_head = np.array([60, 60, 60, 60, 62, 74, 83, 84, 85, 87, 86, 84, 89, 89, 89.0])
    b_head *= p["face_depth"] / 92.0
    b_head[-2] -= 0.3 * p["forehead_slope"]
    b_head[-1] -= p["forehead_slope"]
    return np.column_stack([y, a_head * (mix @ widths), b_head])


def _neck_table(p: dict[str, float]) -> FloatArray:
    """Neck/shoulder half-width, front half-depth and centre ``z`` at the rows, (15, 3) mm."""
    a_neck = np.array([180, 150, 72, 57, 55, 56, 57, 58, 59, 60, 61, 62, 62, 62, 62.0])
    a_neck[:2] *= p["shoulder_width"] / 370.0
    a_neck[2:] *= p["neck_width"] / 116.0
    b_neck = np.array([92, 80, 55, 55, 56, 57, 58, 59, 60, 61, 62, 62, 62, 62, 62.0])
    b_neck *= p["neck_width"] / 116.0
    z_neck = np.array([-2, -6, -14, -15, -14, -13, -12, -11, -10, -10, -10, -10, -10, -10, -10.0])
    return np.column_stack([a_neck, b_neck, z_neck])


def _warp_table(amplitude: FloatArray) -> FloatArray:
    """Per-row amplitudes of the four horizontal warp bumps, (15, 4).

    The eye row widens or narrows at the inner and outer eye corners, the nose row at the
    alae, the mouth row at the lip corners; rows outside :data:`_WARP_SPAN` keep the
    template angles.
    """
    table = np.zeros((_ROW_KNOTS.size, 4))
    for k, row in enumerate(_WARP_ROWS):
        table[np.argmin(np.abs(_ROW_KNOTS - row)), k] = amplitude[k]
    return table


def _fit_warp(identity: Identity, head: PchipInterpolator, neck: PchipInterpolator) -> _Profiles:
    """Profiles whose warp puts the warp landmarks at the identity's half-widths exactly.

    Diagonal Newton iterations on the four bump amplitudes (the bumps barely overlap).
    """
    target = np.array(
        [
            identity.eye_spacing / 2,
            identity.eye_spacing / 2 + identity.eye_width,
            identity.nose_width / 2,
            identity.mouth_width / 2,
        ]
    )
    s, t = np.array(_WARP_LANDMARKS).T
    lid = np.ones(4, dtype=bool)
    ear_y = float(head(np.array([T_EAR]))[0, 0])

    def profiles(amplitude: FloatArray) -> _Profiles:
        warp = PchipInterpolator(_ROW_KNOTS, _warp_table(amplitude), axis=0)
        return _Profiles(head=head, neck=neck, warp=warp, ear_y=ear_y)

    def x(amplitude: FloatArray) -> FloatArray:
        return _neutral(identity, s, t, lid, 1.0, profiles(amplitude))[0][:, 0]

    amplitude = np.zeros(4)
    step = 1e-4
    for _ in range(4):
        now = x(amplitude)
        slope = (x(amplitude + step) - now) / step
        amplitude = amplitude + (target - now) / slope
    return profiles(amplitude)


@lru_cache(maxsize=64)
def _profiles(identity: Identity) -> _Profiles:
    p = {name: getattr(identity, name) for name in SHAPE_STATS}
    head = PchipInterpolator(_ROW_KNOTS, _head_table(p), axis=0)
    neck = PchipInterpolator(_ROW_KNOTS, _neck_table(p), axis=0)
    return _fit_warp(identity, head, neck)


# --------------------------------------------------------------------------------------
# Geometry of the skin
# --------------------------------------------------------------------------------------


def _skin(
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    amounts: dict[str, float],
    eyeball: BoolArray,
) -> FloatArray:
    """Positions (before the head pose) of chart points outside the mouth lens, (n, 3).

    The skin slides over the neutral face: a material point goes where the neutral face
    has the chart point displaced by the expression's flow, then bulges along the radial
    direction and follows the jaw. Eyeball points do not slide.
    """
    tc = _close_lens(s, t)
    ds, dt = skin_flow(s, tc, amounts)
    ds[eyeball] = 0.0
    dt[eyeball] = 0.0
    lip_scale = 1.0 - 0.25 * amounts["au12"] - 0.15 * amounts["spread"] + 0.2 * amounts["round"]
    points, radial = _neutral(identity, s + ds, tc + dt, ~eyeball, lip_scale)
    points += radial * skin_bulge(s, tc, amounts)[:, None]
    return jaw_motion(points, s, t, amounts)


def _close_lens(s: FloatArray, t: FloatArray) -> FloatArray:
    """Chart ``t`` with the mouth lens squeezed out: both inner lip contours map to T_MOUTH.

    Monotone in ``t`` on each side of the lens and the identity farther than
    ``LENS_HALF_HEIGHT + _LENS_BLEND`` from the mouth slit.
    """
    out = t.copy()
    idx = _box(s, t, (0.0, S_MOUTH_INNER, T_MOUTH - 0.09, T_MOUTH + 0.09))
    d = t[idx] - T_MOUTH
    keep = 1.0 - _smoothstep((np.abs(d) - LENS_HALF_HEIGHT) / _LENS_BLEND)
    out[idx] -= np.sign(d) * lens_half_height(s[idx]) * keep
    return out


def _neutral(
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    lid: BoolArray,
    lip_scale: float,
    prof: _Profiles | None = None,
) -> tuple[FloatArray, FloatArray]:
    """The neutral face at chart points: positions (n, 3) and radial unit vectors (n, 3).

    ``lid`` marks skin points (eyeball points have no lid thickness); ``lip_scale``
    scales the vermilion relief (stretched lips are thinner); ``prof`` defaults to the
    identity's profiles.
    """
    prof = prof if prof is not None else _profiles(identity)
    y, a_head, b_head = prof.head(t).T
    theta = _template_theta(s)
    idx = np.flatnonzero((t > _WARP_SPAN[0]) & (t < _WARP_SPAN[1]))
    amplitude = prof.warp(t[idx])
    for k in range(4):
        theta[idx] += amplitude[:, k] * _warp_basis(s[idx], k)
    sin, cos = np.sin(theta), np.cos(theta)
    head = _smoothstep((t - jaw_line(s) + 0.045) / 0.09)
    r = np.zeros_like(s)
    idx = np.flatnonzero(head > 0.0)
    r[idx] = _ellipse_radius(sin[idx], cos[idx], a_head[idx], b_head[idx], 0.0)
    r[idx] += _head_relief(identity, s[idx], t[idx], lid[idx], lip_scale)
    idx = np.flatnonzero(head < 1.0)
    if idx.size:
        a_neck, b_neck, z_neck = prof.neck(t[idx]).T
        r_neck = _ellipse_radius(sin[idx], cos[idx], a_neck, b_neck, z_neck)
        r_neck += _neck_relief(identity, s[idx], t[idx])
        r[idx] = r_neck + head[idx] * (r[idx] - r_neck)
    idx = _box(s, t, _EAR_BOX)
    y[idx] += _ear_shift(identity, s[idx], t[idx], y[idx], prof.ear_y)
    radial = np.zeros((s.size, 3))
    radial[:, 0], radial[:, 2] = sin, cos
    points = np.empty((s.size, 3))
    points[:, 0], points[:, 1], points[:, 2] = r * sin, y, r * cos
    return points, radial


def _ellipse_radius(
    sin: FloatArray, cos: FloatArray, a: FloatArray, front: FloatArray, zc: float | FloatArray
) -> FloatArray:
    """Distance from the vertical axis to an ellipse cross-section along an angle.

    The ellipse has half-width ``a`` and is centred at ``z = zc``; its front half has
    half-depth ``front``, its back half (behind the ears) ``0.9 front + 20`` (C1 where the
    halves meet, at the widest point).
    """
    zc = np.broadcast_to(zc, sin.shape)

    def radius(i: slice | npt.NDArray[np.intp], b: FloatArray) -> FloatArray:
        qa = (sin[i] / a[i]) ** 2 + (cos[i] / b) ** 2
        qb = cos[i] * zc[i] / b**2
        qc = (zc[i] / b) ** 2 - 1.0
        return (qb + np.sqrt(qb * qb - qa * qc)) / qa

    r = radius(slice(None), front)
    back = np.flatnonzero(r * cos < zc)
    if back.size:
        r[back] = radius(back, 0.9 * front[back] + 20.0)
    return r


def _ear_shift(
    identity: Identity, s: FloatArray, t: FloatArray, y: FloatArray, ear_y: float
) -> FloatArray:
    """Vertical shift and scaling of the ear region (ear height and length), mm."""
    near = _g2(np.abs(s), t, S_EAR, T_EAR, 0.05, 0.2)
    scale = identity.ear_length / TEMPLATE["ear_length"] - 1.0
    return near * (identity.ear_height + scale * (y - ear_y))


_EAR_BOX = (S_EAR - 0.18, 1.0, T_EAR - 0.7, T_EAR + 0.7)


def _head_relief(
    identity: Identity, s: FloatArray, t: FloatArray, lid: BoolArray, lip_scale: float
) -> FloatArray:
    """Radial relief of the head over its base cross-section, mm."""
    r = np.zeros_like(s)
    for part, box in _HEAD_PARTS:
        idx = _box(s, t, box)
        if idx.size:
            r[idx] += part(identity, s[idx], t[idx], lid[idx], lip_scale)
    return r


def _forehead(identity: Identity, s: FloatArray, t: FloatArray, *_: object) -> FloatArray:
    """Brow ridges, glabella, nasion, frontal bossing and temples, mm."""
    female = identity.sex == "female"
    r = identity.brow_ridge * (
        _pair(s, t, 0.27, T_BROW, 0.13, 0.035) + 0.6 * _g2(s, t, 0, 0.56, 0.06, 0.04)
    )
    r -= 2.0 * _g2(s, t, 0.0, T_NASION - 0.01, 0.05, 0.03)
    r += (3.0 if female else 2.0) * _pair(s, t, 0.2, 0.8, 0.15, 0.1)
    return r - 2.0 * _pair(s, t, 0.66, 0.62, 0.08, 0.1)


def _eyes(identity: Identity, s: FloatArray, t: FloatArray, lid: BoolArray, _: float) -> FloatArray:
    """Eye sockets, eyeballs (with corneas), lid thickness and the upper lid crease, mm."""
    a = np.abs(s) - S_EYE
    b = t - T_EYE
    r = -identity.eye_depth * _k((a / 0.1) ** 2 + (b / 0.06) ** 2)
    rho2 = (a / 0.17) ** 2 + (b / 0.095) ** 2
    r += 6.0 * np.maximum(1.0 - rho2, 0.0) ** 2
    r += 1.3 * _k((a * a + (b - 0.004) ** 2) / 0.04**2)
    thickness = 1.5 * (1.0 - _smoothstep((np.sqrt(rho2) - 0.55) / 0.45))
    u, upper, _ = eye_margins(s)
    crease = np.maximum(1.0 - (u / 1.15) ** 2, 0.0) ** 2 * _g1(t - upper - 0.05, 0.012)
    return r + np.where(lid, thickness, 0.0) - 1.0 * crease


def _nose(identity: Identity, s: FloatArray, t: FloatArray, *_: object) -> FloatArray:
    """Nasal dorsum, tip, alae with their creases and the nostril openings, mm."""
    p = identity.nose_projection
    tau = _smoothstep((T_NASION - t) / (T_NASION - T_NOSE_TIP))
    height = p * (0.2 + 0.45 * tau)
    width = 0.04 + 0.022 * tau
    beyond = t - np.clip(t, T_NOSE_TIP, T_NASION)
    end = np.where(t < T_NOSE_TIP, 0.028, 0.045)
    r = height * _k((s / width) ** 2 + (beyond / end) ** 2)
    r += 0.38 * p * _g2(s, t, 0.0, T_NOSE_TIP - 0.006, 0.05, 0.034)
    r += 0.35 * p * _pair(s, t, 0.082, T_ALAR, 0.032, 0.026)
    r -= 1.5 * _pair(s, t, S_ALAR + 0.002, T_ALAR, 0.01, 0.03)
    return r - 4.0 * np.maximum(1.0 - _nostril_rho2(s, t), 0.0) ** 3


def _mouth(
    identity: Identity, s: FloatArray, t: FloatArray, _: object, lip_scale: float
) -> FloatArray:
    """Muzzle, philtrum, lips (in lens-closed chart ``t``), corners, chin groove, mm."""
    r = 6.0 * _g2(s, t, 0.0, T_MOUTH + 0.02, 0.2, 0.1)
    r += 0.8 * _pair(s, t, 0.03, T_MOUTH + 0.1, 0.012, 0.04)
    upper = np.maximum(1.0 - (s / 0.25) ** 2, 0.0) ** 2
    lower = np.maximum(1.0 - (s / 0.24) ** 2, 0.0) ** 2
    r += lip_scale * 4.5 * identity.upper_lip_fullness * upper * _g1(t - T_MOUTH - 0.032, 0.018)
    r += lip_scale * 5.2 * identity.lower_lip_fullness * lower * _g1(t - T_MOUTH + 0.038, 0.022)
    contact = np.maximum(1.0 - (s / S_MOUTH_OUTER) ** 2, 0.0)
    r -= 2.2 * contact * _g1(t - T_MOUTH, 0.009)
    r -= 1.2 * _pair(s, t, S_MOUTH_OUTER, T_MOUTH, 0.025, 0.025)
    return r - 2.5 * _g2(s, t, 0.0, T_MOUTH - 0.13, 0.12, 0.03)


def _cheeks(identity: Identity, s: FloatArray, t: FloatArray, *_: object) -> FloatArray:
    """Cheekbones, cheek fat pads and the neutral nasolabial folds, mm."""
    r = identity.cheekbone * _pair(s, t, 0.42, 0.33, 0.11, 0.06)
    r += (4.5 if identity.sex == "female" else 3.5) * _pair(s, t, 0.3, 0.2, 0.12, 0.1)
    return r - 0.5 * _nasolabial(s, t)


def _chin(identity: Identity, s: FloatArray, t: FloatArray, *_: object) -> FloatArray:
    """The chin prominence, mm."""
    return identity.chin_projection * _g2(s, t, 0.0, T_CHIN, 0.1, 0.06)


def _ears(identity: Identity, s: FloatArray, t: FloatArray, *_: object) -> FloatArray:
    """The ears: flaps with a raised helix rim, a concha bowl and a tragus, mm."""
    u = (np.abs(s) - S_EAR) / 0.07
    v = (t - T_EAR) / 0.23
    rho2 = u * u + v * v
    envelope = np.maximum(1.0 - rho2, 0.0) ** 1.3
    rim = 0.35 + 0.65 * _smoothstep((u + 0.7) / 1.3)
    concha = 0.5 * _k(((u + 0.15) ** 2 + ((v + 0.12) / 1.3) ** 2) / 0.28**2)
    ridge = 0.2 * _g1(np.sqrt(rho2) - 0.8, 0.09)
    tragus = 0.3 * _k(((u + 0.78) / 0.12) ** 2 + ((v + 0.08) / 0.14) ** 2)
    return identity.ear_protrusion * (envelope * (rim - concha + ridge) + tragus)


_HEAD_PARTS = (
    (_forehead, (0.0, 0.95, 0.27, 1.0)),
    (_eyes, (0.0, 0.65, 0.24, 0.67)),
    (_nose, (0.0, 0.25, 0.0, 0.7)),
    (_mouth, (0.0, 0.7, -0.42, 0.3)),
    (_cheeks, (0.0, 0.85, -0.26, 0.6)),
    (_chin, (0.0, 0.35, -0.53, -0.09)),
    (_ears, (S_EAR - 0.1, 1.0, T_EAR - 0.26, T_EAR + 0.26)),
)


def _neck_relief(identity: Identity, s: FloatArray, t: FloatArray) -> FloatArray:
    """Relief of the neck and upper chest: neck muscles, sternal notch, clavicles, mm."""
    a = np.abs(s)
    r = 2.0 * _capsule(a, t, (0.8, -0.2), (0.14, -0.76), 0.05)
    r -= 3.0 * _g2(s, t, 0.0, T_NECK_BASE, 0.05, 0.03)
    r += 3.0 * _capsule(a, t, (0.1, -0.84), (0.6, -0.82), 0.025)
    if identity.sex == "male":
        r += 4.0 * _g2(s, t, 0.0, -0.62, 0.035, 0.04)
    return r


def _inner_lips(
    identity: Identity, s: FloatArray, amounts: dict[str, float]
) -> tuple[FloatArray, FloatArray]:
    """Positions (before pose) of the upper and lower inner lip contours at ``s``, (n, 3)."""
    h = lens_half_height(s)
    both = np.concatenate([s, s])
    rim = np.concatenate([T_MOUTH + h, T_MOUTH - h])
    points = _skin(identity, both, rim, amounts, np.zeros(both.size, dtype=bool))
    return points[: s.size], points[s.size :]


def _lens_points(
    identity: Identity, s: FloatArray, t: FloatArray, amounts: dict[str, float]
) -> FloatArray:
    """The mouth lens: a shallow crease between touching lips, the mouth when open, (n, 3).

    A lens point at relative height ``lam`` in (-1, 1) lies between the inner lip contours
    above and below it, recessed into the mouth (deeper the wider the lips are apart).
    """
    upper, lower = _inner_lips(identity, s, amounts)
    lam = (t - T_MOUTH) / lens_half_height(s)
    gap = np.linalg.norm(upper - lower, axis=1)
    bowl = 1.0 - lam**2
    out = lower + (upper - lower) * (0.5 * (1.0 + lam))[:, None]
    out[:, 1] += 0.4 * lam * bowl
    out[:, 2] -= (1.5 + 0.7 * gap) * bowl
    return out


def _apply_pose(points: FloatArray, t: FloatArray, expr: Expression) -> FloatArray:
    """Rigid head pose (rotation fading down the neck) and translation, (n, 3)."""
    rotation, translation = expr.pose
    angle = float(np.linalg.norm(rotation))
    if angle == 0.0:
        return points + translation
    axis = rotation / angle
    out = _transform(points, _rotation_matrix(axis, angle))
    idx = np.flatnonzero(t < T_THROAT)
    if idx.size:
        phi = angle * _smoothstep((t[idx] - T_NECK_BASE) / (T_THROAT - T_NECK_BASE))
        out[idx] = _rotate(points[idx], axis, phi)
    return out + translation


def _rotation_matrix(axis: FloatArray, angle: float) -> FloatArray:
    """Rotation matrix of a unit axis and an angle (Rodrigues), (3, 3)."""
    kx, ky, kz = axis
    cross = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


def _transform(points: FloatArray, matrix: FloatArray) -> FloatArray:
    """``points @ matrix.T`` for (n, 3) points (written out: fast for tiny matrices)."""
    return np.einsum("ij,kj->ik", points, matrix)


def _rotate(points: FloatArray, axis: FloatArray, phi: FloatArray) -> FloatArray:
    """Rotate each point about the unit ``axis`` (through the origin) by its angle ``phi``."""
    c, sn = np.cos(phi)[:, None], np.sin(phi)[:, None]
    cross = np.cross(axis, points)
    dot = np.einsum("ij,j->i", points, axis)[:, None]
    return points * c + cross * sn + axis * dot * (1.0 - c)
