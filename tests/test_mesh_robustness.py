"""Cleaning never ends in a traceback (issue #26), its fill tests cost time in the hole's
neighbourhood only (issue #22), and a slice of the robustness corpus cleans without failure.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest
from mesh_cases import capture, grid

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.mesh import clean_frame, count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.clean import CleaningError
from fourdface.mesh.holes import boundary_components, dangling_vertices, fill_hole, trace_loop
from fourdface.mesh.intersect import FaceIndex, fills_intersect, triangle_pairs_intersect
from fourdface.mesh.topology import MeshTopology

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
DEMO_FACE = Path(__file__).resolve().parents[2] / "shared/data/meshmonk/DemoFace_10K.obj"

TETRA = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


# --- two equal components, pieces joined at a vertex (issue #26) ---------------------


def test_of_two_equal_components_the_first_in_the_file_is_kept_and_the_tie_counted() -> None:
    vertices, faces = grid(5)
    shift = np.array([30.0, 0.0, 0.0])
    both = np.vstack([vertices + shift, vertices])  # the copy's v lines come first
    result = clean_frame(capture(both, np.vstack([faces, faces + len(vertices)])))
    assert result.qc["largest_component_ties"] == 1
    assert result.qc["large_components_removed"] == 1
    assert result.source_vertex.max() < len(vertices)  # the first 25 v lines: the copy
    assert np.allclose(result.vertices, vertices + shift)


def test_on_equal_face_counts_the_larger_surface_is_kept() -> None:
    vertices, faces = grid(5)
    both = np.vstack([vertices, 2.0 * vertices + [30.0, 0, 0]])
    result = clean_frame(capture(both, np.vstack([faces, faces + len(vertices)])))
    assert result.qc["largest_component_ties"] == 1
    assert result.source_vertex.min() >= len(vertices)  # the second, twice as large


def test_no_tie_key_without_a_tie() -> None:
    vertices, faces = grid(5)
    assert "largest_component_ties" not in clean_frame(capture(vertices, faces)).qc


def test_two_tetrahedra_joined_at_a_vertex_are_refused_naming_the_file() -> None:
    points = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]]
    second = np.array([[0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]])
    mesh = CaptureMesh(
        np.array(points, dtype=float), np.vstack([TETRA, second]), source=Path("tetras.obj")
    )
    with pytest.raises(CleaningError) as caught:
        clean_frame(mesh)
    assert isinstance(caught.value, FourDFaceError) and isinstance(caught.value, CaptureFormatError)
    message = str(caught.value)
    assert message.startswith("tetras.obj: no face survives cleaning")
    assert "all 8 faces were removed" in message and "non-manifold vertices" in message


def test_two_triangles_meeting_at_a_corner_are_refused_not_crashed() -> None:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [2, 0, 0], [1, 1, 0.0]])
    with pytest.raises(CleaningError, match="no face survives"):
        clean_frame(capture(vertices, np.array([[0, 1, 2], [3, 4, 5]])))


# --- boundaries the loop tracer meets (issue #26) ------------------------------------


@pytest.mark.parametrize(
    "half_edges",
    [
        [],
        [[0, 1]],  # one boundary edge between two dangling vertices
        [[0, 1], [1, 2]],  # an open chain
        [[0, 1], [1, 2], [2, 0], [0, 3], [3, 4], [4, 0]],  # pinched: vertex 0 on four
        [[0, 1], [1, 2], [2, 0], [3, 4], [4, 5], [5, 3]],  # two loops
        [[0, 1], [1, 0], [1, 2]],  # a side repeated
        [[0, 0], [0, 1], [1, 0]],  # a side from a vertex to itself
    ],
)
def test_trace_loop_returns_none_for_anything_but_one_closed_loop(half_edges: list) -> None:
    assert trace_loop(np.array(half_edges, dtype=np.int64).reshape(-1, 2)) is None


def test_trace_loop_never_raises_on_random_boundaries() -> None:
    rng = np.random.default_rng(0)
    for _ in range(500):
        half_edges = rng.integers(0, 6, size=(rng.integers(0, 9), 2))
        loop = trace_loop(half_edges)
        if loop is not None:  # then a closed loop over exactly the given sides
            sides = set(zip(loop.tolist(), np.roll(loop, -1).tolist(), strict=True))
            undirected = {frozenset(s) for s in sides}
            assert undirected == {frozenset(s) for s in half_edges.tolist()}


def test_dangling_vertices_are_those_on_an_odd_number_of_boundary_edges() -> None:
    half_edges = np.array([[0, 1], [1, 2], [2, 0], [3, 4]])
    assert dangling_vertices(half_edges, 5).tolist() == [3, 4]


def box_surface(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The surface of an n x n x n box of unit squares, each split by a random diagonal
    (a CAD export: coplanar faces, many faces at the corners)."""
    points: list[tuple[int, ...]] = []
    index: dict[tuple[int, ...], int] = {}
    faces = []
    for axis in range(3):
        for side in (0, n):
            for i in range(n):
                for j in range(n):
                    quad = []
                    for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        p = [0, 0, 0]
                        p[axis], p[(axis + 1) % 3], p[(axis + 2) % 3] = side, i + di, j + dj
                        quad.append(index.setdefault(tuple(p), len(index)))
                        if len(index) > len(points):
                            points.append(tuple(p))
                    a, b, c, d = quad[::-1] if side == 0 else quad
                    if rng.random() < 0.5:
                        faces += [(a, b, c), (a, c, d)]
                    else:
                        faces += [(a, b, d), (b, c, d)]
    return np.array(points, dtype=float), np.array(faces)


def overlapping_boxes(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two open boxes exported over each other with different diagonals (the MeshLab CAD
    export of issue #26: duplicate vertices, coplanar faces, fins)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 3))
    vertices, faces = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    for _ in range(2):
        v, f = box_surface(n, rng)
        v = v + rng.integers(-1, 2, 3) * n
        keep = rng.random(len(f)) > 0.15
        faces = np.concatenate([faces, f[keep] + len(vertices)])
        vertices = np.concatenate([vertices, v])
    return vertices, faces


def test_a_repair_leaving_a_dangling_boundary_edge_is_refused_by_name_not_crashed() -> None:
    # this box pair once ended in "not enough values to unpack" in trace_loop: the
    # non-manifold edge repair left one boundary edge between two vertices of other
    # non-manifold edges; those vertices are now removed like pinch vertices, and here
    # the boxes collapse entirely
    vertices, faces = overlapping_boxes(2368)
    with pytest.raises(CleaningError, match="dangling hole vertices"):
        clean_frame(capture(vertices, faces))


@pytest.mark.parametrize("seed", [578, 2706, 2965])
def test_a_repair_leaving_a_dangling_boundary_cleans_to_one_manifold_piece(seed: int) -> None:
    vertices, faces = overlapping_boxes(seed)  # each crashed trace_loop before
    result = clean_frame(capture(vertices, faces))
    counts = count_topology(CaptureMesh(result.vertices, result.faces))
    assert result.qc["dangling_hole_vertices_removed"] > 0
    assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
    assert counts.components == 1 and result.qc["converged"]


def test_random_box_exports_clean_or_raise_the_projects_error() -> None:
    for seed in range(40):
        vertices, faces = overlapping_boxes(seed)
        try:
            clean_frame(capture(vertices, faces))
        except FourDFaceError:
            pass


# --- the spatial index of the fill tests (issue #22) ---------------------------------


def brute_force_intersect(positions, faces, new_faces) -> bool:
    """The test as it was before the index: every face with a vertex in the box."""
    corners = positions[new_faces]
    pad = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max()
    lo, hi = corners.min(axis=(0, 1)) - pad, corners.max(axis=(0, 1)) + pad
    inside = np.all((positions >= lo) & (positions <= hi), axis=1)
    others = np.concatenate([faces[inside[faces].any(axis=1)], new_faces])
    a, b = positions[new_faces], positions[others]
    overlap = np.all(
        (a.min(axis=1)[:, None] <= b.max(axis=1)[None])
        & (b.min(axis=1)[None] <= a.max(axis=1)[:, None]),
        axis=2,
    )
    i, j = np.nonzero(overlap)
    shares = (new_faces[i][:, :, None] == others[j][:, None, :]).any(axis=(1, 2))
    return bool(triangle_pairs_intersect(a[i[~shares]], b[j[~shares]]).any())


def test_the_indexed_test_gives_exactly_the_brute_force_answer() -> None:
    rng = np.random.default_rng(1)
    answers = []
    for _ in range(300):
        # 60 small mesh triangles and a fill of 4 in a 6 x 6 x 1 box; some shared corners
        centres = rng.random((64, 1, 3)) * [6.0, 6.0, 1.0]
        positions = (centres + rng.normal(0.0, 0.7, (64, 3, 3))).reshape(-1, 3)
        faces = np.arange(180).reshape(60, 3)
        new_faces = np.arange(180, 192).reshape(4, 3)
        new_faces[0, 0] = faces[0, 0]
        if rng.random() < 0.3:  # a few long faces, outside the tree
            positions[[0, 3, 6]] += [20.0, 0, 0]
        expected = brute_force_intersect(positions, faces, new_faces)
        # two more fills, each of the mesh's faces pivoted about one of its corners, tested
        # in one call with the first (each against the mesh, not against the others)
        fills = np.stack([new_faces, faces[[1, 5, 9, 13]], faces[[2, 6, 10, 14]][:, ::-1]])
        expected_each = [brute_force_intersect(positions, faces, fill) for fill in fills]
        for scan_tests in (0, 1):  # the tree, and the scan of the first tests of a round
            index = FaceIndex(positions, faces, scan_tests=scan_tests)
            assert bool(fills_intersect(positions, faces, new_faces[None], index)[0]) == expected
            assert index.tree is None or not scan_tests  # the scan builds no tree
            index = FaceIndex(positions, faces, scan_tests=3 * scan_tests)
            assert fills_intersect(positions, faces, fills, index).tolist() == expected_each
        answers.append(expected)
    assert 0 < sum(answers) < len(answers)


def bumped_grid(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat unit grid with a bump around its centre, the faces at the centre vertex
    removed; returns positions, faces and the hole's loop (the centre's six neighbours)."""
    vertices, faces = grid(size)
    centre = (size // 2) * size + size // 2
    r2 = np.sum((vertices[:, :2] - vertices[centre, :2]) ** 2, axis=1)
    vertices[:, 2] = 0.8 * np.exp(-r2 / 6.0)
    faces = faces[~(faces == centre).any(axis=1)]
    topology = MeshTopology(faces, len(vertices))
    half_edges = topology.boundary_half_edges()
    label = boundary_components(half_edges, len(vertices))
    labels, counts = np.unique(label, return_counts=True)
    inner = labels[np.argmin(counts)]
    loop = trace_loop(half_edges[label == inner])
    assert loop is not None
    return vertices, faces, loop


def test_a_fill_test_costs_the_same_next_to_5000_and_50000_faces() -> None:
    work, areas = [], []
    for size in (51, 159):  # 5,000 and 49,928 faces
        positions, faces, loop = bumped_grid(size)
        topology = MeshTopology(faces, len(positions))
        keys = topology.edges[:, 0] * np.int64(len(positions)) + topology.edges[:, 1]
        index = FaceIndex(positions, faces, scan_tests=0)  # the tree from the first test
        new_faces, _ = fill_hole(loop, positions, faces, keys, index=index)
        assert new_faces is not None
        work.append(index.candidates)
        c = positions[new_faces]
        areas.append(np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1).sum())
    assert len(faces) > 9 * 5000
    assert 0 < max(work) <= 2 * min(work)
    assert np.isclose(areas[0], areas[1])  # the same fill of the same hole


# --- a slice of the robustness corpus (benchmarks/cleaning_corpus.py) -----------------


@pytest.mark.skipif(not DEMO_FACE.exists(), reason=f"real scan not available here ({DEMO_FACE})")
def test_a_slice_of_the_corpus_cleans_and_flattens_without_failure() -> None:
    sys.path.insert(0, str(BENCHMARKS))
    try:
        import cleaning_corpus
    finally:
        sys.path.remove(str(BENCHMARKS))
    host = cleaning_corpus.meshmonk_host()
    # every defect kind at once, at random places, next to the holes, next to the seams
    rows = [
        cleaning_corpus.run_case(case, utm="flatten")
        for case in cleaning_corpus.cases([host], [0], ("all",), cleaning_corpus.PLACEMENTS)
    ]
    assert len(rows) == 3 and min(r["injected"] for r in rows) > 8
    assert [r["error"] for r in rows if r["failed"]] == []
    assert min(r["kept"] for r in rows) > 0.95


# --- flattening a frame whose hole is not star-shaped (issue #22) ---------------------


def strip_into_hole(size: int = 21) -> tuple[np.ndarray, np.ndarray]:
    """A flat grid with a rectangular hole (squares of columns 5-15, rows 8-11) and a strip
    one square wide (row 10, columns 5-14) reaching into it from its left side, held by
    one edge at its root: the shape of a mouth closed in the middle."""
    vertices, faces = grid(size)
    vertices[:, 2] = 0.0
    keep = np.ones(len(faces), dtype=bool)
    for row in range(8, 12):
        for col in range(5, 16):
            if not (row == 10 and col < 15):
                square = 2 * (row * (size - 1) + col)
                keep[square : square + 2] = False
    faces = faces[keep]
    used = np.unique(faces)
    remap = np.full(len(vertices), -1)
    remap[used] = np.arange(len(used))
    return vertices[used], remap[faces]


def test_a_strip_reaching_into_a_hole_is_flattened_without_degenerate_triangles(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    flatten_module = importlib.import_module("fourdface.utm.flatten")  # not utm.flatten()
    vertices, faces = strip_into_hole()
    flat = flatten_module.parameterize(vertices, faces)
    assert flat.flipped == flat.degenerate == 0 and flat.hole_splits == 1
    assert len(flat.loops.holes) == 1  # the hole stays one hole; only its cap was split
    monkeypatch.setattr(flatten_module, "MAX_HOLE_SPLITS", 0)  # the fan alone collapses it
    assert flatten_module.parameterize(vertices, faces).degenerate > 0


def test_split_holes_bridges_the_narrow_place_and_keeps_the_orientation() -> None:
    from fourdface.utm.boundary import split_holes, split_loops
    from fourdface.utm.flatten import parameterize

    vertices, faces = strip_into_hole()
    loops = split_loops(vertices, faces)
    bad = np.zeros(len(vertices), dtype=bool)
    flat = parameterize(vertices, faces)
    assert split_holes(vertices, faces, loops.holes, bad) == loops.holes  # nothing bad
    hole = loops.holes[0]
    tip = hole[np.argmax(vertices[hole, 0] * (vertices[hole, 1] == 10))]  # the strip's end
    bad[tip] = True
    halves = split_holes(vertices, faces, loops.holes, bad)
    assert len(halves) == 2 and sum(len(h) for h in halves) == len(loops.holes[0]) + 2
    sides = {s for h in halves for s in zip(h.tolist(), np.roll(h, -1).tolist(), strict=True)}
    original = set(zip(loops.holes[0].tolist(), np.roll(loops.holes[0], -1).tolist(), strict=True))
    assert original < sides and len(sides - original) == 2  # the bridge, once each way
    assert flat.flipped == 0


def test_a_frame_that_cannot_be_cleaned_is_recorded_and_replaced(tmp_path: Path) -> None:
    from fourdface.io.obj import write_obj
    from fourdface.preprocess import CleanParams, UtmParams
    from fourdface.stages.clean import preprocess_chunk, sequence_qc

    vertices, faces = grid(9)
    good = capture(vertices, faces)
    points = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1]]
    second = np.array([[0, 4, 5], [0, 6, 4], [0, 5, 6], [4, 6, 5]])
    tetras = capture(np.array(points, dtype=float), np.vstack([TETRA, second]))
    frames = [tmp_path / name for name in ("a.obj", "tetras.obj", "c.obj")]
    for path, mesh in zip(frames, (good, tetras, good), strict=True):
        write_obj(mesh, path)
    qc = preprocess_chunk(frames, 0, tmp_path / "0000", clean=CleanParams(), utm=UtmParams(64))
    assert qc["ok"].tolist() == [True, False, True]
    assert "tetras.obj: no face survives cleaning" in qc.loc[1, "reason"]
    table = sequence_qc([tmp_path / "0000"])
    assert table["source_frame"].tolist() == [0, 0, 2] and table["replaced"].tolist()[1]


def test_bowed_sides_are_strictly_convex_and_stay_in_the_square() -> None:
    flatten_module = importlib.import_module("fourdface.utm.flatten")
    vertices, faces = grid(9)
    loops = flatten_module.split_loops(vertices, faces)
    corners = flatten_module.choose_corners(vertices, faces, loops.outer, np.array([0, 1.0, 0]))
    outer, corner_at = flatten_module._start_at(loops.outer, corners)
    margin = flatten_module.EAR_MARGIN
    straight, _ = flatten_module.pin_outline(vertices, faces, outer, corner_at, margin)
    bulge = flatten_module.BULGE * margin
    bowed, _ = flatten_module.pin_outline(vertices, faces, outer, corner_at, margin, bulge)
    assert (bowed >= 0).all() and (bowed <= 1).all()
    assert np.abs(bowed - straight).max() <= 2 * bulge + 1e-12
    # every outline vertex is a strict left turn: no three on a line
    a, b, c = bowed, np.roll(bowed, -1, axis=0), np.roll(bowed, -2, axis=0)
    turn = (b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0]
    assert (turn > 0).all()
    a, b, c = straight, np.roll(straight, -1, axis=0), np.roll(straight, -2, axis=0)
    turn = (b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0]
    assert np.isclose(turn, 0.0, atol=1e-15).sum() > len(turn) - 8  # straight but corners
