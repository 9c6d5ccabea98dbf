"""A small offscreen renderer for textured meshes.

One headless OpenGL context per process (EGL; Mesa's llvmpipe renders on the CPU where
there is no GPU), shared by every caller. :func:`render_textured_mesh` draws a mesh with
per-corner texture coordinates, as captures and cleaned frames carry them, seams included.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import moderngl
import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from fourdface.errors import FourDFaceError


class RenderContextError(FourDFaceError, RuntimeError):
    """No headless OpenGL context could be created."""


def create_context() -> moderngl.Context:
    """A new headless OpenGL 3.3+ context through EGL.

    Raises
    ------
    RenderContextError
        If EGL cannot provide one, naming what to install.
    """
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")
    except Exception as exc:  # moderngl raises plain Exception subclasses per backend
        raise RenderContextError(
            f"cannot create a headless OpenGL 3.3 context through EGL ({exc}); install "
            "Mesa's EGL (Debian: libegl1 libgl1-mesa-dri) or run where a GPU driver provides it"
        ) from exc


@cache
def gl_context() -> moderngl.Context:
    """The process's one headless OpenGL context, shared by every renderer of the library.

    Standalone contexts are not made current per call, so two in one process would draw
    into each other; everything renders through this one (created on first use).
    """
    return create_context()


_VERTEX = """
#version 330
uniform mat3 rotation;
uniform vec3 centre;
uniform float scale;
uniform float aspect;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec3 normal;
out vec2 uv;
void main() {
    vec3 p = rotation * (in_position - centre) * scale;
    gl_Position = vec4(p.x * aspect, p.y, -p.z * 0.5, 1.0);
    normal = rotation * in_normal;
    uv = in_uv;
}
"""
_FRAGMENT = """
#version 330
uniform sampler2D image;
uniform float ambient;
in vec3 normal;
in vec2 uv;
out vec4 colour;
void main() {
    float light = ambient + (1.0 - ambient) * abs(normalize(normal).z);
    colour = vec4(texture(image, uv).rgb * light, 1.0);
}
"""


@cache
def _program() -> moderngl.Program:
    return gl_context().program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)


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


@cache
def _warp_program() -> moderngl.Program:
    return gl_context().program(vertex_shader=_WARP_VERTEX, fragment_shader=_WARP_FRAGMENT)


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
    attributes = np.ascontiguousarray(
        np.hstack(
            [
                np.asarray(positions, dtype=np.float64).reshape(-1, 2),
                np.asarray(texcoords, dtype=np.float64).reshape(-1, 2),
            ]
        ),
        dtype="f4",
    )
    flipped = np.ascontiguousarray(np.asarray(image, dtype=np.uint8)[::-1])  # GL: row 0 bottom
    ctx, program = gl_context(), _warp_program()
    resources = [
        texture := ctx.texture((flipped.shape[1], flipped.shape[0]), 3, flipped.tobytes()),
        vbo := ctx.buffer(attributes.tobytes()),
        vao := ctx.vertex_array(program, [(vbo, "2f 2f", "in_position", "in_uv")]),
        colour := ctx.renderbuffer((size, size), 4),
        fbo := ctx.framebuffer([colour]),
    ]
    try:
        texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        texture.repeat_x = texture.repeat_y = False
        texture.use(0)
        fbo.use()
        ctx.viewport = (0, 0, size, size)
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE | moderngl.BLEND)
        vao.render(moderngl.TRIANGLES)
        rgba = np.frombuffer(fbo.read(components=4), dtype=np.uint8).reshape(size, size, 4)
    finally:
        for resource in reversed(resources):
            resource.release()
    rgba = rgba[::-1]
    covered = rgba[..., 3] > 0
    return np.where(covered[..., None], rgba[..., :3], 0).astype(np.uint8), covered


@dataclass(frozen=True)
class OrthoCamera:
    """An orthographic camera looking along -z after turning the mesh by ``rotation``.

    A point x (mm) maps to p = rotation (x - centre) scale; the image shows
    p.x in [-1/aspect, 1/aspect] and p.y in [-1, 1] (aspect = height / width).
    """

    rotation: npt.NDArray[np.float64]
    centre: npt.NDArray[np.float64]
    scale: float
    size: tuple[int, int]

    @classmethod
    def framing(
        cls, vertices: npt.ArrayLike, size: tuple[int, int], yaw_deg: float = 0.0
    ) -> OrthoCamera:
        """The camera that fits ``vertices`` in an image of ``size`` with a small margin."""
        v = np.asarray(vertices, dtype=np.float64)
        rotation = Rotation.from_euler("y", -yaw_deg, degrees=True).as_matrix()
        turned = v @ rotation.T
        low, high = turned.min(axis=0), turned.max(axis=0)
        width, height = size
        half = 0.5 * (high - low) * 1.05
        scale = 1.0 / max(half[0] * height / width, half[1], 1e-9)
        return cls(rotation, rotation.T @ (0.5 * (low + high)), float(scale), size)

    def unproject(self, xy: npt.ArrayLike, depth: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Points (mm) under pixel positions ``xy (n, 2)`` (column, row; row 0 at the top)
        with depth-buffer values ``depth (n,)`` in [0, 1]."""
        xy = np.asarray(xy, dtype=np.float64)
        width, height = self.size
        ndc_x = (xy[:, 0] + 0.5) / width * 2.0 - 1.0
        ndc_y = 1.0 - (xy[:, 1] + 0.5) / height * 2.0
        ndc_z = 2.0 * np.asarray(depth, dtype=np.float64) - 1.0
        p = np.stack([ndc_x * width / height, ndc_y, -2.0 * ndc_z], axis=1)
        return self.centre + (p / self.scale) @ self.rotation

    def project(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Pixel positions (column, row) of ``points (n, 3)``, mm."""
        width, height = self.size
        p = (np.asarray(points, dtype=np.float64) - self.centre) @ self.rotation.T * self.scale
        col = ((p[:, 0] * height / width) + 1.0) / 2.0 * width - 0.5
        row = (1.0 - p[:, 1]) / 2.0 * height - 0.5
        return np.stack([col, row], axis=1)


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
    image = np.ascontiguousarray(np.asarray(texture, dtype=np.uint8)[::-1])
    corners = v[f]  # (m, 3, 3)
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    attributes = np.concatenate(
        [corners.reshape(-1, 3), np.repeat(normal, 3, axis=0), uv], axis=1
    ).astype("f4")
    width, height = camera.size
    ctx, program = gl_context(), _program()
    program["rotation"].write(camera.rotation.T.astype("f4").tobytes())  # column-major
    program["centre"].value = tuple(camera.centre)
    program["scale"].value = float(camera.scale)
    program["aspect"].value = height / width
    program["ambient"].value = float(ambient)
    resources = [
        tex := ctx.texture((image.shape[1], image.shape[0]), 3, image.tobytes()),
        vbo := ctx.buffer(attributes.tobytes()),
        vao := ctx.vertex_array(program, [(vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")]),
        colour := ctx.renderbuffer((width, height), 4),
        depth := ctx.depth_texture((width, height)),
        fbo := ctx.framebuffer([colour], depth),
    ]
    try:
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        tex.use(0)
        fbo.use()
        fbo.clear(*(c / 255.0 for c in background), 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        vao.render(moderngl.TRIANGLES)
        pixels = np.frombuffer(fbo.read(components=3), dtype=np.uint8)
        z = np.frombuffer(depth.read(), dtype=np.float32)
    finally:
        for resource in reversed(resources):
            resource.release()
    rgb = pixels.reshape(height, width, 3)[::-1].copy()
    return rgb, z.reshape(height, width)[::-1].copy()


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
