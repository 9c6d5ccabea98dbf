"""What the action units do to the skin: its slide in the chart, the bulges and the jaw.

The expression fields of :func:`fourdface.synth.face.surface`, functions of chart points
``(s, t)`` (lens-closed ``t``) and of :meth:`~fourdface.synth.face.Expression.amounts`:
:func:`skin_flow` moves the skin tangentially (lip corners, cheeks, brows, lids),
:func:`skin_bulge` moves it along the radial direction (mm) and :func:`jaw_motion` parts the
lips and turns the mandible about the jaw hinge. The conventions (chart, space) are those of
:mod:`fourdface.synth.face`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fourdface.synth.chart import (
    _EYE_TILT,
    S_EYE,
    S_MOUTH_INNER,
    S_MOUTH_OUTER,
    T_BROW,
    T_EYE,
    T_MOUTH,
    W_EYE,
    _box,
    _g1,
    _g2,
    _nasolabial,
    _pair,
    _smoothstep,
    eye_margins,
    jaw_line,
)

FloatArray = npt.NDArray[np.float64]

_LIDS_TOP = 0.52  # above every upper lid margin: brow motion starts here
_TMJ = np.array([0.0, -2.0, 10.0])  # jaw hinge axis (along x) through this point, mm
_JAW_MAX = 0.26  # jaw rotation at AU26 = 1, radians (~25 mm at the incisors)
_SPEECH_JAW = 0.10  # jaw rotation at speech jaw = 1, radians


def skin_flow(
    s: FloatArray, t: FloatArray, amounts: dict[str, float]
) -> tuple[FloatArray, FloatArray]:
    """Tangential skin motion in the chart (lens-closed ``t``): ``(ds, dt)``, each (n,).

    The skin at ``(s, t)`` moves to where the neutral face has ``(s + ds, t + dt)``.
    """
    ds = np.zeros_like(s)
    dt = np.zeros_like(s)
    a12, a6, a1 = amounts["au12"], amounts["au6"], amounts["au1_2"]
    lift = amounts["au6_lift"]
    outward = 0.05 * a12 + 0.03 * amounts["spread"] - 0.03 * amounts["round"]
    if outward or a12:
        idx = _box(s, t, (0.0, 0.62, T_MOUTH - 0.32, T_MOUTH + 0.33))
        si, ti = s[idx], t[idx]
        left = _g2(si, ti, S_MOUTH_OUTER, T_MOUTH + 0.01, 0.1, 0.09)
        right = _g2(si, ti, -S_MOUTH_OUTER, T_MOUTH + 0.01, 0.1, 0.09)
        ds[idx] += outward * (left - right)
        dt[idx] += 0.06 * a12 * (left + right)
    if a6:
        idx = _box(s, t, (0.0, 0.75, 0.02, 0.74))
        si, ti = s[idx], t[idx]
        below_lids = 1.0 - _smoothstep((ti - 0.33) / 0.09)
        above_lids = _smoothstep((ti - _LIDS_TOP) / 0.04)
        dt[idx] += lift * _pair(si, ti, 0.33, 0.3, 0.12, 0.08) * below_lids
        dt[idx] -= lift * (5.0 / 6.0) * _pair(si, ti, 0.42, 0.56, 0.08, 0.05) * above_lids
    if a1:
        idx = _box(s, t, (0.0, 0.65, 0.5, 1.0))
        si, ti = s[idx], t[idx]
        across = 1.0 - _smoothstep((np.abs(si) - 0.35) / 0.3)
        up = _smoothstep((ti - _LIDS_TOP) / 0.065)
        up *= 1.0 - 0.65 * _smoothstep((ti - T_BROW) / 0.415)
        dt[idx] += 0.06 * a1 * across * up
    if a6 or amounts["au45"]:
        idx = _box(s, t, (S_EYE - W_EYE, S_EYE + W_EYE, T_EYE - 0.1, T_EYE + 0.13))
        dt[idx] += _lid_flow(s[idx], t[idx], amounts["au6_lid"], amounts["au45"])
    return ds, dt


def _lid_flow(s: FloatArray, t: FloatArray, lid: float, blink: float) -> FloatArray:
    """Vertical chart motion of the lids: blink closes, AU6 raises the lower lid by the
    share ``lid`` of its way to the eye line."""
    u, upper, lower = eye_margins(s)
    raised = lower + lid * (T_EYE + _EYE_TILT * u - lower)
    meet = raised + 0.3 * (upper - raised)
    flow_up = -blink * (upper - meet) * (1.0 - _smoothstep((t - upper) / 0.075))
    flow_lo = (raised - lower + blink * (meet - raised)) * (1.0 - _smoothstep((lower - t) / 0.06))
    return np.where(t >= upper, flow_up, np.where(t <= lower, flow_lo, 0.0))


def skin_bulge(s: FloatArray, t: FloatArray, amounts: dict[str, float]) -> FloatArray:
    """Radial tissue motion attached to the material (lens-closed chart), mm."""
    r = np.zeros_like(s)
    a12, a6 = amounts["au12"], amounts["au6"]
    lips = 4.0 * amounts["round"] - 1.0 * amounts["spread"]
    if a12 or lips:
        idx = _box(s, t, (0.0, 0.6, T_MOUTH - 0.2, 0.37))
        si, ti = s[idx], t[idx]
        r[idx] -= 2.5 * a12 * _pair(si, ti, S_MOUTH_OUTER, T_MOUTH, 0.03, 0.03)
        r[idx] += 3.0 * a12 * _pair(si, ti, 0.3, 0.12, 0.08, 0.07)
        r[idx] -= 1.5 * a12 * _nasolabial(si, ti)
        r[idx] += lips * _g2(si, ti, 0.0, T_MOUTH, 0.12, 0.05)
    if a6:
        idx = _box(s, t, (0.0, 0.7, 0.05, 0.55))
        si, ti = s[idx], t[idx]
        u, _, lower = eye_margins(si)
        band = np.maximum(1.0 - u * u, 0.0) ** 2 * _g1(ti - lower + 0.022, 0.014)
        band *= _smoothstep((lower - ti) / 0.02)
        cheek = _pair(si, ti, 0.36, 0.3, 0.09, 0.07) * (1.0 - _smoothstep((ti - 0.34) / 0.06))
        r[idx] += 3.75 * amounts["au6_lid"] * band + amounts["au6_bulge"] * cheek
    return r


def _jaw_weight(s: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """How much material points follow the mandible: ``(near, full)``, each (n,).

    ``near`` is 0 above the mouth slit and 1 below it, 0.5 level with the corners, as a
    function of the elliptic coordinates ``(mu, nu)`` round the slit. It jumps only across
    the slit, by ``sin(nu)^4``, which is proportional to the lens height there, so the lips
    part in proportion to the chart room the lens gives them (a lens-shaped opening).
    ``full`` also fades out down the neck, towards the ears and up the cheeks.
    """
    dy = t - T_MOUTH
    d1 = np.hypot(s - S_MOUTH_INNER, dy)
    d2 = np.hypot(s + S_MOUTH_INNER, dy)
    cos_nu = np.clip((d2 - d1) / (2.0 * S_MOUTH_INNER), -1.0, 1.0)
    sin_nu = np.sqrt(1.0 - cos_nu**2)
    mu = np.arccosh(np.maximum((d1 + d2) / (2.0 * S_MOUTH_INNER), 1.0))
    far = _smoothstep(mu / 0.6)
    u = np.clip(sin_nu / 0.6, 0.0, 1.0)
    saturated = u**4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
    side = np.sign(dy) * ((1.0 - far) * sin_nu**4 + far * saturated)
    near = 0.5 - 0.5 * side
    neck = _smoothstep((t - jaw_line(s) + 0.16) / 0.12)
    lateral = 1.0 - _smoothstep((np.abs(s) - 0.7) / 0.2)
    cheeks = 1.0 - _smoothstep((t - T_MOUTH - 0.25) / 0.1)
    return near, near * neck * lateral * cheeks


def jaw_motion(
    points: FloatArray, s: FloatArray, t: FloatArray, amounts: dict[str, float]
) -> FloatArray:
    """Lips part (AU25) and the jaw drops (AU26, speech) about the jaw hinge."""
    angle = _JAW_MAX * amounts["au26"] + _SPEECH_JAW * amounts["jaw"]
    part = amounts["au25"]
    if not (angle or part):
        return points
    idx = _box(s, t, (0.0, 0.9, -1.0, T_MOUTH + 0.35))
    near, full = _jaw_weight(s[idx], t[idx])
    moved = points[idx]
    if part:
        around = _g1(t[idx] - T_MOUTH, 0.06) * (1.0 - _smoothstep((np.abs(s[idx]) - 0.15) / 0.15))
        moved[:, 1] += part * (2.0 * (1.0 - near) - 2.5 * near) * around
    if angle:
        phi = angle * full
        dy, dz = moved[:, 1] - _TMJ[1], moved[:, 2] - _TMJ[2]
        c, sn = np.cos(phi), np.sin(phi)
        moved[:, 1] = _TMJ[1] + dy * c - dz * sn
        moved[:, 2] = _TMJ[2] + dy * sn + dz * c
    out = points.copy()
    out[idx] = moved
    return out
