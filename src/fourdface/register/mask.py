"""The registration mask (thesis 5.6.1, 7.2): the reference mesh every frame is registered to.

The thesis cut the face out of one cleaned frame of subject A by hand in Blender. Here the
cut is automatic and reproducible, from the reference frame's 28 annotated landmarks:

1. *Face frame*: x from the right to the left outer eye corner, y up (from the chin
   towards the eyes, made orthogonal to x), z = x cross y (out of the face).
2. *Landmark region*: the vertices whose (x, y) projection lies inside the convex hull of
   the landmarks' projections and that face the camera side (z component of the vertex
   normal > 0), reduced to the edge-connected component holding the vertex nearest the
   nose tip.
3. *Margin*: every vertex within geodesic distance ``margin = mask_margin_iod * IOD`` of
   that region (Dijkstra over the mesh edges, edge lengths in mm). Below the chin only
   half the margin is kept (measured along -y in the face frame from the chin landmark),
   so the neck stays out; the hairline, the ears and the chest are far more than the margin
   from the landmarks along the surface and stay out too.
4. *Clean-up*: the faces whose three corners are kept, reduced to their largest
   edge-connected component; faces that make a vertex non-manifold (a bow tie) or that
   hang on by one edge are peeled off until the cut is one manifold component with one
   outline (the reference frame's own eye and mouth openings stay as holes).

The mask keeps its own uv, the flattening of :func:`fourdface.utm.flatten.parameterize`
(square outline, face upright): that uv is the layout of every registered texture map.
Its 28 landmarks are the annotated points snapped onto the mask's surface.

A hand-made mask OBJ (one uv per vertex, or none: then it is flattened here) can be used
instead (:func:`fourdface.io.mask.mask_from_obj`), with its own landmark file or
with the reference annotation snapped onto it; :func:`mask_from_mesh` is its array part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from matplotlib.path import Path as PolygonPath
from scipy.sparse import csgraph
from scipy.spatial import ConvexHull

from fourdface.errors import FourDFaceError
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    check_landmark_array,
    inter_ocular_distance,
)
from fourdface.mesh.geometry import (
    edge_length_graph,
    face_components,
    triangle_edges,
    vertex_normals,
)
from fourdface.mesh.surface import closest_surface_points
from fourdface.utm.flatten import parameterize

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_INDEX = {name: i for i, name in enumerate(LANDMARK_NAMES)}
CHIN_MARGIN_SHARE = 0.5
"""Share of the margin kept below the chin landmark (the neck stays out)."""


class MaskError(FourDFaceError):
    """The registration mask cannot be built from the reference frame (say which)."""


@dataclass(frozen=True)
class RegistrationMask:
    """The reference mesh of the registration.

    Attributes
    ----------
    vertices
        ``(n, 3) float64`` positions, mm.
    faces
        ``(m, 3) int64`` triangles (one manifold, edge-connected component).
    uv
        ``(n, 2) float64`` per-vertex uv in ``[0, 1]^2`` (v up): the layout of every
        registered texture map.
    landmarks
        ``(28, 3) float64`` the 28 landmarks on the mask's surface, scheme order, mm.
    source_vertices
        ``(n,) int64`` index of each mask vertex in the reference frame it was cut from,
        or None for a hand-made mask.
    """

    vertices: FloatArray
    faces: IntArray
    uv: FloatArray
    landmarks: FloatArray
    source_vertices: IntArray | None = None

    def __len__(self) -> int:
        return len(self.vertices)


def face_axes(landmarks: npt.ArrayLike) -> FloatArray:
    """``(3, 3)`` rows x (subject's right to left), y (up), z (out of the face) of a face.

    Parameters
    ----------
    landmarks
        ``(28, 3)`` landmarks, mm.
    """
    p = np.asarray(landmarks, dtype=np.float64)
    x = p[_INDEX["eye_l_outer"]] - p[_INDEX["eye_r_outer"]]
    x /= np.linalg.norm(x)
    eyes = p[[_INDEX[n] for n in LANDMARK_NAMES if n.startswith("eye_")]].mean(axis=0)
    up = eyes - p[_INDEX["chin"]]
    y = up - (up @ x) * x
    y /= np.linalg.norm(y)
    return np.stack([x, y, np.cross(x, y)])


def landmark_region(vertices: FloatArray, faces: IntArray, landmarks: FloatArray) -> IntArray:
    """Indices of the vertices inside the landmarks' hull (step 2 of the module notes)."""
    axes = face_axes(landmarks)
    centre = landmarks.mean(axis=0)
    flat = (vertices - centre) @ axes[:2].T
    hull_points = (landmarks - centre) @ axes[:2].T
    hull = hull_points[ConvexHull(hull_points).vertices]
    inside = PolygonPath(hull).contains_points(flat)
    inside &= vertex_normals(vertices, faces) @ axes[2] > 0.0
    nose = int(np.argmin(np.linalg.norm(vertices - landmarks[_INDEX["nose_tip"]], axis=1)))
    inside[nose] = True
    graph = edge_length_graph(vertices, faces)
    keep = np.flatnonzero(inside)
    _, labels = csgraph.connected_components(graph[keep][:, keep], directed=False)
    return keep[labels == labels[np.searchsorted(keep, nose)]]


def _largest(faces: IntArray, n: int) -> IntArray:
    if len(faces) == 0:
        return faces
    labels = face_components(faces, n)
    return faces[labels == np.bincount(labels).argmax()]


def _edge_counts(faces: IntArray, n: int) -> tuple[IntArray, IntArray]:
    """Per face: its number of boundary edges; per vertex: its number of boundary edges."""
    edges, side = triangle_edges(faces)
    count = np.bincount(side.ravel(), minlength=len(edges))
    per_face = (count[side] == 1).sum(axis=1)
    per_vertex = np.bincount(edges[count == 1].ravel(), minlength=n)
    return per_face, per_vertex


def manifold_disk(faces: IntArray, n: int, *, max_rounds: int = 100) -> IntArray:
    """Peel bow ties and one-edge flaps off a face set until it is one manifold component.

    Parameters
    ----------
    faces
        ``(m, 3)`` triangles of a manifold mesh's subset (every edge in at most 2 faces).
    n
        Number of vertices the indices refer to.

    Returns
    -------
    numpy.ndarray
        The kept faces, ``(m', 3)``.
    """
    faces = _largest(np.asarray(faces, dtype=np.int64), n)
    for _ in range(max_rounds):
        per_face, per_vertex = _edge_counts(faces, n)
        bowtie = per_vertex > 2  # a vertex on more than one stretch of the outline
        drop = (per_face >= 2) | (bowtie[faces].any(axis=1) & (per_face >= 1))
        if not drop.any():
            return faces
        faces = _largest(faces[~drop], n)
    raise MaskError(f"the cut did not become manifold in {max_rounds} rounds")


def auto_mask(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    landmarks: npt.ArrayLike,
    margin_iod: float,
) -> RegistrationMask:
    """Cut the registration mask out of an annotated reference frame (module notes).

    Parameters
    ----------
    vertices
        ``(V, 3)`` positions of the cleaned reference frame, mm.
    faces
        ``(F, 3)`` its triangles.
    landmarks
        ``(28, 3)`` its annotated landmarks, mm.
    margin_iod
        Geodesic margin round the landmark region, as a share of the IOD.

    Returns
    -------
    RegistrationMask

    Raises
    ------
    MaskError
        The cut is empty or cannot be flattened without flips.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    lm = check_landmark_array(landmarks, "reference landmarks")
    margin = float(margin_iod) * float(inter_ocular_distance(lm))
    seeds = landmark_region(v, f, lm)
    distance = csgraph.dijkstra(edge_length_graph(v, f), indices=seeds, min_only=True, limit=margin)
    keep = np.isfinite(distance)
    axes = face_axes(lm)
    below_chin = (lm[_INDEX["chin"]] - v) @ axes[1]
    keep &= below_chin <= CHIN_MARGIN_SHARE * margin
    kept_faces = manifold_disk(f[keep[f].all(axis=1)], len(v))
    if len(kept_faces) == 0:
        raise MaskError("no face of the reference frame lies within the landmarks' margin")
    used = np.unique(kept_faces)
    new_index = np.full(len(v), -1, dtype=np.int64)
    new_index[used] = np.arange(len(used))
    return mask_from_mesh(v[used], new_index[kept_faces], lm, used)


def mask_from_mesh(
    vertices: FloatArray,
    faces: IntArray,
    landmarks: FloatArray,
    source: IntArray | None = None,
    uv: FloatArray | None = None,
) -> RegistrationMask:
    """The mask of a cut mesh: flattened (unless ``uv`` is given), the landmarks snapped on.

    Parameters
    ----------
    vertices, faces
        ``(n, 3)`` mm and ``(m, 3)``: the cut (one manifold component, one outline).
    landmarks
        ``(28, 3)`` landmarks near its surface, mm.
    source
        ``(n,)`` index of each vertex in the reference frame, or None (a hand-made mask).
    uv
        ``(n, 2)`` per-vertex uv to keep, or None (flattened here).

    Raises
    ------
    MaskError
        The flattening has flipped or degenerate triangles.
    """
    if uv is None:
        flat = parameterize(vertices, faces, up=face_axes(landmarks)[1])
        if flat.flipped or flat.degenerate:
            raise MaskError(
                f"the mask's flattening has {flat.flipped} flipped and {flat.degenerate} "
                "degenerate triangles"
            )
        uv = flat.uv
    snapped, _ = closest_surface_points(landmarks, vertices, faces)
    return RegistrationMask(vertices, faces, uv, snapped.xyz(vertices, faces), source)
