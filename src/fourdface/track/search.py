"""Local similarity search of one tracked point from frame k to frame k+1 (thesis 5.5.6).

The search pattern is built from the descriptors of the tracked point in the previous
frames; the search space X_S is the descriptor of a larger projected neighbourhood around
the initial estimate, the surface point of frame k+1 closest to P_k, projected on the
tangent plane of P_k's neighbourhood (so pattern and space share one plane). Every r x r
window X_i of X_S is a candidate. Measures (5.5.6):

- ``ssd``: SSD between D(P_k) and X_i;
- ``lincomb``: SSD between Σ a_j D(P_j) over the last ``buffer`` descriptors and X_i, the
  weights decreasing with power ``coefficient`` (2 = quadratic, 7.2);
- ``pca``: a local PCA model of the last ``buffer`` descriptors (95 % of their variance);
  the distance of X_i to the model's mean in PCA space is minimised (its reciprocal is
  the thesis's similarity; see :func:`pca_distance_map` for the part outside the model).
  With fewer than two descriptors (the first step) it is the two-frame SSD.

Beyond the thesis, the ``ssd`` and ``lincomb`` pattern can keep a share (``anchor``) of the
annotated frame's own descriptor, against the drift of a pattern built only from the
search's own results (:meth:`LandmarkTracker.pattern`).

The best window's centre (sub-pixel by a parabola through its neighbours), located in the
projected faces, is the tracked point: a point on the surface of frame k+1 (face and
barycentric coordinates) with its uv in that frame's UTM (5.2.1). Texture and curvature
are searched separately and merged by the mean of their best points, snapped back onto
the surface (5.5.5).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.mesh.frame import FrameSurface, SurfacePoint
from fourdface.track.descriptor import (
    DescriptorParams,
    FloatArray,
    Raster,
    descriptor_rasters,
    raster_features,
)

MEASURES = ("ssd", "lincomb", "pca")
FEATURES = ("texture", "curvature")


@dataclass(frozen=True)
class SearchParams:
    """Parameters of the local search (defaults: thesis 7.2).

    ``anchor`` is the weight the annotated frame's descriptor keeps in the pattern of the
    ``ssd`` and ``lincomb`` measures (0: the thesis's pattern; see :meth:`LandmarkTracker.pattern`).
    ``search_pixels`` is how far (pixels of the descriptor grid) a candidate window's
    centre may be from the initial estimate, None for r / 2; ``min_overlap`` the share of
    pattern pixels a window must cover to be scored; ``subpixel`` refines the best
    offset by a parabola through the SSD of its neighbours.
    """

    descriptor: DescriptorParams = field(default_factory=DescriptorParams)
    features: tuple[str, ...] = ("texture",)
    measure: str = "lincomb"
    coefficient: float = 2.0
    buffer: int = 10
    anchor: float = 0.0
    search_pixels: int | None = None
    min_overlap: float = 0.5
    subpixel: bool = True

    def __post_init__(self) -> None:
        if self.measure not in MEASURES:
            raise ValueError(f"measure must be one of {MEASURES}, got {self.measure!r}")
        unknown = set(self.features) - set(FEATURES)
        if unknown or not self.features:
            raise ValueError(
                f"features must be a non-empty subset of {FEATURES}, got {self.features}"
            )
        if self.buffer < 1:
            raise ValueError(f"buffer must be at least 1, got {self.buffer}")
        if not 0.0 <= self.anchor <= 1.0:
            raise ValueError(f"anchor must lie in [0, 1], got {self.anchor}")

    @property
    def radius(self) -> int:
        if self.search_pixels is not None:
            return int(self.search_pixels)
        return max(1, self.descriptor.resolution // 2)


def lincomb_weights(n: int, coefficient: float) -> FloatArray:
    """Weights a_j of the last ``n`` descriptors, newest first, summing to 1.

    a_i ∝ ((n - i) / n) ** coefficient for age i = 0 (newest) .. n-1: coefficient 2 gives
    quadratically decreasing weights, 0 the plain mean, 1 linear.
    """
    age = np.arange(n, dtype=np.float64)
    w = ((n - age) / n) ** coefficient
    return w / w.sum()


def combine(descriptors: list[FloatArray], weights: FloatArray) -> FloatArray:
    """Σ a_j D(P_j), NaN-aware: per pixel, renormalised over the descriptors covering it."""
    stack = np.stack(descriptors)  # (n, r, r, 3), newest first
    valid = ~np.isnan(stack)
    w = weights[:, None, None, None] * valid
    total = w.sum(axis=0)
    value = (np.where(valid, stack, 0.0) * w).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(total > 0, value / total, np.nan)


def _correlate(image: FloatArray, template: FloatArray) -> FloatArray:
    """Σ_ij image[a+i, b+j] · template[i, j] (summed over channels) for every window."""
    return cv2.matchTemplate(
        np.ascontiguousarray(image, dtype=np.float32),
        np.ascontiguousarray(template, dtype=np.float32),
        cv2.TM_CCORR,
    ).astype(np.float64)


def ssd_map(pattern: FloatArray, space: FloatArray, min_overlap: float = 0.5) -> FloatArray:
    """Mean squared difference of ``pattern`` (r, r, c) against every r x r window of
    ``space`` (R, R, c): shape (R - r + 1, R - r + 1), over the pixels both cover; inf
    where they share fewer than ``min_overlap`` of the pattern's pixels.

    Computed as correlations (OpenCV ``matchTemplate``) of the masked terms of
    Σ m (X - D)² = Σ m_p X² - 2 Σ X D + Σ m_w D², X and D zero off their masks.
    """
    pm = ~np.isnan(pattern).any(axis=2)
    sm = ~np.isnan(space).any(axis=2)
    p = np.where(pm[..., None], pattern, 0.0)
    s = np.where(sm[..., None], space, 0.0)
    pmf, smf = pm.astype(np.float64), sm.astype(np.float64)
    both = _correlate(smf, pmf)
    x2 = _correlate((s * s).sum(axis=2), pmf)
    xd = _correlate(s, p)
    d2 = _correlate(smf, (p * p).sum(axis=2))
    total = np.maximum(x2 - 2.0 * xd + d2, 0.0)
    need = min_overlap * max(pmf.sum(), 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(both >= need - 1e-6, total / np.maximum(both, 1.0), np.inf)


def _parabola(m: float, c: float, p: float) -> float:
    den = m - 2.0 * c + p
    if not np.isfinite(den) or den <= 1e-300:
        return 0.0
    return float(np.clip(0.5 * (m - p) / den, -0.5, 0.5))


def locate(frame: FrameSurface, raster: Raster, row: float, col: float) -> SurfacePoint | None:
    """The surface point under fractional pixel (row, col) of a raster: located in the
    projected faces around the nearest pixel's face (front-most along the normal)."""
    size = raster.size
    i, j = int(np.clip(round(row), 0, size - 1)), int(np.clip(round(col), 0, size - 1))
    lo_i, hi_i = max(0, i - 1), min(size, i + 2)
    lo_j, hi_j = max(0, j - 1), min(size, j + 2)
    cand = np.unique(raster.face[lo_i:hi_i, lo_j:hi_j])
    cand = cand[cand >= 0]
    if len(cand) == 0:
        return None
    q = raster.plane_coords(np.array(row), np.array(col))
    tri = frame.vertices[frame.faces[cand]] - raster.origin  # (k, 3, 3)
    xy = tri @ raster.axes[:2].T  # (k, 3, 2)
    a, b, c = xy[:, 0], xy[:, 1], xy[:, 2]
    v0, v1, v2 = b - a, c - a, q - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-300
    den = np.where(ok, den, 1.0)
    b1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    b2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    bary = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
    outside = np.maximum(-bary, 0.0).sum(axis=1) + (~ok) * 1e9
    depth = np.einsum("kj,kj->k", bary, tri @ raster.axes[2])
    inside = outside <= 1e-9
    if inside.any():
        k = int(np.flatnonzero(inside)[np.argmax(depth[inside])])
    else:  # on a gap between faces of the pixel's neighbourhood: the nearest face
        k = int(np.argmin(outside))
    b = np.clip(bary[k], 0.0, 1.0)
    return frame.surface_point(int(cand[k]), b / b.sum())


def pca_distance_map(
    descriptors: list[FloatArray], space: FloatArray, energy: float = 0.95
) -> FloatArray:
    """Distance of every r x r window of ``space`` to the mean of a local PCA model of
    ``descriptors`` (each (r, r, c)): (a, b).

    The thesis measures the norm of a window's projection into PCA space (5.5.6). Alone,
    that ignores what the model cannot describe: a window orthogonal to the few
    components of a short buffer would sit at the mean. So the distance here is that of
    probabilistic PCA: d² = Σ_k y_k² / (λ_k + ρ) + |residual|² / ρ, y the projection on
    the components keeping ``energy`` of the variance, λ their variances, ρ the
    per-pixel variance left out (at least 1e-4, an 8-bit level of noise). Pixels NaN in a
    window take the mean's value (they add no distance).
    """
    stack = np.stack(descriptors).reshape(len(descriptors), -1)
    mean = np.nanmean(np.where(np.isnan(stack).all(axis=0), 0.0, stack), axis=0)
    filled = np.where(np.isnan(stack), mean, stack) - mean
    _, sv, vt = np.linalg.svd(filled, full_matrices=False)
    var = sv**2 / max(len(descriptors) - 1, 1)
    keep = int(np.searchsorted(np.cumsum(var) / max(var.sum(), 1e-300), energy) + 1)
    keep = min(keep, len(var))
    rho = max(var[keep:].sum() / max(stack.shape[1] - keep, 1), 1e-4)
    r = descriptors[0].shape[0]
    win = np.lib.stride_tricks.sliding_window_view(space, (r, r), axis=(0, 1))  # (a,b,c,r,r)
    win = np.moveaxis(win, 2, -1).reshape(*win.shape[:2], -1)  # (a, b, r*r*c) as stack
    centred = np.where(np.isnan(win), 0.0, win - mean)
    y = centred @ vt[:keep].T
    residual = np.maximum((centred * centred).sum(axis=-1) - (y * y).sum(axis=-1), 0.0)
    return np.sqrt((y * y / (var[:keep] + rho)).sum(axis=-1) + residual / rho)


@dataclass(frozen=True)
class SearchResult:
    """The tracked point in frame k+1, its score (the best window's mean SSD, or its PCA
    distance), the initial estimate and the score map over candidate offsets."""

    point: SurfacePoint
    score: float
    initial: SurfacePoint
    scores: FloatArray


def best_offset(scores: FloatArray, subpixel: bool) -> tuple[float, float] | None:
    """Row and column (fractional) of the smallest finite score, None if none is."""
    if not np.isfinite(scores).any():
        return None
    bi, bj = np.unravel_index(int(np.argmin(scores)), scores.shape)
    di = dj = 0.0
    if subpixel:
        if 0 < bi < scores.shape[0] - 1:
            di = _parabola(scores[bi - 1, bj], scores[bi, bj], scores[bi + 1, bj])
        if 0 < bj < scores.shape[1] - 1:
            dj = _parabola(scores[bi, bj - 1], scores[bi, bj], scores[bi, bj + 1])
    return bi + di, bj + dj


class LandmarkTracker:
    """Landmarks tracked frame to frame, each with a buffer of its last descriptors.

    Create it on the annotated frame with the annotated points (snapped onto the
    surface); :meth:`step` tracks them into the next frame (forwards or backwards: the
    caller decides the order of frames) and pushes their new descriptors. All points of
    a frame are rasterised in one pass.
    """

    def __init__(
        self, frame: FrameSurface, points: npt.ArrayLike, params: SearchParams | None = None
    ):
        params = params or SearchParams()
        self.params = replace(params, descriptor=params.descriptor.fixed(frame))
        self.points = frame.closest_points(np.atleast_2d(points))
        n = 1 if self.params.measure == "ssd" else self.params.buffer
        self.history = [{f: deque(maxlen=n) for f in self.params.features} for _ in self.points]
        self._describe(frame)
        self.anchors = [{f: h[f][0] for f in self.params.features} for h in self.history]

    def _describe(self, frame: FrameSurface) -> None:
        dp = self.params.descriptor
        rasters = descriptor_rasters(frame, self.points, dp.rings, dp.pixel(frame), dp.resolution)
        self.axes = [r.axes for r in rasters]
        for feature in self.params.features:
            for history, d in zip(
                self.history, raster_features(frame, rasters, feature), strict=True
            ):
                history[feature].appendleft(d)

    def pattern(self, point: int, feature: str) -> FloatArray:
        """The search pattern of one point and feature for the ``ssd`` and ``lincomb``
        measures: D(P_k), or Σ a_j D(P_j) over the buffer (5.5.6), blended with the
        annotated frame's descriptor D(P_a) by ``anchor`` = w:
        (1 - w) pattern + w D(P_a), NaN-aware.

        Every buffered descriptor was found by the search, so an error of one step stays
        in the pattern of the next and the track drifts; D(P_a) is the one descriptor at
        the annotated place. Matching the blend is, up to a constant, minimising
        (1 - w) SSD(pattern) + w SSD(D(P_a)) over the pixels both cover.
        """
        p = self.params
        descriptors = list(self.history[point][feature])
        if p.measure == "lincomb" and len(descriptors) > 1:
            pattern = combine(descriptors, lincomb_weights(len(descriptors), p.coefficient))
        else:
            pattern = descriptors[0]
        if p.anchor > 0.0:
            pattern = combine(
                [pattern, self.anchors[point][feature]], np.array([1.0 - p.anchor, p.anchor])
            )
        return pattern

    def _scores(self, point: int, feature: str, space: FloatArray) -> FloatArray:
        p = self.params
        history = self.history[point][feature]
        if p.measure == "pca" and len(history) >= 2:
            return pca_distance_map(list(history), space)
        return ssd_map(self.pattern(point, feature), space, p.min_overlap)

    def step(self, frame: FrameSurface) -> list[SearchResult]:
        """Track every point into ``frame`` and update the buffers."""
        p, dp = self.params, self.params.descriptor
        r, s = dp.resolution, p.radius
        pixel = dp.pixel(frame)
        initial = frame.closest_points([q.xyz for q in self.points])
        extra = int(np.ceil(s * pixel / max(frame.median_edge, 1e-9))) + 1
        rasters = descriptor_rasters(frame, initial, dp.rings + extra, pixel, r + 2 * s, self.axes)
        spaces = {f: raster_features(frame, rasters, f) for f in p.features}
        c = (r + 2 * s - 1) / 2.0
        results = []
        for i, (raster, guess) in enumerate(zip(rasters, initial, strict=True)):
            found, score, scores = [], float("inf"), np.empty((0, 0))
            for feature in p.features:
                feature_scores = self._scores(i, feature, spaces[feature][i])
                offset = best_offset(feature_scores, p.subpixel)
                if offset is None:
                    continue
                hit = locate(frame, raster, c - s + offset[0], c - s + offset[1])
                if hit is not None:
                    found.append(hit)
                if feature == p.features[0]:
                    scores = feature_scores
                    score = float(np.min(feature_scores))
            if not found:
                point = guess
            elif len(found) == 1:
                point = found[0]
            else:  # texture and curvature searched separately, merged by their mean (5.5.5)
                point = frame.closest_point(np.mean([q.xyz for q in found], axis=0))
            results.append(SearchResult(point, score, guess, scores))
        self.points = [res.point for res in results]
        self._describe(frame)
        return results
