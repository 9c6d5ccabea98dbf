"""Registration between subjects refined by texture (issue #35; measured by
``between_subjects.py``, not part of the workflow: it lowers the error little, see
``benchmarks/README.md``).

Between subjects the mask's vertices reach a subject's annotated frame through the
thin-plate spline of 28 landmarks and snapping (:func:`.frames.register_frame`): between
the landmarks the face's shape differs from the mask subject's, and the TPS leaves that.
Eyebrows, eye outlines, lips and nostrils are structure that every face's texture shows;
this module measures, in the mask subject's UTM layout, how far the subject's texture
pulled back through the TPS correspondence is from the mask subject's, and moves each
mask vertex by that residual:

1. every texel of the mask subject's Unified Texture Map (UTM) that a mask triangle covers
   (the mask vertices' uv on the frame the mask was cut from) takes the uv in the
   subject's UTM of the same barycentric point of the registered triangle; the subject's
   UTM sampled there is its texture *pulled back* into the mask subject's layout (texels
   outside the mask, or over a hole of the subject's UTM, keep the mask subject's own);
2. both images are normalised (:attr:`BetweenParams.preprocess`: the skin tones of two
   people differ, their features' edges less) and OpenCV's DIS optical flow measures the
   residual between them (:func:`.dense.warped_flow`);
3. the mask vertex at texel ``x`` corresponds to what the pulled-back image shows at
   ``x + flow(x)``: that point's position on the registered mask (barycentric, in the
   mask triangle under it) goes to the closest point of the subject's surface.

Images are row 0 at the top (:mod:`.dense`'s convention); lengths are mm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.mesh.frame import FrameSurface
from fourdface.mesh.geometry import uv_to_pixel
from fourdface.mesh.surface import SurfacePoints, barycentric, interpolate
from fourdface.register.dense import FLOW_PRESETS, bilinear, fill_nearest, rasterize_uv, warped_flow

FloatArray = npt.NDArray[np.float64]

PREPROCESS = ("none", "clahe", "norm", "grad")
CROP_MARGIN = 16
"""Texels of margin round the mask's texels where the flow is computed."""


@dataclass(frozen=True)
class BetweenParams:
    """Parameters of the texture refinement between subjects.

    Attributes
    ----------
    preset
        DIS preset: ``"ultrafast"``, ``"fast"``, ``"medium"``.
    alpha, iterations
        Smoothness weight and iterations of DIS's variational refinement.
    patch_stride
        DIS's patch stride, texels.
    passes
        Warping passes (:func:`.dense.warped_flow`).
    preprocess
        ``"none"``, ``"clahe"`` (contrast-limited histogram equalisation), ``"norm"``
        (local mean removed and local contrast divided out, over :attr:`blur` texels) or
        ``"grad"`` (gradient magnitude after a blur of :attr:`blur` texels).
    blur
        Scale of ``norm`` / ``grad``, texels (Gaussian sigma).
    gain
        Share of the measured flow applied (1: all of it).
    """

    preset: str = "medium"
    alpha: float = 80.0
    iterations: int = 15
    patch_stride: int = 4
    passes: int = 1
    preprocess: str = "none"
    blur: float = 6.0
    gain: float = 1.0

    def __post_init__(self) -> None:
        if self.preset not in FLOW_PRESETS:
            raise ValueError(f"preset: one of {sorted(FLOW_PRESETS)}, not {self.preset!r}")
        if self.preprocess not in PREPROCESS:
            raise ValueError(f"preprocess: one of {PREPROCESS}, not {self.preprocess!r}")
        if self.passes < 1:
            raise ValueError(f"passes must be >= 1, got {self.passes}")

    def optical_flow(self) -> cv2.DISOpticalFlow:
        """The configured DIS optical flow."""
        dis = cv2.DISOpticalFlow_create(FLOW_PRESETS[self.preset])
        dis.setPatchStride(self.patch_stride)
        dis.setVariationalRefinementAlpha(self.alpha)
        dis.setVariationalRefinementIterations(self.iterations)
        return dis


def prepared(image: npt.NDArray[np.float32], params: BetweenParams) -> npt.NDArray[np.uint8]:
    """``(H, W) uint8`` the flow's input from a gray ``image`` (0..255): :attr:`preprocess`."""
    x = np.asarray(image, dtype=np.float32)
    if params.preprocess == "clahe":
        u8 = np.clip(np.rint(x), 0, 255).astype(np.uint8)
        return cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)).apply(u8)
    if params.preprocess == "norm":
        mean = cv2.GaussianBlur(x, (0, 0), params.blur)
        centred = x - mean
        spread = np.sqrt(cv2.GaussianBlur(centred * centred, (0, 0), params.blur)) + 2.0
        return np.clip(np.rint(128.0 + 40.0 * centred / spread), 0, 255).astype(np.uint8)
    if params.preprocess == "grad":
        smooth = cv2.GaussianBlur(x, (0, 0), max(params.blur / 4.0, 0.5))
        gx = cv2.Sobel(smooth, cv2.CV_32F, 1, 0)
        gy = cv2.Sobel(smooth, cv2.CV_32F, 0, 1)
        magnitude = np.sqrt(gx * gx + gy * gy)
        scale = 255.0 / max(float(np.percentile(magnitude, 99)), 1e-6)
        return np.clip(np.rint(magnitude * scale), 0, 255).astype(np.uint8)
    return np.clip(np.rint(x), 0, 255).astype(np.uint8)


def refine_by_flow(
    reference: FrameSurface,
    mask_uv: npt.ArrayLike,
    mask_faces: npt.ArrayLike,
    target: FrameSurface,
    registered_uv: npt.ArrayLike,
    registered_xyz: npt.ArrayLike,
    params: BetweenParams | None = None,
    warp: Callable[[FloatArray], FloatArray] | None = None,
) -> SurfacePoints:
    """The mask's vertices on ``target`` after the texture refinement (module notes).

    Parameters
    ----------
    reference
        The mask subject's annotated frame (the mask was cut from it), with its UTM.
    mask_uv
        ``(n, 2)`` each mask vertex's uv in ``reference``'s UTM.
    mask_faces
        ``(m, 3)`` the mask's triangles.
    target
        The subject's frame, with its UTM.
    registered_uv, registered_xyz
        ``(n, 2)`` and ``(n, 3)``: each mask vertex's uv in the target's UTM and its
        position on the target (the TPS registration, snapped).
    params
        Flow parameters (default :class:`BetweenParams`).
    warp
        The TPS from the mask's landmarks to the target's, or None. Given, the target's
        UTM is pulled back over the whole crop round the mask (every texel of the
        reference's UTM: its surface point warped and put on the target's surface), not
        only over the mask's texels; the mask's outline then draws no edge of its own.

    Returns
    -------
    SurfacePoints
        Each mask vertex's face and barycentric coordinates on ``target``.
    """
    params = params or BetweenParams()
    f = np.asarray(mask_faces, dtype=np.int64)
    muv = np.asarray(mask_uv, dtype=np.float64)
    tuv = np.asarray(registered_uv, dtype=np.float64)
    xyz = np.asarray(registered_xyz, dtype=np.float64)
    s = reference.size
    face, bary = rasterize_uv(muv, f, s)
    covered = face >= 0
    if not covered.any():
        return target.closest(xyz)[0]
    rows, cols = np.nonzero(covered)
    r0, c0 = max(rows.min() - CROP_MARGIN, 0), max(cols.min() - CROP_MARGIN, 0)
    r1, c1 = min(rows.max() + CROP_MARGIN + 1, s), min(cols.max() + CROP_MARGIN + 1, s)
    box = (slice(r0, r1), slice(c0, c1))
    inside = covered[box]
    at_uv = np.einsum("nk,nkd->nd", bary[box][inside], tuv[f[face[box][inside]]])
    t = target.size
    pixel = uv_to_pixel(at_uv, (t, t))
    target_face, _ = rasterize_uv(target.uv, target.faces, t)
    on_target = bilinear((target_face >= 0).astype(np.float64), pixel) > 0.99
    ref_valid = rasterize_uv(reference.uv, reference.faces, s)[0] >= 0
    ref_image = fill_nearest(np.asarray(reference.gray, dtype=np.float32), ref_valid)[box]
    pulled = ref_image.copy()
    where = np.zeros_like(inside)
    where[inside] = on_target
    pulled[where] = bilinear(np.asarray(target.gray, dtype=np.float32), pixel[on_target])
    if warp is not None:
        extra, extra_pixel = _pulled_by_warp(reference, target, warp, box, ~where)
        rr, cc = np.nonzero(extra)
        pulled[rr, cc] = bilinear(np.asarray(target.gray, dtype=np.float32), extra_pixel)
        where = where | extra
    a = np.ascontiguousarray(prepared(ref_image, params))
    b = prepared(pulled, params)
    # outside the mask's texels the pulled-back image is the reference itself: no flow
    b = np.ascontiguousarray(np.where(where, b, a))
    flow = warped_flow(params.optical_flow(), a, b, params.passes) * np.float32(params.gain)
    x = uv_to_pixel(muv, (s, s)) - np.array([c0, r0], dtype=np.float64)
    moved = x + bilinear(flow, x)
    # the mask triangle under each moved point, and where in it
    texel_face = fill_nearest(face[box], inside)
    col = np.clip(np.rint(moved[:, 0]).astype(np.int64), 0, c1 - c0 - 1)
    row = np.clip(np.rint(moved[:, 1]).astype(np.int64), 0, r1 - r0 - 1)
    under = texel_face[row, col]
    corners = uv_to_pixel(muv, (s, s))[f[under]] - np.array([c0, r0], dtype=np.float64)
    lifted = np.concatenate([corners, np.zeros((*corners.shape[:2], 1))], axis=2)
    b3 = np.clip(barycentric(np.c_[moved, np.zeros(len(moved))], lifted), 0.0, 1.0)
    b3 /= b3.sum(axis=1, keepdims=True)
    position = np.einsum("nk,nkd->nd", b3, xyz[f[under]])
    return target.closest(position)[0]


PULL_STRIDE = 2
"""Texels per grid step where the warp pulls the target's UTM back outside the mask."""


def _pulled_by_warp(
    reference: FrameSurface,
    target: FrameSurface,
    warp: Callable[[FloatArray], FloatArray],
    box: tuple[slice, slice],
    wanted: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.bool_], FloatArray]:
    """Texels of ``box`` (among ``wanted``) the warp carries onto the target's surface
    (within 3 mm), and their ``(k, 2)`` pixel in the target's UTM."""
    s, t = reference.size, target.size
    face, bary = rasterize_uv(reference.uv, reference.faces, s)
    face, bary = face[box], bary[box]
    use = wanted & (face >= 0)
    rr, cc = np.nonzero(use)
    points = interpolate(
        reference.vertices, reference.faces, SurfacePoints(face[rr, cc], bary[rr, cc])
    )
    found, distance = target.closest(warp(points))
    near = distance <= 3.0
    out = np.zeros_like(use)
    out[rr[near], cc[near]] = True
    uv = found.uv(target.uv, target.faces)[near]
    return out, uv_to_pixel(uv, (t, t))
