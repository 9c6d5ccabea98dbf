"""Boundary loops of a cleaned frame: which one is the head's outline, and caps for the rest.

A cleaned frame (:mod:`fourdface.mesh`) is one oriented, edge- and vertex-manifold
component whose boundary is several loops: the outline of the captured head and interior
holes (eyes, mouth, nostrils, small gaps behind the ears). Flattening needs a disk, so the
holes are capped for the solve and the outline is pinned to the square.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.mesh.geometry import MeshTopology

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


class FlattenError(FourDFaceError, ValueError):
    """A mesh cannot be flattened: it is not a disk once its interior holes are capped."""


@dataclass(frozen=True)
class Loops:
    """The boundary loops of a mesh, each in the faces' orientation.

    Attributes
    ----------
    outer
        ``(b,)`` vertex indices of the outline, in order: seen from the side the faces
        point to, it runs counter-clockwise.
    holes
        Vertex indices of every other loop (interior holes), each in order.
    """

    outer: IntArray
    holes: tuple[IntArray, ...]


def boundary_loops(faces: npt.ArrayLike, n_vertices: int) -> list[IntArray]:
    """Every boundary loop of an oriented manifold triangle mesh.

    Parameters
    ----------
    faces
        ``(f, 3)`` vertex indices, consistently oriented.
    n_vertices
        Number of vertices ``k``.

    Returns
    -------
    list of numpy.ndarray
        One ``(b_i,)`` array per loop: vertices in the order of the boundary half-edges
        (the direction each boundary edge has in its face).

    Raises
    ------
    FlattenError
        A boundary vertex has more than one outgoing boundary edge (not vertex-manifold).
    """
    f = np.asarray(faces, dtype=np.int64)
    tail = f.ravel()
    head = f[:, [1, 2, 0]].ravel()
    # a half-edge is on the boundary when no half-edge of its edge runs the other way
    edge = MeshTopology(f, n_vertices).edge_of_side.ravel()
    forward = tail < head
    ahead = np.bincount(edge, weights=forward, minlength=edge.max(initial=-1) + 1)
    back = np.bincount(edge, minlength=len(ahead)) - ahead
    on_boundary = np.where(forward, back[edge], ahead[edge]) == 0
    on_boundary &= tail != head  # a repeated corner's side is its own twin
    start, end = tail[on_boundary], head[on_boundary]
    if len(np.unique(start)) != len(start):
        raise FlattenError("a boundary vertex has several boundary fans (not vertex-manifold)")
    following = np.full(n_vertices, -1, dtype=np.int64)
    following[start] = end
    loops: list[IntArray] = []
    unvisited = np.zeros(n_vertices, dtype=bool)
    unvisited[start] = True
    for first in start:
        if not unvisited[first]:
            continue
        loop = [int(first)]
        vertex = int(following[first])
        while vertex != first:
            loop.append(vertex)
            vertex = int(following[vertex])
        loop_array = np.asarray(loop, dtype=np.int64)
        unvisited[loop_array] = False
        loops.append(loop_array)
    return loops


def vector_area(points: npt.ArrayLike) -> FloatArray:
    """``(3,)`` vector area ``1/2 sum p_i x p_{i+1}`` of a closed polygon ``(b, 3)``, mm^2.

    For a surface patch bounded by the loop its length is at least the patch's projected
    area on any plane, whatever the loop's length: a long, jagged ear rim encloses little.
    """
    p = np.asarray(points, dtype=np.float64)
    return 0.5 * np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)


def split_loops(vertices: npt.ArrayLike, faces: npt.ArrayLike) -> Loops:
    """The head's outline and the interior holes of a cleaned frame.

    The outline is the loop with the largest vector area (see :func:`vector_area`), not
    the longest loop: the thesis's flattening failure (Fig. 4.25) pinned a convoluted ear
    rim to the boundary; an ear rim or an open mouth can be long, but only the outline
    encloses the whole face.

    Parameters
    ----------
    vertices
        ``(k, 3)`` positions, mm.
    faces
        ``(f, 3)`` oriented triangles of one manifold component.

    Returns
    -------
    Loops

    Raises
    ------
    FlattenError
        The mesh has no boundary (a closed surface cannot be pinned to a square).
    """
    v = np.asarray(vertices, dtype=np.float64)
    loops = boundary_loops(faces, len(v))
    if not loops:
        raise FlattenError("the mesh has no boundary: a closed surface cannot be flattened")
    size = [np.linalg.norm(vector_area(v[loop])) for loop in loops]
    outer = int(np.argmax(size))
    return Loops(outer=loops[outer], holes=tuple(x for i, x in enumerate(loops) if i != outer))


def cap_holes(
    vertices: npt.ArrayLike, faces: npt.ArrayLike, holes: tuple[IntArray, ...]
) -> tuple[FloatArray, IntArray]:
    """Close every hole with a fan around a new centre vertex (for the solve only).

    Parameters
    ----------
    vertices
        ``(k, 3)`` positions, mm.
    faces
        ``(f, 3)`` oriented triangles.
    holes
        Loops to close, each in the faces' orientation.

    Returns
    -------
    vertices
        ``(k + h, 3)``: the input, then one centre per hole (its loop's centroid).
    faces
        ``(f + sum b_i, 3)``: the input, then the caps, oriented like their neighbours.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if not holes:
        return v, f
    centres = np.stack([v[loop].mean(axis=0) for loop in holes])
    caps = [
        np.column_stack([np.roll(loop, -1), loop, np.full(len(loop), len(v) + i)])
        for i, loop in enumerate(holes)
    ]
    return np.vstack([v, centres]), np.vstack([f, *caps])


def split_holes(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    holes: tuple[IntArray, ...],
    bad: npt.ArrayLike,
) -> tuple[IntArray, ...]:
    """Split the holes next to bad uv triangles in two, for capping (the solve only).

    A fan cap makes its hole star-shaped around the centre in the map. A hole whose two
    sides nearly touch (a mouth closed in the middle; a strip of faces reaching into the
    hole, held by one edge) is not: the part beyond the narrow place collapses onto rays
    from the centre. Each hole with a vertex in ``bad`` is split by a *bridge* from one of
    those vertices to the nearest (in space) loop vertex at least three sides away along
    the loop both ways, not beside a bad vertex, and not already joined to it by an edge;
    each half then gets its own fan.

    Parameters
    ----------
    vertices
        ``(k, 3)`` positions, mm.
    faces
        ``(f, 3)`` triangles (for the edges a bridge must not repeat).
    holes
        The hole loops, each in the faces' orientation.
    bad
        ``(k,) bool``: vertices of flipped or degenerate uv triangles.

    Returns
    -------
    tuple of numpy.ndarray
        The loops to cap: each hole, or its two halves (same orientation; the bridge is
        a side of both, once in each direction).
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    bad = np.asarray(bad, dtype=bool)
    n = np.int64(len(v))
    # the keys of the edges at a bad vertex (a bridge starts at one), sorted: a bridge is
    # an edge already exactly when its key is among them (the isin of every edge's key
    # sorted all the edges once per hole)
    at = bad[f]
    sides = np.concatenate(
        [f[at[:, k] | at[:, (k + 1) % 3]][:, [k, (k + 1) % 3]] for k in range(3)]
    )
    low, high = np.minimum(sides[:, 0], sides[:, 1]), np.maximum(sides[:, 0], sides[:, 1])
    edge_keys = np.sort(low * n + high)
    out: list[IntArray] = []
    for loop in holes:
        k = len(loop)
        position = np.arange(k)
        at_bad = position[bad[loop]]
        if k < 6 or not len(at_bad):
            out.append(loop)
            continue
        gap = np.abs(position[:, None] - at_bad[None, :])
        gap = np.minimum(gap, k - gap)  # (k, b) loop distance to each bad loop vertex
        far = gap >= 3
        far &= (gap.min(axis=1) >= 2)[:, None]  # not a bad vertex or beside one
        i, j = np.nonzero(far.T)  # i: index into at_bad, j: loop position
        if not len(i):
            out.append(loop)
            continue
        a, b = loop[at_bad[i]], loop[j]
        keys = np.minimum(a, b) * n + np.maximum(a, b)
        where = np.minimum(np.searchsorted(edge_keys, keys), max(len(edge_keys) - 1, 0))
        new = edge_keys[where] != keys if len(edge_keys) else np.ones(len(keys), dtype=bool)
        if not new.any():
            out.append(loop)
            continue
        distance = np.linalg.norm(v[a] - v[b], axis=1)
        distance[~new] = np.inf
        best = int(np.argmin(distance))
        first, last = sorted((int(at_bad[i[best]]), int(j[best])))
        out += [loop[first : last + 1], np.concatenate([loop[last:], loop[: first + 1]])]
    return tuple(out)


def check_disk(n_vertices: int, faces: IntArray, n_boundary: int) -> None:
    """Raise :class:`FlattenError` unless ``faces`` form a topological disk.

    A connected manifold mesh with one boundary loop of ``n_boundary`` edges has
    ``E = (3 F + n_boundary) / 2`` edges and is a disk exactly when its Euler
    characteristic ``V - E + F`` is 1 (a handle lowers it by 2).
    """
    used = int(np.count_nonzero(np.bincount(faces.ravel(), minlength=n_vertices)))
    euler = used - (3 * len(faces) + n_boundary) // 2 + len(faces)
    if used != n_vertices or euler != 1:
        raise FlattenError(
            f"the capped mesh is not a disk (Euler characteristic {euler}, expected 1; "
            f"{n_vertices - used} unused vertices): it has handles or isolated vertices"
        )
