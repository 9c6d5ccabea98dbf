"""The mesh defects of raw captures (thesis 4.1-4.4), injected at configurable rates.

:func:`inject_defects` takes a clean 3dMD-style frame (one edge- and vertex-manifold
component, as :func:`fourdface.synth.capture.capture_frame` makes before defects) and adds
a Poisson-distributed number of each kind of :class:`DefectRates`, mostly on the neck,
chest and ears and some on the face's edges (never on the central face), where the thesis
found them. The report counts what was injected; each kind changes the counts a cleaner
measures by exactly the following, because the defects are placed apart from each other
and from the mesh boundary (except the degenerate faces that need a boundary edge):

==========================  ==================================================================
kind                        construction and measured effect
==========================  ==================================================================
``small_components``        a copy of a 1-3 ring disk of chest skin, floating 4-15 mm in
                            front of it, tilted (clothing): +1 component
``isolated_vertices``       a ``v`` line near the skin that no face uses: +1 isolated vertex
``non_manifold_edges``      a fin: a triangle on an interior edge with a new vertex off the
                            surface: +1 edge with 3 faces (Fig. 4.10)
``non_manifold_vertices``   all triangles around a vertex deleted but two opposite wedges
                            (a bowtie): +1 non-manifold vertex (Fig. 4.11)
``duplicate_faces``         a second copy of a triangle (corners rotated): +1 duplicate face
``degenerate_faces``        half a triangle with a repeated vertex index, half a zero-area
                            triangle on a boundary edge with a new vertex at the edge's
                            midpoint: +1 degenerate face
``pinched_holes``           two vertices two edges apart with a single common neighbour
                            deleted: two holes touching at that neighbour, +1 non-manifold
                            vertex (Fig. 4.16)
``holes_with_faces``        a vertex and its triangles deleted, and an island of two new
                            triangles inside the hole attached to one rim vertex: +1
                            non-manifold vertex (Fig. 4.15 a)
==========================  ==================================================================

Counting conventions behind those effects: ``v`` lines with identical coordinates are one
vertex (welding the seam duplicates); a degenerate face has a repeated (welded) vertex
index or zero area; a duplicate face has the vertex set of an earlier face. Edges,
non-manifold vertices (a vertex whose faces form several fans, fans joined through shared
edges at the vertex) and components (joined through shared vertices) are counted over the
faces with three distinct vertices, duplicates set aside; an isolated vertex is a ``v``
line no face uses.

The 3dMD convention survives: every new ``v`` line gets its own ``vt`` (and ``vn``), taken
from the triangle it was made from, so it lies in that triangle's camera view of the atlas;
``face_texcoords`` and ``face_normals`` stay equal to ``faces``. ``v`` lines left unused by
deleted triangles are removed. Every new vertex gets a canonical chart coordinate: the
chart point of the skin it was made from (fin tips, island corners, midpoints and isolated
vertices stick out of or lie on that skin), and NaN for the clothing fragments, which are
not skin. New ``v`` lines and faces are interleaved at random among the old ones.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import numpy.typing as npt
from scipy import sparse

from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import triangle_cross, triangle_edges, vertex_adjacency


@dataclass(frozen=True)
class DefectRates:
    """Expected number of each defect per frame (the mean of a Poisson draw).

    The defaults give a handful of defects per frame, enough that every cleaning step of
    thesis 4.6 has work on most frames; set a rate to 0 to switch a kind off.

    Attributes
    ----------
    small_components
        Clothing fragments floating near the chest and shoulders (4.3.1).
    isolated_vertices
        ``v`` lines no face uses (4.3.1).
    non_manifold_edges
        Edges with three faces (4.3.2).
    non_manifold_vertices
        Bowties: two fans touching at one vertex (4.3.3).
    duplicate_faces
        Faces repeated with the same vertices.
    degenerate_faces
        Faces with a repeated vertex index or zero area.
    pinched_holes
        Two holes separated by one non-manifold vertex (4.4.3).
    holes_with_faces
        Holes with an island of faces attached to the rim by one vertex (4.4.2).
    """

    small_components: float = 1.5
    isolated_vertices: float = 3.0
    non_manifold_edges: float = 2.0
    non_manifold_vertices: float = 2.0
    duplicate_faces: float = 1.0
    degenerate_faces: float = 1.0
    pinched_holes: float = 0.7
    holes_with_faces: float = 0.7


DEFECT_KINDS: tuple[str, ...] = tuple(f.name for f in fields(DefectRates))
"""The defect kinds: the fields of :class:`DefectRates` and the keys of the report."""

_ATTEMPTS = 30
_FRAGMENT_RADIUS_MM = (8.0, 20.0)
_FRAGMENT_OFFSET_MM = (4.0, 15.0)
_FRAGMENT_TILT_DEG = 25.0
_FRAGMENT_RINGS = 3
_FIN_HEIGHT = (0.6, 1.5)
_ISOLATED_OFFSET_MM = (1.0, 8.0)
_ISLAND_BARYCENTRIC = np.array([[0.45, 0.45, 0.10], [0.45, 0.10, 0.45], [0.75, 0.125, 0.125]])
"""Island corners x, y, z in barycentric coordinates of a deleted (v, u0, u1) triangle."""


def inject_defects(
    mesh: CaptureMesh,
    canonical: npt.ArrayLike,
    rng: np.random.Generator,
    rates: DefectRates,
) -> tuple[CaptureMesh, npt.NDArray[np.float64], dict[str, int]]:
    """Add raw-capture defects to a clean 3dMD-style frame.

    Parameters
    ----------
    mesh
        A clean frame: one vertex- and edge-manifold component without isolated vertices,
        duplicate or degenerate faces, with one ``vt`` and one ``vn`` per ``v``.
    canonical
        ``(n, 2)``: chart coordinate ``st`` of every ``v`` line of ``mesh``.
    rng
        Random source of the counts and the places.
    rates
        Expected count of each kind per frame.

    Returns
    -------
    mesh
        The frame with defects (a new :class:`CaptureMesh`; the texture is shared).
    canonical
        ``(n', 2)``: chart coordinate of every ``v`` line of the new mesh (NaN for
        clothing fragments).
    report
        Number of defects of each kind in :data:`DEFECT_KINDS` actually injected: a kind
        gets fewer than drawn only when no place meets its conditions.

    Raises
    ------
    ValueError
        The mesh does not have one ``vt`` and one ``vn`` per ``v``, or ``canonical`` does
        not have one row per ``v`` line.
    """
    canonical = np.asarray(canonical, dtype=np.float64)
    _check_vertex_style(mesh, canonical)
    editor = _Editor(mesh, canonical)
    place = {
        "pinched_holes": editor.pinched_hole,
        "holes_with_faces": editor.hole_with_faces,
        "non_manifold_vertices": editor.bowtie,
        "non_manifold_edges": editor.fin,
        "degenerate_faces": editor.degenerate_face,
        "small_components": editor.fragment,
        "duplicate_faces": editor.duplicate_face,
        "isolated_vertices": editor.isolated_vertex,
    }
    wanted = {kind: int(rng.poisson(getattr(rates, kind))) for kind in DEFECT_KINDS}
    report = dict.fromkeys(DEFECT_KINDS, 0)
    for kind, make in place.items():
        for _ in range(wanted[kind]):
            report[kind] += bool(any(make(rng) for _ in range(_ATTEMPTS)))
    new_mesh, new_canonical = editor.build(rng)
    return new_mesh, new_canonical, report


def expected_counts(report: dict[str, int]) -> dict[str, int]:
    """What a cleaner measures on a frame with the defects of ``report`` (module table).

    Parameters
    ----------
    report
        The report of :func:`inject_defects` on a clean frame.

    Returns
    -------
    dict
        ``non_manifold_edges``, ``non_manifold_vertices``, ``components``,
        ``isolated_vertices``, ``duplicate_faces`` and ``degenerate_faces``, counted with
        the module's conventions.
    """
    return {
        "non_manifold_edges": report["non_manifold_edges"],
        "non_manifold_vertices": report["non_manifold_vertices"]
        + report["pinched_holes"]
        + report["holes_with_faces"],
        "components": 1 + report["small_components"],
        "isolated_vertices": report["isolated_vertices"],
        "duplicate_faces": report["duplicate_faces"],
        "degenerate_faces": report["degenerate_faces"],
    }


def region_weight(st: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(N,)`` relative chance of a defect at chart points ``st``.

    1 on the neck and chest (``t < -0.4``) and the ears (``|s| > 0.75``), 0.25 on the
    face's edges (``t > 0.75`` or ``|s| > 0.55``), 0 on the central face and at NaN.
    """
    s, t = st[:, 0], st[:, 1]
    periphery = (t < -0.4) | (np.abs(s) > 0.75)
    edge = (t > 0.75) | (np.abs(s) > 0.55)
    return np.where(periphery, 1.0, np.where(edge, 0.25, 0.0))


def _chest_weight(st: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``(N,)`` 1 on the chest and shoulders (``t < -0.5``), where clothing is, else 0."""
    return (st[:, 1] < -0.5).astype(np.float64)


def _check_vertex_style(mesh: CaptureMesh, canonical: npt.NDArray[np.float64]) -> None:
    """Raise ValueError unless the mesh is 3dMD style and ``canonical`` matches it."""
    n = len(mesh.vertices)
    for name, rows, corners in (
        ("texcoords", mesh.texcoords, mesh.face_texcoords),
        ("normals", mesh.normals, mesh.face_normals),
    ):
        if len(rows) != n or corners is None or not np.array_equal(corners, mesh.faces):
            raise ValueError(f"inject_defects needs one {name} row per v line, indexed like faces")
    if canonical.shape != (n, 2):
        raise ValueError(f"canonical must be ({n}, 2), one st per v line, got {canonical.shape}")


def _interleave(n_old: int, n_new: int, rng: np.random.Generator) -> npt.NDArray[np.int64]:
    """A permutation of ``n_old + n_new`` items putting the new ones at random places
    among the old ones, both in their own order."""
    keys = np.concatenate(
        [np.arange(n_old, dtype=np.float64), np.sort(rng.uniform(-0.5, n_old, n_new))]
    )
    return np.argsort(keys, kind="stable")


def _weld(
    vertices: npt.NDArray[np.float64],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """The distinct rows of ``vertices (n, 3)`` in lexicographic order, as
    ``np.unique(vertices, axis=0, return_index=True, return_inverse=True)`` numbers them.

    Returns
    -------
    first
        ``(n_w,)``: the first row of each distinct position, in lexicographic order.
    inverse
        ``(n,)``: the distinct position of each row.

    A stable :func:`numpy.lexsort` on the columns orders the rows as ``np.unique`` does
    (a stable sort of the rows compared column by column, for rows without NaN), several
    times faster than its sort of structured rows.
    """
    order = np.lexsort(vertices.T[::-1])
    ordered = vertices[order]
    starts = np.empty(len(order), dtype=bool)
    starts[:1] = True
    starts[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    inverse = np.empty(len(order), dtype=np.intp)
    inverse[order] = np.cumsum(starts) - 1
    return order[starts], inverse


class _Editor:
    """Pending defects of one mesh, placed in its welded topology.

    Each placement method tries one random place and returns whether it made the defect
    there. A defect changes the triangles around a set of welded vertices it *affects*;
    those must be unclaimed, and their one-ring is then claimed, so no two defects touch
    the same vertex's fans and the effects of the module table add up.
    """

    def __init__(self, mesh: CaptureMesh, canonical: npt.NDArray[np.float64]) -> None:
        self.mesh, self.canonical = mesh, canonical
        first, self.weld = _weld(mesh.vertices)
        self.position, self.st = mesh.vertices[first], canonical[first]
        self.faces = self.weld[mesh.faces]
        n_w, m = len(first), len(mesh.faces)
        rows = self.faces.ravel()
        self.star = sparse.csr_matrix(
            (np.ones(3 * m), (rows, np.repeat(np.arange(m), 3))), (n_w, m)
        )
        edges, side = triangle_edges(self.faces)
        self.boundary_edges = edges[np.bincount(side.ravel(), minlength=len(edges)) == 1]
        self.ring = vertex_adjacency(edges, n_w)
        self.depth = self._depth_from_boundary(3)
        self.weight = region_weight(self.st)
        self.chest = _chest_weight(self.st)
        self.claimed = np.zeros(n_w, dtype=bool)
        self.removed = np.zeros(m, dtype=bool)
        self.used_faces = np.zeros(m, dtype=bool)
        self.new_rows: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self.n_new = 0
        self.new_faces: list[tuple[int, int, int]] = []
        self.isolated: list[int] = []

    # --- topology -------------------------------------------------------------------

    def _depth_from_boundary(self, cap: int) -> npt.NDArray[np.int64]:
        """``(n_w,)`` rings from the nearest boundary vertex, at most ``cap``."""
        depth = np.full(self.ring.shape[0], cap, dtype=np.int64)
        level = np.zeros(self.ring.shape[0], dtype=bool)
        level[self.boundary_edges.ravel()] = True
        depth[level] = 0
        for k in range(1, cap):
            level = (self.ring @ level.astype(np.float64) > 0) & (depth > k)
            depth[level] = k
        return depth

    def neighbours(self, v: int) -> npt.NDArray[np.int64]:
        """Welded neighbours of welded vertex ``v``."""
        return self.ring.indices[self.ring.indptr[v] : self.ring.indptr[v + 1]]

    def faces_at(self, v: int) -> npt.NDArray[np.int64]:
        """Indices of the triangles using welded vertex ``v``."""
        return self.star.indices[self.star.indptr[v] : self.star.indptr[v + 1]]

    def fan(self, v: int) -> list[int]:
        """The triangles around interior vertex ``v`` in cyclic order."""
        following = {}
        for f in self.faces_at(v):
            k = int(np.flatnonzero(self.faces[f] == v)[0])
            following[self.faces[f, (k + 1) % 3]] = (int(f), self.faces[f, (k + 2) % 3])
        face, after = next(iter(following.values()))
        order = [face]
        while len(order) < len(following):
            face, after = following[after]
            order.append(face)
        return order

    def corner_lines(self, f: int, welded: tuple[int, ...]) -> list[int]:
        """The ``v`` lines triangle ``f`` uses for the given welded vertices."""
        return [int(self.mesh.faces[f][self.faces[f] == w][0]) for w in welded]

    # --- choosing places ------------------------------------------------------------

    def site(self, rng: np.random.Generator, min_depth: int, weight: np.ndarray) -> int | None:
        """A random unclaimed welded vertex at least ``min_depth`` rings from the boundary.

        Drawn in proportion to ``weight``, or uniformly where all eligible weights are 0.
        """
        eligible = (self.depth >= min_depth) & ~self.claimed
        if not eligible.any():
            return None
        p = np.where(eligible, weight, 0.0)
        p = p if p.sum() > 0 else eligible.astype(np.float64)
        return int(rng.choice(len(p), p=p / p.sum()))

    def claim(self, affected: npt.ArrayLike) -> bool:
        """Claim the one-ring of ``affected`` welded vertices unless one of them is taken."""
        affected = np.unique(np.asarray(affected, dtype=np.int64))
        if self.claimed[affected].any():
            return False
        self.claimed[affected] = True
        self.claimed[_stored_columns(self.ring, affected)] = True
        return True

    def free_face(self, rng: np.random.Generator) -> int | None:
        """A random original triangle still present and not yet copied or degenerated."""
        free = ~self.removed & ~self.used_faces
        p = np.where(free, self.weight[self.faces].mean(axis=1), 0.0)
        p = p if p.sum() > 0 else free.astype(np.float64)
        if not p.any():
            return None
        face = int(rng.choice(len(p), p=p / p.sum()))
        self.used_faces[face] = True
        return face

    # --- new geometry ---------------------------------------------------------------

    def add_lines(
        self, xyz: np.ndarray, uv: np.ndarray, st: np.ndarray, normal: np.ndarray
    ) -> npt.NDArray[np.int64]:
        """Append ``v`` lines (rows of ``(k, 3)``, ``(k, 2)``, ``(k, 2)``, ``(k, 3)``)."""
        xyz, uv, st, normal = (
            np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in (xyz, uv, st, normal)
        )
        first = len(self.mesh.vertices) + self.n_new
        self.new_rows.append((xyz, uv, st, normal))
        self.n_new += len(xyz)
        return np.arange(first, first + len(xyz))

    def combine(self, lines: list[int], weights: np.ndarray) -> tuple[np.ndarray, ...]:
        """xyz, uv, st and unit normal of barycentric combinations ``weights (k, 3)``."""
        mesh = self.mesh
        xyz = weights @ mesh.vertices[lines]
        uv = weights @ mesh.texcoords[lines]
        st = weights @ self.canonical[lines]
        normal = np.tile(self.face_normal(lines), (len(weights), 1))
        return xyz, uv, st, normal

    def face_normal(self, lines: list[int]) -> npt.NDArray[np.float64]:
        """``(3,)`` unit normal of the triangle with these ``v`` lines."""
        normal = triangle_cross(self.mesh.vertices[lines][None])[0]
        return normal / np.linalg.norm(normal)

    # --- the defects ----------------------------------------------------------------

    def pinched_hole(self, rng: np.random.Generator) -> bool:
        """Delete vertices a, b two rings apart with one common neighbour (Fig. 4.16)."""
        a = self.site(rng, 2, self.weight)
        if a is None:
            return False
        ring_a = self.neighbours(a)
        second = np.setdiff1d(_stored_columns(self.ring, ring_a), np.r_[ring_a, a])
        candidates = [
            b
            for b in second
            if self.depth[b] >= 2 and np.intersect1d(self.neighbours(b), ring_a).size == 1
        ]
        if not candidates:
            return False
        b = int(candidates[rng.integers(len(candidates))])
        if not self.claim(np.r_[a, b, ring_a, self.neighbours(b)]):
            return False
        self.removed[self.faces_at(a)] = True
        self.removed[self.faces_at(b)] = True
        return True

    def hole_with_faces(self, rng: np.random.Generator) -> bool:
        """Delete a vertex's triangles; attach a two-triangle island to one rim vertex."""
        v = self.site(rng, 2, self.weight)
        if v is None or not self.claim(np.r_[v, self.neighbours(v)]):
            return False
        f = int(self.faces_at(v)[0])
        k = int(np.flatnonzero(self.faces[f] == v)[0])
        lines = [int(self.mesh.faces[f, (k + j) % 3]) for j in range(3)]
        x, y, z = self.add_lines(*self.combine(lines, _ISLAND_BARYCENTRIC))
        self.removed[self.faces_at(v)] = True
        self.new_faces += [(lines[1], y, x), (x, y, z)]
        return True

    def bowtie(self, rng: np.random.Generator) -> bool:
        """Delete a vertex's triangles except two opposite wedges (Fig. 4.11)."""
        v = self.site(rng, 2, self.weight)
        if v is None or len(self.faces_at(v)) < 6:
            return False
        if not self.claim(np.r_[v, self.neighbours(v)]):
            return False
        fan = self.fan(v)
        start = int(rng.integers(len(fan)))
        fan = fan[start:] + fan[:start]
        self.removed[[f for i, f in enumerate(fan) if i not in (0, len(fan) // 2)]] = True
        return True

    def fin(self, rng: np.random.Generator) -> bool:
        """A triangle on an interior edge with a new vertex off the surface (Fig. 4.10).

        The tip stands above the edge's midpoint; its ``vt`` lies just beyond the edge in
        the atlas, away from the triangle the fin was made from.
        """
        v = self.site(rng, 1, self.weight)
        if v is None:
            return False
        ring = self.neighbours(v)
        u = int(ring[rng.integers(len(ring))])
        if not self.claim([v, u]):
            return False
        f = int(np.intersect1d(self.faces_at(v), self.faces_at(u))[0])
        a, b = self.corner_lines(f, (v, u))
        (c,) = (int(i) for i in self.mesh.faces[f] if i not in (a, b))
        middle, _, st, normal = self.combine([a, b, c], np.array([[0.5, 0.5, 0.0]]))
        _, uv, _, _ = self.combine([a, b, c], np.array([[0.75, 0.75, -0.5]]))
        height = rng.uniform(*_FIN_HEIGHT) * np.linalg.norm(self.position[v] - self.position[u])
        (tip,) = self.add_lines(middle + height * normal, uv, st, normal)
        self.new_faces.append((b, a, int(tip)))
        return True

    def degenerate_face(self, rng: np.random.Generator) -> bool:
        """A triangle with a repeated index, or of zero area on a boundary edge."""
        if rng.random() < 0.5:
            f = self.free_face(rng)
            if f is None:
                return False
            a, b, _ = (int(i) for i in self.mesh.faces[f])
            self.new_faces.append((a, b, b))
            return True
        edges = self.boundary_edges
        p = self.weight[edges].mean(axis=1)
        p = p if p.sum() > 0 else np.ones(len(edges))
        u, w = (int(i) for i in edges[rng.choice(len(edges), p=p / p.sum())])
        if not self.claim([u, w]):
            return False
        f = int(np.intersect1d(self.faces_at(u), self.faces_at(w))[0])
        a, b = self.corner_lines(f, (u, w))
        (c,) = (int(i) for i in self.mesh.faces[f] if i not in (a, b))
        (middle,) = self.add_lines(*self.combine([a, b, c], np.array([[0.5, 0.5, 0.0]])))
        self.new_faces.append((b, a, int(middle)))
        return True

    def fragment(self, rng: np.random.Generator) -> bool:
        """A tilted copy of a disk of chest skin floating in front of it (clothing)."""
        v = self.site(rng, 2, self.chest)
        if v is None:
            return False
        region = self.disk_around(v, rng.uniform(*_FRAGMENT_RADIUS_MM))
        lines, corner = np.unique(self.mesh.faces[region], return_inverse=True)
        xyz = self.mesh.vertices[lines]
        centre = xyz.mean(axis=0)
        normal = self.mesh.normals[lines].mean(axis=0)
        normal /= np.linalg.norm(normal)
        tilt = _rotation(rng.normal(size=3), np.deg2rad(rng.uniform(-1, 1) * _FRAGMENT_TILT_DEG))
        moved = centre + (xyz - centre) @ tilt.T + rng.uniform(*_FRAGMENT_OFFSET_MM) * normal
        new = self.add_lines(
            moved,
            self.mesh.texcoords[lines],
            np.full((len(lines), 2), np.nan),
            self.mesh.normals[lines] @ tilt.T,
        )
        self.new_faces += [tuple(int(i) for i in row) for row in new[corner.reshape(-1, 3)]]
        return True

    def disk_around(self, v: int, radius: float) -> npt.NDArray[np.int64]:
        """Triangles of the smallest ring neighbourhood of ``v`` reaching ``radius`` mm
        (at most :data:`_FRAGMENT_RINGS` rings) that is still a topological disk."""
        region = self.faces_at(v)
        for _ in range(_FRAGMENT_RINGS - 1):
            vertices = np.unique(self.faces[region])
            if np.linalg.norm(self.position[vertices] - self.position[v], axis=1).max() >= radius:
                break
            grown = np.unique(_stored_columns(self.star, vertices))
            if not _is_disk(self.faces[grown]):
                break
            region = grown
        return region

    def duplicate_face(self, rng: np.random.Generator) -> bool:
        """A second copy of a triangle, its corners rotated."""
        f = self.free_face(rng)
        if f is None:
            return False
        a, b, c = (int(i) for i in self.mesh.faces[f])
        self.new_faces.append((b, c, a))
        return True

    def isolated_vertex(self, rng: np.random.Generator) -> bool:
        """A ``v`` line floating 1-8 mm in front of a random point of the skin."""
        p = self.weight[self.faces].mean(axis=1)
        p = p if p.sum() > 0 else np.ones(len(p))
        f = int(rng.choice(len(p), p=p / p.sum()))
        lines = [int(i) for i in self.mesh.faces[f]]
        xyz, uv, st, normal = self.combine(lines, rng.dirichlet(np.ones(3))[None, :])
        xyz = xyz + rng.uniform(*_ISOLATED_OFFSET_MM) * normal
        self.isolated += self.add_lines(xyz, uv, st, normal).tolist()
        return True

    # --- the result -----------------------------------------------------------------

    def build(self, rng: np.random.Generator) -> tuple[CaptureMesh, npt.NDArray[np.float64]]:
        """The edited mesh and canonical coordinates, unused ``v`` lines dropped."""
        mesh = self.mesh
        n_old = len(mesh.vertices)
        xyz, uv, st, normal = (
            np.concatenate([base, *(rows[k] for rows in self.new_rows)])
            for k, base in enumerate((mesh.vertices, mesh.texcoords, self.canonical, mesh.normals))
        )
        old_faces = mesh.faces[~self.removed]
        new_faces = np.array(self.new_faces, dtype=np.int64).reshape(-1, 3)
        faces = np.concatenate([old_faces, new_faces])
        faces = faces[_interleave(len(old_faces), len(new_faces), rng)]
        used = np.zeros(len(xyz), dtype=bool)
        used[faces.ravel()] = True
        used[self.isolated] = True
        old_lines = np.flatnonzero(used[:n_old])
        new_lines = n_old + np.flatnonzero(used[n_old:])
        lines = np.concatenate([old_lines, new_lines])
        lines = lines[_interleave(len(old_lines), len(new_lines), rng)]
        remap = np.full(len(xyz), -1, dtype=np.int64)
        remap[lines] = np.arange(len(lines))
        faces = remap[faces]
        edited = CaptureMesh(
            vertices=xyz[lines],
            faces=faces,
            texcoords=uv[lines],
            face_texcoords=faces.copy(),
            normals=normal[lines],
            face_normals=faces.copy(),
            material=mesh.material,
            material_properties=dict(mesh.material_properties),
            texture_path=mesh.texture_path,
            texture=mesh.texture,
        )
        return edited, st[lines]


def _stored_columns(matrix: sparse.csr_matrix, rows: npt.ArrayLike) -> npt.NDArray[np.int32]:
    """The column indices stored in ``rows`` of a CSR matrix, row after row: what
    ``matrix[rows].indices`` holds, without building that sub-matrix (scipy's row
    indexing costs far more than the few rows copied here)."""
    indptr, indices = matrix.indptr, matrix.indices
    return np.concatenate(
        [indices[indptr[r] : indptr[r + 1]] for r in np.asarray(rows).ravel().tolist()]
        + [indices[:0]]
    )


def _is_disk(faces: npt.NDArray[np.int64]) -> bool:
    """Whether triangles (connected, welded indices) form a topological disk:
    Euler characteristic 1, no edge with more than two triangles, no bowtie."""
    edges, side = triangle_edges(faces)
    count = np.bincount(side.ravel(), minlength=len(edges))
    if (count > 2).any():
        return False
    boundary = np.bincount(edges[count == 1].ravel())
    n_vertices = np.unique(faces).size
    return n_vertices - len(edges) + len(faces) == 1 and bool((boundary <= 2).all())


def _rotation(axis: npt.NDArray[np.float64], angle: float) -> npt.NDArray[np.float64]:
    """``(3, 3)`` rotation by ``angle`` radians about ``axis`` (Rodrigues)."""
    k = axis / np.linalg.norm(axis)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross
