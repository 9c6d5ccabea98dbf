"""Cleaning costs work bounded by the repairs' own holes (issue #36).

Counts, not the clock: a fill test's work is the number of box pairs the face tree
compares (``qc["fill_test_candidate_pairs"]``), which must grow with the fills' faces,
not with the mesh around them; and a repair must never try to fill a protected boundary
(the outline), whose fans span the whole frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from mesh_cases import capture, grid, vid

from fourdface.mesh import clean_frame, count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.synth.defects import DefectRates, inject_defects

PAIRS_PER_NEW_FACE = 250
"""Box pairs a fill's face may cost: a tree's depth (about 13 levels for 60,000 faces)
times the few nodes near a face's box per level, and its leaves' faces; or, in a round's
first tests, which scan instead of building the tree, the faces near the fill (those
with a vertex in its box enlarged by its longest side, about 20 for a small hole)."""
FINS, BOWTIES = 25.0, 20.0
"""Expected fins and bowties of the thesis-size frame: the real scan's of issue #36."""


def thesis_size_scan(size: int = 174, rng_seed: int = 0) -> tuple[CaptureMesh, dict[str, int]]:
    """A ``size`` x ``size`` grid (30,276 vertices, 59,858 faces at 174: a thesis frame)
    on a bumpy dome, 3dMD style (one ``vt`` and ``vn`` per ``v``), with fins and bowties
    placed by the synthetic generator (:func:`~fourdface.synth.defects.inject_defects`),
    and its report of the defects made."""
    vertices, faces = grid(size)
    vertices[:, 2] += 1.5 * np.sin(vertices[:, 0] / 7.0) * np.cos(vertices[:, 1] / 9.0)
    mesh = CaptureMesh(
        vertices=vertices,
        faces=faces,
        texcoords=vertices[:, :2] / size,
        face_texcoords=faces.copy(),
        normals=np.tile([0.0, 0.0, 1.0], (len(vertices), 1)),
        face_normals=faces.copy(),
        texture=np.zeros((8, 8, 3), dtype=np.uint8),
    )
    rates = DefectRates(**dict.fromkeys(DefectRates.__dataclass_fields__, 0.0))
    rates = dataclasses.replace(rates, non_manifold_edges=FINS, non_manifold_vertices=BOWTIES)
    edited, _, report = inject_defects(
        mesh, vertices[:, :2] / size, np.random.default_rng(rng_seed), rates
    )
    return edited, report


def test_a_thesis_size_frame_with_fins_and_bowties_costs_its_fills_only() -> None:
    mesh, report = thesis_size_scan()
    assert report["non_manifold_edges"] >= 15 and report["non_manifold_vertices"] >= 5
    cleaned = clean_frame(mesh)
    qc = cleaned.qc
    counts = count_topology(CaptureMesh(cleaned.vertices, cleaned.faces))
    assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
    assert qc["non_manifold_edges_repaired"] == report["non_manifold_edges"]
    wanted = report["non_manifold_edges"] + report["non_manifold_vertices"]
    assert qc["holes_filled"] >= wanted and qc["fill_tests"] >= qc["holes_filled"]
    assert 0 < qc["fill_test_candidate_pairs"] <= PAIRS_PER_NEW_FACE * qc["fill_test_new_faces"]
    assert qc["fill_test_pairs_tested"] <= qc["fill_test_candidate_pairs"]
    # every hole is a repair's: a few dozen faces per fill tried, never the outline's
    # 690 (8 anchor fans and a min-area fill per hole at most)
    assert qc["fill_test_new_faces"] <= 9 * 30 * qc["holes_filled"]
    assert qc["hole_fill_s"] <= qc["repairs_s"]


def test_a_stray_last_v_line_leaves_the_outline_protected() -> None:
    """Deleting the vertex of the file's last ``v`` line (a stray point) must not change
    the keys of the protected boundary edges: before issue #36's fix it did, and a fin
    next to the outline made the cleaner try (and here manage) to fill the outline."""
    size = 9
    vertices, faces = grid(size)
    a, b = vid(1, 1), vid(2, 2)  # an interior edge next to the outline
    tip = len(vertices)
    fin_vertices = np.vstack([vertices, (vertices[a] + vertices[b]) / 2 + [0.0, 0.0, 1.0]])
    fin_faces = np.vstack([faces, [(a, b, tip)]])
    plain = clean_frame(capture(fin_vertices, fin_faces))
    stray = np.vstack([fin_vertices, [[4.0, 4.0, 9.0]]])  # the last v line, no face
    cleaned = clean_frame(capture(stray, fin_faces))
    assert cleaned.qc["non_manifold_edges_repaired"] == 1
    assert cleaned.qc["isolated_vertices_removed"] == plain.qc["isolated_vertices_removed"] + 1
    assert np.array_equal(cleaned.vertices, plain.vertices)
    assert np.array_equal(cleaned.faces, plain.faces)
    assert count_topology(CaptureMesh(cleaned.vertices, cleaned.faces)).boundary_loops == 1
    assert cleaned.qc.get("holes_filled", 0) == plain.qc.get("holes_filled", 0) == 0  # a notch
