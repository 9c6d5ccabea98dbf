"""Dense within-sequence correspondence: the annotated frame mapped onto any frame of its capture.

The thesis registers every frame by a thin-plate spline from its 28 tracked landmarks
(5.6); their frame-to-frame error moves the whole registered mesh and its texture. This
module maps the annotated frame's surface onto frame ``t`` of the same capture directly,
with no landmarks and no other frame involved (frames are independent: no drift, and a
failed frame costs only itself), in three steps:

1. **Geometric prior.** The annotated frame's face region is aligned to frame ``t``:
   the head rigidly (trimmed point-to-plane ICP from the identity), then the jaw opened
   about its hinge by the angle that fits the chin and lower lip best (:class:`FaceMotion`),
   and every texel of a grid over the annotated frame's Unified Texture Map (UTM) is
   carried to the closest point of ``t``'s surface. That gives, per texel, a point of
   ``t`` and its uv in ``t``'s UTM.
2. **Residual optical flow.** ``t``'s UTM is pulled back into the annotated frame's UTM
   layout through the prior; the tangential motion the closest point misses (skin sliding
   over the face: cheeks up, lids narrowing) shows as a small residual displacement
   between the annotated UTM and the pulled-back image, which OpenCV's DIS optical flow
   measures. The dense map is the prior composed with that flow.
3. **The lip corners.** A smile slides them 5-6 mm along the mouth opening (20-30 texels
   of a 512² UTM), where the lips' texture runs along the motion and the smooth flow of
   step 2 follows the still cheeks instead: around each lip corner a second, less
   regularised flow is computed in a few warping passes and blended in
   (:attr:`DenseParams.corner_alpha`).

A point given by its uv in the annotated UTM (a landmark, a mask vertex registered once
to the annotated frame) is then carried to ``t`` as ``prior(x + flow(x))`` and put on
``t``'s surface exactly (closest point, barycentric coordinates: face, position, uv).

Images are row 0 at the top; texel ``(row, col)`` covers uv ``((col + 0.5) / S,
1 - (row + 0.5) / S)`` (:func:`fourdface.utm.render.render_utm`). Lengths are mm.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree

from fourdface.io.landmarks import LANDMARK_NAMES, inter_ocular_distance
from fourdface.mesh.frame import FrameSurface
from fourdface.mesh.geometry import uv_to_pixel
from fourdface.mesh.surface import (
    SurfacePoints,
    barycentric,
    interpolate,
    scan_triangles,
)
from fourdface.register.mask import face_axes

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

HOLE_DISTANCE_MM = 3.0
"""A grid texel whose aligned point is farther than this from the target's surface lies
over a hole of the target (an eye or the mouth opened wider): no flow is measured there."""
CROP_MARGIN = 4
"""Grid steps of margin around the face region where the flow is computed."""
CORNER_MARGIN = 8
"""Texels of margin around the lip corners' weight where their flow is computed."""
CORNER_LANDMARKS = [LANDMARK_NAMES.index("lip_corner_r"), LANDMARK_NAMES.index("lip_corner_l")]
"""The landmarks the lip-corner flow is centred on."""

_HEAD_LANDMARKS = [
    k
    for k, n in enumerate(LANDMARK_NAMES)
    if n.startswith(("eye_", "nose", "lip_upper", "lip_inner_upper"))
]
_JAW_LANDMARKS = [
    k
    for k, n in enumerate(LANDMARK_NAMES)
    if n.startswith(("lip_lower", "lip_inner_lower", "chin"))
]
JAW_ICP_WEIGHT = 0.8
"""Points of the face region whose jaw weight exceeds this align the jaw's rigid motion."""
JAW_ANGLES = np.arange(-6.0, 30.5, 1.0)
"""Jaw opening angles searched, degrees (positive opens the mouth)."""
JAW_COARSE = 3
"""Every this many of :data:`JAW_ANGLES` are scored first (``DenseReference._jaw_motion``)."""
HINGE_BACK_IOD, HINGE_UP_IOD = 0.9, 0.35
"""The jaw's hinge behind and above the mouth's centre, in IODs: the condyles lie about
8-10 cm behind the incisors and 3-4 cm above the bite, against an IOD of 9-10 cm."""
MIN_JAW_POINTS = 30
"""Fewer jaw vertices than this: the jaw moves with the head."""

FLOW_PRESETS = {
    "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
    "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
    "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
}


@dataclass(frozen=True)
class DenseParams:
    """Parameters of the dense map.

    Attributes
    ----------
    stride
        Texels of the UTM per grid step of the geometric prior that pulls the target's UTM
        back (interpolated bilinearly in between; mapped points themselves go through the
        exact prior).
    region_iod
        The face region: surface within this share of the inter-ocular distance of a
        landmark (it must cover the registration mask, whose margin is 0.35 IOD).
    icp_iterations, icp_tolerance
        Most rigid ICP iterations; they stop once a step moves no point of the region by
        ``icp_tolerance`` mm or more (50 µm: as accurate as 1 µm, about 7 iterations
        instead of 12, ``benchmarks/README.md``).
    icp_points
        Most vertices of the face region used by ICP (evenly subsampled).
    flow
        ``"none"`` (the prior alone) or a DIS preset: ``"ultrafast"``, ``"fast"``,
        ``"medium"``.
    patch_stride
        DIS's patch stride, texels (the presets' 3: ``medium``; 4: 18 % fewer DIS
        instructions, as accurate, ``benchmarks/README.md``).
    refinement_alpha, refinement_iterations
        Smoothness weight and iterations of DIS's variational refinement (OpenCV's
        defaults, 20 and 5, follow texture edges too closely here: measured in
        ``benchmarks/dense_correspondence.py``).
    corner_alpha, corner_passes
        The lip-corner flow: its refinement's smoothness weight (0: no lip-corner flow)
        and its warping passes (each pass measures the flow left after warping by the
        flow so far; DIS's smoothness then holds back only what is left).
    corner_iod
        ``(inner, outer)``: the lip-corner flow is used alone within ``inner`` IODs of a
        lip corner (on the annotated frame's surface) and blended linearly into the
        face's flow out to ``outer``.

    The defaults of the fields :meth:`from_mapping` reads are those of ``config/config.yaml``.
    """

    stride: int = 5
    region_iod: float = 0.6
    icp_iterations: int = 20
    icp_tolerance: float = 0.05
    icp_points: int = 600
    flow: str = "medium"
    patch_stride: int = 4
    refinement_alpha: float = 80.0
    refinement_iterations: int = 15
    corner_alpha: float = 10.0
    corner_passes: int = 2
    corner_iod: tuple[float, float] = (0.1, 0.3)

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> DenseParams:
        """From the ``dense`` section of the configuration."""
        return cls(
            stride=int(section["stride"]),
            region_iod=float(section["region_iod"]),
            flow=str(section["flow"]),
            patch_stride=int(section["patch_stride"]),
            refinement_alpha=float(section["refinement_alpha"]),
            refinement_iterations=int(section["refinement_iterations"]),
            corner_alpha=float(section["corner_alpha"]),
            corner_passes=int(section["corner_passes"]),
            corner_iod=(float(section["corner_iod"][0]), float(section["corner_iod"][1])),
        )

    def optical_flow(self, alpha: float | None = None) -> cv2.DISOpticalFlow:
        """The configured DIS optical flow (refinement weight ``alpha``, default the face's)."""
        dis = cv2.DISOpticalFlow_create(FLOW_PRESETS[self.flow])
        dis.setPatchStride(self.patch_stride)
        dis.setVariationalRefinementAlpha(self.refinement_alpha if alpha is None else alpha)
        dis.setVariationalRefinementIterations(self.refinement_iterations)
        return dis

    def __post_init__(self) -> None:
        if self.flow != "none" and self.flow not in FLOW_PRESETS:
            raise ValueError(f"flow: 'none' or one of {sorted(FLOW_PRESETS)}, not {self.flow!r}")
        if self.stride < 1:
            raise ValueError(f"stride must be >= 1, got {self.stride}")
        if self.patch_stride < 1:
            raise ValueError(f"patch_stride must be >= 1, got {self.patch_stride}")
        if self.corner_passes < 1:
            raise ValueError(f"corner_passes must be >= 1, got {self.corner_passes}")
        if not 0 <= self.corner_iod[0] < self.corner_iod[1]:
            raise ValueError(
                f"corner_iod must be (inner, outer), 0 <= inner < outer: {self.corner_iod}"
            )


def rasterize_uv(
    uv: npt.ArrayLike, faces: npt.ArrayLike, size: int, stride: int = 1
) -> tuple[IntArray, FloatArray]:
    """Which face covers each texel of a grid over a UTM, and where.

    Parameters
    ----------
    uv, faces
        ``(V, 2)`` per-vertex uv (a flattening: triangles do not overlap) and ``(F, 3)``.
    size
        Side of the UTM, texels.
    stride
        Grid step, texels: grid point ``(i, j)`` sits at texel ``(s i + (s-1)/2, s j +
        (s-1)/2)`` (the centres ``cv2.resize`` uses).

    Returns
    -------
    face : numpy.ndarray
        ``(G, G) int64``, -1 where no face, ``G = size // stride``.
    bary : numpy.ndarray
        ``(G, G, 3)`` barycentric coordinates in that face.
    """
    f = np.asarray(faces, dtype=np.int64)
    g = size // stride
    pix = (uv_to_pixel(uv, (size, size)) - (stride - 1) / 2.0) / stride  # grid units
    col, row = pix[f, 0], pix[f, 1]  # (F, 3)
    out_face = np.full((g, g), -1, dtype=np.int64)
    out_bary = np.zeros((g, g, 3))
    t, pr, pc, bary = scan_triangles(col, row, g, 1e-14)
    bary = np.clip(bary, 0.0, 1.0)
    # on a shared edge the last face written wins: either is exact there
    out_face[pr, pc] = t
    out_bary[pr, pc] = bary / bary.sum(axis=1, keepdims=True)
    return out_face, out_bary


def fill_nearest(values: npt.NDArray, valid: npt.NDArray[np.bool_]) -> npt.NDArray:
    """``values (H, W, ...)`` with every invalid pixel set to its nearest valid one's."""
    if valid.all() or not valid.any():
        return values
    _, (rows, cols) = ndimage.distance_transform_edt(~valid, return_indices=True)
    return values[rows, cols]


def bilinear(image: npt.NDArray, points: npt.ArrayLike) -> FloatArray:
    """Bilinear samples of ``image (H, W, ...)`` at ``points (n, 2)`` (col, row), clamped."""
    p = np.asarray(points, dtype=np.float64)
    h, w = image.shape[:2]
    x = np.clip(p[:, 0], 0.0, w - 1.0)
    y = np.clip(p[:, 1], 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), w - 2) if w > 1 else np.zeros(len(x), np.int64)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 2) if h > 1 else np.zeros(len(y), np.int64)
    fx, fy = x - x0, y - y0
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    extra = (slice(None),) + (None,) * (image.ndim - 2)
    fx, fy = fx[extra], fy[extra]
    img = np.asarray(image, dtype=np.float64)
    top = img[y0, x0] * (1 - fx) + img[y0, x1] * fx
    bottom = img[y1, x0] * (1 - fx) + img[y1, x1] * fx
    return top * (1 - fy) + bottom * fy


def rigid_icp(
    source: FloatArray,
    target: FrameSurface,
    iterations: int,
    start: tuple[FloatArray, FloatArray] | None = None,
    tolerance: float = 1e-3,
) -> tuple[FloatArray, FloatArray, float]:
    """Rigid motion ``(R, T)`` carrying ``source (n, 3)`` onto ``target``'s surface.

    Trimmed point-to-plane ICP from the identity: each iteration pairs every point with
    its closest surface point, drops pairs farther than 2.5 times the median distance
    (non-rigid expression, holes), and solves the linearised rigid motion that minimises
    the squared distances along the faces' normals (Chen and Medioni's error, which
    converges in a few iterations where point-to-point ICP needs tens).

    ``start`` is the motion to start from (default: the identity). The iterations stop
    once a step moves no point by more than ``tolerance`` mm (along any axis).

    Returns
    -------
    R, T, residual
        ``(3, 3)``, ``(3,)`` with ``x -> x @ R.T + T``, and the last median distance, mm.
    """
    rotation, translation = start if start is not None else (np.eye(3), np.zeros(3))
    median = np.inf
    for _ in range(iterations):
        moved = source @ rotation.T + translation
        face, closest, distance = target.nearest(moved)
        median = float(np.median(distance))
        keep = distance <= max(2.5 * median, 1e-6)
        x = moved[keep]
        n = target.face_normals[face[keep]]
        r = np.einsum("ij,ij->i", x - closest[keep], n)
        jacobian = np.hstack([np.cross(x, n), n])  # d r / d (omega, t)
        step, *_ = np.linalg.lstsq(jacobian, -r, rcond=None)
        omega, shift = step[:3], step[3:]
        turn = _rotation(omega)
        rotation, translation = turn @ rotation, translation @ turn.T + shift
        moved_by = np.abs(np.cross(omega, source @ rotation.T)).max(initial=0) + np.abs(shift).max()
        if moved_by < tolerance:
            break
    return rotation, translation, median


def _rotation(omega: FloatArray) -> FloatArray:
    """The rotation matrix of the rotation vector ``omega (3,)`` (Rodrigues), radians."""
    angle = float(np.linalg.norm(omega))
    if angle < 1e-15:
        return np.eye(3)
    k = omega / angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross


@dataclass(frozen=True)
class FaceMotion:
    """The rigid motion of the head and that of the jaw, ``x -> x @ R.T + T`` each.

    A point moves by the blend of the two, weighted by how much it moves with the jaw
    (:meth:`DenseReference.jaw_weight`): the jaw drop of an open smile or of speech is
    a rotation of its own, which one rigid motion of the face cannot follow.
    """

    head_rotation: FloatArray
    head_translation: FloatArray
    jaw_rotation: FloatArray
    jaw_translation: FloatArray

    def apply(self, points: npt.ArrayLike, jaw_weight: npt.ArrayLike) -> FloatArray:
        """``(n, 3)`` the moved ``points (n, 3)`` given their ``jaw_weight (n,)``."""
        p = np.asarray(points, dtype=np.float64)
        w = np.asarray(jaw_weight, dtype=np.float64)[:, None]
        head = p @ self.head_rotation.T + self.head_translation
        jaw = p @ self.jaw_rotation.T + self.jaw_translation
        return (1.0 - w) * head + w * jaw


class DenseReference:
    """The annotated frame of a capture, prepared to be mapped onto its other frames.

    Parameters
    ----------
    frame
        The annotated (cleaned) frame.
    landmarks
        ``(28, 3)`` its landmarks, mm: they define the face region.
    params
        Map parameters.
    """

    def __init__(
        self, frame: FrameSurface, landmarks: npt.ArrayLike, params: DenseParams | None = None
    ) -> None:
        self.frame = frame
        self.params = params = params or DenseParams()
        landmarks = np.asarray(landmarks, dtype=np.float64)
        radius = params.region_iod * float(inter_ocular_distance(landmarks))
        s = frame.size
        self.grid = s // params.stride
        face, bary = rasterize_uv(frame.uv, frame.faces, s, params.stride)
        covered = face >= 0
        points = np.zeros((self.grid, self.grid, 3))
        points[covered] = interpolate(
            frame.vertices, frame.faces, SurfacePoints(face[covered], bary[covered])
        )
        near = np.zeros_like(covered)
        if covered.any():
            distance, _ = cKDTree(landmarks).query(points[covered])
            near[covered] = distance <= radius
        self.region = near
        """``(G, G) bool`` grid texels of the face region."""
        self.points = points
        """``(G, G, 3)`` the annotated frame's surface at each grid texel, mm."""
        self._head = cKDTree(landmarks[_HEAD_LANDMARKS])
        self._jaw = cKDTree(landmarks[_JAW_LANDMARKS])
        v_distance, _ = cKDTree(landmarks).query(frame.vertices)
        inside = frame.vertices[v_distance <= radius]
        weight = self.jaw_weight(inside)
        self.icp_head = _subsample(inside[weight < 0.5], params.icp_points)
        """Vertices of the face region that move with the head (ICP), mm."""
        self.point_weight = self.jaw_weight(points[near]) if near.any() else np.zeros(0)
        jaw_points = points[near][self.point_weight > JAW_ICP_WEIGHT]
        self.icp_jaw = _subsample(jaw_points, params.icp_points // 2)
        """Grid points of the face region that move with the jaw (chin, lower lip), mm: the
        UTM grid samples the surface evenly whatever the mesh's resolution (the 50-odd
        vertices of a ``default`` frame's chin gave the jaw search a false minimum at its
        largest angle in open smiles, ``benchmarks/README.md``)."""
        axes = face_axes(landmarks)
        iod = float(inter_ocular_distance(landmarks))
        mouth = landmarks[
            [LANDMARK_NAMES.index("lip_corner_r"), LANDMARK_NAMES.index("lip_corner_l")]
        ]
        self.hinge = mouth.mean(axis=0) + iod * (HINGE_UP_IOD * axes[1] - HINGE_BACK_IOD * axes[2])
        """The jaw's hinge (temporomandibular joints' midpoint), mm."""
        self.hinge_axis = axes[0]
        """Unit axis the jaw opens about (the face's left-right axis)."""
        texel_face, _ = rasterize_uv(frame.uv, frame.faces, s)
        self.valid = texel_face >= 0
        """``(S, S) bool`` texels of the UTM inside the flattened mesh."""
        self.texel_face = fill_nearest(texel_face, self.valid)
        """``(S, S)`` the face under each texel (a hole's texel: the nearest face's)."""
        self.image = _filled_u8(frame.gray, self.valid)
        self._pixel = uv_to_pixel(frame.uv, (s, s))
        self._dis = params.optical_flow() if params.flow != "none" else None
        self.corner_weight = self._corner_weight(landmarks, iod, covered)
        """``(S, S) float32`` how much the lip-corner flow counts at each texel, or None."""
        self._corner_dis = (
            params.optical_flow(params.corner_alpha) if self.corner_weight is not None else None
        )

    def _corner_weight(
        self, landmarks: FloatArray, iod: float, covered: npt.NDArray[np.bool_]
    ) -> npt.NDArray[np.float32] | None:
        """The lip-corner flow's weight per UTM texel, from each grid texel's distance (mm,
        on the annotated frame's surface points) to the nearest lip corner."""
        params = self.params
        if params.flow == "none" or params.corner_alpha <= 0 or not covered.any():
            return None
        inner, outer = params.corner_iod
        distance = np.full(covered.shape, np.inf)
        distance[covered] = cKDTree(landmarks[CORNER_LANDMARKS]).query(self.points[covered])[0]
        weight = np.clip((outer - distance / iod) / (outer - inner), 0.0, 1.0)
        s = self.frame.size
        size = (self.grid * params.stride, self.grid * params.stride)
        full = np.zeros((s, s), dtype=np.float32)
        full[: size[1], : size[0]] = cv2.resize(
            weight.astype(np.float32), size, interpolation=cv2.INTER_LINEAR
        )
        return full

    def _jaw_motion(
        self, target: FrameSurface, rotation: FloatArray, translation: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """The jaw's rigid motion: the head's, then the jaw opened about its hinge.

        The opening angle is the one of :data:`JAW_ANGLES` (refined by a parabola through
        the best and its neighbours) whose motion brings the jaw's vertices closest to
        the target's surface (median distance). One degree of freedom, not six: a free
        rigid fit of the small, round chin slides off along it. The angles are scored
        coarse to fine: every :data:`JAW_COARSE`-th, then those within ``JAW_COARSE - 1``
        of the best of them (the same angle as scoring all where the score has one
        minimum).
        """
        hinge_moved = self.hinge @ rotation.T + translation
        axis = rotation @ self.hinge_axis
        base = self.icp_jaw @ rotation.T + translation - hinge_moved
        angles = np.radians(JAW_ANGLES)
        score = np.full(len(angles), np.inf)

        def scored(which: IntArray) -> None:
            turns = np.stack([_rotation(a * axis) for a in angles[which]])
            moved = np.einsum("aij,nj->ani", turns, base) + hinge_moved
            distance = target.distance(moved.reshape(-1, 3)).reshape(len(which), -1)
            score[which] = np.median(distance, axis=1)

        scored(np.arange(0, len(angles), JAW_COARSE))
        coarse = int(np.argmin(score))
        near = np.arange(max(coarse - JAW_COARSE + 1, 0), min(coarse + JAW_COARSE, len(angles)))
        scored(near[~np.isfinite(score[near])])
        best = int(np.argmin(score))
        angle = angles[best]
        if 0 < best < len(angles) - 1:
            left, mid, right = score[best - 1 : best + 2]
            curve = left - 2 * mid + right
            if curve > 0:
                angle += 0.5 * (left - right) / curve * (angles[1] - angles[0])
        turn = _rotation(angle * axis)
        return turn @ rotation, (translation - hinge_moved) @ turn.T + hinge_moved

    def jaw_weight(self, points: npt.ArrayLike) -> FloatArray:
        """``(n,)`` how much each point of the annotated frame moves with the jaw, in [0, 1].

        ``d_h^2 / (d_h^2 + d_j^2)``, with ``d_h`` the distance to the nearest landmark
        that moves with the head (eyes, nose, upper lip) and ``d_j`` to the nearest
        that moves with the jaw (lower lip, chin): 1 at the chin, 0 at the eyes, about
        one half at the lip corners.
        """
        head, _ = self._head.query(np.asarray(points, dtype=np.float64))
        jaw, _ = self._jaw.query(np.asarray(points, dtype=np.float64))
        return head**2 / np.maximum(head**2 + jaw**2, 1e-12)

    def locate(self, pixel: npt.ArrayLike) -> SurfacePoints:
        """The annotated frame's surface points at ``pixel (n, 2)`` (col, row) of its UTM.

        The face is the one under the nearest texel; the barycentric coordinates are
        exact in its uv triangle, clipped to it (a point in a hole goes to its edge).
        """
        p = np.asarray(pixel, dtype=np.float64)
        s = self.frame.size
        col = np.clip(np.rint(p[:, 0]).astype(np.int64), 0, s - 1)
        row = np.clip(np.rint(p[:, 1]).astype(np.int64), 0, s - 1)
        face = self.texel_face[row, col]
        corners = self._pixel[self.frame.faces[face]]  # (n, 3, 2)
        lifted = np.concatenate([corners, np.zeros((*corners.shape[:2], 1))], axis=2)
        bary = np.clip(barycentric(np.c_[p, np.zeros(len(p))], lifted), 0.0, 1.0)
        return SurfacePoints(face, bary / bary.sum(axis=1, keepdims=True))

    def map_to(self, target: FrameSurface) -> DenseMap:
        """The dense map from the annotated frame onto ``target`` (a frame of the capture)."""
        if target.size != self.frame.size:
            raise ValueError(
                f"the frame's UTM has side {target.size}, the annotated frame's {self.frame.size}"
            )
        params = self.params
        *head, residual = rigid_icp(
            self.icp_head, target, params.icp_iterations, tolerance=params.icp_tolerance
        )
        jaw = tuple(head)
        if len(self.icp_jaw) >= MIN_JAW_POINTS:
            jaw = self._jaw_motion(target, *head)
        motion = FaceMotion(*head, *jaw)
        flow = None
        if params.flow != "none":
            flow = self._residual_flow(target, motion)
        return DenseMap(self, target, flow, motion, residual)

    def _residual_flow(self, target: FrameSurface, motion: FaceMotion) -> npt.NDArray[np.float32]:
        """``(S, S, 2)`` the flow from the annotated UTM to the target's pulled back through
        the geometric prior, over the face region's bounding box (zero elsewhere)."""
        s, stride = self.frame.size, self.params.stride
        moved = motion.apply(self.points[self.region], self.point_weight)
        found, distance = target.closest(moved)
        # grid texels over a hole of the target have no surface of their own there
        keep = np.zeros_like(self.region)
        keep[self.region] = distance <= HOLE_DISTANCE_MM
        flow = np.zeros((s, s, 2), dtype=np.float32)
        if not keep.any():
            return flow
        uv_grid = np.zeros((self.grid, self.grid, 2))
        uv_grid[self.region] = found.uv(target.uv, target.faces)
        uv_grid = fill_nearest(uv_grid, keep)
        rows, cols = np.nonzero(keep)
        g0 = np.maximum([rows.min() - CROP_MARGIN, cols.min() - CROP_MARGIN], 0)
        g1 = np.minimum([rows.max() + CROP_MARGIN + 1, cols.max() + CROP_MARGIN + 1], self.grid)
        box = (slice(g0[0], g1[0]), slice(g0[1], g1[1]))
        pixels = (slice(g0[0] * stride, g1[0] * stride), slice(g0[1] * stride, g1[1] * stride))
        size = ((g1[1] - g0[1]) * stride, (g1[0] - g0[0]) * stride)  # (width, height)
        pixel = cv2.resize(
            uv_to_pixel(uv_grid[box], (s, s)).astype(np.float32),
            size,
            interpolation=cv2.INTER_LINEAR,
        )
        pulled = cv2.remap(
            target.gray, pixel[..., 0], pixel[..., 1], cv2.INTER_LINEAR, cv2.BORDER_REPLICATE
        )
        use = cv2.resize(keep[box].astype(np.uint8), size, interpolation=cv2.INTER_NEAREST)
        use = use.astype(bool) & self.valid[pixels]
        # outside the face region and over the target's holes the pulled-back image is the
        # annotated one, so the flow there is zero, not the streaks of a fill
        reference = np.ascontiguousarray(self.image[pixels])
        image = np.where(use, np.clip(np.rint(pulled), 0, 255), reference).astype(np.uint8)
        face = self._dis.calc(reference, image, None)
        if self.corner_weight is not None:
            weight = self.corner_weight[pixels]
            rows, cols = np.nonzero(weight)
            if len(rows):
                m = CORNER_MARGIN
                box = (
                    slice(max(rows.min() - m, 0), rows.max() + m + 1),
                    slice(max(cols.min() - m, 0), cols.max() + m + 1),
                )
                corner = warped_flow(
                    self._corner_dis,
                    np.ascontiguousarray(reference[box]),
                    np.ascontiguousarray(image[box]),
                    self.params.corner_passes,
                )
                w = weight[box][..., None]
                face[box] = w * corner + (1.0 - w) * face[box]
        flow[pixels] = face
        return flow


@dataclass(frozen=True)
class DenseMap:
    """The annotated frame's UTM layout mapped onto one frame.

    Attributes
    ----------
    reference, target
        The annotated frame and the frame mapped onto.
    flow
        ``(S, S, 2) float32`` residual displacement (col, row) in the annotated UTM's
        layout, or None for the prior alone.
    motion
        The head's and the jaw's rigid motion (ICP).
    icp_residual
        Median ICP distance of the head's part of the face region at the end, mm.
    """

    reference: DenseReference
    target: FrameSurface
    flow: npt.NDArray[np.float32] | None
    motion: FaceMotion
    icp_residual: float

    def surface_points(self, uv: npt.ArrayLike) -> tuple[SurfacePoints, FloatArray]:
        """Where points of the annotated frame lie on the target.

        Parameters
        ----------
        uv
            ``(n, 2)`` the points' uv in the annotated frame's UTM (v up).

        Returns
        -------
        SurfacePoints, ndarray
            Their faces and barycentric coordinates on the target, and ``(n,)`` the
            distance from each mapped point to the target's surface where it was put, mm.
        """
        ref = self.reference
        x = uv_to_pixel(np.atleast_2d(uv), (ref.frame.size, ref.frame.size))
        if self.flow is not None:
            x = x + bilinear(self.flow, x)
        on_reference = ref.locate(x).xyz(ref.frame.vertices, ref.frame.faces)
        moved = self.motion.apply(on_reference, ref.jaw_weight(on_reference))
        return self.target.closest(moved)


def warped_flow(
    dis: cv2.DISOpticalFlow,
    reference: npt.NDArray[np.uint8],
    image: npt.NDArray[np.uint8],
    passes: int,
) -> npt.NDArray[np.float32]:
    """``(H, W, 2)`` the flow from ``reference`` to ``image`` (both ``(H, W) uint8``) in
    ``passes`` warping passes: each pass measures the flow ``step`` from ``reference`` to
    ``image`` warped by the flow so far ``f``, and the flow becomes
    ``step(x) + f(x + step(x))``; the flow's smoothness then holds back only what is left."""
    flow = dis.calc(reference, image, None)
    if passes == 1:
        return flow
    h, w = reference.shape
    grid = np.dstack(np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32)))
    for _ in range(passes - 1):
        at = grid + flow
        warped = cv2.remap(image, at[..., 0], at[..., 1], cv2.INTER_LINEAR, cv2.BORDER_REPLICATE)
        step = dis.calc(reference, warped, None)
        at = grid + step
        flow = step + cv2.remap(
            flow, at[..., 0], at[..., 1], cv2.INTER_LINEAR, cv2.BORDER_REPLICATE
        )
    return flow


def _subsample(points: FloatArray, most: int) -> FloatArray:
    """Every k-th of ``points``, at most ``most`` of them."""
    return points[:: max(1, -(-len(points) // max(most, 1)))]


def _filled_u8(gray: npt.NDArray[np.float32], valid: npt.NDArray[np.bool_]) -> npt.NDArray:
    """A grey image for the flow: invalid texels (holes, outside) take the nearest valid."""
    out = fill_nearest(np.asarray(gray, dtype=np.float32), valid)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
