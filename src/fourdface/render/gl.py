"""The library's rendering core: one headless OpenGL context, its shader programs,
offscreen targets and the orthographic camera.

Everything that draws (the figures' and videos' renderers of :mod:`.offscreen` and
:mod:`.scene`, the UTM and registered-texture warps, the landmarking server and the
synthetic capture rig of :mod:`fourdface.synth.capture`) draws through what this module
holds:

- :func:`gl_context`: the process's one headless context (EGL; Mesa's llvmpipe renders
  on the CPU where there is no GPU). Standalone contexts are not made current per call, so
  two in one process would draw into each other.
- :func:`program`: a shader program compiled once per process and source pair. Programs
  are shared, so a renderer sets every uniform it uses before it draws.
- :data:`MESH_VERTEX` and :data:`MESH_FRAGMENT`: the shaded, textured mesh seen by an
  orthographic camera (:class:`OrthoCamera`, :meth:`MeshView.apply`), lit by a
  directional light fixed to the camera plus ambient light; a second output holds the
  index + 1 of the triangle drawn at each pixel (0: none).
- :class:`PinholeCamera`, :func:`look_rotation` and :func:`perspective_clip`: the
  perspective cameras of the synthetic capture rig.
- :class:`OffscreenTarget`: a framebuffer of colour and depth attachments, read back as
  arrays with row 0 at the top.

Image conventions: ``size`` is ``(width, height)`` in pixels; images are ``(height,
width, ...)`` arrays, row 0 at the top; textures are uploaded flipped (GL's row 0 is the
bottom).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

import cv2
import moderngl
import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from fourdface.errors import FourDFaceError

FloatArray = npt.NDArray[np.float64]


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
    """The process's one headless OpenGL context, shared by every renderer of the library
    (created on first use)."""
    return create_context()


@cache
def program(vertex_shader: str, fragment_shader: str) -> moderngl.Program:
    """The program of these shader sources on :func:`gl_context`, compiled once."""
    return gl_context().program(vertex_shader=vertex_shader, fragment_shader=fragment_shader)


def rgb_texture(image: npt.ArrayLike) -> moderngl.Texture:
    """An RGB texture of ``image (H, W, >=3) uint8`` (row 0 at the top), bilinear.

    Uploaded as opaque RGBA: Mesa's llvmpipe stores RGB textures with four channels and
    converts an RGB upload at about twice the cost (13 against 6.5 ms for a 2048^2 atlas);
    what the shaders sample (``.rgb``) is the same.
    """
    rgb = np.ascontiguousarray(np.asarray(image, dtype=np.uint8)[:, :, :3])
    rgba = cv2.cvtColor(cv2.flip(rgb, 0), cv2.COLOR_RGB2RGBA)
    texture = gl_context().texture((rgba.shape[1], rgba.shape[0]), 4, rgba)
    texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
    return texture


MESH_VERTEX = """
#version 330
uniform mat3 rotation;
uniform vec3 centre;
uniform float scale;
uniform float depth_scale;
uniform vec2 aspect;
uniform vec2 pan;
in vec3 in_position;
in vec3 in_normal;
in vec2 in_uv;
out vec3 normal;
out vec2 uv;
void main() {
    vec3 q = rotation * (in_position - centre);
    gl_Position = vec4(q.x * scale * aspect.x + pan.x, q.y * scale * aspect.y + pan.y,
                       -q.z * depth_scale, 1.0);
    normal = rotation * in_normal;
    uv = in_uv;
}
"""
"""Vertex shader of the textured mesh: a point x (mm) goes to ``q = rotation (x -
centre)`` and to normalised device coordinates ``(q.x scale aspect.x + pan.x, q.y scale
aspect.y + pan.y, -q.z depth_scale)``."""

MESH_FRAGMENT = """
#version 330
uniform sampler2D image;
uniform vec3 light;
uniform float ambient;
in vec3 normal;
in vec2 uv;
layout(location = 0) out vec4 colour;
layout(location = 1) out float face_id;
void main() {
    float lambert = abs(dot(normalize(normal), light));
    colour = vec4(texture(image, uv).rgb * (ambient + (1.0 - ambient) * lambert), 1.0);
    face_id = float(gl_PrimitiveID + 1);  // 0 = background (exact in float32 to 2^24)
}
"""
"""Fragment shader of the textured mesh: texture times ``ambient + (1 - ambient) |n .
light|`` (two-sided), and the triangle's index + 1 in the second output."""

HEAD_LIGHT = (0.0, 0.0, 1.0)
"""A light along the viewing axis (camera coordinates: x right, y up, z to the viewer)."""


def mesh_program() -> moderngl.Program:
    """The shared program of :data:`MESH_VERTEX` and :data:`MESH_FRAGMENT`."""
    return program(MESH_VERTEX, MESH_FRAGMENT)


@dataclass(frozen=True)
class MeshView:
    """The uniforms of :func:`mesh_program`: where the camera is and how the mesh is lit.

    Attributes
    ----------
    rotation
        ``(3, 3)`` model-to-view rotation.
    centre
        ``(3,)`` point of the model at the image centre, mm.
    scale
        Normalised device units per mm.
    aspect
        Per-axis factors on x and y after ``scale``.
    pan
        Shift of the image, normalised device units.
    depth_scale
        Normalised device depth per mm of view depth (towards the viewer is negative).
    light
        ``(3,)`` unit direction towards the light, camera coordinates.
    ambient
        Share of light that reaches every surface.
    """

    rotation: FloatArray
    centre: tuple[float, float, float]
    scale: float
    aspect: tuple[float, float]
    depth_scale: float
    light: tuple[float, float, float] = HEAD_LIGHT
    ambient: float = 0.35
    pan: tuple[float, float] = (0.0, 0.0)

    def apply(self, shader: moderngl.Program) -> None:
        """Set every uniform of ``shader`` (a :func:`mesh_program`) to this view."""
        shader["rotation"].write(np.asarray(self.rotation).T.astype("f4").tobytes())  # column-major
        shader["centre"].value = tuple(self.centre)
        shader["scale"].value = float(self.scale)
        shader["depth_scale"].value = float(self.depth_scale)
        shader["aspect"].value = tuple(self.aspect)
        shader["pan"].value = tuple(self.pan)
        shader["light"].value = tuple(self.light)
        shader["ambient"].value = float(self.ambient)

    def ndc(self, points: npt.ArrayLike) -> FloatArray:
        """``(n, 3)`` normalised device coordinates of ``points (n, 3)`` mm (as the vertex
        shader computes them, in float64)."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        q = (p - np.asarray(self.centre)) @ np.asarray(self.rotation).T
        ndc_x = q[:, 0] * self.scale * self.aspect[0] + self.pan[0]
        ndc_y = q[:, 1] * self.scale * self.aspect[1] + self.pan[1]
        return np.column_stack([ndc_x, ndc_y, -q[:, 2] * self.depth_scale])

    def unscale(self, ndc_x: float, ndc_y: float) -> FloatArray:
        """``(2,)`` view-space x and y (mm, before ``rotation``'s inverse) of normalised
        device coordinates: the inverse of :meth:`ndc` in the image plane."""
        return np.array(
            [
                (ndc_x - self.pan[0]) / (self.scale * self.aspect[0]),
                (ndc_y - self.pan[1]) / (self.scale * self.aspect[1]),
            ]
        )


def yaw_rotation(yaw_deg: float) -> FloatArray:
    """``(3, 3)`` turn of the scene about the vertical axis by ``yaw_deg`` degrees
    (positive turns the face towards the image's left)."""
    return Rotation.from_euler("y", -yaw_deg, degrees=True).as_matrix()


def framing(
    vertices: npt.ArrayLike, rotation: FloatArray, size: tuple[int, int], enlarge: float
) -> tuple[FloatArray, float]:
    """Centre and half height (mm) of the view that fits ``vertices (n, 3)`` turned by
    ``rotation`` into an image of ``size``, their box enlarged by the factor ``enlarge``.

    Returns
    -------
    centre, half_height
        ``(3,)`` the box's centre in model coordinates, and the larger of the box's half
        height and its half width times height / width (before any lower bound).
    """
    turned = np.asarray(vertices, dtype=np.float64).reshape(-1, 3) @ rotation.T
    low, high = turned.min(axis=0), turned.max(axis=0)
    width, height = size
    half = 0.5 * (high - low) * enlarge
    return rotation.T @ (0.5 * (low + high)), max(half[1], half[0] * height / width)


@dataclass(frozen=True)
class OrthoCamera:
    """An orthographic camera looking along -z after turning the mesh by ``rotation``.

    A point x (mm) maps to p = rotation (x - centre) scale; the image shows
    p.x in [-1/aspect, 1/aspect] and p.y in [-1, 1] (aspect = height / width); the depth
    buffer holds ``(1 - depth p.z) / 2``.
    """

    rotation: FloatArray
    centre: FloatArray
    scale: float
    size: tuple[int, int]
    depth: float = 0.5

    @classmethod
    def framing(
        cls, vertices: npt.ArrayLike, size: tuple[int, int], yaw_deg: float = 0.0
    ) -> OrthoCamera:
        """The camera that fits ``vertices`` in an image of ``size`` with a small margin."""
        rotation = yaw_rotation(yaw_deg)
        centre, half_height = framing(vertices, rotation, size, 1.05)
        return cls(rotation, centre, float(1.0 / max(half_height, 1e-9)), size)

    def view(
        self, light: tuple[float, float, float] = HEAD_LIGHT, ambient: float = 0.35
    ) -> MeshView:
        """The :func:`mesh_program` uniforms of this camera and a light."""
        width, height = self.size
        return MeshView(
            rotation=self.rotation,
            centre=tuple(self.centre),
            scale=float(self.scale),
            aspect=(height / width, 1.0),
            depth_scale=float(self.scale) * self.depth,
            light=light,
            ambient=ambient,
        )

    def unproject(self, xy: npt.ArrayLike, depth: npt.ArrayLike) -> FloatArray:
        """Points (mm) under pixel positions ``xy (n, 2)`` (column, row; row 0 at the top)
        with depth-buffer values ``depth (n,)`` in [0, 1]."""
        xy = np.asarray(xy, dtype=np.float64)
        width, height = self.size
        ndc_x = (xy[:, 0] + 0.5) / width * 2.0 - 1.0
        ndc_y = 1.0 - (xy[:, 1] + 0.5) / height * 2.0
        ndc_z = 2.0 * np.asarray(depth, dtype=np.float64) - 1.0
        p = np.stack([ndc_x * width / height, ndc_y, -ndc_z / self.depth], axis=1)
        return self.centre + (p / self.scale) @ self.rotation

    def project(self, points: npt.ArrayLike) -> FloatArray:
        """Pixel positions (column, row) of ``points (n, 3)``, mm."""
        width, height = self.size
        p = (np.asarray(points, dtype=np.float64) - self.centre) @ self.rotation.T * self.scale
        col = ((p[:, 0] * height / width) + 1.0) / 2.0 * width - 0.5
        row = (1.0 - p[:, 1]) / 2.0 * height - 0.5
        return np.stack([col, row], axis=1)


@dataclass(frozen=True)
class PinholeCamera:
    """A perspective camera: optical centre, orientation, focal length, principal point.

    Attributes
    ----------
    position
        ``(3,)`` mm, the optical centre.
    rotation
        ``(3, 3)``: rows are the camera's right, up and forward (viewing) unit vectors in
        model coordinates.
    focal_px
        Focal length, pixels.
    principal_px
        ``(2,)``: the principal point in the image, pixels (x right, y down).
    """

    position: FloatArray
    rotation: FloatArray
    focal_px: float
    principal_px: FloatArray

    def camera_coordinates(self, points: npt.ArrayLike) -> FloatArray:
        """``(N, 3)`` mm points in camera coordinates (right, up, forward depth)."""
        return (np.asarray(points, dtype=np.float64) - self.position) @ self.rotation.T

    def project(self, points: npt.ArrayLike) -> FloatArray:
        """``(N, 3)`` mm points to ``(N, 2)`` image pixels (x right, y down)."""
        q = self.camera_coordinates(points)
        x = self.principal_px[0] + self.focal_px * q[:, 0] / q[:, 2]
        y = self.principal_px[1] - self.focal_px * q[:, 1] / q[:, 2]
        return np.stack([x, y], axis=1)


def look_rotation(forward: npt.ArrayLike, up: npt.ArrayLike = (0.0, 1.0, 0.0)) -> FloatArray:
    """``(3, 3)`` rows right, up and ``forward`` (unit) of a camera looking along
    ``forward`` with ``up`` (not parallel to it) in its vertical plane."""
    forward = np.asarray(forward, dtype=np.float64)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(right, forward), forward])


def perspective_clip(
    pixels: FloatArray, depth: FloatArray, size: tuple[int, int]
) -> npt.NDArray[np.float64]:
    """``(n, 4)`` clip coordinates of points seen at image positions ``pixels (n, 2)``
    (x right, y down, pixels) and depths ``depth (n,)`` (mm along the viewing axis) in an
    image of ``size``, with the depth range from half the nearest to twice the farthest
    depth (perspective-correct: ``w`` is the depth)."""
    w, h = size
    near, far = 0.5 * depth.min(), 2.0 * depth.max()
    return np.stack(
        [
            (2.0 * pixels[:, 0] / w - 1.0) * depth,
            (1.0 - 2.0 * pixels[:, 1] / h) * depth,
            ((far + near) * depth - 2.0 * far * near) / (far - near),
            depth,
        ],
        axis=1,
    )


class OffscreenTarget:
    """A framebuffer on :func:`gl_context`: colour renderbuffers and a depth attachment.

    Parameters
    ----------
    size
        ``(width, height)``, pixels.
    colours
        Per colour attachment, ``(components, dtype)`` (moderngl dtypes: ``"f1"`` 8-bit,
        ``"f4"`` float).
    depth
        ``"renderbuffer"``, ``"texture"`` (the depth can be read back with
        :meth:`read_depth`) or None.

    Use as a context manager (or call :meth:`release`) to free the GPU resources.
    """

    def __init__(
        self,
        size: tuple[int, int],
        colours: tuple[tuple[int, str], ...] = ((4, "f1"),),
        depth: str | None = "renderbuffer",
    ) -> None:
        ctx = gl_context()
        self.size = size
        self.colours = [ctx.renderbuffer(size, c, dtype=d) for c, d in colours]
        self.depth: Any = None
        if depth == "renderbuffer":
            self.depth = ctx.depth_renderbuffer(size)
        elif depth == "texture":
            self.depth = ctx.depth_texture(size)
        elif depth is not None:
            raise ValueError(f"depth: 'renderbuffer', 'texture' or None, not {depth!r}")
        self.fbo = ctx.framebuffer(self.colours, self.depth)

    def use(self, clear: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        """Draw into this target from now on, every attachment cleared (colour ``clear``,
        depth 1)."""
        self.fbo.use()
        gl_context().viewport = (0, 0, *self.size)
        self.fbo.clear(*clear, depth=1.0)

    def draw(
        self,
        vao: moderngl.VertexArray,
        clear: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
        *,
        depth_test: bool = True,
        cull: bool = False,
    ) -> None:
        """Clear this target (:meth:`use`) and draw ``vao``'s triangles into it, without
        blending, with or without the depth test and back-face culling (counter-clockwise
        faces are the front)."""
        ctx = gl_context()
        self.use(clear)
        ctx.disable(moderngl.BLEND)
        (ctx.enable if depth_test else ctx.disable)(moderngl.DEPTH_TEST)
        ctx.front_face = "ccw"
        (ctx.enable if cull else ctx.disable)(moderngl.CULL_FACE)
        vao.render(moderngl.TRIANGLES)

    def read(self, components: int = 3, attachment: int = 0, dtype: str = "f1") -> npt.NDArray:
        """``(height, width, components)`` the attachment's pixels, row 0 at the top."""
        width, height = self.size
        raw = self.fbo.read(components=components, attachment=attachment, dtype=dtype)
        pixels = np.frombuffer(raw, dtype=np.uint8 if dtype == "f1" else np.float32)
        return pixels.reshape(height, width, components)[::-1].copy()

    def read_depth(self) -> npt.NDArray[np.float32]:
        """``(height, width) float32`` depth-buffer values in [0, 1], row 0 at the top
        (a ``"texture"`` depth only)."""
        width, height = self.size
        z = np.frombuffer(self.depth.read(), dtype=np.float32)
        return z.reshape(height, width)[::-1].copy()

    def release(self) -> None:
        """Free the GPU resources."""
        for resource in (self.fbo, self.depth, *reversed(self.colours)):
            if resource is not None:
                resource.release()

    def __enter__(self) -> OffscreenTarget:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
