"""Thin-plate-spline dense correspondence (thesis 5.6.1).

The mask's vertices ``M_ref`` are carried to a frame ``M_k`` by the 3D thin-plate spline
that maps the mask's 28 landmarks exactly onto the frame's tracked landmarks: scipy's
:class:`~scipy.interpolate.RBFInterpolator` with the ``thin_plate_spline`` kernel
(``r^2 log r``) plus an affine part, no smoothing. That is the kernel of the 2D thin-plate
spline, used in 3D as face-registration work usually does (the 3D minimiser of bending
energy would be the biharmonic ``r``). The warped
vertices ``M_new`` keep the mask's triangulation; snapping (:mod:`.snap`) then removes the
remaining distance to the frame's surface.

``register.spline`` picks the kernel (:data:`SPLINES`): ``thin_plate`` (the default, the
thesis's) is ``r^2 log r``; ``biharmonic`` is ``r``, the 3D minimiser of bending energy.
Both interpolate the landmarks exactly and reproduce any affine map; ``r^2 log r`` grows
faster away from the landmarks and bends the warp more between and beyond them. Between
subjects (the mask cut from one subject's frame, registered to another subject's
annotated frame) it carries each landmark's annotation error and the faces' differences
far out onto the cheeks and the jaw: with ``biharmonic`` the error there is a quarter to
a third lower, its p95 a third lower (issue #35, ``benchmarks/README.md``). Either is
equivariant: a rotated and shifted frame gets the rotated and shifted warp.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.interpolate import RBFInterpolator
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from fourdface.io.landmarks import check_landmark_array

FloatArray = npt.NDArray[np.float64]
SPLINES = {"thin_plate": "thin_plate_spline", "biharmonic": "linear"}
"""``register.spline`` values and their :class:`~scipy.interpolate.RBFInterpolator` kernels."""
COINCIDENT_MM = 0.05
"""Mask landmarks closer than this (mm) are one control point (see :func:`merge_coincident`)."""


def fit_tps(
    source: npt.ArrayLike, target: npt.ArrayLike, spline: str = "thin_plate"
) -> ThinPlateSpline:
    """The 3D thin-plate spline taking ``source (28, 3)`` landmarks onto ``target (28, 3)``.

    Parameters
    ----------
    source
        The mask's landmarks, mm, scheme order.
    target
        The frame's (tracked) landmarks, mm, scheme order.
    spline
        The kernel, a key of :data:`SPLINES` (module notes).

    Returns
    -------
    callable
        Callable on ``(n, 3)`` points, giving ``(n, 3)`` warped points (mm).

    Raises
    ------
    CaptureFormatError
        A landmark array is not ``(28, 3)`` or holds NaN/infinite values.
    ValueError
        ``spline`` is not a key of :data:`SPLINES`.
    """
    if spline not in SPLINES:
        raise ValueError(f"spline: one of {sorted(SPLINES)}, not {spline!r}")
    src = check_landmark_array(source, "mask landmarks")
    dst = check_landmark_array(target, "frame landmarks")
    src, dst = merge_coincident(src, dst)
    # interpolate the displacement: the affine part then starts from the identity
    return ThinPlateSpline(RBFInterpolator(src, dst - src, kernel=SPLINES[spline], degree=1))


def merge_coincident(
    source: FloatArray, target: FloatArray, tolerance_mm: float = COINCIDENT_MM
) -> tuple[FloatArray, FloatArray]:
    """Merge source landmarks closer than ``tolerance_mm`` (their targets are averaged).

    A closed mouth puts the inner upper and inner lower lip points on one spot; two equal
    control points make the spline's system singular, so they become one.

    Returns
    -------
    source, target : numpy.ndarray
        ``(k, 3)`` each, ``k <= 28``.
    """
    pairs = cKDTree(source).query_pairs(tolerance_mm, output_type="ndarray")
    if len(pairs) == 0:
        return source, target
    n = len(source)
    graph = sparse.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    k, labels = csgraph.connected_components(graph, directed=False)
    count = np.bincount(labels, minlength=k)[:, None]
    merged_source = np.zeros((k, 3))
    merged_target = np.zeros((k, 3))
    np.add.at(merged_source, labels, source)
    np.add.at(merged_target, labels, target)
    return merged_source / count, merged_target / count


class ThinPlateSpline:
    """The warp ``x -> x + d(x)`` of a fitted displacement interpolator ``d``."""

    def __init__(self, displacement: RBFInterpolator) -> None:
        self.displacement = displacement

    def __call__(self, points: npt.ArrayLike) -> FloatArray:
        p = np.asarray(points, dtype=np.float64)
        return p + self.displacement(p)
