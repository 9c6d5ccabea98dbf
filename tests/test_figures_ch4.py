"""The chapter 4 figures' helpers and drawing functions on small meshes the tests make."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fourdface.figures import ch4, ch4_analysis
from fourdface.io.obj import read_obj, write_obj
from fourdface.mesh.capture import CaptureMesh
from fourdface.stages.figures_ch4 import CUT_PATCH, repair_figure, usable_frames

N = 12
LEFT, RIGHT = (4, 60, 2, 30), (4, 60, 34, 62)  # camera images: rows, columns of a 64 px atlas


def _grid(n: int = N) -> tuple[np.ndarray, np.ndarray]:
    return ch4_analysis.sheet(n)


def _at(i: int, j: int) -> int:
    return j * N + i


def _atlas(boxes) -> np.ndarray:
    atlas = np.zeros((64, 64, 3), dtype=np.uint8)
    for r0, r1, c0, c1 in boxes:
        atlas[r0:r1, c0:c1] = 70
    return atlas


def _two_view_frame() -> tuple[CaptureMesh, np.ndarray, np.ndarray]:
    """A 3dMD-style frame: the sheet's left half textured from the left camera image,
    the right half from the right one; seam vertices repeated once per view."""
    vertices, faces = _grid()
    view = (vertices[faces].mean(axis=1)[:, 0] > (N - 1) / 2).astype(int)
    lines: dict[tuple[int, int], int] = {}
    for f, v in zip(faces, view, strict=True):
        for corner in f:
            lines.setdefault((int(corner), int(v)), len(lines))
    rows = np.array(list(lines))
    uv = np.empty((len(rows), 2))
    for k, (corner, v) in enumerate(rows):
        r0, r1, c0, c1 = (LEFT, RIGHT)[v]
        x, y = vertices[corner, :2] / (N - 1)
        uv[k] = [(c0 + 1 + x * (c1 - c0 - 3)) / 64, 1 - (r0 + 1 + (1 - y) * (r1 - r0 - 3)) / 64]
    raw_faces = np.array(
        [[lines[(int(c), int(v))] for c in f] for f, v in zip(faces, view, strict=True)]
    )
    mesh = CaptureMesh(
        vertices[rows[:, 0]],
        raw_faces,
        texcoords=uv,
        face_texcoords=raw_faces,
        texture=_atlas([LEFT, RIGHT]),
    )
    seam = np.flatnonzero(np.bincount(rows[:, 0], minlength=len(vertices)) > 1)
    return mesh, view, seam


def test_atlas_views_and_layouts() -> None:
    boxes = ch4_analysis.atlas_views(_atlas([RIGHT, LEFT]))
    assert boxes.tolist() == [list(LEFT), list(RIGHT)]  # left to right
    assert ch4_analysis.atlas_layout(boxes) == "side_by_side"
    stacked = ch4_analysis.atlas_views(_atlas([(2, 20, 10, 40), (30, 60, 2, 30), (30, 62, 34, 62)]))
    assert stacked[:, 0].tolist() == [2, 30, 30] and stacked[1:, 2].tolist() == [2, 34]
    assert ch4_analysis.atlas_layout(stacked) == "stacked"
    # a speck smaller than min_share is no camera image
    speck = _atlas([LEFT])
    speck[0:2, 40:42] = 200
    assert len(ch4_analysis.atlas_views(speck)) == 1


def test_views_seams_and_welded_uv() -> None:
    mesh, view, seam = _two_view_frame()
    boxes = ch4_analysis.atlas_views(mesh.texture)
    assert np.array_equal(ch4_analysis.face_views(mesh.corner_uv, boxes, mesh.texture.shape), view)
    assert not ch4_analysis.cross_view_faces(mesh.corner_uv, boxes, mesh.texture.shape).any()
    _, seams = ch4.texture_seams_figure(mesh, boxes)
    assert seams["faces"].tolist() == np.bincount(view).tolist()
    assert seams["seam_v_lines"].tolist() == [len(seam), len(seam)]
    _, duplicates = ch4.duplicate_vertices_figure(mesh, boxes)
    row = duplicates.iloc[0]
    assert row["duplicate_v_lines"] == len(seam) > 0
    # welded, the right view's faces at the seam take the left view's uv there
    at_seam = np.isin(ch4_analysis.WeldedFrame.of(mesh).faces, seam).any(axis=1) & (view == 1)
    assert 0 < row["faces_spanning_views_when_welded"] <= at_seam.sum()


def _cases(vertices, faces, cleaned_faces):
    raw = CaptureMesh(vertices, faces)
    welded = ch4_analysis.WeldedFrame.of(raw)
    used = np.unique(cleaned_faces)
    remap = np.full(len(vertices), -1)
    remap[used] = np.arange(len(used))
    in_raw = ch4_analysis.cleaned_in_raw(welded, vertices[used])[remap[cleaned_faces]]
    return welded, in_raw, ch4_analysis.find_repair_cases(welded, in_raw)


def _without(faces, vertices_gone) -> np.ndarray:
    return faces[~np.isin(faces, vertices_gone).any(axis=1)]


def test_finds_a_non_manifold_edge_and_what_its_repair_did() -> None:
    vertices, faces = _grid()
    a, b = _at(5, 5), _at(6, 5)
    vertices = np.vstack([vertices, [5.5, 5.2, 1.5]])
    raw_faces = np.vstack([faces, [[a, b, len(vertices) - 1]]])
    cleaned = _without(faces, [a, b])
    ring = np.unique(faces[np.isin(faces, [a, b]).any(axis=1)])
    ring = ring[~np.isin(ring, [a, b])]
    fill = np.array([[ring[0], ring[k], ring[k + 1]] for k in range(1, len(ring) - 1)])
    welded, in_raw, cases = _cases(vertices, raw_faces, np.vstack([cleaned, fill]))
    kinds = [c.kind for c in cases]
    assert kinds.count("non_manifold_edge") == 1
    case = cases[kinds.index("non_manifold_edge")]
    np.testing.assert_allclose(case.centre, 0.5 * (vertices[a] + vertices[b]))
    assert len(case.defect_faces) == 3
    removed, added = ch4_analysis.repair_difference(welded, in_raw)
    assert removed.sum() == len(raw_faces) - len(cleaned) and added.sum() == len(fill)
    assert ch4_analysis.added_near(welded, in_raw, case) > 0
    _, table = ch4.repair_cases_figure([welded], [in_raw], [case], ["frame"])
    assert table.loc[0, "faces_added"] == ch4_analysis.added_near(welded, in_raw, case)
    assert table.loc[0, "faces_removed"] > 0


def test_tells_the_non_manifold_vertex_cases_apart() -> None:
    vertices, faces = _grid()
    c = _at(5, 5)
    around = np.flatnonzero((faces == c).any(axis=1))
    # bowtie: two opposite faces of c's six kept
    bowtie = np.delete(faces, around[[1, 2, 4, 5]], axis=0)
    # pinched: two vertices with c as their single common neighbour deleted
    pinched = _without(faces, [_at(4, 5), _at(6, 5)])
    # hole with faces: c deleted, an island of two faces attached to a rim vertex
    island = np.array([[5.3, 5.2, 0.1], [5.5, 4.7, 0.1], [5.0, 4.6, 0.1]])
    k = len(vertices)
    hole = np.vstack([_without(faces, [c]), [[_at(4, 5), k, k + 2], [k, k + 1, k + 2]]])
    expected = {
        "non_manifold_vertex": (vertices, bowtie),
        "pinched_hole": (vertices, pinched),
        "hole_with_faces": (np.vstack([vertices, island]), hole),
    }
    for kind, (v, f) in expected.items():
        _, _, cases = _cases(v, f, _without(f, [c]))
        assert [case.kind for case in cases] == [kind], kind
        centre = v[_at(4, 5)] if kind == "hole_with_faces" else v[c]
        np.testing.assert_allclose(cases[0].centre, centre)


def test_regular_hole_is_a_fill_away_from_raw_holes() -> None:
    vertices, faces = _grid()
    c = _at(5, 5)
    ring = [_at(6, 5), _at(6, 6), _at(5, 6), _at(4, 5), _at(4, 4), _at(5, 4)]
    fill = np.array([[ring[0], ring[k], ring[k + 1]] for k in range(1, 5)])
    welded, in_raw, cases = _cases(vertices, faces, np.vstack([_without(faces, [c]), fill]))
    assert [case.kind for case in cases] == ["regular_hole"]
    np.testing.assert_allclose(cases[0].centre, vertices[ring].mean(axis=0))
    _, table = ch4.repair_cases_figure([welded], [in_raw], cases, ["frame"])
    assert table.loc[0, ["faces_removed", "faces_added"]].tolist() == [6, 4]
    # the same fill at the sheet's edge, where the raw frame had its boundary, is no
    # regular hole
    edge = [_at(1, 0), _at(1, 1), _at(0, 1), _at(0, 0)]
    cleaned = np.vstack([_without(faces, [_at(0, 0)]), [[edge[0], edge[1], edge[2]]]])
    assert not _cases(vertices, faces, cleaned)[2]


def test_cleaned_vertices_must_be_raw_positions() -> None:
    vertices, faces = _grid()
    welded = ch4_analysis.WeldedFrame.of(CaptureMesh(vertices, faces))
    with pytest.raises(ValueError, match="1 cleaned vertices"):
        ch4_analysis.cleaned_in_raw(welded, np.vstack([vertices[:3], [[0.5, 0.5, 0.0]]]))


def test_loops_and_the_pinned_map() -> None:
    vertices, faces = _grid()
    faces = _without(faces, [_at(5, 5)])
    loops = ch4_analysis.loop_table(vertices, faces)
    assert sorted(loops["vertices"]) == [6, 4 * (N - 1)]
    outline = loops.loc[loops["outline"]].iloc[0]
    assert outline["vertices"] == 4 * (N - 1) and bool(outline["by_perimeter"])
    np.testing.assert_allclose(outline["perimeter_mm"], 4 * (N - 1), rtol=1e-3)
    inner = int(loops.index[~loops["outline"]][0])
    uv = ch4_analysis.pinned_map(vertices, faces, loops.attrs["loops"], inner)
    ring = loops.attrs["loops"][inner]
    np.testing.assert_allclose(np.linalg.norm(uv[ring] - 0.5, axis=1), 0.5, atol=1e-9)
    assert uv.min() >= 0 and uv.max() <= 1
    identity = vertices[:, :2] / (N - 1)
    assert ch4_analysis.stretch_ratio(vertices, faces, identity) < 1.1
    assert ch4_analysis.stretch_ratio(vertices, faces, uv) > 10


def test_scaled_uv_table() -> None:
    atlas = _atlas([LEFT, RIGHT])
    boxes = ch4_analysis.atlas_views(atlas)
    before = np.array([[[0.1, 0.5], [0.12, 0.52], [0.8, 0.5]]])  # one corner in the right image
    after = before.copy()
    after[0, 2] = [0.2, 0.5]
    fig, table = ch4.scaled_uv_figure(atlas, boxes, before, after, threshold=0.25)
    assert table[["spans_views_before", "spans_views_after"]].iloc[0].tolist() == [True, False]
    np.testing.assert_allclose(table["perimeter_before"], ch4.uv_perimeter(before))
    assert len(fig.axes) == 2


def test_usable_frames_skips_failed_and_replaced_frames(tmp_path) -> None:
    chunk = tmp_path / "0000"
    chunk.mkdir()
    for k in range(3):
        (chunk / f"frame_{k:05d}.obj").write_text("")
    qc = tmp_path / "qc.csv"
    pd.DataFrame(
        {
            "frame": [0, 1, 2],
            "raw": ["a.obj", "b.obj", "c.obj"],
            "ok": [False, True, True],
            "replaced": [True, True, False],
        }
    ).to_csv(qc, index=False)
    assert usable_frames(qc, chunk) == [("c.obj", chunk / "frame_00002.obj")]
    pd.read_csv(qc).assign(replaced=True).to_csv(qc, index=False)
    with pytest.raises(ValueError, match="cleaned from itself"):
        usable_frames(qc, chunk)


def test_sheet_and_cut_patches() -> None:
    positions, faces = ch4_analysis.sheet(4)
    assert positions.shape == (16, 3) and faces.shape == (18, 3)
    corners = positions[faces]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert (normal[:, 2] > 0).all()  # every face towards +z
    for kind in ch4.CASE_TITLES:
        v, f = ch4_analysis.cut_patch(kind)
        welded = ch4_analysis.WeldedFrame.of(CaptureMesh(v, f))
        kinds = {c.kind for c in ch4_analysis.find_repair_cases(welded, welded.faces)}
        assert kind in kinds or kind == "regular_hole", kind  # holes appear once repaired
    with pytest.raises(ValueError, match="no cut patch"):
        ch4_analysis.cut_patch("hole")


def test_repair_figure_cuts_a_patch_where_the_run_has_no_defect(tmp_path) -> None:
    positions, faces = ch4_analysis.sheet()
    raw, chunk = tmp_path / "raw", tmp_path / "0000"
    raw.mkdir()
    chunk.mkdir()
    write_obj(CaptureMesh(positions, faces), raw / "frame_0.obj")
    write_obj(CaptureMesh(positions, faces), chunk / "frame_00000.obj")
    qc = tmp_path / "qc.csv"
    pd.DataFrame({"frame": [0], "raw": ["frame_0.obj"], "ok": [True]}).to_csv(qc, index=False)
    png, csv = tmp_path / "fig.png", tmp_path / "fig.csv"
    table = repair_figure("fig4_16_pinched_holes", raw, chunk, qc, png, csv)
    assert table["frame"].tolist() == [CUT_PATCH] and table.loc[0, "faces_added"] > 0
    assert png.stat().st_size > 0 and pd.read_csv(csv).equals(table)


def test_repair_figure_reads_a_raw_frame_in_metres_in_mm(tmp_path) -> None:
    """A data root in metres: the raw frame read with its mm_per_unit has the positions
    of its cleaned frame (mm), as the cleaning read it; read in metres, it has none."""
    positions, faces = ch4_analysis.sheet()
    raw, chunk = tmp_path / "raw", tmp_path / "0000"
    raw.mkdir()
    chunk.mkdir()
    write_obj(CaptureMesh(positions / 1000.0, faces), raw / "frame_0.obj")
    cleaned = read_obj(raw / "frame_0.obj", mm_per_unit=1000.0)
    write_obj(cleaned, chunk / "frame_00000.obj")
    qc = tmp_path / "qc.csv"
    pd.DataFrame({"frame": [0], "raw": ["frame_0.obj"], "ok": [True]}).to_csv(qc, index=False)
    png, csv = tmp_path / "fig.png", tmp_path / "fig.csv"
    figure = "fig4_16_pinched_holes"
    table = repair_figure(figure, raw, chunk, qc, png, csv, mm_per_unit=1000.0)
    assert table["frame"].tolist() == [CUT_PATCH]
    with pytest.raises(ValueError, match="not positions of the raw frame"):
        repair_figure(figure, raw, chunk, qc, png, csv)
