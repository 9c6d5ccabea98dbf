"""Rendering registered meshes with a fixed camera and light (stimuli, figures of ch. 6).

Registered frames share the mask's topology and uv layout (one uv per vertex), so a
sequence is one index buffer, one uv buffer and per frame new positions and a new
texture map. The camera and the light are fixed for a whole sequence (fit them once, e.g.
to the AAM mean or the first frame), so the face moves in the video and not the camera.
Rendering goes through the library's rendering core (:mod:`fourdface.render.gl`: the one
headless context, the shared textured-mesh program, an offscreen target); vertex normals
come from :func:`fourdface.mesh.geometry.vertex_normals`.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.mesh.geometry import vertex_normals
from fourdface.render.gl import (
    OffscreenTarget,
    OrthoCamera,
    framing,
    gl_context,
    mesh_program,
    yaw_rotation,
)

__all__ = ["Camera", "Light", "SceneRenderer", "vertex_normals"]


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
        centre, half_height = framing(vertices, yaw_rotation(yaw_deg), size, 1.0 + 2.0 * margin)
        return cls(tuple(float(c) for c in centre), float(max(half_height, 1e-6)), size, yaw_deg)

    def ortho(self) -> OrthoCamera:
        """The same camera as an :class:`~fourdface.render.gl.OrthoCamera`, with the
        scene renderer's depth scale :data:`DEPTH`."""
        rotation = yaw_rotation(self.yaw_deg)
        return OrthoCamera(
            rotation, np.asarray(self.centre), 1.0 / self.half_height, self.size, DEPTH
        )


DEPTH = 0.25
"""Normalised device depth per unit of scaled view depth (:attr:`OrthoCamera.depth`): the
scene renderer's depth range is twice :func:`~fourdface.render.offscreen.render_view`'s."""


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
        ctx = gl_context()
        n = len(self.uv)
        self._positions = ctx.buffer(reserve=n * 24)
        self._uv = ctx.buffer(self.uv.astype("f4").tobytes())
        self._index = ctx.buffer(self.faces.astype("i4").tobytes())
        self._vao = ctx.vertex_array(
            mesh_program(),
            [(self._positions, "3f 3f", "in_position", "in_normal"), (self._uv, "2f", "in_uv")],
            index_buffer=self._index,
        )
        self._target = OffscreenTarget(camera.size)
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
        light = np.asarray(self.light.direction, dtype=np.float64)
        # the program is shared by every renderer: set this one's camera and light
        self.camera.ortho().view(
            tuple(light / np.linalg.norm(light)), float(self.light.ambient)
        ).apply(mesh_program())
        self._positions.write(np.hstack([v, vertex_normals(v, self.faces)]).astype("f4").tobytes())
        size = (image.shape[1], image.shape[0])
        if self._texture is None or self._texture.size != size:
            if self._texture is not None:
                self._texture.release()
            self._texture = ctx.texture(size, 3)
            self._texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._texture.write(image.tobytes())
        self._texture.use(0)
        self._target.draw(self._vao, clear=(*(c / 255.0 for c in self.background), 1.0))
        return self._target.read(components=3)

    def release(self) -> None:
        """Free the GPU resources."""
        self._target.release()
        for resource in (
            self._texture,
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
