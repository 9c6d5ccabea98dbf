"""A small offscreen renderer for textured meshes, on the rendering core of :mod:`.gl`.

:func:`render_view` and :func:`render_textured_mesh` draw a mesh with per-corner texture
coordinates, as captures and cleaned frames carry them, seams included, through an
:class:`OrthoCamera`; :func:`warp_triangles` is the piecewise-affine texture transfer of
the UTM (:mod:`fourdface.utm.render`) and of registered texture maps. The context
(:func:`gl_context`, :class:`RenderContextError`) and the camera live in :mod:`.gl` and
are importable from here too.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from fourdface.mesh.geometry import face_normals
from fourdface.render.gl import (
    OffscreenTarget,
    OrthoCamera,
    RenderContextError,
    create_context,
    gl_context,
    mesh_program,
    program,
    rgb_texture,
)

__all__ = [
    "OrthoCamera",
    "RenderContextError",
    "create_context",
    "gl_context",
    "render_textured_mesh",
    "render_view",
    "warp_triangles",
]

_WARP_VERTEX = """
#version 330
in vec2 in_position;
in vec2 in_uv;
out vec2 uv;
void main() {
    gl_Position = vec4(2.0 * in_position - 1.0, 0.0, 1.0);
    uv = in_uv;
}
"""
_WARP_FRAGMENT = """
#version 330
uniform sampler2D image;
in vec2 uv;
out vec4 colour;
void main() {
    colour = vec4(texture(image, uv).rgb, 1.0);
}
"""


def warp_triangles(
    positions: npt.ArrayLike, texcoords: npt.ArrayLike, image: npt.ArrayLike, size: int
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.bool_]]:
    """Piecewise-affine texture transfer: every triangle drawn at its ``positions`` in a
    ``size`` x ``size`` map samples ``image`` (bilinear) at its ``texcoords``.

    Parameters
    ----------
    positions, texcoords
        ``(m, 3, 2)`` corner positions in the output map and in ``image``, both in
        ``[0, 1]^2`` with v up (OBJ convention).
    image
        ``(H, W, 3) uint8`` RGB, row 0 at the top.
    size
        Side of the output map, texels.

    Returns
    -------
    rgb : numpy.ndarray
        ``(size, size, 3) uint8``, row 0 at the top (v = 1); texel ``(row, col)`` covers
        ``((col + 0.5) / size, 1 - (row + 0.5) / size)``; black where nothing is drawn.
    covered : numpy.ndarray
        ``(size, size) bool``: texels inside some triangle.
    """
    corners = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    attributes = np.empty((len(corners), 4), dtype="f4")
    attributes[:, :2] = corners
    attributes[:, 2:] = np.asarray(texcoords, dtype=np.float64).reshape(-1, 2)
    ctx = gl_context()
    with OffscreenTarget((size, size), depth=None) as target:
        texture = rgb_texture(image)
        vbo = ctx.buffer(attributes)
        vao = ctx.vertex_array(
            program(_WARP_VERTEX, _WARP_FRAGMENT), [(vbo, "2f 2f", "in_position", "in_uv")]
        )
        try:
            texture.repeat_x = texture.repeat_y = False
            texture.use(0)
            target.draw(vao, depth_test=False)
            rgba = target.read(components=4)
        finally:
            for resource in (vao, vbo, texture):
                resource.release()
    # cleared to (0, 0, 0, 0) and drawn opaque: uncovered texels are black already
    return np.ascontiguousarray(rgba[..., :3]), rgba[..., 3] > 0


def render_view(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    corner_uv: npt.ArrayLike,
    texture: npt.ArrayLike,
    camera: OrthoCamera,
    *,
    background: tuple[int, int, int] = (40, 40, 40),
    ambient: float = 0.35,
) -> tuple[npt.NDArray[np.uint8], npt.NDArray[np.float32]]:
    """Render a textured mesh through ``camera``: RGB ``(h, w, 3) uint8`` and the depth
    buffer ``(h, w) float32`` in [0, 1] (1 where no surface), row 0 at the top.

    ``vertices (n, 3)`` mm, ``faces (m, 3)``, ``corner_uv (m, 3, 2)`` (OBJ convention: v
    up), ``texture (H, W, 3) uint8`` with row 0 at the top.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    uv = np.asarray(corner_uv, dtype=np.float64).reshape(-1, 2)
    attributes = np.concatenate(
        [v[f].reshape(-1, 3), np.repeat(face_normals(v, f), 3, axis=0), uv], axis=1
    ).astype("f4")
    ctx, shader = gl_context(), mesh_program()
    camera.view(ambient=float(ambient)).apply(shader)
    with OffscreenTarget(camera.size, depth="texture") as target:
        image = rgb_texture(texture)
        vbo = ctx.buffer(attributes.tobytes())
        vao = ctx.vertex_array(shader, [(vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")])
        try:
            image.use(0)
            target.draw(vao, clear=(*(c / 255.0 for c in background), 1.0))
            return target.read(components=3), target.read_depth()
        finally:
            for resource in (vao, vbo, image):
                resource.release()


def render_textured_mesh(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    corner_uv: npt.ArrayLike,
    texture: npt.ArrayLike,
    *,
    size: tuple[int, int] = (512, 512),
    yaw_deg: float = 0.0,
    background: tuple[int, int, int] = (40, 40, 40),
    ambient: float = 0.35,
) -> npt.NDArray[np.uint8]:
    """Render a textured mesh with an orthographic camera looking along -z.

    Parameters
    ----------
    vertices
        ``(n, 3)`` positions, mm (y up, z towards the camera).
    faces
        ``(m, 3)`` triangles.
    corner_uv
        ``(m, 3, 2)`` texture coordinates of each face corner (OBJ convention: v up).
    texture
        ``(H, W, 3) uint8`` RGB image, row 0 at the top.
    size
        ``(width, height)`` of the image, pixels.
    yaw_deg
        Rotation of the mesh about the vertical axis before viewing, degrees (positive
        turns the face towards the image's left).
    background
        RGB of uncovered pixels.
    ambient
        Share of light that does not depend on the surface's orientation (a head light
        gives the rest).

    Returns
    -------
    numpy.ndarray
        ``(height, width, 3) uint8`` RGB, row 0 at the top; the mesh fills the image's
        shorter side with a small margin.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    camera = OrthoCamera.framing(v[np.unique(f)], size, yaw_deg)
    rgb, _ = render_view(v, f, corner_uv, texture, camera, background=background, ambient=ambient)
    return rgb
