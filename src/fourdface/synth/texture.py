"""Skin albedo of the synthetic subjects, defined on the canonical chart.

The albedo is a procedural function of the material point (``st`` in the canonical chart
of :mod:`fourdface.synth.face`), the identity and the expression, well defined at any
point, so a renderer can sample it at whatever texel resolution it needs. It is built from
hashed-lattice value noise and per-cell random dots (each dot lies inside its own lattice
cell, so a point needs only its own cell), deterministic from the identity's texture seed:

- per-subject skin tone with smooth low-frequency variation (redder cheeks, nose and
  lips, darker round the eyes, beard shadow on the male subjects);
- high-frequency detail on the whole skin: mottling at 1.5-6 mm, pores every ~1 mm,
  freckles (per-subject density), a few moles: a texture tracker finds structure within
  any 5 mm of the face;
- the red lips with a sharp-ish vermilion border and vertical lip lines; eyebrows drawn
  as hair strokes; dark lash lines; sclera, iris and pupil on the eyeballs; hair above the
  hairline, at the temples, sideburns and behind the ears; stubble dots on the male
  subjects; clothing with a woven texture on the chest;
- expression changes at fixed material places: crow's feet at the outer eye corners and
  a darker, bunched lower lid (AU6), deeper nasolabial folds (AU12), horizontal forehead
  lines (AU1+2) and the dark mouth interior with the teeth when the lips part.

The expression-independent layers (everything but the expression marks, the eyeballs
and the mouth lens) are evaluated once per identity on a chart-space grid with nodes
:data:`TEXEL_MM` (0.25 mm) apart on the face, cached, and interpolated bilinearly at the
requested points (exact at the nodes; between them, detail finer than a texel is
smoothed); the expression marks, eyeballs and mouth lens are evaluated at the points.

Chart distances are converted to millimetres with the face's scale (about 125 mm per
chart unit across and 132 mm up the face), the scale at which feature sizes are given.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import numpy.typing as npt
from scipy.interpolate import PchipInterpolator

from fourdface.synth import chart
from fourdface.synth.face import Expression
from fourdface.synth.identity import Identity

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]

MM_PER_S = 125.0
"""Millimetres per chart unit of ``s`` on the face (the scale of texture features)."""
MM_PER_T = 132.0
"""Millimetres per chart unit of ``t`` on the face."""

TEXEL_MM = 0.25
"""Node spacing of the cached chart texture of the expression-independent layers, mm."""
_TEXTURE_SHAPE = (round(2.0 * MM_PER_S / TEXEL_MM) + 1, round(2.0 * MM_PER_T / TEXEL_MM) + 1)
"""Nodes of the cached chart texture along ``s`` and ``t``."""
_BAND_ROWS = 96  # rows of the chart texture built at a time

_SCLERA = np.array([0.93, 0.90, 0.86])
_PUPIL = np.array([0.02, 0.02, 0.025])
_TEETH = np.array([0.86, 0.83, 0.74])
_MOUTH = np.array([0.13, 0.045, 0.045])
_CARUNCLE = np.array([0.85, 0.5, 0.5])
_IRIS_MM, _PUPIL_MM = 5.5, 1.7

# Hairline (chart t above which there is hair) against |s|: forehead, temples, sideburn,
# above the ear, behind the ear. Short hair and long hair (over the temples, to the neck).
_HAIR_S = (0.0, 0.3, 0.5, 0.62, 0.70, 0.75, 0.79, 0.815, 0.935, 0.965, 1.0)
_HAIR_SHORT = (0.965, 0.945, 0.86, 0.72, 0.52, 0.30, 0.30, 0.645, 0.645, 0.15, 0.05)
_HAIR_LONG = (0.955, 0.94, 0.84, 0.66, 0.44, 0.40, 0.42, 0.645, 0.645, -0.2, -0.45)
_HAIRLINES = {
    False: PchipInterpolator(_HAIR_S, _HAIR_SHORT),
    True: PchipInterpolator(_HAIR_S, _HAIR_LONG),
}
# Upper edge of the beard region (chart t) against |s|: moustache to sideburn.
_BEARD = PchipInterpolator(
    (0.0, 0.1, 0.2, 0.3, 0.45, 0.62, 0.76, 0.85), (0.09, 0.085, 0.0, 0.02, 0.12, 0.22, 0.32, 0.32)
)


def albedo(identity: Identity, st: npt.ArrayLike, expression: Expression | None = None) -> F32Array:
    """Diffuse colour of material points.

    Parameters
    ----------
    identity
        The subject (skin, lip, hair, iris and clothing colours, freckles, stubble).
    st
        Canonical chart coordinates, shape ``(N, 2)``.
    expression
        ``None`` is neutral; only the action units and speech matter (not the pose).

    Returns
    -------
    numpy.ndarray
        Shape ``(N, 3)``, float32 linear RGB in ``[0, 1]``.
    """
    st = np.asarray(st, dtype=np.float64)
    if st.ndim != 2 or st.shape[1] != 2:
        raise ValueError(f"st must have shape (N, 2), got {st.shape}")
    expr = expression if expression is not None else Expression.neutral()
    amounts = expr.intensities()
    s, t = st[:, 0], st[:, 1]
    seed = identity.texture_seed
    x, y = s * MM_PER_S, t * MM_PER_T
    rgb = _sample(_static_texture(identity), s, t)
    _expression_marks(rgb, s, t, x, y, seed, amounts)
    eyes = chart.eyeball_region(st)
    if eyes.any():
        rgb[eyes] = _eyeballs(identity, s[eyes], t[eyes], seed)
    mouth = chart.mouth_region(st)
    if mouth.any():
        rgb[mouth] = _mouth_lens(identity, s[mouth], t[mouth], x[mouth], amounts)
    return np.clip(rgb, 0.0, 1.0).astype(np.float32)


def shade(normals: npt.ArrayLike, light_dir: npt.ArrayLike, ambient: float = 0.3) -> FloatArray:
    """Lambert shading with an ambient term, as the renderer lights the albedo.

    Parameters
    ----------
    normals
        Unit surface normals, shape ``(N, 3)``.
    light_dir
        Direction towards the light, shape ``(3,)`` (normalised here).
    ambient
        Share of the light that reaches every point.

    Returns
    -------
    numpy.ndarray
        Shape ``(N,)``: ``ambient + (1 - ambient) * max(0, n . l)``, in ``[0, 1]``.
    """
    n = np.asarray(normals, dtype=np.float64)
    light = np.asarray(light_dir, dtype=np.float64)
    light = light / np.linalg.norm(light)
    lambert = np.clip(n[:, 0] * light[0] + n[:, 1] * light[1] + n[:, 2] * light[2], 0.0, 1.0)
    return ambient + (1.0 - ambient) * lambert


# --------------------------------------------------------------------------------------
# The expression-independent layers, cached per identity on a chart-space texture
# --------------------------------------------------------------------------------------


@lru_cache(maxsize=8)
def _static_texture(identity: Identity) -> F32Array:
    """The identity's expression-independent albedo on the chart, ``(NT, NS, 3)`` float32.

    Texel ``(j, i)`` is the chart point ``(-1 + i * 2 / (NS - 1), -1 + j * 2 / (NT - 1))``
    (nodes :data:`TEXEL_MM` apart on the face). It holds every layer but the expression
    marks, the eyeballs and the mouth lens, unclipped; :func:`_sample` interpolates it
    bilinearly. Built in bands of rows, each as a grid (the noise is evaluated separably).
    """
    ns, nt = _TEXTURE_SHAPE
    s_nodes = np.linspace(-1.0, 1.0, ns)
    t_nodes = np.linspace(-1.0, 1.0, nt)
    out = np.empty((nt, ns, 3), dtype=np.float32)
    for j0 in range(0, nt, _BAND_ROWS):
        rows = slice(j0, min(j0 + _BAND_ROWS, nt))
        out[rows] = _static_layers(identity, s_nodes, t_nodes[rows])
    out.flags.writeable = False
    return out


def _sample(texture: F32Array, s: FloatArray, t: FloatArray) -> FloatArray:
    """Bilinear samples of a chart texture of :func:`_static_texture` at ``(s, t)``, (n, 3).

    Points outside the chart take the value at its nearest edge.
    """
    nt, ns = texture.shape[:2]
    gs = (np.clip(s, -1.0, 1.0) + 1.0) * (0.5 * (ns - 1))
    gt = (np.clip(t, -1.0, 1.0) + 1.0) * (0.5 * (nt - 1))
    i = np.minimum(gs.astype(np.intp), ns - 2)
    j = np.minimum(gt.astype(np.intp), nt - 2)
    fs = (gs - i).astype(np.float32)[:, None]
    ft = (gt - j).astype(np.float32)[:, None]
    flat = texture.reshape(-1, 3)
    k = j * ns + i
    # take along axis 0 gathers the same texels as flat[k], several times faster
    c00, c10 = flat.take(k, axis=0), flat.take(k + 1, axis=0)
    c01, c11 = flat.take(k + ns, axis=0), flat.take(k + ns + 1, axis=0)
    bottom = c00 + (c10 - c00) * fs
    top = c01 + (c11 - c01) * fs
    return (bottom + (top - bottom) * ft).astype(np.float64)


def _static_layers(identity: Identity, s_nodes: FloatArray, t_nodes: FloatArray) -> FloatArray:
    """All expression-independent layers on the grid ``t_nodes x s_nodes``, (NT, NS, 3).

    The layers take ``s`` as a row ``(1, NS)`` and ``t`` as a column ``(NT, 1)``, so that
    their fields broadcast over the grid; the layers confined to parts of the chart work
    on the grid points there (:func:`_pick`).
    """
    s, t = s_nodes[None, :], t_nodes[:, None]
    seed = identity.texture_seed
    x, y = s * MM_PER_S, t * MM_PER_T
    rgb = _skin(identity, s, t, x, y, seed)
    _freckles_and_moles(rgb, identity, s, t, x, y, seed)
    flat = rgb.reshape(-1, 3)
    if identity.stubble > 0.0:
        _stubble(flat, identity, s, t, x, y, seed)
    _lips(flat, identity, s, t, x, y, seed)
    _nostrils(flat, s, t)
    _brows_and_lashes(flat, identity, s, t, x, y, seed)
    _hair(flat, identity, s, t, x, y, seed)
    _clothing(flat, identity, s, t, x, y, seed)
    return rgb


def _pick(
    idx: npt.NDArray[np.intp], s: FloatArray, t: FloatArray, *fields: FloatArray
) -> list[FloatArray]:
    """Values at the grid points ``idx`` (flat, row-major) of grid fields, each (len(idx),).

    ``s`` is the grid's row ``(1, NS)`` and ``t`` its column ``(NT, 1)``; each field
    broadcasts to the grid.
    """
    shape = (t.shape[0], s.shape[1])
    rows, cols = np.divmod(idx, shape[1])
    out = []
    for f in (s, t, *fields):
        if f.shape == shape:
            out.append(f.reshape(-1)[idx])
        elif f.shape[0] == 1:
            out.append(np.broadcast_to(f, (1, shape[1]))[0, cols])
        else:
            out.append(np.broadcast_to(f, (shape[0], 1))[rows, 0])
    return out


def _skin(
    identity: Identity, s: FloatArray, t: FloatArray, x: FloatArray, y: FloatArray, seed: int
) -> FloatArray:
    """Skin tone with regional tints, low-frequency variation, mottling and pores, (NT, NS, 3)."""
    base = np.asarray(identity.skin_rgb)
    low = 0.05 * _fbm(x / 40.0, y / 40.0, seed + 1, 2)
    red = 0.035 * (_pair(s, t, 0.3, 0.2, 0.12, 0.1) + _g2(s, t, 0.0, chart.T_NOSE_TIP, 0.06, 0.05))
    red = red + 0.03 * _fbm(x / 25.0, y / 25.0, seed + 2, 2)
    dark = 0.08 * _pair(s, t, chart.S_EYE, chart.T_EYE - 0.02, 0.12, 0.06)
    neck = 0.04 * (1.0 - _smoothstep((t - chart.jaw_line(s) + 0.05) / 0.1))
    mottle = 0.04 * _fbm(x / 5.0, y / 5.0, seed + 3, 3)
    mottle += 0.035 * _noise(x / 1.2, y / 1.2, seed + 18)
    pores = _dots(x, y, seed + 4, cell=0.9, presence=0.5, radius=(0.1, 0.3))
    shade_ = (1.0 + low + mottle - dark + neck) * (1.0 - 0.1 * pores)
    rgb = np.empty((*shade_.shape, 3))
    rgb[..., 0] = base[0] * shade_ * (1.0 + red)
    rgb[..., 1] = base[1] * shade_ * (1.0 - 0.6 * red)
    rgb[..., 2] = base[2] * shade_ * (1.0 - 0.5 * red)
    return rgb


def _freckles_and_moles(
    rgb: FloatArray,
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
) -> None:
    """Freckles (denser on the nose and cheeks) and a few moles, in place."""
    region = 0.35 + _pair(s, t, 0.22, 0.25, 0.18, 0.12) + _g2(s, t, 0.0, 0.25, 0.08, 0.12)
    presence = np.clip(identity.freckles * region, 0.0, 0.9)
    freckles = _dots(x, y, seed + 5, cell=3.0, presence=presence, radius=(0.12, 0.3))
    freckles *= 0.15 + 0.2 * _cell_value(x, y, seed + 6, 3.0)
    brown = np.asarray(identity.skin_rgb) * np.array([0.72, 0.55, 0.45])
    _blend(rgb, brown, freckles)
    moles = _dots(x, y, seed + 7, cell=28.0, presence=0.18, radius=(0.03, 0.07))
    _blend(rgb, np.array([0.25, 0.15, 0.1]), 0.8 * _smoothstep(moles / 0.3))


def _stubble(
    rgb: FloatArray,
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
) -> None:
    """Beard shadow and stubble dots of the male subjects, in place (``rgb`` flat)."""
    a = np.abs(s)
    top = _BEARD(np.clip(a, 0.0, 0.85))
    region = 1.0 - _smoothstep((t - top) / 0.09 + 0.3)
    region = region * _smoothstep((t - chart.jaw_line(s) + 0.16) / 0.06)
    region *= 1.0 - _smoothstep((a - 0.8) / 0.05)
    idx = np.flatnonzero(region > 0.0)
    if not idx.size:
        return
    _, _, xi, yi, ri = _pick(idx, s, t, x, y, region)
    amount = identity.stubble * ri
    hair = np.asarray(identity.hair_rgb)
    _blend(rgb, hair * 0.6 + np.array([0.05, 0.06, 0.08]), 0.15 * amount, idx)
    dots = _dots(xi, yi, seed + 8, cell=0.55, presence=0.85, radius=(0.15, 0.3))
    _blend(rgb, hair * 0.7, 0.75 * amount * dots, idx)


def _lips(
    rgb: FloatArray,
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
) -> None:
    """Vermilion colour with a sharp-ish border (0.4 mm) and vertical lip lines, in place."""
    idx = np.flatnonzero((np.abs(s) < chart.S_MOUTH_OUTER) & (np.abs(t - chart.T_MOUTH) < 0.09))
    if not idx.size:
        return
    si, ti, xi, yi = _pick(idx, s, t, x, y)
    top = chart.T_MOUTH + chart.vermilion_upper(si) - ti
    bottom = ti - chart.T_MOUTH + chart.vermilion_lower(si)
    edge = 0.4 / MM_PER_T
    inside = _smoothstep(np.minimum(top, bottom) / edge + 0.5)
    lines = 0.5 + 0.5 * np.cos(2.0 * np.pi * xi / 1.3 + 2.0 * _noise(xi, yi, seed + 9))
    depth = np.abs(ti - chart.T_MOUTH) / 0.07
    lip = np.asarray(identity.lip_rgb) * (0.9 + 0.15 * depth[:, None] - 0.08 * lines[:, None] ** 4)
    _blend(rgb, lip, inside, idx)


def _nostrils(rgb: FloatArray, s: FloatArray, t: FloatArray) -> None:
    """Dark nostril openings with a soft rim, in place."""
    a, b = chart.NOSTRIL_AXES
    rho2 = ((np.abs(s) - chart.S_NOSTRIL) / a) ** 2 + ((t - chart.T_NOSTRIL) / b) ** 2
    idx = np.flatnonzero(rho2 < 1.0)
    (r,) = _pick(idx, s, t, rho2)[2:]
    _blend(rgb, _MOUTH, 0.9 * (1.0 - _smoothstep((r - 0.3) / 0.6)), idx)


def _brows_and_lashes(
    rgb: FloatArray,
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
) -> None:
    """Eyebrows as hair strokes along the brow arch, dark lash lines, in place."""
    a = np.abs(s)
    hair = np.asarray(identity.hair_rgb) * 0.55
    idx = np.flatnonzero(
        (a > 0.09) & (a < 0.53) & (t > chart.T_EYE + 0.05) & (t < chart.T_EYE + 0.2)
    )
    if idx.size:
        si, ti, xi, yi = _pick(idx, s, t, x, y)
        ai = np.abs(si)
        along = np.clip((ai - 0.11) / 0.39, 0.0, 1.0)
        arch = 0.025 + (0.008 if identity.sex == "female" else 0.0)
        centre = chart.T_EYE + 0.118 + arch * np.sin(np.pi * along) ** 0.8 - 0.012 * along
        half = (0.036 if identity.sex == "male" else 0.026) * (1.0 - 0.6 * along)
        across = 1.0 - _smoothstep((np.abs(ti - centre) - 0.5 * half) / (0.5 * half + 0.004))
        across *= _smoothstep((ai - 0.1) / 0.03) * (1.0 - _smoothstep((ai - 0.46) / 0.05))
        angle = np.deg2rad(70.0 - 85.0 * along)
        strands = _strands(xi * np.sign(si), yi, angle, seed + 10, (2.5, 0.18), 0.35)
        _blend(rgb, hair, identity.brow_density * across * strands, idx)
    idx = np.flatnonzero(
        (a > chart.S_EYE - chart.W_EYE)
        & (a < chart.S_EYE + chart.W_EYE)
        & (np.abs(t - chart.T_EYE) < 0.07)
    )
    if idx.size:
        si, ti = _pick(idx, s, t)
        u, upper, lower = chart.eye_margins(si)
        ends = np.clip(1.0 - u * u, 0.0, None) ** 0.3
        over = (ti - upper) * MM_PER_T
        under = (lower - ti) * MM_PER_T
        lash = (1.0 - _smoothstep(over / 0.9)) * (over >= 0.0)
        lash += 0.5 * (1.0 - _smoothstep(under / 0.5)) * (under >= 0.0)
        _blend(rgb, np.asarray(identity.hair_rgb) * 0.2 + 0.03, 0.85 * ends * lash, idx)


def _hair(
    rgb: FloatArray,
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
) -> None:
    """Scalp hair above the hairline, at the temples and sideburns, behind the ears."""
    a = np.abs(s)
    line = _HAIRLINES[identity.long_hair](np.clip(a, 0.0, 1.0))
    line = line + 0.006 * _noise(x / 2.0, y / 2.0, seed + 11)
    idx = np.flatnonzero(t > line - 0.02)
    if not idx.size:
        return
    si, ti, xi, yi, li = _pick(idx, s, t, x, y, line)
    ai = np.abs(si)
    cover = _smoothstep((ti - li) / 0.02)
    angle = np.deg2rad(np.where(ai > 0.6, -80.0, 100.0 - 20.0 * ai))
    strands = _strands(xi * np.sign(si), yi, angle, seed + 12, (6.0, 0.25), 0.1)
    edge = _smoothstep((ti - li) / 0.04)
    coverage = cover * (0.55 + 0.45 * edge) * (0.6 + 0.4 * strands)
    tone = np.asarray(identity.hair_rgb) * (0.75 + 0.5 * strands)[:, None]
    _blend(rgb, tone, np.clip(coverage, 0.0, 1.0), idx)


def _clothing(
    rgb: FloatArray,
    identity: Identity,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
) -> None:
    """A crew-neck top with a woven texture on the chest and shoulders, in place."""
    a = np.abs(s)
    neckline = -0.86 + 0.1 * _smoothstep((a - 0.1) / 0.5)
    idx = np.flatnonzero(t < neckline + 0.01)
    if not idx.size:
        return
    _, ti, xi, yi, ni = _pick(idx, s, t, x, y, neckline)
    cover = _smoothstep((ni - ti) / 0.01)
    weave = np.cos(2.0 * np.pi * xi / 1.2) * np.cos(2.0 * np.pi * yi / 1.2)
    tone = 1.0 + 0.06 * weave + 0.08 * _fbm(xi / 8.0, yi / 8.0, seed + 13, 2)
    _blend(rgb, np.asarray(identity.clothing_rgb) * tone[:, None], cover, idx)


# --------------------------------------------------------------------------------------
# The expression-dependent layers and the eyes and mouth, at the sampled points
# --------------------------------------------------------------------------------------


def _expression_marks(
    rgb: FloatArray,
    s: FloatArray,
    t: FloatArray,
    x: FloatArray,
    y: FloatArray,
    seed: int,
    amounts: dict[str, float],
) -> None:
    """Crow's feet and lower-lid bunching (AU6), nasolabial folds (AU12), forehead lines."""
    a = np.abs(s)
    dark = np.zeros_like(s)
    if amounts["au6"]:
        corner_s, corner_t = chart.S_EYE + chart.W_EYE, chart.T_EYE + 0.008
        idx = np.flatnonzero(
            (a > corner_s - 0.02) & (a < corner_s + 0.2) & (np.abs(t - corner_t) < 0.18)
        )
        dx = (a[idx] - corner_s) * MM_PER_S
        dy = (t[idx] - corner_t) * MM_PER_T
        r = np.hypot(dx, dy)
        phi = np.degrees(np.arctan2(dy, dx)) + 8.0
        fan = _smoothstep((r - 2.5) / 3.0) * (1.0 - _smoothstep((r - 13.0) / 8.0))
        fan *= 1.0 - _smoothstep((np.abs(phi) - 38.0) / 15.0)
        wobble = 0.7 * _noise(dx / 3.0, dy / 3.0, seed + 14)
        lines = (0.5 + 0.5 * np.cos(2.0 * np.pi * phi / 15.0 + wobble)) ** 6
        dark[idx] += 0.3 * amounts["au6"] * fan * lines
        idx = np.flatnonzero(
            (a > chart.S_EYE - chart.W_EYE) & (a < corner_s) & (np.abs(t - chart.T_EYE) < 0.1)
        )
        u, _, lower = chart.eye_margins(s[idx])
        below = (lower - t[idx]) * MM_PER_T
        band = np.clip(1.0 - u * u, 0.0, None) * _smoothstep(below / 1.0)
        band *= 1.0 - _smoothstep((below - 3.0) / 2.5)
        line = np.exp(-0.5 * ((below - 2.6) / 0.4) ** 2)
        dark[idx] += amounts["au6"] * band * (0.12 + 0.25 * line)
    if amounts["au12"]:
        (s0, t0), (s1, t1) = chart.NASOLABIAL_SEGMENT
        idx = np.flatnonzero((a > s0 - 0.05) & (a < s1 + 0.05) & (t > t1 - 0.05) & (t < t0 + 0.05))
        ab = np.array([s1 - s0, t1 - t0])
        lam = np.clip(((a[idx] - s0) * ab[0] + (t[idx] - t0) * ab[1]) / (ab @ ab), 0.0, 1.0)
        ds = (a[idx] - s0 - lam * ab[0]) * MM_PER_S
        dt = (t[idx] - t0 - lam * ab[1]) * MM_PER_T
        fold = np.exp(-0.5 * (ds * ds + dt * dt) / 1.2**2) * np.sin(np.pi * np.sqrt(lam)) ** 0.5
        dark[idx] += 0.3 * amounts["au12"] * fold
    if amounts["au1_2"]:
        idx = np.flatnonzero((a < 0.45) & (t > 0.64) & (t < 0.94))
        envelope = (1.0 - _smoothstep((a[idx] - 0.3) / 0.15)) * _smoothstep((t[idx] - 0.64) / 0.04)
        envelope *= 1.0 - _smoothstep((t[idx] - 0.9) / 0.04)
        wobble = 0.8 * _noise(x[idx] / 12.0, y[idx] / 12.0, seed + 15)
        lines = (0.5 + 0.5 * np.cos(2.0 * np.pi * y[idx] / 6.5 + wobble)) ** 8
        dark[idx] += 0.25 * amounts["au1_2"] * envelope * lines
    rgb *= (1.0 - np.clip(dark, 0.0, 0.8))[:, None]


def _eyeballs(identity: Identity, s: FloatArray, t: FloatArray, seed: int) -> FloatArray:
    """Sclera with faint vessels, iris with radial fibres and a limbal ring, pupil, (n, 3)."""
    dx = (np.abs(s) - chart.S_EYE) * MM_PER_S
    dy = (t - chart.T_EYE - 0.003) * MM_PER_T
    r = np.hypot(dx, dy)
    u = (np.abs(s) - chart.S_EYE) / chart.W_EYE
    vessels = _smoothstep((_noise(dx / 1.5, dy / 1.5, seed + 16) - 0.75) / 0.25)
    sclera = _SCLERA * (1.0 - 0.12 * np.abs(u) ** 3)[:, None]
    sclera = sclera * (1.0 - 0.2 * vessels[:, None] * np.array([0.0, 1.0, 1.0]))
    angle = np.arctan2(dy, dx)
    fibres = _noise(angle * 18.0 / np.pi, r / 1.2, seed + 17)
    iris = (
        np.asarray(identity.iris_rgb)
        * (1.0 + 0.3 * fibres - 0.35 * _smoothstep((r - 4.6) / 1.2))[:, None]
    )
    iris_cover = 1.0 - _smoothstep((r - _IRIS_MM) / 0.25)
    rgb = sclera + (iris - sclera) * iris_cover[:, None]
    rgb += (_PUPIL - rgb) * (1.0 - _smoothstep((r - _PUPIL_MM) / 0.2))[:, None]
    inner = _smoothstep((-u - 0.82) / 0.1)
    return rgb + (_CARUNCLE - rgb) * inner[:, None]


def _mouth_lens(
    identity: Identity, s: FloatArray, t: FloatArray, x: FloatArray, amounts: dict[str, float]
) -> FloatArray:
    """The mouth lens: a dark lip crease when closed, mouth and teeth when open, (n, 3)."""
    lam = (t - chart.T_MOUTH) / chart.lens_half_height(s)
    gap = 4.5 * amounts["au25"] + 25.0 * amounts["au26"] + 10.0 * amounts["jaw"]
    open_ = _smoothstep((gap - 1.0) / 4.0)
    crease = np.asarray(identity.lip_rgb) * 0.45
    across = np.abs(s) / chart.S_MOUTH_INNER
    tooth = 0.5 + 0.5 * np.cos(2.0 * np.pi * (x / 8.5))
    teeth = (_smoothstep((lam - 0.3) / 0.15) + _smoothstep((-lam - 0.75) / 0.1) * 0.7) * (
        1.0 - _smoothstep((across - 0.7) / 0.15)
    )
    interior = _MOUTH + (_TEETH * (1.0 - 0.35 * tooth[:, None] ** 20) - _MOUTH) * teeth[:, None]
    return crease + (interior - crease) * open_


# --------------------------------------------------------------------------------------
# Procedural noise
# --------------------------------------------------------------------------------------


def _hash(ix: npt.NDArray[np.int64], iy: npt.NDArray[np.int64], key: int) -> npt.NDArray[np.uint32]:
    """A well-mixed 32-bit hash of integer lattice points (lowbias32 finaliser)."""
    h = (ix.astype(np.uint32) * np.uint32(0x9E3779B1)) ^ (
        iy.astype(np.uint32) * np.uint32(0x85EBCA77)
    )
    h ^= np.uint32(key * 0x27D4EB2F & 0xFFFFFFFF)
    h ^= h >> np.uint32(16)
    h *= np.uint32(0x7FEB352D)
    h ^= h >> np.uint32(15)
    h *= np.uint32(0x846CA68B)
    h ^= h >> np.uint32(16)
    return h


def _unit(h: npt.NDArray[np.uint32]) -> FloatArray:
    """A hash as a float in [0, 1)."""
    return h.astype(np.float64) * (1.0 / 4294967296.0)


def _byte(h: npt.NDArray[np.uint32], shift: int) -> FloatArray:
    """Eight bits of a hash, from bit ``shift``, as a float in (0, 1)."""
    return (((h >> np.uint32(shift)) & np.uint32(0xFF)).astype(np.float64) + 0.5) * (1.0 / 256.0)


def _noise(x: FloatArray, y: FloatArray, key: int) -> FloatArray:
    """Value noise on the unit lattice, C2 (quintic fade), in [-1, 1].

    ``x`` and ``y`` broadcast together; a row ``x (1, NS)`` with a column ``y (NT, 1)``
    (a grid) is evaluated separably, from the lattice values of the cells it covers.
    """
    fx, fy = np.floor(x), np.floor(y)
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    u, v = _fade(x - fx), _fade(y - fy)
    if x.ndim == 2 and y.ndim == 2 and x.shape[0] == 1 and y.shape[1] == 1:
        x0, y0 = int(ix.min()), int(iy.min())
        lx = np.arange(x0, int(ix.max()) + 2)[None, :]
        ly = np.arange(y0, int(iy.max()) + 2)[:, None]
        lattice = _unit(_hash(lx, ly, key))
        jx, jy = ix[0] - x0, iy[:, 0] - y0
        left, right = lattice[:, jx], lattice[:, jx + 1]
        rows = left + (right - left) * u
        bottom, top = rows[jy], rows[jy + 1]
        return 2.0 * (bottom + (top - bottom) * v) - 1.0
    c00 = _unit(_hash(ix, iy, key))
    c10 = _unit(_hash(ix + 1, iy, key))
    c01 = _unit(_hash(ix, iy + 1, key))
    c11 = _unit(_hash(ix + 1, iy + 1, key))
    bottom = c00 + (c10 - c00) * u
    top = c01 + (c11 - c01) * u
    return 2.0 * (bottom + (top - bottom) * v) - 1.0


def _fbm(x: FloatArray, y: FloatArray, key: int, octaves: int) -> FloatArray:
    """Sum of ``octaves`` value-noise octaves (each half the size, half the amplitude)."""
    out: FloatArray | float = 0.0
    amplitude, norm = 1.0, 0.0
    for octave in range(octaves):
        scale = 2.0**octave
        out = out + amplitude * _noise(
            x * scale + 17.3 * octave, y * scale - 5.1 * octave, key + octave
        )
        norm += amplitude
        amplitude *= 0.5
    return np.asarray(out) / norm


def _cell_hash(
    x: FloatArray, y: FloatArray, key: int, cell: float
) -> tuple[npt.NDArray[np.uint32], FloatArray, FloatArray]:
    """The hash of each point's lattice cell of side ``cell`` and the point in the cell.

    Returns ``(hash, gx - floor(gx), gy - floor(gy))`` with ``g = x / cell``; for a grid
    (see :func:`_noise`) the cells' hashes are computed once each.
    """
    gx, gy = x / cell, y / cell
    fx, fy = np.floor(gx), np.floor(gy)
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    if x.ndim == 2 and y.ndim == 2 and x.shape[0] == 1 and y.shape[1] == 1:
        x0, y0 = int(ix.min()), int(iy.min())
        lx = np.arange(x0, int(ix.max()) + 1)[None, :]
        ly = np.arange(y0, int(iy.max()) + 1)[:, None]
        cells = _hash(lx, ly, key)
        h = cells[iy[:, 0] - y0][:, ix[0] - x0]
    else:
        h = _hash(ix, iy, key)
    return h, gx - fx, gy - fy


def _dots(
    x: FloatArray,
    y: FloatArray,
    key: int,
    cell: float,
    presence: float | FloatArray,
    radius: tuple[float, float],
) -> FloatArray:
    """Round dots, at most one per lattice cell of side ``cell`` mm, each inside its cell.

    ``presence`` is the probability that a cell has a dot, ``radius`` the range of dot
    radii as a share of the cell. Returns the coverage in [0, 1] (a C1 bump per dot).
    """
    h, px, py = _cell_hash(x, y, key, cell)
    rad = radius[0] + (radius[1] - radius[0]) * _byte(h, 24)
    margin = radius[1]
    cx = margin + (1.0 - 2.0 * margin) * _byte(h, 0)
    cy = margin + (1.0 - 2.0 * margin) * _byte(h, 8)
    present = _byte(h, 16) < presence
    d2 = ((px - cx) ** 2 + (py - cy) ** 2) / (rad * rad)
    return np.where(present, np.clip(1.0 - d2, 0.0, None) ** 2, 0.0)


def _cell_value(x: FloatArray, y: FloatArray, key: int, cell: float) -> FloatArray:
    """One random value in [0, 1) per lattice cell of side ``cell`` mm."""
    return _unit(_cell_hash(x, y, key, cell)[0])


def _strands(
    x: FloatArray,
    y: FloatArray,
    angle: FloatArray,
    key: int,
    size: tuple[float, float],
    fill: float,
) -> FloatArray:
    """Hair-like streaks: noise stretched along ``angle`` (radians), coverage in [0, 1].

    ``size`` is the streak length and width, mm; ``fill`` (about -0.5 to 0.5) thickens
    the streaks.
    """
    c, sn = np.cos(angle), np.sin(angle)
    along = (x * c + y * sn) / size[0]
    across = (-x * sn + y * c) / size[1]
    return _smoothstep((_noise(along, across, key) + fill) / 0.6)


# --------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------


def _blend(
    rgb: FloatArray,
    colour: FloatArray,
    weight: FloatArray,
    idx: npt.NDArray[np.intp] | None = None,
) -> None:
    """``rgb[idx] += (colour - rgb[idx]) * weight`` in place (all points without idx).

    ``rgb`` is ``(..., 3)`` and contiguous; ``weight`` has one value per point of ``idx``
    (per point of ``rgb`` without it), ``colour`` is one colour or one per weight. Only
    the points of non-zero weight are touched.
    """
    flat = rgb.reshape(-1, 3)
    w = np.asarray(weight).reshape(-1)
    nz = np.flatnonzero(w)
    colour = np.asarray(colour)
    c = colour if colour.ndim == 1 else colour.reshape(-1, 3)[nz]
    target = nz if idx is None else idx[nz]
    flat[target] += (c - flat[target]) * w[nz, None]


def _fade(u: FloatArray) -> FloatArray:
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def _smoothstep(x: FloatArray) -> FloatArray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _g2(s: FloatArray, t: FloatArray, s0: float, t0: float, ss: float, st: float) -> FloatArray:
    return np.exp(-0.5 * ((s - s0) / ss) ** 2) * np.exp(-0.5 * ((t - t0) / st) ** 2)


def _pair(s: FloatArray, t: FloatArray, s0: float, t0: float, ss: float, st: float) -> FloatArray:
    return _g2(s, t, s0, t0, ss, st) + _g2(s, t, -s0, t0, ss, st)
