"""The hole fills' self-intersection test costs work bounded by the fills (issue #36).

Counts, not the clock: a fill test's work is the number of box pairs the face tree
compares (``qc["fill_test_candidate_pairs"]``), which must grow with the fills' faces,
not with the mesh around them.
"""

from __future__ import annotations

import numpy as np
from mesh_cases import grid

from fourdface.io.obj import CaptureMesh
from fourdface.mesh import clean_frame, count_topology
from fourdface.synth.defects import _Editor

PAIRS_PER_NEW_FACE = 250
"""Box pairs a fill's face may cost: a tree's depth (about 13 levels for 60,000 faces)
times the few nodes near a face's box per level, and its leaves' faces; or, in a round's
first tests, which scan instead of building the tree, the faces near the fill (those
with a vertex in its box enlarged by its longest side, about 20 for a small hole)."""


def thesis_size_scan(size: int = 174, rng_seed: int = 0) -> CaptureMesh:
    """A ``size`` x ``size`` grid (30,276 vertices, 59,858 faces at 174: a thesis frame)
    on a bumpy dome, 3dMD style (one ``vt`` and ``vn`` per ``v``), with 25 fins and 20
    bowties placed by the synthetic generator's defect code."""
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
    editor = _Editor(mesh, vertices[:, :2] / size)
    rng = np.random.default_rng(rng_seed)
    made = [any(editor.fin(rng) for _ in range(30)) for _ in range(25)]
    made += [any(editor.bowtie(rng) for _ in range(30)) for _ in range(20)]
    assert all(made)
    edited, _ = editor.build(rng)
    return edited


def test_a_thesis_size_frame_with_fins_and_bowties_costs_its_fills_only() -> None:
    cleaned = clean_frame(thesis_size_scan())
    qc = cleaned.qc
    counts = count_topology(CaptureMesh(cleaned.vertices, cleaned.faces))
    assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
    assert qc["non_manifold_edges_repaired"] == 25
    assert qc["holes_filled"] >= 45 and qc["fill_tests"] >= qc["holes_filled"]
    assert 0 < qc["fill_test_candidate_pairs"] <= PAIRS_PER_NEW_FACE * qc["fill_test_new_faces"]
    assert qc["fill_test_pairs_tested"] <= qc["fill_test_candidate_pairs"]
    assert qc["hole_fill_s"] <= qc["repairs_s"]
