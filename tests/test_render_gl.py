"""The rendering core (fourdface.render.gl): shared programs, offscreen targets, cameras."""

from __future__ import annotations

import numpy as np

from fourdface.render.gl import (
    MESH_FRAGMENT,
    MESH_VERTEX,
    MeshView,
    OffscreenTarget,
    OrthoCamera,
    PinholeCamera,
    gl_context,
    look_rotation,
    mesh_program,
    perspective_clip,
    program,
    rgb_texture,
)
from fourdface.render.offscreen import render_view

SQUARE = np.array([[-10.0, -10.0, 0.0], [10.0, -10.0, 0.0], [10.0, 10.0, 0.0], [-10.0, 10.0, 0.0]])
TWO_TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def test_programs_are_compiled_once_per_source_pair() -> None:
    assert program(MESH_VERTEX, MESH_FRAGMENT) is mesh_program()


def test_the_mesh_program_draws_colour_and_face_ids_into_a_target() -> None:
    # a square in the left half of a 40 x 20 image, two faces, white texture
    ctx = gl_context()
    corners = SQUARE[TWO_TRIANGLES].reshape(-1, 3)
    normals = np.tile([0.0, 0.0, 1.0], (6, 1))
    attributes = np.hstack([corners, normals, np.full((6, 2), 0.5)]).astype("f4")
    view = MeshView(
        rotation=np.eye(3),
        centre=(10.0, 0.0, 0.0),
        scale=0.1,
        aspect=(0.5, 1.0),
        depth_scale=0.01,
        ambient=0.5,
    )
    shader = mesh_program()
    view.apply(shader)
    texture = rgb_texture(np.full((2, 2, 3), 200, dtype=np.uint8))
    vbo = ctx.buffer(attributes.tobytes())
    vao = ctx.vertex_array(shader, [(vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")])
    with OffscreenTarget((40, 20), ((4, "f1"), (1, "f4"))) as target:
        texture.use(0)
        target.use(clear=(0.0, 0.0, 0.0, 1.0))
        vao.render()
        rgb = target.read(3)
        ids = target.read(1, 1, "f4")[..., 0]
    for resource in (vao, vbo, texture):
        resource.release()
    assert rgb.shape == (20, 40, 3) and ids.shape == (20, 40)
    assert (rgb[:, :20] == 200).all()  # lit head-on: full light
    assert (rgb[:, 21:] == 0).all() and (ids[:, 21:] == 0).all()
    assert set(np.unique(ids[:, :20])) == {1.0, 2.0}
    # face 0 is below the diagonal (row 0 at the top: the lower right of the square)
    assert ids[18, 18] == 1.0 and ids[1, 1] == 2.0


def test_an_ortho_camera_unprojects_the_depth_buffer_back_onto_the_mesh() -> None:
    tilted = SQUARE @ np.array([[1.0, 0.0, 0.0], [0.0, 0.8, 0.6], [0.0, -0.6, 0.8]]).T
    camera = OrthoCamera.framing(tilted, (64, 48), yaw_deg=25.0)
    texture = np.full((4, 4, 3), 255, dtype=np.uint8)
    uv = np.full((2, 3, 2), 0.5)
    _, depth = render_view(tilted, TWO_TRIANGLES, uv, texture, camera)
    rows, cols = np.nonzero(depth < 1.0)
    points = camera.unproject(np.stack([cols, rows], axis=1), depth[rows, cols])
    normal = np.cross(tilted[1] - tilted[0], tilted[2] - tilted[0])
    normal /= np.linalg.norm(normal)
    assert np.abs((points - tilted[0]) @ normal).max() < 0.05  # on the square's plane, mm
    np.testing.assert_allclose(camera.project(points), np.stack([cols, rows], axis=1), atol=1e-6)
    centre = camera.project(tilted.mean(axis=0)[None])[0]
    np.testing.assert_allclose(centre, [31.5, 23.5], atol=1e-9)  # framed at the centre


def test_a_pinhole_camera_projects_its_axis_to_the_principal_point() -> None:
    camera = PinholeCamera(
        position=np.array([0.0, 0.0, 1000.0]),
        rotation=np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]),
        focal_px=800.0,
        principal_px=np.array([320.0, 240.0]),
    )
    points = np.array([[0.0, 0.0, 0.0], [10.0, 20.0, 0.0], [0.0, 0.0, 500.0]])
    pixels = camera.project(points)
    np.testing.assert_allclose(pixels[0], [320.0, 240.0])
    np.testing.assert_allclose(pixels[1], [320.0 - 8.0, 240.0 - 16.0])  # x mirrored, y down
    depth = camera.camera_coordinates(points)[:, 2]
    clip = perspective_clip(pixels, depth, (640, 480))
    np.testing.assert_allclose(clip[:, 3], depth)
    ndc = clip[:, :3] / clip[:, 3:]
    assert (np.abs(ndc) <= 1.0).all()
    np.testing.assert_allclose(ndc[0, :2], 0.0)
    assert ndc[2, 2] < ndc[0, 2]  # nearer is smaller depth


def test_look_rotation_rows_are_right_up_and_forward() -> None:
    forward = np.array([0.6, 0.0, -0.8])
    rotation = look_rotation(forward)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(rotation[2], forward)
    assert rotation[1, 1] > 0.99  # up stays up
    np.testing.assert_allclose(look_rotation([0.0, 0.0, -1.0])[0], [1.0, 0.0, 0.0])
