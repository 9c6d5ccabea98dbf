"""Rendering registered meshes with a fixed camera and light (stimuli, figures of ch. 6).

Registered frames share the mask's topology and uv layout (one uv per vertex), so a
sequence is one index buffer, one uv buffer and per frame new positions and a new
texture map. The camera and the light are fixed for a whole sequence (fit them once, e.g.
to the AAM mean or the first frame), so the face moves in the video and not the camera.
Rendering goes through the library's one headless context
(:func:`fourdface.render.offscreen.gl_context`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import moderngl
import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from fourdface.errors import FourDFaceError
from fourdface.render.offscreen import gl_context


@dataclass(frozen=True)
class Camera:
    """An orthographic camera looking along -z after turning the mesh by ``yaw_deg``.

    Attributes
    ----------
    centre
        ``(3,)`` point of the scene at the image centre, mm.
    half_height
        Half the visible height, mm.
    size
        ``(width, height)`` of the image, pixels.
    yaw_deg
        Turn of the scene about the vertical axis, degrees.
    """

    centre: tuple[float, float, float]
    half_height: float
    size: tuple[int, int] = (512, 512)
    yaw_deg: float = 0.0

    @classmethod
    def fit(
        cls,
        vertices: npt.ArrayLike,
        size: tuple[int, int] = (512, 512),
        *,
        yaw_deg: float = 0.0,
        margin: float = 0.08,
    ) -> Camera:
        """A camera that frames ``(n, 3)`` or ``(F, n, 3)`` vertices (all frames) with a
        ``margin`` share of space around them."""
        v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        rotation = _rotation(yaw_deg)
        turned = v @ rotation.T
        low, high = turned.min(axis=0), turned.max(axis=0)
        width, height = size
        half = 0.5 * (high - low) * (1.0 + 2.0 * margin)
        half_height = max(half[1], half[0] * height / width, 1e-6)
        centre = rotation.T @ (0.5 * (low + high))
        return cls(tuple(float(c) for c in centre), float(half_height), size, yaw_deg)


@dataclass(frozen=True)
class Light:
    """A directional light fixed to the camera plus ambient light.

    Attributes
    ----------
    direction
        ``(3,)`` direction towards the light in camera coordinates (x right, y up, z
        towards the viewer).
    ambient
        Share of the light that reaches every surface.
    """

    direction: tuple[float, float, float] = (0.3, 0.4, 1.0)
    ambient: float = 0.35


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
    gl_Position = vec4(p.x * aspect, p.y, -p.z * 0.25, 1.0);
    normal = rotation * in_normal;
    uv = in_uv;
}
"""
_FRAGMENT = """
#version 330
uniform sampler2D image;
uniform vec3 light;
uniform float ambient;
in vec3 normal;
in vec2 uv;
out vec4 colour;
void main() {
    float lambert = abs(dot(normalize(normal), light));
    colour = vec4(texture(image, uv).rgb * (ambient + (1.0 - ambient) * lambert), 1.0);
}
"""


@cache
def _program() -> moderngl.Program:
    return gl_context().program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)


def _rotation(yaw_deg: float) -> npt.NDArray[np.float64]:
    return Rotation.from_euler("y", -yaw_deg, degrees=True).as_matrix()


def vertex_normals(
    vertices: npt.NDArray[np.float64], faces: npt.NDArray[np.int64]
) -> npt.NDArray[np.float64]:
    """``(n, 3)`` area-weighted unit vertex normals."""
    corners = vertices[faces]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    n = len(vertices)
    corner = faces.ravel()
    weights = np.repeat(face_normals, 3, axis=0)
    normals = np.stack([np.bincount(corner, weights[:, i], minlength=n) for i in range(3)], 1)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


class SceneRenderer:
    """Renders frames of one registered topology with a fixed camera and light.

    Parameters
    ----------
    faces
        ``(m, 3)`` triangles of the mask.
    uv
        ``(n, 2)`` per-vertex texture coordinates (OBJ convention: v up).
    camera, light
        Fixed for every frame.
    background
        RGB of uncovered pixels.

    Use as a context manager (or call :meth:`release`) to free the GPU resources.
    """

    def __init__(
        self,
        faces: npt.ArrayLike,
        uv: npt.ArrayLike,
        camera: Camera,
        light: Light = Light(),
        background: tuple[int, int, int] = (40, 40, 40),
    ) -> None:
        self.faces = np.asarray(faces, dtype=np.int64)
        self.uv = np.asarray(uv, dtype=np.float64)
        if self.faces.ndim != 2 or self.faces.shape[1] != 3 or len(self.faces) == 0:
            raise FourDFaceError(f"faces must be (m, 3) with m > 0, got {self.faces.shape}")
        if self.uv.ndim != 2 or self.uv.shape[1] != 2:
            raise FourDFaceError(f"uv must be (n, 2), got {self.uv.shape}")
        self.camera, self.light, self.background = camera, light, background
        ctx, program = gl_context(), _program()
        width, height = camera.size
        n = len(self.uv)
        self._positions = ctx.buffer(reserve=n * 24)
        self._uv = ctx.buffer(self.uv.astype("f4").tobytes())
        self._index = ctx.buffer(self.faces.astype("i4").tobytes())
        self._vao = ctx.vertex_array(
            program,
            [(self._positions, "3f 3f", "in_position", "in_normal"), (self._uv, "2f", "in_uv")],
            index_buffer=self._index,
        )
        self._colour = ctx.renderbuffer((width, height), 4)
        self._depth = ctx.depth_renderbuffer((width, height))
        self._fbo = ctx.framebuffer([self._colour], self._depth)
        self._texture: moderngl.Texture | None = None

    def render(self, vertices: npt.ArrayLike, texture: npt.ArrayLike) -> npt.NDArray[np.uint8]:
        """One frame.

        Parameters
        ----------
        vertices
            ``(n, 3)`` positions, mm.
        texture
            ``(s, s, 3) uint8`` registered texture map, row 0 at the top (v = 1).

        Returns
        -------
        numpy.ndarray
            ``(height, width, 3) uint8`` RGB, row 0 at the top.
        """
        v = np.asarray(vertices, dtype=np.float64)
        if v.shape != (len(self.uv), 3):
            raise FourDFaceError(f"vertices {v.shape} do not match the mask's {len(self.uv)}")
        image = np.ascontiguousarray(np.asarray(texture, dtype=np.uint8)[::-1])
        if image.ndim != 3 or image.shape[2] != 3:
            raise FourDFaceError(f"texture must be (s, s, 3) RGB, got {image.shape}")
        ctx = gl_context()
        self._set_uniforms()
        self._positions.write(np.hstack([v, vertex_normals(v, self.faces)]).astype("f4").tobytes())
        size = (image.shape[1], image.shape[0])
        if self._texture is None or self._texture.size != size:
            if self._texture is not None:
                self._texture.release()
            self._texture = ctx.texture(size, 3)
            self._texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._texture.write(image.tobytes())
        self._texture.use(0)
        width, height = self.camera.size
        self._fbo.use()
        ctx.viewport = (0, 0, width, height)
        self._fbo.clear(*(c / 255.0 for c in self.background), 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        self._vao.render(moderngl.TRIANGLES)
        pixels = np.frombuffer(self._fbo.read(components=3, alignment=1), dtype=np.uint8)
        return pixels.reshape(height, width, 3)[::-1].copy()

    def _set_uniforms(self) -> None:
        # the program is shared by every renderer: set this one's camera and light
        program, camera = _program(), self.camera
        width, height = camera.size
        program["rotation"].write(_rotation(camera.yaw_deg).T.astype("f4").tobytes())
        program["centre"].value = camera.centre
        program["scale"].value = 1.0 / camera.half_height
        program["aspect"].value = height / width
        direction = np.asarray(self.light.direction, dtype=np.float64)
        program["light"].value = tuple(direction / np.linalg.norm(direction))
        program["ambient"].value = float(self.light.ambient)

    def release(self) -> None:
        """Free the GPU resources."""
        for resource in (
            self._texture,
            self._fbo,
            self._depth,
            self._colour,
            self._vao,
            self._index,
            self._uv,
            self._positions,
        ):
            if resource is not None:
                resource.release()
        self._texture = None

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
