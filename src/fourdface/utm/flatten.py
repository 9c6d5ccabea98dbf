"""Flattening a cleaned frame onto the unit square (thesis 4.5).

The thesis used Toolbox Graph's ``compute_parameterization`` with a square boundary and
the combinatorial Laplacian: a Tutte (barycentric) embedding. Here the same map is built
with three fixes for the ways it failed or could fail:

1. The outline is the loop of largest vector area, never an ear rim or a hole
   (:func:`~fourdface.utm.boundary.split_loops`; the failure of thesis Fig. 4.25).
2. Interior holes (eyes, mouth, nostrils) are capped by a fan around a temporary centre
   vertex, so the solve sees a disk; the caps are dropped afterwards and the holes stay.
   A fan makes its hole star-shaped in the map; where a hole is not (its sides nearly
   touch, or a strip of faces held by one edge reaches into it, as at a mouth closed in
   the middle), the part beyond the narrow place collapses and its uv triangles are
   degenerate. The solve is then repeated with each such hole split in two by a bridge
   across the narrow place, each half with its own fan
   (:func:`~fourdface.utm.boundary.split_holes`, up to :data:`MAX_HOLE_SPLITS` times).
4. The ear lifting of 3 covers arcs cut off by one interior edge. An arc cut off by a
   path of two or more interior edges (an outline notch whose mouth is bridged by faces
   around one interior vertex) still lies on a straight side, and the patch behind the
   path collapses onto it. Where the map has flipped or degenerate triangles after 2,
   the solve is repeated with every side bowed outward into a parabola of height
   :data:`BULGE` ``* ear_margin`` (the square inset by that much more): the outline is
   then strictly convex between the corners, so no patch can lie on a straight side,
   and the lifted arcs and the rest are bounded by convex curves as before. Outline
   vertices then lie within ``(1 + BULGE) * ear_margin`` of the square.
3. Tutte's theorem (Floater 2003) guarantees an embedding for a convex boundary only if
   no interior edge joins two vertices of one straight side. A boundary "ear" (a triangle
   with two boundary edges) whose chord lands on one side collapses to a segment; a
   captured outline has dozens, more than four corners can absorb. Each maximal such
   chord's cut-off arc is lifted off the side onto a parabola of height ``ear_margin``
   over the chord, with the square inset by the same margin: the cut-off patch and the
   rest are then each bounded by a convex polygon meeting in the chord, and the one
   linear solve embeds both. Outline vertices lie within ``ear_margin`` of the square.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import igl
import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.sparse.linalg import splu

from fourdface.mesh.geometry import face_cross
from fourdface.utm.boundary import (
    FlattenError,
    FloatArray,
    IntArray,
    Loops,
    cap_holes,
    check_disk,
    split_holes,
    split_loops,
)

Weights = Literal["uniform", "cotangent"]
EAR_MARGIN = 2e-3
"""Default height (uv units) of the strip that lifted ear arcs occupy along the sides."""
BULGE = 0.5
"""Height of the bowed sides of the second fallback, as a share of ``ear_margin``."""
MAX_HOLE_SPLITS = 4
"""Rounds of hole splitting tried while the map has flipped or degenerate triangles."""
DEGENERATE_AREA = 1e-8
"""A uv triangle is degenerate below this share of the mean uv triangle area."""
_SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
_OUTWARD = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
_CORNER_ANGLES = np.deg2rad([-135.0, -45.0, 45.0, 135.0])


@dataclass(frozen=True)
class Flattening:
    """A flattened frame and how it was made.

    Attributes
    ----------
    uv
        ``(k, 2)`` position of every vertex in ``[0, 1]^2`` (v up).
    loops
        The outline (pinned to the square) and the interior holes (capped for the solve).
    corners
        ``(4,)`` vertex indices at the square's corners (0,0), (1,0), (1,1), (0,1).
    weights
        The weights of the solve that was kept: ``"cotangent"`` falls back to
        ``"uniform"`` when it flips a triangle.
    lifted_arcs
        Number of outline arcs lifted off the square's sides (see the module notes).
    flipped, degenerate
        Counts of uv triangles with negative or (near) zero signed area.
    hole_splits
        Bridges added across holes for the solve that was kept (see the module notes).
    bowed
        Whether the square's sides were bowed outward for the solve that was kept.
    """

    uv: FloatArray
    loops: Loops
    corners: IntArray
    weights: Weights
    lifted_arcs: int
    flipped: int
    degenerate: int
    hole_splits: int = 0
    bowed: bool = False


def flatten(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    weights: Weights = "uniform",
    up: npt.ArrayLike = (0.0, 1.0, 0.0),
    ear_margin: float = EAR_MARGIN,
) -> FloatArray:
    """Flatten a cleaned frame onto the unit square; see :func:`parameterize`.

    Returns
    -------
    numpy.ndarray
        ``(k, 2)`` uv of every vertex in ``[0, 1]^2``.
    """
    return parameterize(vertices, faces, weights=weights, up=up, ear_margin=ear_margin).uv


def parameterize(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    *,
    weights: Weights = "uniform",
    up: npt.ArrayLike = (0.0, 1.0, 0.0),
    ear_margin: float = EAR_MARGIN,
) -> Flattening:
    """Harmonic map of a cleaned frame with its outline pinned to the unit square.

    Parameters
    ----------
    vertices
        ``(k, 3)`` positions, mm.
    faces
        ``(f, 3)`` triangles of one oriented, manifold component that is a disk once its
        interior holes are capped.
    weights
        ``"uniform"`` (the combinatorial Laplacian of the thesis: a Tutte embedding,
        guaranteed without flips) or ``"cotangent"`` (conformal; its weights can be
        negative, so a solve that flips a triangle is replaced by the uniform one).
    up
        ``(3,)`` direction that becomes +v in the map (the head's up; y in capture
        coordinates). The corners are the outline vertices nearest the four diagonal
        directions seen from the faces' side, so the face is upright and not mirrored.
    ear_margin
        Height of the strip along the sides for lifted ear arcs, uv units.

    Returns
    -------
    Flattening

    Raises
    ------
    FlattenError
        The mesh has no boundary, an outline of fewer than 4 vertices, or is not a disk
        once its holes are capped.
    ValueError
        ``weights`` is not one of the two options.
    """
    if weights not in ("uniform", "cotangent"):
        raise ValueError(f"weights must be 'uniform' or 'cotangent', got {weights!r}")
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    loops = split_loops(v, f)
    if len(loops.outer) < 4:
        raise FlattenError(f"the outline has {len(loops.outer)} vertices: a square needs 4")
    capped_v, capped_f = cap_holes(v, f, loops.holes)
    check_disk(len(capped_v), capped_f, len(loops.outer))
    corners = choose_corners(v, f, loops.outer, np.asarray(up, dtype=np.float64))
    outer, corner_at = _start_at(loops.outer, corners)
    boundary_uv, lifted = pin_outline(v, f, outer, corner_at, ear_margin)
    uv = _solve(capped_v, capped_f, outer, boundary_uv, weights)[: len(v)]
    used: Weights = weights
    flipped, degenerate = count_bad_triangles(uv, f)
    if weights == "cotangent" and flipped + degenerate > 0:
        uv = _solve(capped_v, capped_f, outer, boundary_uv, "uniform")[: len(v)]
        used = "uniform"
        flipped, degenerate = count_bad_triangles(uv, f)
    holes, splits, bowed = loops.holes, 0, False
    for bulge in (0.0, BULGE * ear_margin):
        if not flipped + degenerate:
            break
        if bulge:  # the second fallback: strictly convex sides (see the module notes)
            bowed_uv, bowed_lifted = pin_outline(v, f, outer, corner_at, ear_margin, bulge)
            retry = _solve(*cap_holes(v, f, holes), outer, bowed_uv, used)[: len(v)]
            bad = count_bad_triangles(retry, f)
            if sum(bad) >= flipped + degenerate:
                break
            uv, (flipped, degenerate), bowed = retry, bad, True
            boundary_uv, lifted = bowed_uv, bowed_lifted
        for _ in range(MAX_HOLE_SPLITS if loops.holes else 0):
            if not flipped + degenerate:
                break
            split = split_holes(v, f, holes, _bad_vertices(uv, f, len(v)))
            if len(split) == len(holes):
                break
            retry = _solve(*cap_holes(v, f, split), outer, boundary_uv, used)[: len(v)]
            bad = count_bad_triangles(retry, f)
            if sum(bad) >= flipped + degenerate:
                break
            holes, uv, (flipped, degenerate) = split, retry, bad
            splits = len(holes) - len(loops.holes)
    return Flattening(
        uv=np.clip(uv, 0.0, 1.0),
        loops=loops,
        corners=outer[corner_at],
        weights=used,
        lifted_arcs=lifted,
        flipped=flipped,
        degenerate=degenerate,
        hole_splits=splits,
        bowed=bowed,
    )


def signed_areas(uv: npt.ArrayLike, faces: npt.ArrayLike) -> FloatArray:
    """``(f,)`` signed areas of the uv triangles (positive: counter-clockwise), uv^2."""
    corners = np.asarray(uv, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]
    a = corners[:, 1] - corners[:, 0]
    b = corners[:, 2] - corners[:, 0]
    return 0.5 * (a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])


def count_bad_triangles(uv: npt.ArrayLike, faces: npt.ArrayLike) -> tuple[int, int]:
    """Numbers of flipped and of degenerate uv triangles.

    Degenerate: ``|area|`` below :data:`DEGENERATE_AREA` times the mean area ``1 / f`` of
    a triangle tiling the unit square; flipped: area below minus that.
    """
    area = signed_areas(uv, faces)
    tol = DEGENERATE_AREA / max(len(area), 1)
    return int(np.sum(area < -tol)), int(np.sum(np.abs(area) <= tol))


def _bad_vertices(uv: FloatArray, faces: IntArray, n: int) -> npt.NDArray[np.bool_]:
    """``(n,) bool``: vertices of flipped or degenerate uv triangles."""
    area = signed_areas(uv, faces)
    bad = np.zeros(n, dtype=bool)
    bad[faces[area <= DEGENERATE_AREA / max(len(area), 1)].ravel()] = True
    return bad


def mean_normal(vertices: FloatArray, faces: IntArray) -> FloatArray:
    """``(3,)`` unit area-weighted mean normal of the oriented faces."""
    total = face_cross(vertices, faces).sum(axis=0)
    return total / max(np.linalg.norm(total), 1e-300)


def choose_corners(
    vertices: FloatArray, faces: IntArray, outer: IntArray, up: FloatArray
) -> IntArray:
    """``(4,)`` positions in ``outer`` of the square's corners, in the loop's order.

    In the view frame (right = up x normal, up), each corner is the outline vertex whose
    direction from the outline's centroid is nearest a diagonal (bottom-left first). Where
    those four are not in the loop's cyclic order (a very irregular outline), the corners
    fall at quarter lengths of the loop from the bottom-left one instead.
    """
    normal = mean_normal(vertices, faces)
    upright = up - np.dot(up, normal) * normal
    if np.linalg.norm(upright) < 1e-6 * max(np.linalg.norm(up), 1e-300):
        upright = np.eye(3)[np.argmin(np.abs(normal))]
        upright -= np.dot(upright, normal) * normal
    upright /= np.linalg.norm(upright)
    right = np.cross(upright, normal)
    p = vertices[outer] - vertices[outer].mean(axis=0)
    angle = np.arctan2(p @ upright, p @ right)
    gap = np.abs(np.angle(np.exp(1j * (angle[:, None] - _CORNER_ANGLES[None, :]))))
    corners = np.argmin(gap, axis=0)
    relative = (corners - corners[0]) % len(outer)
    if np.all(np.diff(relative) > 0):
        return corners
    length = _arc_length(vertices[np.roll(outer, -corners[0])])
    quarter = np.searchsorted(length, length[-1] * np.arange(4) / 4.0)
    for k in range(1, 4):  # distinct corners, room for the ones after
        quarter[k] = min(max(quarter[k], quarter[k - 1] + 1), len(outer) - 4 + k)
    return (corners[0] + quarter) % len(outer)


def _start_at(outer: IntArray, corners: IntArray) -> tuple[IntArray, IntArray]:
    """The outline rolled to start at the first corner, and the corners' new positions."""
    rolled = np.roll(outer, -corners[0])
    return rolled, np.sort((corners - corners[0]) % len(outer))


def _arc_length(points: FloatArray) -> FloatArray:
    """``(b + 1,)`` cumulative length along a closed polygon ``(b, 3)`` back to its start."""
    steps = np.linalg.norm(np.diff(points, axis=0, append=points[:1]), axis=1)
    return np.concatenate([[0.0], np.cumsum(steps)])


def pin_outline(
    vertices: FloatArray,
    faces: IntArray,
    outer: IntArray,
    corner_at: IntArray,
    ear_margin: float,
    bulge: float = 0.0,
) -> tuple[FloatArray, int]:
    """uv of the outline: on the square by arc length, ear arcs lifted off the sides.

    Parameters
    ----------
    vertices, faces
        The uncapped mesh.
    outer
        ``(b,)`` outline vertices, starting at the first corner.
    corner_at
        ``(4,)`` increasing positions of the corners in ``outer`` (the first is 0).
    ear_margin
        Inset of the square and height of the lifted arcs, uv units.
    bulge
        Height of the outward parabola each side is bowed into (0: straight sides); the
        square is inset by that much more.

    Returns
    -------
    uv
        ``(b, 2)`` positions of the outline vertices.
    lifted
        Number of arcs lifted.
    """
    b = len(outer)
    length = _arc_length(vertices[outer])
    ends = np.append(corner_at, b)
    side = np.searchsorted(ends, np.arange(b), side="right") - 1
    along = (length[:b] - length[ends[side]]) / (length[ends[side + 1]] - length[ends[side]])
    arcs = _collapsing_arcs(faces, outer, ends, len(vertices))
    margin = ear_margin if len(arcs) else 0.0
    inset = margin + bulge
    square = inset + (1.0 - 2.0 * inset) * _SQUARE
    start, stop = square[side], square[(side + 1) % 4]
    uv = start + along[:, None] * (stop - start)
    uv += (4.0 * bulge * along * (1.0 - along))[:, None] * _OUTWARD[side]
    closed = np.vstack([uv, uv[:1]])
    for first, last, k in arcs:
        inside = np.arange(first + 1, last)
        sigma = (length[inside] - length[first]) / (length[last] - length[first])
        chord = closed[first] + sigma[:, None] * (closed[last] - closed[first])
        uv[inside] = chord + (4.0 * margin * sigma * (1.0 - sigma))[:, None] * _OUTWARD[k]
    return uv, len(arcs)


def _collapsing_arcs(
    faces: IntArray, outer: IntArray, ends: IntArray, n_vertices: int
) -> list[tuple[int, int, int]]:
    """Maximal outline arcs cut off by an interior edge whose ends share a square side.

    Returns
    -------
    list of (first, last, side)
        Positions in ``outer`` of the chord's ends (``last`` may be ``b``: the start) with
        ``first + 1 < last``, and the side (0 bottom, 1 right, 2 top, 3 left).
    """
    b = len(outer)
    position = np.full(n_vertices, -1, dtype=np.int64)
    position[outer] = np.arange(b)
    sides = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    i, j = position[sides[:, 0]], position[sides[:, 1]]
    on_outline = (i >= 0) & (j >= 0)
    i, j = i[on_outline], j[on_outline]
    chord = ((j - i) % b > 1) & ((i - j) % b > 1)  # not an outline edge
    i, j = i[chord], j[chord]
    keep = i < j  # an interior edge appears once in each direction
    i, j = i[keep], j[keep]
    arcs: list[tuple[int, int, int]] = []
    for k in range(4):
        low, high = ends[k], ends[k + 1]
        if k == 3:  # the left side ends at the start: position 0 is b there
            j_wrapped = np.where(i == 0, b, j)
            i_wrapped = np.where(i == 0, j, i)
            first, last = i_wrapped, j_wrapped
        else:
            first, last = i, j
        mine = (first >= low) & (last <= high)
        arcs.extend((int(a), int(c), k) for a, c in zip(first[mine], last[mine], strict=True))
    return _maximal(arcs)


def _maximal(arcs: list[tuple[int, int, int]]) -> list[tuple[int, int, int]]:
    """The arcs not inside another (chords of a disk do not cross)."""
    arcs = sorted(arcs, key=lambda arc: (arc[0], -arc[1]))
    kept: list[tuple[int, int, int]] = []
    reach = -1
    for arc in arcs:
        if arc[1] > reach:
            kept.append(arc)
            reach = arc[1]
    return kept


def laplacian_weights(vertices: FloatArray, faces: IntArray, weights: Weights) -> sparse.csr_matrix:
    """``(k, k)`` symmetric edge weights: 1 per edge, or ``(cot a + cot b) / 2``."""
    n = len(vertices)
    rows = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]])
    cols = np.concatenate([faces[:, 2], faces[:, 0], faces[:, 1]])
    if weights == "uniform":
        data = np.ones(len(rows))
    else:
        corners = vertices[faces]
        cot = []
        for k in range(3):  # the angle at corner k faces the edge of the other two
            a = corners[:, (k + 1) % 3] - corners[:, k]
            c = corners[:, (k + 2) % 3] - corners[:, k]
            cross = np.linalg.norm(np.cross(a, c), axis=1)
            cot.append(np.sum(a * c, axis=1) / np.maximum(cross, 1e-300))
        data = 0.5 * np.concatenate(cot)
    w = sparse.coo_matrix((data, (rows, cols)), shape=(n, n)).tocsr()
    w = w + w.T
    if weights == "uniform":
        w.data[:] = 1.0
    return w


def _solve(
    vertices: FloatArray,
    faces: IntArray,
    fixed: IntArray,
    fixed_uv: FloatArray,
    weights: Weights,
) -> FloatArray:
    """``(k, 2)`` harmonic extension of ``fixed_uv``.

    The free block of the Laplacian is symmetric positive definite (the mesh is connected
    and its outline fixed), so it is solved by libigl's ``min_quad_with_fixed`` (Eigen's
    sparse Cholesky factorisation: 2 to 3 times faster than SuperLU's LU on a thesis
    frame, the same uv to 1e-13). Should that factorisation fail (a block that is not
    numerically positive definite, as cotangent weights of near-degenerate triangles could
    make it), SuperLU solves it, in symmetric mode with a minimum-degree ordering of
    ``A + A^T``.
    """
    w = laplacian_weights(vertices, faces, weights)
    n = len(vertices)
    laplacian = (sparse.diags(np.asarray(w.sum(axis=1)).ravel()) - w).tocsc()
    try:
        return igl.min_quad_with_fixed(
            laplacian,
            np.zeros((n, 2)),
            np.asarray(fixed, dtype=np.int64),
            np.ascontiguousarray(fixed_uv, dtype=np.float64),
            sparse.csc_matrix((0, n)),
            np.zeros((0, 2)),
            True,
        )
    except RuntimeError:  # "Optimization failed": the Cholesky factorisation broke down
        pass
    free = np.ones(n, dtype=bool)
    free[fixed] = False
    rows = laplacian.tocsr()[free]
    rhs = -(rows[:, fixed] @ fixed_uv)
    lu = splu(rows[:, free].tocsc(), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
    uv = np.empty((n, 2))
    uv[fixed] = fixed_uv
    uv[free] = lu.solve(np.asarray(rhs))
    return uv
