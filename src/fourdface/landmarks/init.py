"""Automatic initialisation of the 28 landmarks on a frame of a new sequence.

The thesis places the landmarks of one frame per sequence by hand (5.5.3); this module
goes beyond it and proposes them from one annotated reference frame of any subject (the
registration mask of 5.6.1, or any annotated frame), leaving the person to check and
correct them in the browser tool (:mod:`fourdface.landmarks.server`):

1. **Coarse alignment**: the reference's centroid onto the target's, with the rotation
   taken as the identity (captures of one system share their coordinate frame) or from
   the principal axes of both point clouds (four proper sign choices), each start refined
   below and the best kept.
2. **Rigid scaled alignment**: ICP with scale (Umeyama's similarity fit on trimmed closest
   surface points, libigl AABB queries), reference towards target.
3. **Non-rigid fit**: a few iterations of a smoothing thin-plate spline (TPS) fitted on
   control points of the reference and their closest points on the target, with the
   smoothing decreasing so that the fit goes from coarse to fine.
4. **Transfer and snapping**: the reference landmarks moved by the same similarity and
   TPS, then snapped onto the target surface
   (:func:`fourdface.mesh.surface.closest_surface_points`).

The result is a starting point; its error against the synthetic ground truth is measured
by ``benchmarks/landmark_init.py`` (per landmark group, % of the inter-ocular distance).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import RBFInterpolator
from scipy.spatial import cKDTree

from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import LANDMARK_NAMES, N_LANDMARKS, check_landmark_array
from fourdface.mesh.frame import FrameSurface
from fourdface.mesh.geometry import boundary_edges
from fourdface.mesh.surface import SurfacePoints, closest_surface_points
from fourdface.synth import chart, face
from fourdface.synth.identity import make_identity

FloatArray = npt.NDArray[np.float64]


class LandmarkInitError(FourDFaceError, ValueError):
    """The inputs of an automatic initialisation are unusable (empty or malformed meshes)."""


@dataclass(frozen=True)
class Similarity:
    """A similarity transform ``x -> scale * R x + t`` (mm)."""

    scale: float
    rotation: FloatArray  # (3, 3), proper
    translation: FloatArray  # (3,), mm

    def apply(self, points: npt.ArrayLike) -> FloatArray:
        """Transform ``points (n, 3)`` (mm); returns ``(n, 3)``."""
        p = np.asarray(points, dtype=np.float64)
        return self.scale * p @ self.rotation.T + self.translation

    def then(self, other: Similarity) -> Similarity:
        """This transform followed by ``other``."""
        return Similarity(
            other.scale * self.scale,
            other.rotation @ self.rotation,
            other.scale * other.rotation @ self.translation + other.translation,
        )


@dataclass
class InitDiagnostics:
    """What one automatic initialisation did, for the QC record.

    Attributes
    ----------
    scale, rotation_deg
        The rigid scaled alignment: scale factor (target / reference) and rotation angle.
    start
        Which coarse start won: its rotation (``identity`` or ``principal axes k``) and
        centre (``centroid`` or ``axis i ±1``).
    rigid_rms_mm, nonrigid_rms_mm
        Trimmed RMS distance of the reference samples to the target surface after the
        rigid and after the non-rigid fit, mm.
    snap_mm
        ``(28,)`` distance each transferred landmark moved when snapped onto the surface.
    surface
        The landmarks as surface points of the target (face index, barycentric).
    seconds
        Wall time of the whole initialisation.
    timings
        Wall time of its stages: ``rigid_s`` and ``nonrigid_s``.
    """

    scale: float
    rotation_deg: float
    start: str
    rigid_rms_mm: float
    nonrigid_rms_mm: float
    snap_mm: FloatArray
    surface: SurfacePoints
    seconds: float
    timings: dict[str, float] = field(default_factory=dict)

    def to_record(self) -> dict[str, Any]:
        """A flat QC record (JSON-serialisable)."""
        return {
            "init_method": "auto",
            "init_scale": self.scale,
            "init_rotation_deg": self.rotation_deg,
            "init_start": self.start,
            "init_rigid_rms_mm": self.rigid_rms_mm,
            "init_nonrigid_rms_mm": self.nonrigid_rms_mm,
            "init_snap_max_mm": float(self.snap_mm.max()),
            "init_seconds": self.seconds,
        }


def similarity_fit(source: FloatArray, target: FloatArray) -> Similarity:
    """Least-squares similarity mapping ``source (n, 3)`` onto ``target (n, 3)`` (Umeyama)."""
    mu_s, mu_t = source.mean(axis=0), target.mean(axis=0)
    s, t = source - mu_s, target - mu_t
    u, sigma, vt = np.linalg.svd(t.T @ s / len(s))
    d = np.ones(3)
    d[2] = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = u @ np.diag(d) @ vt
    variance = (s**2).sum() / len(s)
    scale = float((sigma * d).sum() / variance) if variance > 0 else 1.0
    return Similarity(scale, rotation, mu_t - scale * rotation @ mu_s)


def _sample(n_points: int, count: int, rng: np.random.Generator) -> npt.NDArray[np.intp]:
    """``min(count, n_points)`` distinct indices, sorted."""
    if n_points <= count:
        return np.arange(n_points)
    return np.sort(rng.choice(n_points, size=count, replace=False))


def _trimmed(distances: FloatArray, keep: float) -> npt.NDArray[np.bool_]:
    """Mask of the ``keep`` share of smallest distances."""
    return distances <= np.quantile(distances, keep)


def _near_landmarks(
    points: FloatArray, landmarks: FloatArray, margin: float
) -> npt.NDArray[np.bool_]:
    """Mask of ``points (n, 3)`` inside the landmarks' enlarged bounding sphere."""
    centre = 0.5 * (landmarks.min(axis=0) + landmarks.max(axis=0))
    radius = np.linalg.norm(landmarks - centre, axis=1).max() * (1.0 + margin)
    inside = np.linalg.norm(points - centre, axis=1) <= radius
    return inside if inside.sum() >= 10 else np.ones(len(points), dtype=bool)


def _boundary_faces(faces: npt.NDArray[np.int64], n_vertices: int) -> npt.NDArray[np.bool_]:
    """``(m,)`` mask of the faces touching a boundary vertex (an edge used by one face)."""
    on_boundary = np.zeros(n_vertices, dtype=bool)
    on_boundary[boundary_edges(faces).ravel()] = True
    return on_boundary[faces].any(axis=1)


def _principal_axes(points: FloatArray) -> FloatArray:
    """``(3, 3)`` rows = principal axes of ``points``, largest variance first."""
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return vt


def _coarse_starts(reference: FloatArray, target: FloatArray) -> list[tuple[str, Similarity]]:
    """Coarse starts: centroid onto centroid (and onto points half a standard deviation
    along the target's principal axes, for a reference that covers only part of the
    target), with the identity rotation or the principal-axes rotations."""
    c_ref, c_tgt = reference.mean(axis=0), target.mean(axis=0)
    a_ref, a_tgt = _principal_axes(reference), _principal_axes(target)
    sd_tgt = (target - c_tgt) @ a_tgt.T
    sd_tgt = sd_tgt.std(axis=0)
    rotations = [("identity", np.eye(3))]
    for k, signs in enumerate(([1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1])):
        rotation = a_tgt.T @ np.diag(signs) @ a_ref
        if np.linalg.det(rotation) < 0:
            rotation = a_tgt.T @ np.diag(np.array(signs) * [1, 1, -1]) @ a_ref
        rotations.append((f"principal axes {k}", rotation))
    centres = [("centroid", c_tgt)]
    for axis in range(3):
        for sign in (-1, 1):
            centres.append(
                (f"axis {axis} {sign:+d}", c_tgt + 0.5 * sign * sd_tgt[axis] * a_tgt[axis])
            )
    starts = []
    for r_name, rotation in rotations:
        for c_name, centre in centres:
            starts.append(
                (f"{r_name}, {c_name}", Similarity(1.0, rotation, centre - rotation @ c_ref))
            )
    return starts


def _icp_vertices(
    points: FloatArray,
    tree: cKDTree,
    target: FloatArray,
    start: Similarity,
    iterations: int,
    keep: float,
) -> tuple[Similarity, float]:
    """Coarse scaled ICP onto the target's vertices (KD-tree, point to point)."""
    transform = start
    for _ in range(iterations):
        moved = transform.apply(points)
        dist, nearest = tree.query(moved)
        good = _trimmed(dist, keep)
        transform = transform.then(similarity_fit(moved[good], target[nearest[good]]))
    dist, _ = tree.query(transform.apply(points))
    return transform, float(np.sqrt((dist[_trimmed(dist, keep)] ** 2).mean()))


def icp_scaled(
    points: FloatArray,
    target: FrameSurface,
    start: Similarity,
    *,
    iterations: int = 30,
    keep: float = 0.8,
    tolerance_mm: float = 1e-3,
    boundary: npt.NDArray[np.bool_] | None = None,
) -> tuple[Similarity, float]:
    """Scaled ICP of ``points (n, 3)`` onto a surface, from ``start``.

    Each iteration matches the transformed points to their closest surface points, keeps
    the ``keep`` share of closest matches and refits the similarity to them; matches on
    faces flagged in ``boundary (m,)`` (at the rim of a hole, e.g. the eyes and mouth,
    where closest points pile up) are left out.

    Returns
    -------
    Similarity, float
        The transform (points -> target frame) and the trimmed RMS distance, mm.
    """
    transform, previous = start, np.inf
    rms = np.inf
    for _ in range(iterations):
        moved = transform.apply(points)
        face, closest, dist = target.nearest(moved)
        good = _trimmed(dist, keep)
        rms = float(np.sqrt((dist[good] ** 2).mean()))
        if boundary is not None:
            inner = good & ~boundary[face]
            good = inner if inner.sum() >= 10 else good
        transform = transform.then(similarity_fit(moved[good], closest[good]))
        if previous - rms < tolerance_mm:
            break
        previous = rms
    dist = target.distance(transform.apply(points))
    return transform, float(np.sqrt((dist[_trimmed(dist, keep)] ** 2).mean()))


def _check_mesh(vertices: npt.ArrayLike, faces: npt.ArrayLike, what: str) -> tuple[FloatArray, Any]:
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.isfinite(v).all():
        raise LandmarkInitError(f"{what} vertices must be finite (n >= 4, 3), got {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 or f.min() < 0 or f.max() >= len(v):
        raise LandmarkInitError(
            f"{what} faces must be (m >= 1, 3) indices into {len(v)} vertices, got {f.shape}"
        )
    return v, f


def initialise_landmarks(
    reference_vertices: npt.ArrayLike,
    reference_faces: npt.ArrayLike,
    reference_landmarks: npt.ArrayLike,
    target_vertices: npt.ArrayLike,
    target_faces: npt.ArrayLike,
    *,
    samples: int = 2000,
    control_points: int = 300,
    smoothing: tuple[float, ...] = (1e3, 1e2, 1e1),
    keep: float = 0.9,
    face_margin: float | None = 0.35,
    seed: int = 0,
) -> tuple[FloatArray, InitDiagnostics]:
    """Place the 28 landmarks on a target frame from one annotated reference frame.

    Parameters
    ----------
    reference_vertices, reference_faces
        The annotated reference mesh (any subject; e.g. the registration mask), ``(n, 3)``
        mm and ``(m, 3)`` triangles.
    reference_landmarks
        Its 28 landmarks, ``(28, 3)`` mm, scheme order (on or near its surface).
    target_vertices, target_faces
        The frame to annotate, ``(n', 3)`` mm and ``(m', 3)`` triangles (a raw or cleaned
        frame; it may extend beyond the reference, e.g. a whole head around a face mask).
    samples
        Reference vertices used by the ICP (a random subset, for speed).
    control_points
        Reference samples (plus the landmarks) carrying the thin-plate spline.
    smoothing
        Smoothing of the TPS per non-rigid iteration (coarse to fine; ``RBFInterpolator``
        units, mm²-like); an empty tuple skips the non-rigid fit.
    keep
        Share of closest matches used in every fit (the rest is treated as outliers:
        regions one mesh has and the other lacks).
    face_margin
        After the rigid alignment of the whole reference, the alignment is refined and the
        non-rigid fit made on the reference vertices within the landmarks' bounding sphere
        enlarged by this share of its radius (the face, not the head, neck or clothes of a
        whole frame); ``None`` uses the whole reference throughout.
    seed
        Seed of the subsampling (the result is deterministic for a seed).

    Returns
    -------
    points : numpy.ndarray
        ``(28, 3)`` mm, on the target surface, scheme order.
    diagnostics : InitDiagnostics
        The alignment's parameters, residuals, snap distances and timing.

    Raises
    ------
    LandmarkInitError
        If a mesh is empty or malformed.
    CaptureFormatError
        If the reference landmarks are not a finite ``(28, 3)`` array.
    """
    start_time = time.perf_counter()
    ref_v, ref_f = _check_mesh(reference_vertices, reference_faces, "reference")
    tgt_v, tgt_f = _check_mesh(target_vertices, target_faces, "target")
    ref_lm = check_landmark_array(reference_landmarks, "reference landmarks")
    rng = np.random.default_rng(seed)
    used = np.unique(ref_f)
    ref_points = ref_v[used[_sample(len(used), samples, rng)]]
    on_face = used
    if face_margin is not None:
        on_face = used[_near_landmarks(ref_v[used], ref_lm, face_margin)]
    face_points = ref_v[on_face[_sample(len(on_face), samples, rng)]]
    tgt_used = np.unique(tgt_f)
    rim = _boundary_faces(tgt_f, len(tgt_v))
    tgt_points = tgt_v[tgt_used[_sample(len(tgt_used), 3 * samples, rng)]]
    timings: dict[str, float] = {}

    # 1-2: coarse starts, then scaled ICP from each, keeping the best
    best: tuple[float, str, Similarity] | None = None
    tree = cKDTree(tgt_points)
    coarse = ref_points[_sample(len(ref_points), 500, rng)]
    for name, start in _coarse_starts(ref_points, tgt_points):
        transform, rms = _icp_vertices(coarse, tree, tgt_points, start, 10, keep)
        if best is None or rms < best[0]:
            best = (rms, name, transform)
    assert best is not None
    _, start_name, transform = best
    surface_tree = FrameSurface(tgt_v, tgt_f)
    transform, rigid_rms = icp_scaled(ref_points, surface_tree, transform, keep=keep)
    if face_margin is not None:  # refine on the face alone
        transform, rigid_rms = icp_scaled(
            face_points, surface_tree, transform, keep=keep, boundary=rim
        )
    timings["rigid_s"] = time.perf_counter() - start_time

    # 3: non-rigid fit, TPS on control points from coarse to fine
    moved = transform.apply(face_points)
    landmarks = transform.apply(ref_lm)
    control = _sample(len(moved), control_points, rng)
    nonrigid_rms = rigid_rms
    for level in smoothing:
        face, closest, dist = surface_tree.nearest(moved)
        good = _trimmed(dist, keep) & ~rim[face]
        fit = control[good[control]]
        tps = RBFInterpolator(
            moved[fit],
            closest[fit] - moved[fit],
            kernel="thin_plate_spline",
            smoothing=level,
            degree=1,
        )
        moved = moved + tps(moved)
        landmarks = landmarks + tps(landmarks)
        dist = surface_tree.distance(moved)
        nonrigid_rms = float(np.sqrt((dist[_trimmed(dist, keep)] ** 2).mean()))
    timings["nonrigid_s"] = time.perf_counter() - start_time - timings["rigid_s"]

    # 4: snap onto the target surface
    surface, snap = closest_surface_points(landmarks, tgt_v, tgt_f)
    points = surface.xyz(tgt_v, tgt_f)
    angle = np.degrees(np.arccos(np.clip((np.trace(transform.rotation) - 1.0) / 2.0, -1, 1)))
    diagnostics = InitDiagnostics(
        scale=transform.scale,
        rotation_deg=float(angle),
        start=start_name,
        rigid_rms_mm=rigid_rms,
        nonrigid_rms_mm=nonrigid_rms,
        snap_mm=snap,
        surface=surface,
        seconds=time.perf_counter() - start_time,
        timings=timings,
    )
    return points, diagnostics


def landmark_errors_pct_iod(points: npt.ArrayLike, truth: npt.ArrayLike) -> dict[str, float]:
    """Mean landmark error per landmark group, in % of the true inter-ocular distance.

    Parameters
    ----------
    points, truth
        ``(28, 3)`` mm each (or ``(F, 28, 3)``; errors are then averaged over frames).

    Returns
    -------
    dict
        Group name -> mean error (% IOD), plus ``all`` over the 28 landmarks.
    """
    from fourdface.io.landmarks import inter_ocular_distance, landmark_groups

    p = np.asarray(points, dtype=np.float64).reshape(-1, N_LANDMARKS, 3)
    t = np.asarray(truth, dtype=np.float64).reshape(-1, N_LANDMARKS, 3)
    iod = np.asarray(inter_ocular_distance(t)).reshape(-1, 1)
    error = 100.0 * np.linalg.norm(p - t, axis=-1) / iod  # (F, 28)
    index = {name: i for i, name in enumerate(LANDMARK_NAMES)}
    result = {
        group: float(error[:, [index[n] for n in names]].mean())
        for group, names in landmark_groups().items()
    }
    result["all"] = float(error.mean())
    return result


def template_reference(
    resolution: int = 90,
) -> tuple[FloatArray, npt.NDArray[np.int64], FloatArray]:
    """A reference for data roots with no annotated frame at all: a synthetic face.

    The face region (5.6.1's mask region, without the eye and mouth openings) of the
    synthetic generator's neutral face for the identity named ``template``, sampled on a
    regular grid of its canonical chart and triangulated, with its 28 true landmarks. It
    is in the generator's head-centred millimetre frame (y up, the face towards +z), the
    frame of 3dMD-style captures; the coarse alignment of :func:`initialise_landmarks`
    copes with other rotations through its principal-axes starts.

    Parameters
    ----------
    resolution
        Grid points along each chart axis.

    Returns
    -------
    vertices : numpy.ndarray
        ``(n, 3)`` mm.
    faces : numpy.ndarray
        ``(m, 3)`` triangles.
    landmarks : numpy.ndarray
        ``(28, 3)`` mm, scheme order.
    """
    identity = make_identity("template", "female", 0)
    s, t = np.meshgrid(np.linspace(-0.7, 0.7, resolution), np.linspace(-0.6, 1.0, resolution))
    st = np.column_stack([s.ravel(), t.ravel()])
    keep = (
        chart.face_region(st)
        & ~chart.eyeball_region(st)
        & ~chart.mouth_region(st)
        & ~chart.nostril_region(st)
    ).reshape(resolution, resolution)
    index = np.arange(resolution * resolution).reshape(resolution, resolution)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    cell = (keep[:-1, :-1] & keep[:-1, 1:] & keep[1:, :-1] & keep[1:, 1:]).ravel()
    faces = np.concatenate(
        [np.column_stack([a, b, d])[cell], np.column_stack([a, d, c])[cell]]
    ).astype(np.int64)
    used, faces = np.unique(faces, return_inverse=True)
    vertices = face.surface(identity, st[used])
    return vertices, faces.reshape(-1, 3).astype(np.int64), face.landmarks(identity)
