"""Robustness corpus of cleaning + flattening (issue #22): every defect kind, everywhere.

Each *case* is one host mesh with defects of one kind of thesis 4.1-4.4 (or all kinds at
once) injected at random places, rates and seeds by the synthetic generator's own
placement code (:mod:`fourdface.synth.defects`, its planted effects unchanged), with the
placement weight replaced by one of three:

* ``random``: every vertex equally (the central face included);
* ``holes``: vertices within a few rings of the host's own holes (eyes, mouth, nostrils,
  the scan's gaps; every boundary loop but the outline);
* ``seams``: vertices within a few rings of a texture seam (a position with several
  ``v`` lines).

Hosts:

* ``meshmonk``: the real MeshMonk demo scan (``../shared/data/meshmonk/DemoFace_10K.obj``,
  10,000 vertices, 18,324 faces, with its own 21 non-manifold vertices, 15 boundary loops
  and 4 face components), re-exported as a 3dMD frame would be: three camera views
  (left, centre, right), each face textured from the view facing it best (smoothed), one
  ``v`` line per (vertex, view) pair in use (seam duplicates) and a 1024² three-view atlas;
* ``meshmonk4``: the same scan subdivided once (midpoints, 4 faces per face: about
  40,000 positions, 73,000 faces), the size of a thesis frame, re-exported the same way;
* ``synthetic``: thesis-size synthetic frames (``thesis`` preset, 30,000 vertices, 2048²
  atlas) captured *without* defects, one per seed, defects then injected per case;
* ``scan30k`` (issue #36): the scan subdivided twice (median edge 1.38, the real scans'
  resolution) and cut to the 60,000 faces nearest the nose tip (about 30,000 positions:
  a thesis-size real face), re-exported the same way; its kinds are ``scan_x1``,
  ``scan_x2`` and ``scan_x4``: the defects of a real scan that took a minute to clean
  (:data:`SCAN_RATES`: fins, bowties, small displaced components, duplicate, degenerate
  faces and isolated vertices) times 1, 2 or 4; ``scan_x1_tail`` and ``scan_x4_tail`` add
  a stray point as the last ``v`` line (the case that took 40 s before issue #36's fix).

Every case is cleaned with :func:`fourdface.mesh.clean_frame` and flattened + rendered with
:func:`fourdface.utm.make_utm` (``clean`` and ``utm`` sections of the ``thesis`` preset) on
one core; PyMeshLab's repair-only chain (the one of ``benchmarks/cleaning.py``, no hole
closing beyond 20 edges, no UTM) runs on the same mesh as a peer when ``pymeshlab`` is
installed. A case *fails* when cleaning or flattening raises, cleaning does not converge,
the cleaned mesh has a non-manifold edge or vertex or more than one component, or the map
has a flipped or degenerate uv triangle. Run from the repository root::

    python benchmarks/cleaning_corpus.py [--seeds 5] [--hosts meshmonk meshmonk4 synthetic]

It prints one line per case and Markdown tables per host and kind and per host and
placement. ``--repeats 3`` times every case (ours, and PyMeshLab's repair chain alone and
followed by its harmonic parametrization) that many times, keeps the medians and prints
the issue #36 table. ``--hashes FILE`` writes a hash of every cleaned mesh, of its UTM (uv
and image) and of the UTM image alone, to compare two versions of the code byte for byte;
``--utm-dir DIR`` saves every map's uv and image (``.npz``), to measure how far two
versions' maps differ; ``--no-utm`` times cleaning only.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import hashlib
import json
import os
import platform
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import sparse

from fourdface.config import synth_config
from fourdface.io.obj import read_obj
from fourdface.mesh import clean_frame, count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.synth.defects import DEFECT_KINDS, DefectRates, _Editor

MESHMONK = Path(__file__).resolve().parents[2] / "shared/data/meshmonk/DemoFace_10K.obj"
HOSTS = ("meshmonk", "meshmonk4", "synthetic", "scan30k")
PLACEMENTS = ("random", "holes", "seams")
KINDS = (*DEFECT_KINDS, "all")
SCAN_RATES = {
    "non_manifold_edges": 25.0,
    "non_manifold_vertices": 20.0,
    "small_components": 8.0,
    "duplicate_faces": 10.0,
    "degenerate_faces": 10.0,
    "isolated_vertices": 10.0,
}
"""Expected defects of the ``scan_x1`` kind: those of the real scan of issue #36."""
SCAN_KINDS = ("scan_x1", "scan_x2", "scan_x4", "scan_x1_tail", "scan_x4_tail")
"""The ``scan30k`` host's kinds: :data:`SCAN_RATES` times 1, 2 and 4; ``_tail``: with a
stray point (an isolated vertex) as the file's last ``v`` line, as a scanner writes the
points it could not mesh after the surface. Deleting the vertex of the last line changed
the keys of the protected boundary edges before issue #36's fix, so every repair near
the outline tried to fill it (tens of seconds)."""
STRAY_POINT_MM = 5.0
"""How far in front of a vertex (along its normal) the stray last ``v`` line lies."""
SCAN_FACES = 60_000
"""Faces of the ``scan30k`` host: those nearest the nose tip."""
RINGS = 4
"""Rings around a hole or seam vertex that count as next to it."""
VIEW_YAW_DEG = (-60.0, 0.0, 60.0)
ATLAS_SIZE = 1024
RATE = (1.0, 8.0)
"""Range of the expected count of the one kind a case injects (uniform draw)."""
ALL_SCALE = (0.5, 4.0)
"""Range of the factor on the generator's default rates of a case with every kind."""


# --------------------------------------------------------------------------- hosts


@dataclass
class Host:
    """A clean 3dMD-style frame to inject defects into."""

    name: str
    mesh: CaptureMesh
    canonical: np.ndarray


def _face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    c = vertices[faces]
    n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _face_adjacency(faces: np.ndarray) -> sparse.csr_matrix:
    """Faces sharing an edge."""
    m = len(faces)
    sides = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1)
    key = sides[:, 0] * (faces.max() + 1) + sides[:, 1]
    owner = np.tile(np.arange(m), 3)
    order = np.argsort(key, kind="stable")
    same = key[order][1:] == key[order][:-1]
    a, b = owner[order][:-1][same], owner[order][1:][same]
    return sparse.coo_matrix((np.ones(2 * len(a)), (np.r_[a, b], np.r_[b, a])), (m, m)).tocsr()


def reexport_3dmd(
    vertices: np.ndarray, faces: np.ndarray, name: str, rng: np.random.Generator
) -> Host:
    """A mesh as a three-view 3dMD frame: seam duplicates, per-view atlas uv, an atlas."""
    normals = _face_normals(vertices, faces)
    front = normals.sum(axis=0)
    up = np.array([0.0, 1.0, 0.0])
    front = front - np.dot(front, up) * up
    front /= np.linalg.norm(front)
    right = np.cross(up, front)
    yaw = np.deg2rad(VIEW_YAW_DEG)
    directions = np.stack([np.cos(a) * front + np.sin(a) * right for a in yaw])
    score = normals @ directions.T
    labels = np.argmax(score, axis=1)
    adjacency = _face_adjacency(faces)
    degree = np.maximum(np.asarray(adjacency.sum(axis=1)), 1.0)
    for _ in range(4):  # remove speckle: contiguous patches per view
        onehot = np.eye(len(yaw))[labels]
        labels = np.argmax(score + 0.8 * (adjacency @ onehot) / degree, axis=1)
    n = len(vertices)
    order = np.argsort(labels, kind="stable")
    faces, labels = faces[order], labels[order]
    keys, inverse = np.unique(labels[:, None] * n + faces, return_inverse=True)
    view, vertex = keys // n, keys % n
    lines = inverse.reshape(-1, 3)
    uv = np.empty((len(keys), 2))
    for k, direction in enumerate(directions):
        mine = view == k
        side = np.cross(up, direction)
        p = vertices[vertex[mine]]
        xy = np.stack([p @ side, p @ up], axis=1)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        unit = (xy - lo) / np.maximum(hi - lo, 1e-9)
        uv[mine, 0] = (k + 0.05 + 0.9 * unit[:, 0]) / len(yaw)
        uv[mine, 1] = 0.1 + 0.8 * unit[:, 1]
    y, x = np.mgrid[0:ATLAS_SIZE, 0:ATLAS_SIZE] / ATLAS_SIZE
    atlas = np.stack(
        [
            128 + 100 * np.sin(23 * x + 3 * rng.random()),
            128 + 100 * np.sin(17 * y + 3 * rng.random()),
            128 + 100 * np.sin(11 * (x + y)),
        ],
        axis=2,
    ).astype(np.uint8)
    vertex_normals = np.zeros((n, 3))
    np.add.at(vertex_normals, faces.ravel(), np.repeat(_face_normals(vertices, faces), 3, 0))
    vertex_normals /= np.maximum(np.linalg.norm(vertex_normals, axis=1, keepdims=True), 1e-300)
    mesh = CaptureMesh(
        vertices=vertices[vertex],
        faces=lines,
        texcoords=uv,
        face_texcoords=lines.copy(),
        normals=vertex_normals[vertex],
        face_normals=lines.copy(),
        material="material0",
        texture=atlas,
    )
    return Host(name, mesh, np.zeros((len(keys), 2)))


def subdivide(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One midpoint subdivision: every face into four, positions unmoved."""
    n = len(vertices)
    sides = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)
    key = np.sort(sides, axis=1) @ np.array([n, 1])
    unique, inverse = np.unique(key, return_inverse=True)
    middle = 0.5 * (vertices[unique // n] + vertices[unique % n])
    m = (n + inverse).reshape(-1, 3)  # m[:, k]: midpoint of side k (corner k to k + 1)
    a, b, c = faces.T
    new = np.concatenate(
        [
            np.stack([a, m[:, 0], m[:, 2]], 1),
            np.stack([m[:, 0], b, m[:, 1]], 1),
            np.stack([m[:, 2], m[:, 1], c], 1),
            np.stack([m[:, 0], m[:, 1], m[:, 2]], 1),
        ]
    )
    return np.concatenate([vertices, middle]), new


def meshmonk_host(subdivisions: int = 0) -> Host:
    """The MeshMonk demo scan re-exported as a three-view 3dMD frame."""
    scan = read_obj(MESHMONK, load_texture=False)
    vertices, faces = scan.vertices, scan.faces
    for _ in range(subdivisions):
        vertices, faces = subdivide(vertices, faces)
    name = "meshmonk" if not subdivisions else f"meshmonk{4**subdivisions}"
    return reexport_3dmd(vertices, faces, name, np.random.default_rng(subdivisions))


def scan_host() -> Host:
    """The MeshMonk scan at a real scan's resolution and a thesis frame's size.

    Subdivided twice (median edge 1.38, a 3dMD face scan's), cut to the
    :data:`SCAN_FACES` faces whose centroids are nearest the nose tip (the most frontal
    vertex), re-exported as a three-view 3dMD frame.
    """
    scan = read_obj(MESHMONK, load_texture=False)
    vertices, faces = scan.vertices, scan.faces
    for _ in range(2):
        vertices, faces = subdivide(vertices, faces)
    tip = vertices[np.argmax(vertices[:, 2])]
    distance = np.linalg.norm(vertices[faces].mean(axis=1) - tip, axis=1)
    faces = faces[np.argsort(distance, kind="stable")[:SCAN_FACES]]
    used, faces = np.unique(faces, return_inverse=True)
    return reexport_3dmd(vertices[used], faces.reshape(-1, 3), "scan30k", np.random.default_rng(2))


def synthetic_host(seed: int) -> Host:
    """A thesis-size synthetic frame of seed ``seed`` captured without defects."""
    import copy

    from fourdface.synth import face, generate, texture
    from fourdface.synth.capture import capture_frame
    from fourdface.synth.identity import identity_for
    from fourdface.synth.plan import plan_manifest, stream

    config = copy.deepcopy(thesis_config())
    config["seed"] = seed
    synth = config["synth"]
    seq = plan_manifest(synth_config(config)).select("psych")[0]
    identity = identity_for(seq.subject, seed)
    track = generate.expression_track(
        synth_config(config), generate.sequence_scenario(synth_config(config), seq)
    )
    k = (37 * seed) % seq.n_frames
    expression = track.at(k)
    raw = capture_frame(
        lambda st: face.surface(identity, st, expression),
        lambda st: texture.albedo(identity, st, expression),
        lambda st: face.hole_mask(identity, st, expression),
        stream(seed, seq.dataset, seq.sequence, "frame", str(k)),
        n_vertices=synth["vertices"],
        atlas_size=synth["atlas_size"],
        views=synth["views"],
        noise_mm=synth["noise_mm"],
        defect_rates=None,
    )
    return Host("synthetic", raw.mesh, raw.canonical)


# --------------------------------------------------------------------------- cases


def _within_rings(ring: sparse.csr_matrix, seeds: np.ndarray, rings: int) -> np.ndarray:
    near = seeds.copy()
    for _ in range(rings):
        near = near | (ring @ near.astype(np.float64) > 0)
    return near


def placement_weight(editor: _Editor, placement: str) -> np.ndarray:
    """``(n_welded,)`` chance of a defect per welded vertex for a placement."""
    n = editor.ring.shape[0]
    if placement == "random":
        return np.ones(n)
    if placement == "holes":
        edges = editor.boundary_edges
        graph = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), (n, n))
        label = sparse.csgraph.connected_components(graph, directed=False)[1][edges[:, 0]]
        outline = np.argmax(np.bincount(label))
        seeds = np.zeros(n, dtype=bool)
        seeds[edges[label != outline].ravel()] = True
    else:  # seams: positions with several v lines
        seeds = np.bincount(editor.weld, minlength=n) > 1
    return _within_rings(editor.ring, seeds, RINGS).astype(np.float64)


def inject(
    host: Host, kind: str, placement: str, rng: np.random.Generator
) -> tuple[CaptureMesh, dict[str, int]]:
    """The host with defects of ``kind`` (or ``"all"``) at ``placement`` places.

    The placement loop of :func:`fourdface.synth.defects.inject_defects`, with the
    generator's region weight (neck, chest, ears) replaced by the placement's.
    """
    if kind in SCAN_KINDS:
        density = float(kind.removeprefix("scan_x").removesuffix("_tail"))
        rates = {k: density * SCAN_RATES.get(k, 0.0) for k in DEFECT_KINDS}
    elif kind == "all":
        scale = rng.uniform(*ALL_SCALE)
        defaults = DefectRates()
        rates = {k: scale * getattr(defaults, k) for k in DEFECT_KINDS}
    else:
        rates = {k: (rng.uniform(*RATE) if k == kind else 0.0) for k in DEFECT_KINDS}
    editor = _Editor(host.mesh, host.canonical)
    editor.weight = placement_weight(editor, placement)
    editor.chest = editor.weight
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
    report = dict.fromkeys(DEFECT_KINDS, 0)
    for name, make in place.items():
        for _ in range(int(rng.poisson(rates[name]))):
            report[name] += bool(any(make(rng) for _ in range(30)))
    mesh, _ = editor.build(rng)
    if kind.endswith("_tail"):
        mesh = with_stray_last_line(mesh, rng)
        report["isolated_vertices"] += 1
    return mesh, report


def with_stray_last_line(mesh: CaptureMesh, rng: np.random.Generator) -> CaptureMesh:
    """``mesh`` with one more ``v`` line, last, that no face uses: a point
    :data:`STRAY_POINT_MM` in front of a random vertex (its ``vt`` and ``vn`` copied)."""
    v = int(rng.integers(len(mesh.vertices)))
    normal = mesh.normals[v] / np.linalg.norm(mesh.normals[v])
    return dataclasses.replace(
        mesh,
        vertices=np.vstack([mesh.vertices, mesh.vertices[v] + STRAY_POINT_MM * normal]),
        texcoords=np.vstack([mesh.texcoords, mesh.texcoords[v]]),
        normals=np.vstack([mesh.normals, mesh.normals[v]]),
    )


@dataclass
class Case:
    """One corpus case."""

    host: str
    kind: str
    placement: str
    seed: int
    mesh: CaptureMesh
    injected: dict[str, int]


def cases(
    hosts: list[Host], seeds: list[int], kinds=KINDS, placements=PLACEMENTS
) -> Iterator[Case]:
    """Every (host, kind, placement, seed) case, defects drawn from its own stream."""
    for host in hosts:
        for seed in seeds:
            for kind in kinds:
                for placement in placements:
                    digest = hashlib.sha256(f"{host.name}/{kind}/{placement}".encode()).digest()
                    words = np.frombuffer(digest[:8], dtype=np.uint32).tolist()
                    rng = np.random.default_rng(np.random.SeedSequence([seed, *words]))
                    mesh, report = inject(host, kind, placement, rng)
                    yield Case(host.name, kind, placement, seed, mesh, report)


# --------------------------------------------------------------------------- running


def mesh_hash(cleaned: Any) -> str:
    """A hash of every array of a cleaned frame."""
    return _array_hash(
        cleaned.vertices,
        cleaned.faces,
        cleaned.source_vertex,
        cleaned.atlas_corner_uv,
        cleaned.corner_source_vertex,
        cleaned.new_face,
    )


def _array_hash(*arrays: np.ndarray) -> str:
    """A hash of the arrays' bytes (16 hex digits)."""
    digest = hashlib.sha256()
    for array in arrays:
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()[:16]


def write_hashes(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write case (or thesis frame) -> cleaned-mesh, UTM (uv + image) and image hashes."""
    hashes = {}
    for r in rows:
        hashes[case_key(r)] = {
            "mesh": r["hash"],
            "utm": r.get("utm_hash", ""),
            "image": r.get("image_hash", ""),
        }
    path.write_text(json.dumps(hashes, indent=1, sort_keys=True))


def case_key(row: dict[str, Any]) -> str:
    """A case's name: the thesis frame's, or host/kind/placement/seed."""
    return row.get("name") or f"{row['host']}/{row['kind']}/{row['placement']}/{row['seed']}"


def utm_file(directory: Path | None, key: str) -> Path | None:
    """Where ``--utm-dir`` keeps the map of case ``key`` (None: not kept)."""
    return None if directory is None else directory / (key.replace("/", "_") + ".npz")


_CONFIG: dict[str, Any] = {}


def thesis_config() -> dict[str, Any]:
    """The ``thesis`` preset, read once per run (a later edit of the file is not seen)."""
    if not _CONFIG:
        from fourdface.config import load_config

        _CONFIG.update(load_config(preset="thesis"))
    return _CONFIG


def run_case(case: Case, *, utm: str = "render", utm_file: Path | None = None) -> dict[str, Any]:
    """Clean (and flatten: ``utm`` ``"render"``, ``"flatten"`` or ``"none"``) one case;
    with ``utm_file``, the rendered map's uv and image are saved there (``.npz``)."""
    from fourdface.utm import make_utm
    from fourdface.utm.flatten import parameterize

    config = thesis_config()
    clean = config["clean"]
    row: dict[str, Any] = {"host": case.host, "kind": case.kind, "placement": case.placement}
    row["seed"] = case.seed
    row["injected"] = sum(case.injected.values())
    distinct = len(np.unique(case.mesh.vertices, axis=0))
    start = time.process_time()
    try:
        cleaned = clean_frame(
            case.mesh,
            small_component_fraction=clean["small_component_fraction"],
            uv_perimeter_threshold_scale=clean["uv_perimeter_threshold_scale"],
            hole_filling=clean["hole_filling"],
            reject_self_intersecting_fills=clean["reject_self_intersecting_fills"],
        )
        row["clean_s"] = time.process_time() - start
        flipped = 0
        if utm == "render":
            texture = make_utm(
                cleaned.vertices,
                cleaned.faces,
                cleaned.atlas_corner_uv,
                case.mesh.texture,
                size=config["utm"]["size"],
                weights=config["utm"]["weights"],
            )
            flipped = texture.flipped + texture.degenerate
            row["utm_hash"] = _array_hash(texture.uv, texture.image)
            row["image_hash"] = _array_hash(texture.image)
        elif utm == "flatten":
            flat = parameterize(cleaned.vertices, cleaned.faces, weights=config["utm"]["weights"])
            flipped = flat.flipped + flat.degenerate
        row["total_s"] = time.process_time() - start
        if utm == "render" and utm_file is not None:  # not timed
            np.savez_compressed(utm_file, uv=texture.uv, image=texture.image)
        counts = count_topology(CaptureMesh(cleaned.vertices, cleaned.faces))
        row.update(
            kept=len(cleaned.vertices) / distinct,
            nm=counts.non_manifold_edges + counts.non_manifold_vertices,
            components=counts.components,
            flips=flipped,
            converged=bool(cleaned.qc["converged"]),
            hash=mesh_hash(cleaned),
            error="",
            candidates=int(cleaned.qc.get("fill_test_candidate_pairs", 0)),
            pairs_tested=int(cleaned.qc.get("fill_test_pairs_tested", 0)),
            hole_fill_s=float(cleaned.qc.get("hole_fill_s", 0.0)),
        )
        row["failed"] = bool(
            not row["converged"] or row["nm"] or row["components"] != 1 or row["flips"]
        )
    except Exception as exc:  # a failed case is a result
        row.update(failed=True, error=f"{type(exc).__name__}: {exc}"[:200], hash="")
        row.setdefault("total_s", time.process_time() - start)
        traceback.print_exc(limit=3)
    return row


_warmed = False


def warm_up(case: Case) -> None:
    """Clean ``case`` once, untimed, before the process's first timed case: the first clean
    compiles the cleaning's numba kernels (about 7 CPU s on a new machine) or loads them
    from their cache beside the package (about 0.3 s); the tables measure the steady
    state, and the warm-up's time is printed apart."""
    global _warmed
    if _warmed:
        return
    _warmed = True
    row = run_case(case, utm="render")
    print(
        f"warm-up ({case.host}/{case.kind}): {row['total_s']:.2f} s, the first clean of this "
        "process (numba kernels compiled or loaded; not in the tables)",
        flush=True,
    )


def run_pymeshlab(mesh: CaptureMesh, fraction: float = 0.05) -> float | None:
    """CPU seconds of PyMeshLab's repair-only chain on the mesh, or None without it."""
    times = run_pymeshlab_parametrized(mesh, fraction, parametrize=False)
    return None if times is None else times[0]


def run_pymeshlab_parametrized(
    mesh: CaptureMesh, fraction: float = 0.05, *, parametrize: bool = True
) -> tuple[float, float | None] | None:
    """CPU seconds of PyMeshLab's repair chain and of its harmonic parametrization.

    The repair chain of ``benchmarks/cleaning.py``; then, as there, every hole but the
    outline closed on a copy (the filter needs a disc), null faces removed and
    ``compute_texcoord_parametrization_harmonic``, without the texture transfer.
    Returns ``(repair_s, parametrization_s)`` (the second None without
    ``parametrize``), or None without ``pymeshlab``.
    """
    try:
        import pymeshlab
    except ImportError:
        return None
    ms = pymeshlab.MeshSet()
    ms.add_mesh(
        pymeshlab.Mesh(vertex_matrix=mesh.vertices, face_matrix=mesh.faces.astype(np.int32))
    )
    start = time.process_time()
    ms.meshing_remove_duplicate_vertices()
    ms.meshing_remove_duplicate_faces()
    ms.meshing_remove_null_faces()
    ms.meshing_repair_non_manifold_edges()
    ms.meshing_repair_non_manifold_vertices()
    ms.meshing_remove_connected_component_by_face_number(
        mincomponentsize=int(np.ceil(fraction * ms.current_mesh().face_number()))
    )
    ms.meshing_remove_unreferenced_vertices()
    ms.meshing_close_holes(maxholesize=20)
    repair_s = time.process_time() - start
    if not parametrize:
        return repair_s, None
    from cleaning import boundary_loop_lengths  # benchmarks/cleaning.py, the same chain

    start = time.process_time()
    ms.generate_copy_of_current_mesh()
    loops = boundary_loop_lengths(ms.current_mesh().face_matrix())
    if len(loops) > 1:
        ms.set_selection_none()
        ms.meshing_close_holes(maxholesize=loops[-1] - 1, selfintersection=False)
        ms.meshing_remove_null_faces()
    ms.compute_texcoord_parametrization_harmonic()
    return repair_s, time.process_time() - start


def run_repeated(case: Case, repeats: int, *, pymeshlab: bool = True) -> dict[str, Any]:
    """:func:`run_case` (clean + UTM) and PyMeshLab's repair and repair +
    parametrization, each ``repeats`` times in turn; the row of the first run with the
    medians of the times (``total_s``, ``pymeshlab_s``, ``pymeshlab_param_s``)."""
    rows, peer = [], []
    for _ in range(repeats):
        rows.append(run_case(case, utm="render"))
        if pymeshlab:
            times = run_pymeshlab_parametrized(case.mesh)
            if times is not None:
                peer.append(times)
    row = dict(rows[0])
    for key in ("total_s", "clean_s"):
        if all(key in r for r in rows):
            row[key] = float(np.median([r[key] for r in rows]))
    row["hash_stable"] = len({r["hash"] for r in rows}) == 1
    row["pymeshlab_s"] = float(np.median([t[0] for t in peer])) if peer else None
    row["pymeshlab_param_s"] = float(np.median([t[0] + t[1] for t in peer])) if peer else None
    return row


def issue36_table(rows: list[dict[str, Any]]) -> str:
    """Markdown table per case: our clean + UTM, PyMeshLab's repair and repair +
    parametrization (medians), their ratio and the fill tests' work."""
    lines = [
        "| case | failed | ours clean + UTM s | PyMeshLab repair s | PyMeshLab repair + param s "
        "| ours / (repair + param) | fill tests' candidate pairs | pairs tested |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        peer = r.get("pymeshlab_param_s")
        ratio = f"{r['total_s'] / peer:.2f}" if peer else "–"
        lines.append(
            f"| {case_key(r)} | {int(r['failed'])} | {r['total_s']:.3f} "
            f"| {fmt_or_dash(r.get('pymeshlab_s'))} | {fmt_or_dash(peer)} | {ratio} "
            f"| {r.get('candidates', 0)} | {r.get('pairs_tested', 0)} |"
        )
    return "\n".join(lines)


def fmt_or_dash(value: float | None) -> str:
    """``value`` to 3 decimals, or an en dash."""
    return "–" if value is None else f"{value:.3f}"


# --------------------------------------------------------------------------- thesis frames


def thesis_frames(seed: int, n: int, indices: list[int] | None = None) -> Iterator[tuple[str, Any]]:
    """``n`` thesis-size raw frames of seed ``seed`` as the workflow generates them
    (defects at the generator's rates), spread over the psych sequences.

    Yields ``(name, mesh)``: the raw mesh through an OBJ file and back (as the pipeline
    reads it), its atlas in memory; only frames ``indices`` of the ``n`` when given.
    """
    import copy
    import dataclasses
    import tempfile

    from fourdface.io.obj import write_obj
    from fourdface.synth import face, generate, texture
    from fourdface.synth.capture import capture_frame
    from fourdface.synth.identity import identity_for
    from fourdface.synth.plan import plan_manifest, stream

    config = copy.deepcopy(thesis_config())
    config["seed"] = seed
    synth = config["synth"]
    sequences = plan_manifest(synth_config(config)).select("psych")
    tracks: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(n) if indices is None else indices:
            seq = sequences[i % len(sequences)]
            if seq.sequence not in tracks:
                identity = identity_for(seq.subject, seed)
                scenario = generate.sequence_scenario(synth_config(config), seq)
                tracks[seq.sequence] = (
                    identity,
                    generate.expression_track(synth_config(config), scenario),
                )
            identity, track = tracks[seq.sequence]
            k = (i // len(sequences) * 7919 + 13 * i) % seq.n_frames
            expression = track.at(k)
            raw = capture_frame(
                lambda st, e=expression, d=identity: face.surface(d, st, e),
                lambda st, e=expression, d=identity: texture.albedo(d, st, e),
                lambda st, e=expression, d=identity: face.hole_mask(d, st, e),
                stream(seed, seq.dataset, seq.sequence, "frame", str(k)),
                n_vertices=synth["vertices"],
                atlas_size=synth["atlas_size"],
                views=synth["views"],
                noise_mm=synth["noise_mm"],
                defect_rates=DefectRates(**synth["defects"]),
            )
            path = Path(tmp) / "frame.obj"
            bare = dataclasses.replace(raw.mesh, texture=None, texture_path=None, material=None)
            write_obj(bare, path)
            mesh = dataclasses.replace(read_obj(path, load_texture=False), texture=raw.atlas)
            yield f"{seed}/{seq.sequence}/{k}", mesh


def run_thesis_frames(
    seeds: list[int], n: int, *, pymeshlab: bool = True, utm_dir: Path | None = None
) -> list[dict[str, Any]]:
    """Clean + UTM of ``n`` thesis frames per seed; failures recorded and replaced (4.7).

    With ``pymeshlab``, PyMeshLab's repair-only chain is timed on each frame too; with
    ``utm_dir``, every map is saved there.
    """
    import pandas as pd

    from fourdface.mesh.replacement import apply_replacements

    rows = []
    for seed in seeds:
        table = []
        for i, (name, mesh) in enumerate(thesis_frames(seed, n)):
            case = Case("thesis-frame", "generator", "generator", seed, mesh, {})
            warm_up(case)
            row = run_case(case, utm="render", utm_file=utm_file(utm_dir, name))
            row.update(frame=i, name=name, ok=not row["failed"])
            row["pymeshlab_s"] = run_pymeshlab(mesh) if pymeshlab else None
            table.append(row)
            print(
                f"{name}: clean {row.get('clean_s', 0):.3f} s, total {row['total_s']:.3f} s"
                + (f" (PyMeshLab {row['pymeshlab_s']:.3f} s)" if row["pymeshlab_s"] else "")
                + (" FAILED " + row["error"] if row["failed"] else ""),
                flush=True,
            )
        qc = apply_replacements(pd.DataFrame(table))
        replaced = qc[qc["replaced"]]
        for _, r in replaced.iterrows():
            reason = r["error"] or "flipped/degenerate uv or not manifold"
            print(
                f"seed {seed} frame {r['frame']} failed ({reason}): replaced by {r['source_frame']}"
            )
        rows += table
    return rows


# --------------------------------------------------------------------------- report


def _fmt(values: list[float], how: str) -> str:
    if not values:
        return "–"
    value = {"median": np.median, "max": np.max, "min": np.min, "mean": np.mean}[how](values)
    return f"{value:.3f}"


def table(rows: list[dict[str, Any]], by: tuple[str, ...]) -> str:
    """Markdown table of the rows grouped by the ``by`` columns."""
    head = (
        "| " + " | ".join(by) + " | cases | failed | median s | max s | clean median s "
        "| PyMeshLab median s | PyMeshLab max s | fourdface clean slower | kept min / mean "
        "| NM left | flips |"
    )
    lines = [head, "|" + "---|" * (len(by) + 11)]
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(tuple(row[k] for k in by), []).append(row)
    for key, group in groups.items():
        ok = [r for r in group if "kept" in r]
        meshlab = [r["pymeshlab_s"] for r in group if r.get("pymeshlab_s") is not None]
        slower = sum(
            1 for r in ok if r.get("pymeshlab_s") is not None and r["clean_s"] > r["pymeshlab_s"]
        )
        lines.append(
            "| "
            + " | ".join(str(k) for k in key)
            + f" | {len(group)} | {sum(r['failed'] for r in group)}"
            + f" | {_fmt([r['total_s'] for r in group], 'median')}"
            + f" | {_fmt([r['total_s'] for r in group], 'max')}"
            + f" | {_fmt([r['clean_s'] for r in ok], 'median')}"
            + f" | {_fmt(meshlab, 'median')} | {_fmt(meshlab, 'max')}"
            + f" | {slower if meshlab else '–'}"
            + f" | {_fmt([100 * r['kept'] for r in ok], 'min')} / "
            + f"{_fmt([100 * r['kept'] for r in ok], 'mean')} %"
            + f" | {sum(r['nm'] for r in ok)} | {sum(r['flips'] for r in ok)} |"
        )
    return "\n".join(lines)


def main() -> None:
    for var in (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "NUMEXPR_NUM_THREADS",
        "LP_NUM_THREADS",
    ):
        os.environ.setdefault(var, "1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hosts", nargs="+", default=list(HOSTS), choices=HOSTS)
    parser.add_argument("--seeds", type=int, default=5, help="seeds per meshmonk host")
    parser.add_argument("--synthetic-seeds", type=int, default=3)
    parser.add_argument("--meshmonk4-seeds", type=int, default=2)
    parser.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    parser.add_argument("--no-utm", action="store_true", help="time cleaning only")
    parser.add_argument(
        "--repeats",
        type=int,
        default=0,
        help="time each case this many times (clean + UTM, PyMeshLab repair and repair + "
        "parametrization) and print the issue #36 table of the medians",
    )
    parser.add_argument("--no-pymeshlab", action="store_true")
    parser.add_argument("--hashes", type=Path, help="write case -> cleaned-mesh and UTM hash JSON")
    parser.add_argument("--rows", type=Path, help="write every row as JSON")
    parser.add_argument("--utm-dir", type=Path, help="save every map's uv and image here")
    parser.add_argument(
        "--thesis-frames",
        type=int,
        default=0,
        help="instead of the corpus: this many generator frames per --frame-seeds seed",
    )
    parser.add_argument("--frame-seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args()
    if args.utm_dir:
        args.utm_dir.mkdir(parents=True, exist_ok=True)
    thesis_config()
    load_before = os.getloadavg()
    rows: list[dict[str, Any]] = []
    if args.thesis_frames:
        rows = run_thesis_frames(
            args.frame_seeds,
            args.thesis_frames,
            pymeshlab=not args.no_pymeshlab,
            utm_dir=args.utm_dir,
        )
        total = [r["total_s"] for r in rows]
        clean = [r["clean_s"] for r in rows if "clean_s" in r]
        peer = [r["pymeshlab_s"] for r in rows if r["pymeshlab_s"] is not None]
        slower = sum(r.get("clean_s", 0) > r["pymeshlab_s"] for r in rows if r["pymeshlab_s"])
        print(
            f"\n{datetime.date.today()}, {platform.node()}, load average "
            f"{load_before[0]:.2f} before / {os.getloadavg()[0]:.2f} after: {len(rows)} thesis "
            f"frames, seeds {args.frame_seeds}, {sum(r['failed'] for r in rows)} failed; "
            f"clean + UTM median {np.median(total):.3f} s, max {np.max(total):.3f} s; "
            f"clean median {np.median(clean):.3f} s, max {np.max(clean):.3f} s"
            + (
                f"; PyMeshLab median {np.median(peer):.3f} s, max {np.max(peer):.3f} s, "
                f"fourdface clean slower on {slower} of {len(peer)}"
                if peer
                else ""
            )
        )
        if args.hashes:
            write_hashes(args.hashes, rows)
        if args.rows:
            args.rows.write_text(json.dumps(rows, indent=1, default=str))
        return
    for name in args.hosts:
        if name == "synthetic":
            hosts, seeds = [synthetic_host(s) for s in range(args.synthetic_seeds)], [0]
        elif name == "meshmonk4":
            hosts, seeds = [meshmonk_host(1)], list(range(args.meshmonk4_seeds))
        elif name == "scan30k":
            hosts, seeds = [scan_host()], list(range(args.meshmonk4_seeds))
        else:
            hosts, seeds = [meshmonk_host(0)], list(range(args.seeds))
        for i, host in enumerate(hosts):
            host_seeds = seeds if name != "synthetic" else [i]
            kinds = SCAN_KINDS if name == "scan30k" else args.kinds
            for case in cases([host], host_seeds, kinds):
                key = f"{case.host}/{case.kind}/{case.placement}/{case.seed}"
                warm_up(case)
                if args.repeats:
                    row = run_repeated(case, args.repeats, pymeshlab=not args.no_pymeshlab)
                else:
                    row = run_case(
                        case,
                        utm="none" if args.no_utm else "render",
                        utm_file=utm_file(args.utm_dir, key),
                    )
                    row["pymeshlab_s"] = None if args.no_pymeshlab else run_pymeshlab(case.mesh)
                rows.append(row)
                print(
                    f"{row['host']} {row['kind']} {row['placement']} seed {row['seed']}: "
                    f"{row['injected']} defects, {row['total_s']:.3f} s"
                    + (f" (PyMeshLab {row['pymeshlab_s']:.3f} s)" if row["pymeshlab_s"] else "")
                    + (" FAILED " + row.get("error", "") if row["failed"] else ""),
                    flush=True,
                )
    load_after = os.getloadavg()
    print()
    print(
        f"{datetime.date.today()}, {platform.node()}, {os.cpu_count()} CPUs, pinned to "
        f"{sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}, "
        f"load average {load_before[0]:.2f} before / {load_after[0]:.2f} after, "
        f"{len(rows)} cases, {sum(r['failed'] for r in rows)} failed"
    )
    print()
    print(table(rows, ("host", "kind")))
    print()
    print(table(rows, ("host", "placement")))
    if args.repeats:
        print()
        print(issue36_table(rows))
    if args.hashes:
        write_hashes(args.hashes, rows)
    if args.rows:
        args.rows.write_text(json.dumps(rows, indent=1, default=str))


if __name__ == "__main__":
    main()
