"""Rendering registered meshes with a fixed camera, MP4 writing, side-by-side composite."""

from __future__ import annotations

import logging

import imageio_ffmpeg
import numpy as np
import pytest

from fourdface.errors import FourDFaceError
from fourdface.render.scene import Camera, SceneRenderer
from fourdface.render.video import count_video_frames, render_frames, side_by_side, write_video


def grid_mesh(n: int = 12):
    """A bumped square patch (mm) with one uv per vertex."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    z = 10.0 * np.exp(-((u - 0.5) ** 2 + (v - 0.5) ** 2) * 8).ravel()
    vertices = np.stack([uv[:, 0] * 100 - 50, uv[:, 1] * 120 - 60, z], axis=1)
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + 1, a + n], 1), np.stack([a + 1, a + n + 1, a + n], 1)])
    return vertices, faces, uv


def red_top_texture(side: int = 32) -> np.ndarray:
    """Red in the top half (v > 0.5, rows 0..side/2), blue below."""
    texture = np.zeros((side, side, 3), dtype=np.uint8)
    texture[: side // 2] = (220, 30, 30)
    texture[side // 2 :] = (30, 30, 220)
    return texture


def test_render_gives_a_textured_image_of_the_requested_size():
    vertices, faces, uv = grid_mesh()
    camera = Camera.fit(vertices, (160, 96))
    with SceneRenderer(faces, uv, camera) as renderer:
        image = renderer.render(vertices, red_top_texture())
    assert image.shape == (96, 160, 3) and image.dtype == np.uint8
    background = np.all(image == (40, 40, 40), axis=2)
    assert 0.1 < 1 - background.mean() < 0.9  # the mesh covers the middle, not all
    top, bottom = image[20, 80].astype(int), image[76, 80].astype(int)
    assert top[0] > top[2] + 50 and bottom[2] > bottom[0] + 50  # texture orientation


def test_camera_is_fixed_across_frames():
    vertices, faces, uv = grid_mesh()
    camera = Camera.fit(np.stack([vertices, vertices * 1.5]), (64, 64))
    with SceneRenderer(faces, uv, camera) as renderer:
        small = renderer.render(vertices, red_top_texture())
        large = renderer.render(vertices * 1.5, red_top_texture())
    covered = lambda im: (~np.all(im == (40, 40, 40), axis=2)).sum()  # noqa: E731
    assert covered(large) > 1.8 * covered(small)


def test_bad_mesh_is_an_error():
    vertices, faces, uv = grid_mesh()
    with SceneRenderer(faces, uv, Camera.fit(vertices, (32, 32))) as renderer:
        with pytest.raises(FourDFaceError, match="do not match"):
            renderer.render(vertices[:5], red_top_texture())


def test_mp4_has_the_frames_written(tmp_path, caplog):
    vertices, faces, uv = grid_mesh()
    camera = Camera.fit(vertices, (64, 48))
    meshes = [vertices + np.array([0.0, 0.0, 2.0 * i]) for i in range(9)]
    with SceneRenderer(faces, uv, camera) as renderer:
        frames = list(render_frames(renderer, meshes, [red_top_texture()] * 9))
    with caplog.at_level(logging.INFO, logger="fourdface"):
        n = write_video(tmp_path / "a.mp4", iter(frames), 8, n_frames=9, progress_every_s=0)
    assert n == 9 and count_video_frames(tmp_path / "a.mp4") == 9
    assert "9/9 frames" in caplog.text
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "a.mp4"))
    meta = next(reader)
    assert tuple(meta["size"]) == (64, 48) and meta["fps"] == pytest.approx(8)
    first = np.frombuffer(next(reader), np.uint8).reshape(48, 64, 3)
    assert np.abs(first.astype(int) - frames[0]).mean() < 12
    with pytest.raises(FourDFaceError, match="even"):
        write_video(tmp_path / "odd.mp4", [np.zeros((5, 8, 3), np.uint8)], 8)


def test_side_by_side_preserves_the_offset():
    front = np.stack([np.full((4, 6, 3), i, np.uint8) for i in range(10)])
    back = np.stack([np.full((4, 4, 3), 100 + i, np.uint8) for i in range(5)])
    frames = list(side_by_side(front, back, 7, gap=2))
    assert len(frames) == 12 and frames[0].shape == (4, 12, 3)
    assert [f[0, -1, 0] for f in frames] == [100] * 8 + [101, 102, 103, 104]
    assert [f[0, 0, 0] for f in frames] == [*range(10), 9, 9]
    early = list(side_by_side(front, back, -2))
    assert len(early) == 12 and early[0][0, 0, 0] == 0 and early[2][0, 0, 0] == 0
    assert early[0][0, -1, 0] == 100 and early[3][0, 0, 0] == 1
