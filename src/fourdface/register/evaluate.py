"""Registration accuracy against the synthetic ground truth (thesis 5.7.2, made measurable).

The synthetic generator stores, for every raw vertex, its canonical chart coordinate
``st`` (:mod:`fourdface.synth.face`): the same ``st`` is the same material point of the
skin on every subject and in every expression. Cleaning never moves a vertex, so each
cleaned vertex takes the ``st`` of the raw vertex at its position. Then:

- each mask vertex has an ``st`` (through the reference frame it was cut from);
- in frame ``k`` that material point truly lies at ``X_k(st)``, interpolated linearly over
  the raw frame's vertices in the chart (a Delaunay triangulation of their ``st``);
- the *correspondence error* of a mask vertex is ``|registered_k - X_k(st)|`` (mm, and % of
  the frame's true IOD);
- the *surface distance* is measured both ways: registered vertices to the cleaned frame's
  surface (zero up to rounding after snapping), and the cleaned frame's face-region
  vertices (those whose ``st`` is within one mask edge of a mask vertex's ``st``) to the
  registered surface.

Mask vertices without an ``st`` (none, unless cleaning filled a hole there) are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import igl
import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.interpolate import LinearNDInterpolator
from scipy.spatial import cKDTree

from fourdface.io.landmarks import inter_ocular_distance

FloatArray = npt.NDArray[np.float64]
MATCH_TOLERANCE_MM = 1e-6


def canonical_of(
    vertices: npt.ArrayLike, raw_vertices: npt.ArrayLike, raw_canonical: npt.ArrayLike
) -> FloatArray:
    """``(n, 2)`` canonical ``st`` of cleaned ``vertices (n, 3)``: that of the raw vertex there.

    NaN for a vertex with no raw vertex at its position (a hole-filling vertex).
    """
    raw = np.asarray(raw_vertices, dtype=np.float64)
    st = np.asarray(raw_canonical, dtype=np.float64)
    distance, nearest = cKDTree(raw).query(np.asarray(vertices, dtype=np.float64))
    out = st[nearest].copy()
    out[distance > MATCH_TOLERANCE_MM] = np.nan
    return out


class ChartPositions:
    """``st -> (x, y, z)`` of one raw frame: linear over the Delaunay triangulation of its
    vertices' canonical coordinates (clothing and duplicates dropped)."""

    def __init__(self, raw_vertices: npt.ArrayLike, raw_canonical: npt.ArrayLike) -> None:
        st = np.asarray(raw_canonical, dtype=np.float64)
        xyz = np.asarray(raw_vertices, dtype=np.float64)
        good = np.isfinite(st).all(axis=1)
        st, index = np.unique(st[good], axis=0, return_index=True)
        self._interpolate = LinearNDInterpolator(st, xyz[good][index])

    def __call__(self, st: npt.ArrayLike) -> FloatArray:
        """``(n, 3)`` true positions (mm) of ``st (n, 2)``; NaN outside the frame's chart."""
        return np.asarray(self._interpolate(np.asarray(st, dtype=np.float64)), dtype=np.float64)


@dataclass(frozen=True)
class FrameErrors:
    """Accuracy of one registered frame (mm unless said)."""

    correspondence: FloatArray  # (n_mask,) NaN where unknown
    iod: float
    to_surface: FloatArray  # (n_mask,) registered -> cleaned frame surface
    from_surface: FloatArray  # (k,) cleaned face-region vertices -> registered surface

    def summary(self) -> dict[str, float]:
        """Mean / 95th percentile of each error, mm and % IOD."""
        c = self.correspondence[np.isfinite(self.correspondence)]
        return {
            "error_mm": float(c.mean()),
            "error_p95_mm": float(np.percentile(c, 95)),
            "error_pct_iod": float(100.0 * c.mean() / self.iod),
            "error_p95_pct_iod": float(100.0 * np.percentile(c, 95) / self.iod),
            "to_surface_mean_mm": float(self.to_surface.mean()),
            "to_surface_max_mm": float(self.to_surface.max()),
            "from_surface_mean_mm": float(self.from_surface.mean()),
            "from_surface_p95_mm": float(np.percentile(self.from_surface, 95)),
            "evaluated_vertices": int(c.size),
        }


def point_surface_distance(
    points: npt.ArrayLike, vertices: npt.ArrayLike, faces: npt.ArrayLike
) -> FloatArray:
    """``(n,)`` distances (mm) from ``points (n, 3)`` to a mesh surface (libigl AABB)."""
    sq, _, _ = igl.point_mesh_squared_distance(
        np.ascontiguousarray(points, dtype=np.float64),
        np.ascontiguousarray(vertices, dtype=np.float64),
        np.ascontiguousarray(faces, dtype=np.int64),
    )
    return np.sqrt(np.asarray(sq, dtype=np.float64))


def frame_errors(
    registered: npt.ArrayLike,
    mask_faces: npt.ArrayLike,
    mask_st: npt.ArrayLike,
    cleaned_vertices: npt.ArrayLike,
    cleaned_faces: npt.ArrayLike,
    raw_vertices: npt.ArrayLike,
    raw_canonical: npt.ArrayLike,
    true_landmarks: npt.ArrayLike,
) -> FrameErrors:
    """The errors of one registered frame against its ground truth (module notes).

    Parameters
    ----------
    registered
        ``(n_mask, 3)`` registered vertices, mm.
    mask_faces
        ``(m, 3)`` the mask's triangles.
    mask_st
        ``(n_mask, 2)`` canonical coordinate of each mask vertex (NaN: unknown).
    cleaned_vertices, cleaned_faces
        The cleaned frame the vertices were snapped to.
    raw_vertices, raw_canonical
        The raw frame it was cleaned from and its ``(n_v_lines, 2)`` truth.
    true_landmarks
        ``(28, 3)`` the frame's true landmarks (for the IOD), mm.
    """
    reg = np.asarray(registered, dtype=np.float64)
    mf = np.asarray(mask_faces, dtype=np.int64)
    mst = np.asarray(mask_st, dtype=np.float64)
    truth = ChartPositions(raw_vertices, raw_canonical)(mst)
    correspondence = np.linalg.norm(reg - truth, axis=1)
    cv = np.asarray(cleaned_vertices, dtype=np.float64)
    to_surface = point_surface_distance(reg, cv, cleaned_faces)
    cleaned_st = canonical_of(cv, raw_vertices, raw_canonical)
    known = np.isfinite(mst).all(axis=1)
    edges = np.concatenate([mf[:, [0, 1]], mf[:, [1, 2]], mf[:, [2, 0]]])
    edge_st = np.linalg.norm(mst[edges[:, 0]] - mst[edges[:, 1]], axis=1)
    reach = float(np.nanmedian(edge_st))
    near, _ = cKDTree(mst[known]).query(np.nan_to_num(cleaned_st, nan=1e9))
    inside = near <= reach
    from_surface = point_surface_distance(cv[inside], reg, mf)
    return FrameErrors(
        correspondence, float(inter_ocular_distance(true_landmarks)), to_surface, from_surface
    )


def summarise(table: pd.DataFrame, by: list[str] | None = None) -> pd.DataFrame:
    """Mean and 95th percentile over frames of every error column of :func:`frame_errors` rows."""
    columns = [c for c in table.columns if c.endswith(("_mm", "_pct_iod")) or c == "seconds"]
    groups = table.groupby(by) if by else [((), table)]
    rows = []
    for key, part in groups:
        row = dict(zip(by or [], key if isinstance(key, tuple) else (key,), strict=False))
        row["frames"] = len(part)
        for c in columns:
            row[f"{c}_mean"] = float(part[c].mean())
        rows.append(row)
    return pd.DataFrame(rows)
