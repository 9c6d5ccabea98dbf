"""Mesh cleaning + Unified Texture Map against PyMeshLab and MeshFix (issue #4, "Measure").

Generates ``--frames`` thesis-size synthetic raw frames (fixed seed) into a temporary
folder and runs, on one core, on the same frames:

* **fourdface**: :func:`fourdface.mesh.clean_frame` (clean) and
  :func:`fourdface.utm.make_utm` (flattening + UTM rendering), with the ``clean`` / ``utm``
  configuration of the ``thesis`` preset;
* **PyMeshLab**: the filter chain a MeshLab user would pick (see :func:`run_pymeshlab`),
  then MeshLab's single-chart harmonic parametrization and the texture transfer from the
  multi-view atlas to a 2048² map;
* **MeshFix** (``pymeshfix``): ``MeshFix(v, f).repair()`` on the position-welded mesh (it
  makes no uv).

Every output is counted with :func:`fourdface.mesh.count_topology` on a ``CaptureMesh`` of
its vertices and faces, so the counts are comparable. Times are CPU seconds of the process
(``time.process_time``), which a loaded machine inflates less than wall time; wall time is
printed too. Run from the repository root::

    python benchmarks/cleaning.py --frames 5

The script pins itself to CPU 0 and sets the BLAS/OpenMP/llvmpipe thread counts to 1
before numpy is imported. It needs ``pymeshlab`` and ``pymeshfix`` (benchmark-only, see
``benchmarks/README.md``).
"""

from __future__ import annotations

import os

for _var in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "LP_NUM_THREADS",  # Mesa llvmpipe rasterizer threads (the UTM rendering)
):
    os.environ.setdefault(_var, "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import argparse  # noqa: E402
import datetime  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from scipy.sparse import coo_matrix  # noqa: E402
from scipy.sparse.csgraph import connected_components  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from fourdface.config import load_config, synth_config  # noqa: E402
from fourdface.io.obj import read_obj  # noqa: E402
from fourdface.mesh import clean_frame, count_topology  # noqa: E402
from fourdface.mesh.capture import CaptureMesh  # noqa: E402
from fourdface.stages.synth import synth_frame  # noqa: E402
from fourdface.synth import chart, generate  # noqa: E402
from fourdface.synth.identity import identity_for  # noqa: E402
from fourdface.synth.plan import plan_manifest  # noqa: E402
from fourdface.utm import count_bad_triangles, make_utm, texel_density  # noqa: E402

MATCH_MM = 1e-4
"""An output vertex within this distance of a raw position is that (kept) vertex; MeshLab
stores positions as float32, so exact equality would miss its kept vertices."""

MESHLAB_MAX_HOLE = 20
"""``meshing_close_holes(maxholesize=...)`` in edges: closes the defect holes, keeps the
eyes, nostrils, mouth and outline (the smallest natural loop of the synthetic frames has
about 25 edges)."""

TOOLS = ("fourdface", "PyMeshLab", "MeshFix")


class Clock:
    """CPU and wall seconds since construction."""

    def __init__(self) -> None:
        self.cpu, self.wall = time.process_time(), time.perf_counter()

    def lap(self) -> tuple[float, float]:
        """``(cpu, wall)`` seconds since construction or the previous lap."""
        cpu, wall = time.process_time(), time.perf_counter()
        out = (cpu - self.cpu, wall - self.wall)
        self.cpu, self.wall = cpu, wall
        return out


# --------------------------------------------------------------------------- frames


def make_frames(root: Path, n: int, seed: int) -> list[Path]:
    """``n`` thesis-size raw frames spread over the first psych sequence, seed ``seed``."""
    config = load_config(preset="thesis")
    config["seed"] = seed
    seq = plan_manifest(synth_config(config)).select("psych")[0]
    identity = identity_for(seq.subject, config["seed"])
    track = generate.expression_track(
        synth_config(config), generate.sequence_scenario(synth_config(config), seq)
    )
    step = max(1, seq.n_frames // n)
    paths = []
    for i in range(n):
        k = (i * step) % seq.n_frames
        synth_frame(synth_config(config), seq, identity, track.at(k), k, root, root)
        paths.append(root / f"frame_{k:05d}.obj")
    return paths


class Reference:
    """The raw frame's distinct positions and their canonical chart coordinates."""

    def __init__(self, raw: CaptureMesh, canonical: np.ndarray) -> None:
        positions, first = np.unique(raw.vertices, axis=0, return_index=True)
        self.positions = positions
        self.in_face = chart.face_region(np.nan_to_num(canonical[first], nan=9.0))
        self.tree = cKDTree(positions)

    def match(self, vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per output vertex: raw position index (or -1 for a new vertex), in face region."""
        distance, index = self.tree.query(vertices)
        index = np.where(distance <= MATCH_MM, index, -1)
        return index, np.where(index >= 0, self.in_face[index], False)

    def measures(self, vertices: np.ndarray, faces: np.ndarray) -> dict[str, Any]:
        """Kept share, added vertices and the topology counts of an output mesh."""
        counts = count_topology(CaptureMesh(vertices=vertices, faces=faces))
        distinct = np.unique(vertices, axis=0)
        index, _ = self.match(distinct)
        return {
            "kept": len(np.unique(index[index >= 0])) / len(self.positions),
            "added": int(np.count_nonzero(index < 0)),
            "nm_edges": counts.non_manifold_edges,
            "nm_vertices": counts.non_manifold_vertices,
            "components": counts.components,
            "loops": counts.boundary_loops,
        }

    def face_region(self, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
        """``(f,) bool``: faces whose three corners are kept vertices in the face region."""
        _, inside = self.match(vertices)
        return inside[faces].all(axis=1)


# --------------------------------------------------------------------------- tools


def run_fourdface(obj: Path, ref: Reference, config: dict[str, Any]) -> dict[str, Any]:
    """fourdface cleaning, then flattening + UTM rendering."""
    mesh = read_obj(obj)
    atlas = mesh.texture
    clock = Clock()
    clean = config["clean"]
    cleaned = clean_frame(
        mesh,
        small_component_fraction=clean["small_component_fraction"],
        uv_perimeter_threshold_scale=clean["uv_perimeter_threshold_scale"],
        hole_filling=clean["hole_filling"],
        reject_self_intersecting_fills=clean["reject_self_intersecting_fills"],
    )
    clean_s = clock.lap()
    region = ref.face_region(cleaned.vertices, cleaned.faces)
    clock.lap()
    utm = make_utm(
        cleaned.vertices,
        cleaned.faces,
        cleaned.atlas_corner_uv,
        atlas,
        size=config["utm"]["size"],
        weights=config["utm"]["weights"],
        region=region,
    )
    utm_s = clock.lap()
    return {
        "clean_s": clean_s,
        "utm_s": utm_s,
        "ok": bool(cleaned.qc.get("converged", True)) and utm.flipped == 0,
        "flipped": utm.flipped + utm.degenerate,
        "density": utm.density.overall,
        "atlas_density": utm.atlas_density.overall,
        **ref.measures(cleaned.vertices, cleaned.faces),
    }


def boundary_loop_lengths(faces: np.ndarray) -> list[int]:
    """Edges of each boundary loop (vertex-connected groups of boundary edges), sorted."""
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    boundary = unique[count == 1]
    if not len(boundary):
        return []
    n = int(faces.max()) + 1
    graph = coo_matrix((np.ones(len(boundary)), (boundary[:, 0], boundary[:, 1])), (n, n))
    labels = connected_components(graph, directed=False)[1][boundary[:, 0]]
    return sorted(np.bincount(labels)[np.unique(labels)].tolist())


def run_pymeshlab(obj: Path, ref: Reference, config: dict[str, Any]) -> dict[str, Any]:
    """PyMeshLab repair filters, then harmonic parametrization + texture transfer.

    MeshLab's single-chart parametrizations (``compute_texcoord_parametrization_harmonic``
    and ``..._least_squares_conformal_maps``) need a topological disk: on a frame with
    eye/nostril/mouth holes they return NaN uv. So the UTM step closes every hole but the
    outline on a copy (the holes stay open in the repaired mesh that is counted), maps it
    harmonically onto the unit disk, rescales to ``[0, 1]²`` and renders the atlas into it
    with ``transfer_attributes_to_texture_per_vertex`` (closest-point texture transfer from
    the raw mesh). The per-wedge/trivial and Voronoi/iso parametrizations make many charts
    (an xatlas-like atlas, not a UTM) and are not used.
    """
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(obj))
    raw_id = ms.current_mesh_id()
    ms.generate_copy_of_current_mesh()
    fraction = config["clean"]["small_component_fraction"]
    clock = Clock()
    ms.meshing_remove_duplicate_vertices()
    ms.meshing_remove_duplicate_faces()
    ms.meshing_remove_null_faces()
    ms.meshing_repair_non_manifold_edges()
    ms.meshing_repair_non_manifold_vertices()
    ms.meshing_remove_connected_component_by_face_number(
        mincomponentsize=math.ceil(fraction * ms.current_mesh().face_number())
    )
    ms.meshing_remove_unreferenced_vertices()
    ms.meshing_close_holes(maxholesize=MESHLAB_MAX_HOLE)
    clean_s = clock.lap()
    repaired = ms.current_mesh()
    vertices, faces = repaired.vertex_matrix(), repaired.face_matrix()
    clock.lap()
    ms.generate_copy_of_current_mesh()
    loops = boundary_loop_lengths(ms.current_mesh().face_matrix())
    if len(loops) > 1:
        ms.set_selection_none()  # else only holes next to the last fill's faces are closed
        ms.meshing_close_holes(maxholesize=loops[-1] - 1, selfintersection=False)
        ms.meshing_remove_null_faces()  # zero-area fill triangles make the solve NaN
    ms.compute_texcoord_parametrization_harmonic()
    ms.compute_texcoord_by_function_per_vertex(u="(vtu+1)/2", v="(vtv+1)/2")
    ms.compute_texcoord_transfer_vertex_to_wedge()
    size = config["utm"]["size"]
    ms.transfer_attributes_to_texture_per_vertex(
        sourcemesh=raw_id,
        targetmesh=ms.current_mesh_id(),
        attributeenum="Texture Color",
        textw=size,
        texth=size,
        textname="utm_meshlab.png",
    )
    utm_s = clock.lap()
    uv = ms.current_mesh().vertex_tex_coord_matrix()  # same vertices as `repaired`
    flipped, degenerate = count_bad_triangles(uv, faces)
    flipped = min(flipped, len(faces) - flipped - degenerate)  # either orientation
    region = ref.face_region(vertices, faces)
    finite = bool(np.isfinite(uv).all())
    return {
        "clean_s": clean_s,
        "utm_s": utm_s,
        "ok": finite and flipped == 0 and degenerate == 0,
        "flipped": flipped + degenerate if finite else len(faces),
        "density": texel_density(vertices, faces, uv[faces], (size, size), region).overall,
        **ref.measures(vertices, faces),
    }


def run_meshfix(obj: Path, ref: Reference, config: dict[str, Any]) -> dict[str, Any]:
    """MeshFix on the position-welded raw mesh (seam duplicates merged first)."""
    import pymeshfix

    mesh = read_obj(obj, load_texture=False)
    clock = Clock()
    positions, inverse = np.unique(mesh.vertices, axis=0, return_inverse=True)
    fix = pymeshfix.MeshFix(positions, inverse.reshape(-1)[mesh.faces])
    fix.repair()
    clean_s = clock.lap()
    vertices, faces = np.asarray(fix.points, dtype=np.float64), np.asarray(fix.faces)
    return {
        "clean_s": clean_s,
        "utm_s": None,
        "ok": True,
        "flipped": None,
        "density": None,
        **ref.measures(vertices, faces.reshape(-1, 3)),
    }


RUNNERS: dict[str, Callable[[Path, Reference, dict[str, Any]], dict[str, Any]]] = {
    "fourdface": run_fourdface,
    "PyMeshLab": run_pymeshlab,
    "MeshFix": run_meshfix,
}


# --------------------------------------------------------------------------- report


def mean(rows: list[dict[str, Any]], key: str, part: int | None = None) -> float | None:
    """Mean of ``key`` over the rows that have it (element ``part`` of a pair)."""
    values = [r[key] if part is None else r[key][part] for r in rows if r.get(key) is not None]
    return float(np.mean(values)) if values else None


def fmt(value: float | None, spec: str) -> str:
    """``value`` formatted, or an en dash when it does not apply."""
    return "–" if value is None else format(value, spec)


def table(results: dict[str, list[dict[str, Any]]], failures: dict[str, int], n: int) -> str:
    """The Markdown table of means per frame."""
    base = results["fourdface"]
    base_total = (mean(base, "clean_s", 0) or 0.0) + (mean(base, "utm_s", 0) or 0.0)
    lines = [
        "| tool | clean s | UTM s | total s (wall) | × fourdface | kept | added v "
        "| NM edges | NM vertices | components | boundary loops | flipped uv "
        "| face-region texels/mm² (atlas) | failed |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for tool in TOOLS:
        rows = results[tool]
        if not rows:
            lines.append(f"| {tool} | " + " | ".join(["–"] * 12) + f" | {failures[tool]}/{n} |")
            continue
        clean, utm = mean(rows, "clean_s", 0) or 0.0, mean(rows, "utm_s", 0)
        wall = (mean(rows, "clean_s", 1) or 0.0) + (mean(rows, "utm_s", 1) or 0.0)
        total = clean + (utm or 0.0)
        density = fmt(mean(rows, "density"), ".1f")
        if mean(rows, "atlas_density") is not None:
            density += f" ({mean(rows, 'atlas_density'):.1f})"
        lines.append(
            f"| {tool} | {clean:.3f} | {fmt(utm, '.3f')} | {total:.3f} ({wall:.3f}) "
            f"| {total / base_total:.2f} | {100 * mean(rows, 'kept'):.2f} % "
            f"| {mean(rows, 'added'):.1f} | {mean(rows, 'nm_edges'):.1f} "
            f"| {mean(rows, 'nm_vertices'):.1f} | {mean(rows, 'components'):.1f} "
            f"| {mean(rows, 'loops'):.1f} | {fmt(mean(rows, 'flipped'), '.1f')} "
            f"| {density} | {failures[tool]}/{n} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=5, help="thesis-size frames to time")
    parser.add_argument("--seed", type=int, default=0, help="synthetic data seed")
    parser.add_argument("--tools", nargs="+", default=list(TOOLS), choices=TOOLS)
    args = parser.parse_args()
    config = load_config(preset="thesis")
    load_before = os.getloadavg()
    results: dict[str, list[dict[str, Any]]] = {tool: [] for tool in TOOLS}
    failures = dict.fromkeys(TOOLS, 0)
    with tempfile.TemporaryDirectory() as tmp:
        frames = make_frames(Path(tmp), args.frames, args.seed)
        for obj in frames:
            raw = read_obj(obj, load_texture=False)
            canonical = np.load(obj.with_suffix(".npz"))["canonical"]
            ref = Reference(raw, canonical)
            for tool in args.tools:
                try:
                    row = RUNNERS[tool](obj, ref, config)
                except Exception:  # a tool failing on a frame is a result, not a crash
                    failures[tool] += 1
                    print(f"{obj.name} {tool} FAILED:\n{traceback.format_exc(limit=2)}")
                    continue
                if not row.pop("ok"):
                    failures[tool] += 1
                results[tool].append(row)
                print(
                    f"{obj.name} {tool}: clean {row['clean_s'][0]:.3f} s, UTM "
                    f"{fmt(row['utm_s'] and row['utm_s'][0], '.3f')} s, "
                    + ", ".join(f"{k} {row[k]}" for k in ("kept", "added", "loops", "flipped")),
                    flush=True,
                )
    load_after = os.getloadavg()
    print()
    print(
        f"{datetime.date.today()}, {platform.node()}, {os.cpu_count()} CPUs, pinned to "
        f"{sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}, "
        f"load average {load_before[0]:.2f} before / {load_after[0]:.2f} after, "
        f"{args.frames} thesis frames, seed {args.seed}"
    )
    print()
    print(table({t: results[t] if t in args.tools else [] for t in TOOLS}, failures, args.frames))


if __name__ == "__main__":
    main()
