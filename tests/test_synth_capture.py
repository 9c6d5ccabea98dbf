"""Synthetic raw captures: one 3dMD frame (fourdface.synth.capture) and its defects
(fourdface.synth.defects)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage, sparse
from scipy.sparse.csgraph import connected_components

from fourdface.io.bayer import BAYER_PATTERNS, bayer_mosaic, demosaic
from fourdface.io.obj import read_obj, write_obj
from fourdface.mesh.capture import CaptureMesh
from fourdface.render import gl
from fourdface.render.gl import RenderContextError
from fourdface.synth import chart, face, texture
from fourdface.synth.capture import RawFrame, capture_frame
from fourdface.synth.defects import DEFECT_KINDS, DefectRates, expected_counts, inject_defects
from fourdface.synth.identity import identity_for
from fourdface.synth.rig import LAYOUTS

TINY = {"n_vertices": 1500, "atlas_size": 512}
ChartFn = Callable[[np.ndarray], np.ndarray]
Source = tuple[ChartFn, ChartFn, ChartFn, ChartFn]
"""Surface, albedo, hole mask and unit normals of a test surface, functions of st."""
MANY_DEFECTS = DefectRates(**dict.fromkeys(DEFECT_KINDS, 3.0))


# --- a stand-in face: a half cylinder with a nose, a mouth slit and dark eyes ---------------


def standin_surface(st: np.ndarray) -> np.ndarray:
    """``(N, 3)`` mm: x = 80 s, y = 110 t, z a bulging half-cylinder with a nose."""
    s, t = st[:, 0], st[:, 1]
    head = 90.0 * np.sqrt(np.clip(1.0 - 0.85 * s**2, 0.0, None))
    chest = np.where(t < -0.5, 25.0 * (t + 0.5), 0.0)
    nose = 22.0 * np.exp(-(s**2) / 0.012 - (t - 0.2) ** 2 / 0.04)
    return np.stack([80.0 * s, 110.0 * t, head + chest + nose - 60.0], axis=1)


def standin_holes(st: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: an open mouth."""
    return (np.abs(st[:, 0]) < 0.22) & (np.abs(st[:, 1] + 0.15) < 0.03)


def standin_albedo(st: np.ndarray) -> np.ndarray:
    """``(N, 3)`` skin with fine ripples, red lips and dark eyes."""
    s, t = st[:, 0], st[:, 1]
    ripple = 0.06 * np.sin(25 * s) * np.cos(19 * t)
    lips = np.exp(-(s**2) / 0.05 - (t + 0.15) ** 2 / 0.004)
    eyes = np.exp(-((np.abs(s) - 0.3) ** 2) / 0.004 - (t - 0.35) ** 2 / 0.002)
    rgb = (
        np.array([0.78, 0.58, 0.48])
        + ripple[:, None]
        + lips[:, None] * np.array([0.03, -0.08, -0.05])
        - eyes[:, None] * np.array([0.3, 0.25, 0.2])
    )
    return np.clip(rgb, 0.0, 1.0)


def standin_normals(st: np.ndarray) -> np.ndarray:
    """``(N, 3)`` unit normals of the stand-in, toward +z."""
    return finite_normals(standin_surface, st)


def face_sources(expression: face.Expression) -> Source:
    """Surface, albedo, holes and normals of subject A of the face model."""
    identity = identity_for("A", 0)

    def surface(st: np.ndarray) -> np.ndarray:
        return face.surface(identity, st, expression)

    def albedo(st: np.ndarray) -> np.ndarray:
        return texture.albedo(identity, st, expression)

    def holes(st: np.ndarray) -> np.ndarray:
        return face.hole_mask(identity, st, expression)

    return surface, albedo, holes, lambda st: finite_normals(surface, st)


def finite_normals(surface: ChartFn, st: np.ndarray, step: float = 1e-4) -> np.ndarray:
    """``(N, 3)`` unit normals ``dp/ds x dp/dt`` of a chart surface at ``st``."""
    ds = surface(st + np.array([step, 0.0])) - surface(st - np.array([step, 0.0]))
    dt = surface(st + np.array([0.0, step])) - surface(st - np.array([0.0, step]))
    normal = np.cross(ds, dt)
    return normal / np.linalg.norm(normal, axis=1, keepdims=True)


SOURCES: dict[str, Source] = {
    "standin": (standin_surface, standin_albedo, standin_holes, standin_normals),
    "face": face_sources(face.Expression.neutral()),
}
OPEN_MOUTH = face_sources(face.Expression(au25=1.0, au26=0.6))


def frame(seed: int, source: Source = SOURCES["standin"], **options: object) -> RawFrame:
    """A frame of ``source`` (surface, albedo, holes, normals) at the tiny preset's size."""
    surface, albedo, holes, _ = source
    return capture_frame(surface, albedo, holes, np.random.default_rng(seed), **(TINY | options))


@pytest.fixture(scope="module", params=sorted(SOURCES))
def source(request: pytest.FixtureRequest) -> Source:
    """Each surface: the stand-in and the face model."""
    return SOURCES[request.param]


@pytest.fixture(scope="module")
def frames(source: Source) -> list[RawFrame]:
    """Two clean frames of the same surface."""
    return [frame(1, source), frame(2, source)]


@pytest.fixture(scope="module")
def defect_frames(source: Source) -> list[RawFrame]:
    """Frames with many defects of every kind."""
    return [frame(seed, source, defect_rates=MANY_DEFECTS) for seed in (3, 4, 5)]


# --- independent measurements on a mesh -----------------------------------------------------


def welded(mesh: CaptureMesh) -> tuple[np.ndarray, np.ndarray]:
    """Positions of the distinct vertices and the faces indexing them (seams welded)."""
    positions, weld = np.unique(mesh.vertices, axis=0, return_inverse=True)
    return positions, weld.ravel()[mesh.faces]


def measure(mesh: CaptureMesh) -> dict[str, int]:
    """Counts of the defect kinds, with the conventions of fourdface.synth.defects."""
    positions, faces = welded(mesh)
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
    repeated |= faces[:, 0] == faces[:, 2]
    corners = positions[faces]
    area = np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    )
    proper = faces[~repeated]
    _, first = np.unique(np.sort(proper, axis=1), axis=0, return_index=True)
    proper = proper[np.sort(first)]
    sides = np.concatenate([proper[:, [0, 1]], proper[:, [1, 2]], proper[:, [2, 0]]])
    edges, edge_of_side, edge_count = np.unique(
        np.sort(sides, axis=1), axis=0, return_inverse=True, return_counts=True
    )
    n = len(positions)
    graph = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), (n, n))
    _, component = connected_components(graph, directed=False)
    return {
        "non_manifold_edges": int(np.sum(edge_count > 2)),
        "non_manifold_vertices": int(np.sum(fans_per_vertex(proper, edge_of_side.ravel()) > 1)),
        "components": len(np.unique(component[proper])),
        "isolated_vertices": len(mesh.vertices) - len(np.unique(mesh.faces)),
        "duplicate_faces": len(faces) - int(repeated.sum()) - len(proper),
        "degenerate_faces": int(np.sum(repeated | (area <= 1e-9 * np.median(area)))),
    }


def fans_per_vertex(faces: np.ndarray, edge_of_side: np.ndarray) -> np.ndarray:
    """Number of fans at each vertex: its corners joined through faces sharing an edge
    at that vertex. ``edge_of_side`` numbers the sides (0-1 of all faces, 1-2, 2-0)."""
    m = len(faces)
    face = np.tile(np.arange(m), 3)
    k = np.repeat([0, 1, 2], m)
    ends = [3 * face + k, 3 * face + (k + 1) % 3]  # the corners at each side's two ends
    order = np.argsort(edge_of_side, kind="stable")
    pair = np.flatnonzero(edge_of_side[order][1:] == edge_of_side[order][:-1])
    i, j = order[pair], order[pair + 1]
    vertex = faces.ravel()
    links = [
        (p[i][vertex[p[i]] == vertex[q[j]]], q[j][vertex[p[i]] == vertex[q[j]]])
        for p in ends
        for q in ends
    ]
    rows, cols = (np.concatenate(side) for side in zip(*links, strict=True))
    corners = sparse.coo_matrix((np.ones(len(rows)), (rows, cols)), (3 * m, 3 * m))
    _, fan = connected_components(corners, directed=False)
    fans = np.unique(np.stack([vertex, fan[np.arange(3 * m)]], axis=1), axis=0)
    return np.bincount(fans[:, 0])


def cross2(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``(N,)`` z components of the cross products of 2D vectors ``(N, 2)``."""
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def in_rect(uv: np.ndarray, rect: tuple[int, int, int, int], size: int) -> np.ndarray:
    """Whether atlas coordinates ``uv (..., 2)`` lie in the pixel rectangle ``rect``."""
    x0, y0, w, h = rect
    x, y = uv[..., 0] * size, (1.0 - uv[..., 1]) * size
    return (x >= x0) & (x <= x0 + w) & (y >= y0) & (y <= y0 + h)


def assert_views_in_rects(raw: RawFrame) -> None:
    """Every corner's vt lies in the atlas rectangle of its face's view."""
    corner_uv = raw.mesh.texcoords[raw.mesh.faces]
    assert raw.view_of_face.min() >= 0
    for k, camera in enumerate(raw.cameras):
        mine = raw.view_of_face == k
        assert mine.any()
        assert in_rect(corner_uv[mine], camera.rect, raw.atlas.shape[0]).all()


# --- the clean frame --------------------------------------------------------------------------


def test_every_frame_is_a_fresh_triangulation(frames: list[RawFrame]) -> None:
    a, b = frames
    assert (len(a.mesh.vertices), len(a.mesh.faces)) != (len(b.mesh.vertices), len(b.mesh.faces))
    assert not {row.tobytes() for row in a.canonical} & {row.tobytes() for row in b.canonical}
    welded_vertices = len(welded(a.mesh)[0])
    assert 0.8 * TINY["n_vertices"] < welded_vertices <= 1.1 * TINY["n_vertices"]


def test_mesh_is_3dmd_style_with_seam_duplicates(frames: list[RawFrame]) -> None:
    mesh, canonical = frames[0].mesh, frames[0].canonical
    n = len(mesh.vertices)
    assert mesh.texcoords.shape == (n, 2) and mesh.normals.shape == (n, 3)
    assert np.array_equal(mesh.face_texcoords, mesh.faces)
    assert np.array_equal(mesh.face_normals, mesh.faces)
    assert canonical.shape == (n, 2) and np.isfinite(canonical).all()
    assert mesh.texture is frames[0].atlas
    _, weld, copies = np.unique(mesh.vertices, axis=0, return_inverse=True, return_counts=True)
    weld = weld.ravel()
    seam = np.flatnonzero(copies[weld] > 1)
    assert seam.size > 0
    assert copies.max() <= len(frames[0].cameras)
    order = seam[np.argsort(weld[seam], kind="stable")]
    first, second = order[:-1], order[1:]
    same = weld[first] == weld[second]
    first, second = first[same], second[same]
    np.testing.assert_array_equal(mesh.vertices[first], mesh.vertices[second])
    np.testing.assert_array_equal(canonical[first], canonical[second])
    assert np.all(np.any(mesh.texcoords[first] != mesh.texcoords[second], axis=1))


def test_faces_point_toward_the_cameras(frames: list[RawFrame]) -> None:
    mesh = frames[0].mesh
    corners = mesh.vertices[mesh.faces]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    toward = np.stack([frames[0].cameras[k].position for k in frames[0].view_of_face])
    assert np.all(np.sum(normal * (toward - corners.mean(axis=1)), axis=1) > 0)


def test_clean_frame_is_one_manifold_component(frames: list[RawFrame]) -> None:
    for raw in frames:
        assert measure(raw.mesh) == expected_counts(dict.fromkeys(DEFECT_KINDS, 0))
        assert raw.defects == dict.fromkeys(DEFECT_KINDS, 0)


def test_faces_of_a_view_have_their_vt_in_its_rectangle(frames: list[RawFrame]) -> None:
    for raw in frames:
        assert_views_in_rects(raw)


def test_atlas_layouts_differ_and_do_not_overlap(frames: list[RawFrame]) -> None:
    layouts = [raw.layout for raw in frames] + [frame(seed).layout for seed in (6, 7)]
    assert {layout["kind"] for layout in layouts} == set(LAYOUTS)
    assert len({str(layout["rects"]) for layout in layouts}) == len(layouts)
    for layout in layouts:
        size = layout["atlas_size"]
        used = np.zeros((size, size), dtype=int)
        for x0, y0, w, h in layout["rects"].values():
            assert x0 >= 0 and y0 >= 0 and x0 + w <= size and y0 + h <= size
            used[y0 : y0 + h, x0 : x0 + w] += 1
        assert used.max() == 1
        assert sorted(layout["order"]) == sorted(layout["rects"])
        assert json.loads(json.dumps(layout)) == layout


def expected_colour(raw: RawFrame, source: Source, bary: np.ndarray) -> np.ndarray:
    """``(m, 3)``: albedo times shading times gain at barycentric points of the triangles,
    with the renderer's normal (the corners' surface normals interpolated)."""
    _, albedo, _, normals = source
    faces = raw.mesh.faces
    st = np.einsum("mk,mkd->md", bary, raw.canonical[faces])
    normal = np.einsum("mk,mkd->md", bary, normals(raw.canonical)[faces])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    colour = np.empty((len(faces), 3))
    for k, camera in enumerate(raw.cameras):
        mine = raw.view_of_face == k
        shade = texture.shade(normal[mine], camera.light_dir)
        colour[mine] = albedo(st[mine]) * shade[:, None] * camera.gain
    return np.clip(colour, 0.0, 1.0)


def test_atlas_pixels_are_albedo_times_shading(source: Source, frames: list[RawFrame]) -> None:
    """The pixel nearest a triangle's uv centroid shows the albedo and shading at the
    chart point the renderer interpolates there, up to sensor noise and 8-bit rounding."""
    raw = frames[0]
    size = raw.atlas.shape[0]
    corners = raw.mesh.texcoords[raw.mesh.faces] * size
    corners[..., 1] = size - corners[..., 1]  # atlas pixels, y down
    centre = np.floor(corners.mean(axis=1)) + 0.5
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    area = cross2(b - a, c - a)
    bary = np.stack([cross2(b - centre, c - centre), cross2(c - centre, a - centre)], axis=1)
    bary = np.column_stack([bary, area - bary.sum(axis=1)]) / area[:, None]
    inside = (bary >= 0).all(axis=1)
    assert inside.mean() > 0.95
    pixel = raw.atlas[centre[:, 1].astype(int), centre[:, 0].astype(int)] / 255.0
    error = np.abs(pixel - expected_colour(raw, source, bary))[inside]
    assert np.median(error) < 0.006
    assert np.quantile(error, 0.99) < 0.03


def test_atlas_colour_at_the_uv_centroid_is_that_at_the_chart_centroid(
    source: Source, frames: list[RawFrame]
) -> None:
    """The property later stages rely on: the atlas sampled at a triangle's uv centroid
    is the albedo times shading at its chart centroid (up to texture finer than a texel)."""
    raw = frames[0]
    size = raw.atlas.shape[0]
    uv = raw.mesh.texcoords[raw.mesh.faces].mean(axis=1)
    pixel = np.stack([(1.0 - uv[:, 1]) * size - 0.5, uv[:, 0] * size - 0.5])
    sampled = np.stack(
        [ndimage.map_coordinates(raw.atlas[..., c] / 255.0, pixel, order=1) for c in range(3)],
        axis=1,
    )
    centroid = np.full((len(uv), 3), 1.0 / 3.0)
    error = np.abs(sampled - expected_colour(raw, source, centroid))
    assert np.median(error) < 0.01
    assert np.quantile(error, 0.9) < 0.04


def test_no_triangle_spans_a_hole() -> None:
    holes = OPEN_MOUTH[2]
    raw = frame(11, OPEN_MOUTH)
    st = raw.canonical[raw.mesh.faces]
    probes = np.concatenate([st.mean(axis=1), (st + st[:, [1, 2, 0]]).reshape(-1, 2) / 2])
    assert not holes(probes).any()
    axis = np.linspace(-0.3, 0.3, 61)
    mouth = np.stack(np.meshgrid(axis, axis + chart.T_MOUTH), axis=-1).reshape(-1, 2)
    assert holes(mouth).sum() > 20
    assert measure(raw.mesh) == expected_counts(dict.fromkeys(DEFECT_KINDS, 0))


def test_views_and_layout_options() -> None:
    raw = frame(8, views=2, layout="stacked")
    assert [camera.name for camera in raw.cameras] == ["left", "right"]
    assert raw.layout["kind"] == "stacked"
    assert set(np.unique(raw.view_of_face)) == {0, 1}
    assert_views_in_rects(raw)
    with pytest.raises(ValueError, match="views"):
        frame(8, views=4)
    with pytest.raises(ValueError, match="layout"):
        frame(8, layout="mosaic")


def test_same_seed_gives_the_same_frame(source: Source, frames: list[RawFrame]) -> None:
    again = frame(1, source)
    for name in ("vertices", "faces", "texcoords", "normals"):
        np.testing.assert_array_equal(getattr(again.mesh, name), getattr(frames[0].mesh, name))
    np.testing.assert_array_equal(again.canonical, frames[0].canonical)
    np.testing.assert_array_equal(again.atlas, frames[0].atlas)
    assert again.layout == frames[0].layout


def test_obj_round_trip(frames: list[RawFrame], tmp_path: Path) -> None:
    mesh = frames[0].mesh
    back = read_obj(write_obj(mesh, tmp_path / "frame_0001.obj", texture_format="bmp"))
    assert back.texture_path.name == "frame_0001.bmp"
    for name in ("vertices", "faces", "texcoords", "face_texcoords", "normals", "face_normals"):
        np.testing.assert_array_equal(getattr(back, name), getattr(mesh, name))
    np.testing.assert_array_equal(back.texture, frames[0].atlas)


SENSOR_LAYOUT = {"RG": "RGGB", "BG": "BGGR", "GR": "GRBG", "GB": "GBRG"}
"""Filter colours of each 2x2 cell, row by row, per sensor pattern."""


def test_bayer_mosaic_is_what_demosaic_inverts(frames: list[RawFrame]) -> None:
    image = frames[0].view_image(0)
    x0, y0, w, h = frames[0].cameras[0].rect
    np.testing.assert_array_equal(image, frames[0].atlas[y0 : y0 + h, x0 : x0 + w])
    inner = (slice(2, -2), slice(2, -2))
    for pattern in BAYER_PATTERNS:
        raw = bayer_mosaic(image, pattern)
        colour = demosaic(raw, pattern)
        for (row, col), letter in zip(np.ndindex(2, 2), SENSOR_LAYOUT[pattern], strict=True):
            channel = "RGB".index(letter)
            cell = (slice(row, None, 2), slice(col, None, 2))
            np.testing.assert_array_equal(raw[cell], image[cell][..., channel])
            np.testing.assert_array_equal(colour[inner][cell][..., channel], raw[inner][cell])
    with pytest.raises(ValueError, match="pattern"):
        bayer_mosaic(image, "RR")


def test_render_context_failure_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_egl(**_: object) -> None:
        raise RuntimeError("no EGL display")

    monkeypatch.setattr(gl.moderngl, "create_standalone_context", no_egl)
    with pytest.raises(RenderContextError, match=r"EGL.*libegl1"):
        gl.create_context()


# --- defects ------------------------------------------------------------------------------


def test_defect_counts_match_the_report(defect_frames: list[RawFrame]) -> None:
    for raw in defect_frames:
        assert sum(raw.defects.values()) > 0
        assert measure(raw.mesh) == expected_counts(raw.defects)


def test_every_kind_of_defect_is_injected(defect_frames: list[RawFrame]) -> None:
    for kind in DEFECT_KINDS:
        assert any(raw.defects[kind] > 0 for raw in defect_frames), kind


def test_defects_keep_the_3dmd_convention(defect_frames: list[RawFrame]) -> None:
    for raw in defect_frames:
        mesh = raw.mesh
        n = len(mesh.vertices)
        assert raw.canonical.shape == (n, 2)
        assert mesh.texcoords.shape == (n, 2) and mesh.normals.shape == (n, 3)
        assert np.array_equal(mesh.face_texcoords, mesh.faces)
        assert np.array_equal(mesh.face_normals, mesh.faces)
        assert_views_in_rects(raw)
        fragments = np.isnan(raw.canonical).all(axis=1)
        assert fragments.any() == (raw.defects["small_components"] > 0)
        assert not np.isnan(raw.canonical[~fragments]).any()


def test_defects_lie_off_the_central_face(frames: list[RawFrame]) -> None:
    raw = frames[0]
    mesh, canonical, report = inject_defects(
        raw.mesh, raw.canonical, np.random.default_rng(10), MANY_DEFECTS
    )
    keys = {row.tobytes() for row in raw.mesh.vertices}
    new = np.array([row.tobytes() not in keys for row in mesh.vertices])
    st = canonical[new & ~np.isnan(canonical).any(axis=1)]
    assert len(st) > 0
    central = (np.abs(st[:, 0]) < 0.5) & (st[:, 1] > -0.35) & (st[:, 1] < 0.7)
    assert not central.any()
    assert sum(report.values()) > 0


def test_no_defects_at_zero_rates(frames: list[RawFrame]) -> None:
    raw = frames[0]
    zero = DefectRates(**dict.fromkeys(DEFECT_KINDS, 0.0))
    mesh, canonical, report = inject_defects(
        raw.mesh, raw.canonical, np.random.default_rng(0), zero
    )
    assert report == dict.fromkeys(DEFECT_KINDS, 0)
    np.testing.assert_array_equal(mesh.vertices, raw.mesh.vertices)
    np.testing.assert_array_equal(mesh.faces, raw.mesh.faces)
    np.testing.assert_array_equal(canonical, raw.canonical)


def test_inject_defects_needs_one_vt_per_v(frames: list[RawFrame]) -> None:
    mesh = frames[0].mesh
    meshlab = CaptureMesh(mesh.vertices, mesh.faces, mesh.texcoords, mesh.face_texcoords[:, ::-1])
    with pytest.raises(ValueError, match="texcoords"):
        inject_defects(meshlab, frames[0].canonical, np.random.default_rng(0), MANY_DEFECTS)
    with pytest.raises(ValueError, match="canonical"):
        inject_defects(mesh, frames[0].canonical[1:], np.random.default_rng(0), MANY_DEFECTS)
