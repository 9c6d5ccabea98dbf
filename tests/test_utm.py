"""Unified Texture Map (fourdface.utm): flattening onto the square and the UTM image."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

import cv2
import numpy as np
import pytest
from scipy import ndimage, sparse
from scipy.sparse.linalg import spsolve

from fourdface.synth import chart, face, texture
from fourdface.synth.capture import capture_frame
from fourdface.synth.identity import identity_for
from fourdface.utm import (
    FlattenError,
    UnifiedTextureMap,
    make_utm,
    parameterize,
    render_utm,
    split_loops,
)
from fourdface.utm.boundary import cap_holes
from fourdface.utm.flatten import EAR_MARGIN, laplacian_weights
from fourdface.utm.render import dilate

flatten_module = importlib.import_module("fourdface.utm.flatten")
"""The module (``fourdface.utm.flatten`` names the function)."""

SIZE = 512
"""UTM side in the tests, texels."""
COLOUR_BOUNDS = {0.5: 1 / 255, 0.95: 3 / 255, 0.99: 6 / 255}
"""Quantiles of |UTM - atlas| at face centroids, per channel. Measured at 512^2 on the
fixture frame: 0.22, 1.1 and 2.9 /255 (256^2: 0.35, 2.7, 6.0; 1024^2: 0.19, 0.61, 1.6);
the residue is bilinear resampling of fine texture (pores, stubble) at another rate."""


@dataclass(frozen=True)
class Frame:
    """A welded synthetic capture: the cleaned frame a UTM is made from."""

    vertices: np.ndarray
    faces: np.ndarray
    corner_uv: np.ndarray
    atlas: np.ndarray
    st: np.ndarray


@pytest.fixture(scope="module")
def frame() -> Frame:
    """Subject A with the mouth open, 1500 vertices, 512^2 atlas, no defects."""
    identity = identity_for("A", 0)
    expression = face.Expression(au25=1.0, au26=0.6)
    raw = capture_frame(
        lambda st: face.surface(identity, st, expression),
        lambda st: texture.albedo(identity, st, expression),
        lambda st: face.hole_mask(identity, st, expression),
        np.random.default_rng(1),
        n_vertices=1500,
        atlas_size=512,
    )
    positions, first, weld = np.unique(
        raw.mesh.vertices, axis=0, return_index=True, return_inverse=True
    )
    faces = weld.ravel()[raw.mesh.faces]
    corner_uv = raw.mesh.texcoords[raw.mesh.faces]
    return Frame(positions, faces, corner_uv, raw.atlas, raw.canonical[first])


@pytest.fixture(scope="module")
def utm(frame: Frame) -> UnifiedTextureMap:
    return make_utm(frame.vertices, frame.faces, frame.corner_uv, frame.atlas, size=SIZE)


# --- independent measurements -----------------------------------------------------------


def loops_of(faces: np.ndarray) -> list[list[int]]:
    """Boundary loops: edges used by one face, chained head to tail."""
    half = {(a, b) for a, b in zip(faces.ravel(), np.roll(faces, -1, axis=1).ravel(), strict=True)}
    following = {a: b for a, b in half if (b, a) not in half}
    loops, seen = [], set()
    for start in following:
        if start in seen:
            continue
        loop, vertex = [start], following[start]
        while vertex != start:
            loop.append(vertex)
            vertex = following[vertex]
        seen.update(loop)
        loops.append(loop)
    return loops


def uv_areas(uv: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed areas of the uv triangles."""
    a, b, c = uv[faces[:, 0]], uv[faces[:, 1]], uv[faces[:, 2]]
    return 0.5 * ((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])


def sample(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear RGB in [0, 1] of an image (row 0 top) at OBJ uv (v up) ``(N, 2)``."""
    h, w = image.shape[:2]
    pixel = np.stack([(1.0 - uv[:, 1]) * h - 0.5, uv[:, 0] * w - 0.5])
    channels = [
        ndimage.map_coordinates(image[..., c] / 255.0, pixel, order=1, mode="nearest")
        for c in range(3)
    ]
    return np.stack(channels, axis=1)


def hole_near(frame: Frame, st: tuple[float, float]) -> list[int]:
    """The boundary loop whose chart centroid is nearest ``st``."""
    loops = loops_of(frame.faces)
    gaps = [np.linalg.norm(frame.st[loop].mean(axis=0) - st) for loop in loops]
    return loops[int(np.argmin(gaps))]


# --- the synthetic frame ------------------------------------------------------------------


def test_uv_fills_the_square_without_flips(frame: Frame, utm: UnifiedTextureMap) -> None:
    assert utm.uv.shape == (len(frame.vertices), 2)
    assert (utm.uv >= 0).all() and (utm.uv <= 1).all()
    area = uv_areas(utm.uv, frame.faces)
    assert area.min() > 1e-3 * np.median(area)  # no flipped, no degenerate triangle
    assert utm.flipped == 0 and utm.degenerate == 0
    assert 0.9 < area.sum() <= 1.0  # the square minus the capped holes


def test_outline_is_the_heads_and_lies_on_the_square(frame: Frame, utm: UnifiedTextureMap) -> None:
    bottom = int(np.argmin(frame.vertices[:, 1]))  # the chest's lower edge
    outline = next(loop for loop in loops_of(frame.faces) if bottom in loop)
    assert set(utm.flattening.loops.outer.tolist()) == set(outline)
    uv = utm.uv[outline]
    to_border = np.minimum(np.minimum(uv, 1.0 - uv)[:, 0], np.minimum(uv, 1.0 - uv)[:, 1])
    assert to_border.max() <= EAR_MARGIN + 1e-12
    inside = np.setdiff1d(np.arange(len(frame.vertices)), outline)
    assert (np.minimum(utm.uv[inside], 1.0 - utm.uv[inside]) > 0).all()
    np.testing.assert_allclose(
        np.sort(utm.uv[utm.flattening.corners], axis=0)[[0, -1]],
        [[EAR_MARGIN, EAR_MARGIN], [1 - EAR_MARGIN, 1 - EAR_MARGIN]],
        atol=1e-12,
    )


def test_face_is_upright_and_not_mirrored(frame: Frame, utm: UnifiedTextureMap) -> None:
    """Chart s runs to the subject's left (x), t up (y): so do u and v."""
    s, t = frame.st[:, 0], frame.st[:, 1]
    assert np.corrcoef(s, utm.uv[:, 0])[0, 1] > 0.9  # subject's left on the image's right
    assert np.corrcoef(t, utm.uv[:, 1])[0, 1] > 0.9  # head at the top


@pytest.mark.parametrize(
    "st", [(-chart.S_EYE, chart.T_EYE), (chart.S_EYE, chart.T_EYE), (0.0, chart.T_MOUTH)]
)
def test_eyes_and_mouth_stay_open(
    frame: Frame, utm: UnifiedTextureMap, st: tuple[float, float]
) -> None:
    hole = hole_near(frame, st)
    assert len(hole) >= 6
    assert np.linalg.norm(frame.st[hole].mean(axis=0) - st) < 0.05
    polygon = utm.uv[hole]
    area = 0.5 * np.sum(
        polygon[:, 0] * np.roll(polygon[:, 1], -1) - np.roll(polygon[:, 0], -1) * polygon[:, 1]
    )
    assert area < -1e-4  # open, and clockwise: a hole
    centre = sample(utm.image, polygon.mean(axis=0)[None])
    assert centre.max() < 0.05  # not filled: background


def test_utm_colours_are_the_atlas_colours(frame: Frame, utm: UnifiedTextureMap) -> None:
    """The UTM at a face's uv centroid shows the atlas at the face's atlas centroid."""
    here = sample(utm.image, utm.uv[frame.faces].mean(axis=1))
    there = sample(frame.atlas, frame.corner_uv.mean(axis=1))
    error = np.abs(here - there)
    for quantile, bound in COLOUR_BOUNDS.items():
        assert np.quantile(error, quantile) < bound, quantile


def test_dilate_fills_rings_with_the_mean_of_covered_neighbours() -> None:
    covered = np.zeros((7, 7), dtype=bool)
    covered[3, 2:4] = True
    rgb = np.full((7, 7, 3), 255, dtype=np.uint8)  # uncovered texels are ignored
    rgb[3, 2], rgb[3, 3] = (10, 20, 30), (20, 40, 60)
    out = dilate(rgb, covered, 2)
    assert (out[3, 2] == [10, 20, 30]).all() and (out[3, 3] == [20, 40, 60]).all()
    assert (out[2, 2] == [15, 30, 45]).all()  # ring 1: mean of both covered neighbours
    assert (out[3, 1] == [10, 20, 30]).all() and (out[3, 4] == [20, 40, 60]).all()
    # ring 2 averages ring 1's texels: (3, 0) sees (2, 1), (3, 1), (4, 1), all (10, 20, 30)
    assert (out[3, 0] == [10, 20, 30]).all()
    assert (out[0] == 0).all() and (out[:, 6] == 0).all()  # beyond two rings: black


def test_dilate_equals_the_whole_image_box_filter() -> None:
    """The ring-by-ring dilation gives, texel for texel, the whole-image box-filter one."""
    rng = np.random.default_rng(2)
    border = cv2.BORDER_CONSTANT
    for _ in range(20):
        height, width = rng.integers(3, 120, 2)
        covered = rng.random((height, width)) < rng.uniform(0.02, 0.95)
        rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        expected = rgb * covered[..., None]
        colour, mask = expected.astype(np.float32), covered.astype(np.float32)
        for rings in range(1, 4):
            total = cv2.boxFilter(colour, -1, (3, 3), normalize=False, borderType=border)
            count = cv2.boxFilter(mask, -1, (3, 3), normalize=False, borderType=border)
            grow = np.nonzero((mask == 0) & (count > 0))
            colour[grow] = total[grow] * (np.float32(1.0) / count[grow])[:, None]
            mask[grow] = 1.0
            expected[grow] = np.rint(colour[grow])
            assert np.array_equal(dilate(rgb, covered, rings), expected)


def test_mesh_edge_does_not_bleed_black(frame: Frame, utm: UnifiedTextureMap) -> None:
    """Bilinear samples at outline vertices, on the drawn area's edge, keep the atlas's
    colour thanks to the dilation (without it, some turn dark)."""
    bottom = int(np.argmin(frame.vertices[:, 1]))
    outline = next(loop for loop in loops_of(frame.faces) if bottom in loop)
    face_of, corner = np.nonzero(np.isin(frame.faces, outline))
    uv = utm.uv[frame.faces[face_of, corner]]
    atlas = sample(frame.atlas, frame.corner_uv[face_of, corner]).max(axis=1)

    def dark(image: np.ndarray) -> float:
        return float(np.mean(sample(image, uv).max(axis=1) < 0.5 * atlas))

    assert dark(utm.image) < 0.01
    undilated = render_utm(utm.uv, frame.faces, frame.corner_uv, frame.atlas, SIZE, dilation=0)
    assert dark(undilated) > 0.03


def test_texel_densities_cover_the_same_faces(frame: Frame, utm: UnifiedTextureMap) -> None:
    corners = frame.vertices[frame.faces]
    area3d = 0.5 * np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    )
    texels = uv_areas(utm.uv, frame.faces).sum() * SIZE**2
    assert utm.density.overall == pytest.approx(texels / area3d.sum())
    assert utm.density.faces == utm.atlas_density.faces == len(frame.faces)
    region = chart.face_region(frame.st[frame.faces].mean(axis=1))
    region_utm = make_utm(
        frame.vertices, frame.faces, frame.corner_uv, frame.atlas, size=SIZE, region=region
    )
    assert region_utm.density.faces == region_utm.atlas_density.faces == region.sum()
    assert region_utm.density.mean > 0 and region_utm.atlas_density.mean > 0


def test_cotangent_weights(frame: Frame, utm: UnifiedTextureMap) -> None:
    conformal = parameterize(frame.vertices, frame.faces, weights="cotangent")
    assert conformal.flipped == 0 and conformal.degenerate == 0
    assert conformal.weights in ("cotangent", "uniform")
    assert (uv_areas(conformal.uv, frame.faces) > 0).all()
    if conformal.weights == "cotangent":
        assert not np.allclose(conformal.uv, utm.uv)
    with pytest.raises(ValueError, match="weights"):
        parameterize(frame.vertices, frame.faces, weights="mean-value")  # type: ignore[arg-type]


def test_cholesky_solve_equals_the_direct_solve(
    frame: Frame, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The map's linear solve (libigl's Cholesky, SuperLU where it breaks down) equals a
    direct solve of the free block to rounding (measured on thesis frames: 6e-14 uv, no UTM
    texel changed)."""
    loops = split_loops(frame.vertices, frame.faces)
    capped_v, capped_f = cap_holes(frame.vertices, frame.faces, loops.holes)
    fixed = loops.outer
    fixed_uv = np.random.default_rng(0).uniform(size=(len(fixed), 2))
    for weights in ("uniform", "cotangent"):
        w = laplacian_weights(capped_v, capped_f, weights)
        laplacian = (sparse.diags(np.asarray(w.sum(axis=1)).ravel()) - w).tocsr()
        free = np.setdiff1d(np.arange(len(capped_v)), fixed)
        expected = np.zeros((len(capped_v), 2))
        expected[fixed] = fixed_uv
        expected[free] = spsolve(
            laplacian[free][:, free].tocsc(), -(laplacian[free][:, fixed] @ fixed_uv)
        )
        uv = flatten_module._solve(capped_v, capped_f, fixed, fixed_uv, weights)
        assert np.abs(uv - expected).max() < 1e-10
        with monkeypatch.context() as patch:  # the SuperLU path
            patch.setattr(flatten_module.igl, "min_quad_with_fixed", _broken_cholesky)
            fallback = flatten_module._solve(capped_v, capped_f, fixed, fixed_uv, weights)
        assert np.abs(fallback - expected).max() < 1e-10


def _broken_cholesky(*args: object) -> np.ndarray:
    raise RuntimeError("min_quad_with_fixed: Optimization failed.")


# --- hand-made meshes -------------------------------------------------------------------------


def grid(n: int) -> tuple[np.ndarray, np.ndarray]:
    """An ``n x n`` vertex grid of 10 mm squares in the xy plane, faces toward +z."""
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    vertices = np.column_stack([10.0 * x.ravel(), 10.0 * y.ravel(), np.zeros(n * n)])
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    faces = np.concatenate(
        [np.column_stack([a, a + 1, a + n + 1]), np.column_stack([a, a + n + 1, a + n])]
    )
    return vertices, faces


def test_ears_along_one_side_are_not_degenerate() -> None:
    """Ears hung below the bottom row: with every outline vertex on the square each
    collapses onto the bottom side; the flattening lifts them off it."""
    n = 6
    vertices, faces = grid(n)
    tips = np.column_stack([10.0 * np.arange(n - 1) + 5.0, np.full(n - 1, -4.0), np.zeros(n - 1)])
    ears = np.column_stack([np.arange(n - 1), n * n + np.arange(n - 1), np.arange(1, n)])
    # one bump with an inner vertex too: tip x over chord a-b, inner y joined to a, x, b
    bump = np.array([[-4.0, 25.0, 0.0], [-2.0, 25.0, 0.0]])
    x, y = len(vertices) + len(tips), len(vertices) + len(tips) + 1
    a, b = 3 * n, 2 * n  # left column, rows 3 and 2 (the outline runs down the left side)
    bump_faces = np.array([[a, x, y], [x, b, y], [a, y, b]])
    vertices = np.vstack([vertices, tips, bump])
    faces = np.vstack([faces, ears, bump_faces])
    naive = parameterize(vertices, faces, ear_margin=0.0)
    assert naive.degenerate >= n - 1
    flat = parameterize(vertices, faces)
    assert flat.flipped == 0 and flat.degenerate == 0
    assert flat.lifted_arcs >= n - 1
    area = uv_areas(flat.uv, faces)
    assert area.min() > 0
    assert (flat.uv >= 0).all() and (flat.uv <= 1).all()


def test_outline_is_not_the_longest_loop() -> None:
    """A comb-shaped hole whose rim is longer than the outline does not become the boundary
    (the thesis's ear-rim failure, Fig. 4.25)."""
    n = 11
    vertices, faces = grid(n)
    cell = np.arange(len(faces)) % ((n - 1) ** 2)
    col, row = cell % (n - 1), cell // (n - 1)
    comb = ((col % 2 == 1) & (col < n - 2) & (row >= 1) & (row <= n - 4)) | (
        (row == 1) & (col >= 1) & (col <= n - 3)
    )
    faces = faces[~comb]
    loops = sorted(loops_of(faces), key=len)
    assert len(loops) == 2 and len(loops[1]) > 4 * (n - 1)  # the hole's rim is the longer
    found = split_loops(vertices, faces)
    assert len(found.outer) == 4 * (n - 1)
    assert set(found.outer.tolist()) == set(loops[0])
    flat = parameterize(vertices, faces)
    assert flat.flipped == 0 and flat.degenerate == 0


def test_closed_mesh_and_triangle_are_refused() -> None:
    tetrahedron = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    closed = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    with pytest.raises(FlattenError, match="boundary"):
        parameterize(tetrahedron, closed)
    with pytest.raises(FlattenError, match="outline"):
        parameterize(tetrahedron[:3], closed[:1])
