"""clean_frame end to end: each hole case and issue of thesis 4.3-4.4, synthetic raw frames
with injected defects, and a real scan."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mesh_cases import assert_clean, capture, grid, vid, without_faces_at

from fourdface.io.obj import read_obj
from fourdface.mesh import clean_frame
from fourdface.mesh.holes import uv_perimeter, uv_perimeter_threshold
from fourdface.synth import face, texture
from fourdface.synth.capture import capture_frame
from fourdface.synth.defects import DEFECT_KINDS, DefectRates
from fourdface.synth.identity import identity_for

DEMO_FACE = Path(__file__).resolve().parents[2] / "shared/data/meshmonk/DemoFace_10K.obj"


def fin(vertices: np.ndarray, faces: np.ndarray, a: int, b: int):
    """A triangle on interior edge a-b with a new vertex above it (Fig. 4.10)."""
    tip = 0.5 * (vertices[a] + vertices[b]) + np.array([0, 0.3, 1.0])
    return np.concatenate([vertices, [tip]]), np.concatenate([faces, [(b, a, len(vertices))]])


def test_regular_hole_left_by_a_non_manifold_edge_is_filled() -> None:
    vertices, faces = fin(*grid(), vid(4, 4), vid(5, 4))
    mesh = capture(vertices, faces)
    result = clean_frame(mesh)
    counts = assert_clean(result, mesh)
    assert counts["boundary_loops"] == 1  # the hole of the two deleted vertices is filled
    assert result.qc["non_manifold_edges_repaired"] == 1
    assert result.qc["holes_filled"] == 1 and result.new_face.any()
    assert len(result.vertices) == 81 - 2  # the edge's two vertices (the fin's tip: isolated)


def test_non_manifold_edge_of_a_flap_is_repaired() -> None:
    vertices, faces = grid()
    a, b = vid(3, 5), vid(4, 5)
    flap = vertices[[a, b]].mean(axis=0) + np.array([[0, -0.5, 1.5], [0, 0.5, 1.5]])
    n = len(vertices)
    faces = np.concatenate([faces, [(a, b, n), (b, n + 1, n)]])
    mesh = capture(np.concatenate([vertices, flap]), faces)
    result = clean_frame(mesh)
    assert assert_clean(result, mesh)["boundary_loops"] == 1


def test_hole_with_faces_attached_at_one_vertex_is_filled() -> None:
    """Fig. 4.15 a: an island of two faces inside a hole, joined to its rim by one vertex."""
    vertices, faces = grid()
    v, rim = vid(4, 4), vid(5, 4)
    faces = without_faces_at(faces, v)
    centre = vertices[v]
    island = centre + np.array([[0.3, 0.2, 0], [0.2, -0.3, 0], [-0.3, 0.0, 0]])
    n = len(vertices)
    faces = np.concatenate([faces, [(rim, n, n + 1), (n + 1, n, n + 2)]])
    mesh = capture(np.concatenate([vertices, island]), faces)
    result = clean_frame(mesh)
    assert assert_clean(result, mesh)["boundary_loops"] == 1
    assert result.qc["holes_filled"] >= 1


def test_pinched_hole_is_filled_after_its_pinch_vertex_goes() -> None:
    """Fig. 4.16: two holes sharing vertex (3, 2)."""
    vertices, faces = grid()
    mesh = capture(vertices, without_faces_at(faces, vid(2, 2), vid(4, 2)))
    result = clean_frame(mesh)
    assert assert_clean(result, mesh)["boundary_loops"] == 1
    assert vid(3, 2) not in result.source_vertex
    assert len(result.vertices) == 81 - 3


def test_disconnected_vertices_on_the_boundary_are_not_part_of_the_hole() -> None:
    """Fig. 4.17: a removed face reaches the outer boundary; its boundary vertex is in the
    neighbour list, but the hole is the interior one and the outer boundary stays open."""
    vertices, faces = grid()
    a, b, edge_vertex = vid(4, 4), vid(5, 4), vid(8, 0)
    faces = np.concatenate([faces, [(b, a, edge_vertex)]])  # a third face on a-b
    mesh = capture(vertices, faces)
    result = clean_frame(mesh)
    counts = assert_clean(result, mesh)
    assert counts["boundary_loops"] == 1
    assert edge_vertex in result.source_vertex
    assert result.qc["holes_filled"] == 1


def test_bowtie_vertex_is_removed_and_its_hole_filled() -> None:
    vertices, faces = grid()
    v = vid(4, 4)
    around = np.flatnonzero(np.isin(faces, v).any(axis=1))
    centroid_angle = np.arctan2(*(vertices[faces[around]].mean(axis=1) - vertices[v])[:, :2].T)
    wedges = around[np.argsort(centroid_angle)][[0, 3]]
    keep = np.ones(len(faces), dtype=bool)
    keep[np.setdiff1d(around, wedges)] = False
    mesh = capture(vertices, faces[keep])
    result = clean_frame(mesh)
    assert assert_clean(result, mesh)["boundary_loops"] == 1
    assert result.qc["non_manifold_vertices_repaired"] == 1
    assert v not in result.source_vertex


def test_small_component_isolated_vertex_duplicate_and_degenerate_faces() -> None:
    vertices, faces = grid()
    n = len(vertices)
    speck = np.array([[30.0, 30, 0], [31, 30, 0], [30, 31, 0], [50.0, 50, 50]])
    middle = 0.5 * (vertices[vid(3, 0)] + vertices[vid(4, 0)])  # on a boundary edge
    extra = np.concatenate([speck, [middle]])
    faces = np.concatenate(
        [
            faces,
            [(n, n + 1, n + 2)],  # small component
            [np.roll(faces[10], 1)],  # duplicate face
            [(vid(2, 2), vid(3, 3), vid(3, 3))],  # repeated index
            [(vid(4, 0), vid(3, 0), n + 4)],  # zero area
        ]
    )
    mesh = capture(np.concatenate([vertices, extra]), faces)
    result = clean_frame(mesh)
    counts = assert_clean(result, mesh)
    assert counts["boundary_loops"] == 1 and len(result.vertices) == n
    qc = result.qc
    assert qc["small_components_removed"] == 1
    assert qc["duplicate_faces_removed"] == 1 and qc["degenerate_faces_removed"] == 2
    assert qc["isolated_vertices_removed"] == 1 + 1 + 3  # floating, midpoint, speck
    assert "holes_filled" not in qc


def test_eye_like_holes_in_the_input_are_not_filled() -> None:
    vertices, faces = grid()
    faces = without_faces_at(faces, vid(2, 6), vid(6, 6))
    mesh = capture(vertices, faces)
    result = clean_frame(mesh)
    assert assert_clean(result, mesh)["boundary_loops"] == 3
    assert not result.new_face.any()


def test_unknown_hole_filling_is_an_error() -> None:
    vertices, faces = grid(3)
    with pytest.raises(ValueError, match="hole_filling"):
        clean_frame(capture(vertices, faces), hole_filling="centroid")


# --- synthetic raw frames -------------------------------------------------------------------

IDENTITY = identity_for("A", 0)
NEUTRAL = face.Expression.neutral()
MANY_DEFECTS = DefectRates(**dict.fromkeys(DEFECT_KINDS, 3.0))


@pytest.fixture(scope="module", params=[3, 4])
def raw_frame(request: pytest.FixtureRequest):
    """A tiny synthetic raw frame with many defects of every kind."""
    return capture_frame(
        lambda st: face.surface(IDENTITY, st, NEUTRAL),
        lambda st: texture.albedo(IDENTITY, st, NEUTRAL),
        lambda st: face.hole_mask(IDENTITY, st, NEUTRAL),
        np.random.default_rng(request.param),
        n_vertices=1500,
        atlas_size=512,
        defect_rates=MANY_DEFECTS,
    )


@pytest.mark.parametrize("hole_filling", ["anchor", "min_area"])
def test_synthetic_frame_cleans_to_one_manifold_component(raw_frame, hole_filling) -> None:
    mesh = raw_frame.mesh
    result = clean_frame(mesh, hole_filling=hole_filling)
    assert_clean(result, mesh)
    positions = len(np.unique(mesh.vertices, axis=0))
    assert len(result.vertices) / positions > 0.95
    injected = raw_frame.defects
    qc = result.qc
    assert qc["non_manifold_edges_repaired"] >= injected["non_manifold_edges"] > 0
    assert qc.get("small_components_removed", 0) >= injected["small_components"]
    assert qc["duplicate_faces_removed"] == injected["duplicate_faces"]
    assert qc["degenerate_faces_removed"] == injected["degenerate_faces"]
    threshold = uv_perimeter_threshold(mesh.corner_uv, 10.0)
    assert (uv_perimeter(result.atlas_corner_uv[result.new_face]) <= threshold * 1.000001).all()


# --- a real scan ----------------------------------------------------------------------------


def test_real_scan_cleans_to_one_manifold_component() -> None:
    if not DEMO_FACE.is_file():
        pytest.skip(f"real scan not available here ({DEMO_FACE} absent)")
    mesh = read_obj(DEMO_FACE)
    result = clean_frame(mesh)
    counts = assert_clean(result, mesh)
    assert result.qc["non_manifold_vertices_repaired"] > 0
    assert counts["boundary_loops"] >= 1
    assert len(result.vertices) / len(mesh.vertices) > 0.95
