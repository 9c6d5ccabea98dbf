"""A frame on the GPU for the landmarking tool: views, rendered images and picked points.

:class:`FrameView` uploads a frame once and, for any :class:`ViewParams` (rotation, zoom,
pan), renders it through the library's textured-mesh program into a colour buffer and a
face-id buffer; :meth:`FrameView.pick` turns a click into a surface point by intersecting
the viewing ray with the triangle under the cursor (module docstring of
:mod:`fourdface.landmarks.server`).
"""

from __future__ import annotations

import base64
import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.landmarks.errors import AnnotateError
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import face_normals, triangle_cross
from fourdface.mesh.surface import barycentric
from fourdface.render.gl import MeshView, OffscreenTarget, gl_context, mesh_program, rgb_texture

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ViewParams:
    """A view of a frame: orthographic camera looking along -z after the rotation.

    Attributes
    ----------
    yaw, pitch
        Rotation about the vertical axis, then about the horizontal axis, degrees.
    zoom
        1 shows the whole frame; larger values magnify about the view centre.
    pan_x, pan_y
        Shift of the image in normalised device units (-1..1 across the image).
    width, height
        Image size, pixels.
    """

    yaw: float = 0.0
    pitch: float = 0.0
    zoom: float = 1.0
    pan_x: float = 0.0
    pan_y: float = 0.0
    width: int = 640
    height: int = 640

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)``, pixels."""
        return (self.width, self.height)

    @classmethod
    def from_json(cls, data: Any) -> ViewParams:
        """Parse a view object of the API (missing keys take their defaults)."""
        if not isinstance(data, dict):
            return cls()
        try:
            params = cls(
                yaw=float(data.get("yaw", 0.0)),
                pitch=float(data.get("pitch", 0.0)),
                zoom=float(data.get("zoom", 1.0)),
                pan_x=float(data.get("pan_x", 0.0)),
                pan_y=float(data.get("pan_y", 0.0)),
                width=int(data.get("width", 640)),
                height=int(data.get("height", 640)),
            )
        except (TypeError, ValueError) as exc:
            raise AnnotateError(f"bad view {data!r}: {exc}") from exc
        if not (16 <= params.width <= 4096 and 16 <= params.height <= 4096):
            raise AnnotateError(f"view size {params.size} outside 16..4096 pixels")
        if not np.isfinite(
            [params.yaw, params.pitch, params.zoom, params.pan_x, params.pan_y]
        ).all():
            raise AnnotateError(f"bad view {data!r}: values must be finite")
        return params

    def rotation(self) -> FloatArray:
        """``(3, 3)`` model-to-view rotation: yaw about y, then pitch about x."""
        y, p = np.radians(self.yaw), np.radians(self.pitch)
        ry = np.array([[np.cos(y), 0, np.sin(y)], [0, 1, 0], [-np.sin(y), 0, np.cos(y)]])
        rx = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
        return rx @ ry


class FrameView:
    """A frame uploaded to the GPU once, rendered and picked for any :class:`ViewParams`.

    Parameters
    ----------
    mesh
        The frame (raw or cleaned; per-corner uv and its texture are used, a frame without
        texture is drawn grey).
    ambient
        Share of light independent of the surface orientation (a head light gives the rest).
    """

    def __init__(self, mesh: CaptureMesh, *, ambient: float = 0.35) -> None:
        self.vertices = np.asarray(mesh.vertices, dtype=np.float64)
        self.faces = np.asarray(mesh.faces, dtype=np.int64)
        corners = self.vertices[self.faces]
        low, high = corners.reshape(-1, 3).min(axis=0), corners.reshape(-1, 3).max(axis=0)
        self.centre = 0.5 * (low + high)
        self.radius = float(np.linalg.norm(corners.reshape(-1, 3) - self.centre, axis=1).max())
        normal = face_normals(self.vertices, self.faces)
        self.ambient = float(ambient)
        uv = mesh.corner_uv
        texture = mesh.texture
        if uv is None or texture is None:
            uv = np.zeros((len(self.faces), 3, 2))
            texture = np.full((2, 2, 3), 200, dtype=np.uint8)
        attributes = np.concatenate(
            [corners.reshape(-1, 3), np.repeat(normal, 3, axis=0), uv.reshape(-1, 2)], axis=1
        ).astype("f4")
        self.ctx = gl_context()
        self.program = mesh_program()
        self.texture = rgb_texture(texture)
        self.vbo = self.ctx.buffer(attributes.tobytes())
        self.vao = self.ctx.vertex_array(
            self.program, [(self.vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")]
        )
        self._fbo: tuple[ViewParams, OffscreenTarget] | None = None

    def release(self) -> None:
        """Free the GPU resources."""
        self._release_fbo()
        for resource in (self.vao, self.vbo, self.texture):
            resource.release()

    def _release_fbo(self) -> None:
        if self._fbo is not None:
            self._fbo[1].release()
            self._fbo = None

    def view(self, params: ViewParams) -> MeshView:
        """The textured-mesh program's camera and light for ``params``: the frame's bounding
        sphere fills the image's shorter side at zoom 1, a head light."""
        w, h = params.size
        return MeshView(
            rotation=params.rotation(),
            centre=tuple(self.centre),
            scale=params.zoom / (self.radius * 1.02),
            aspect=(min(1.0, h / w), min(1.0, w / h)),
            depth_scale=1.0 / (self.radius * 1.05),
            ambient=self.ambient,
            pan=(params.pan_x, params.pan_y),
        )

    def _draw(self, params: ViewParams) -> Any:
        """Render ``params`` into a (cached) framebuffer with colour + face id + depth."""
        if self._fbo is not None and self._fbo[0] == params:
            return self._fbo[1]
        self._release_fbo()
        target = OffscreenTarget(params.size, ((4, "f1"), (1, "f4")))
        self.view(params).apply(self.program)
        self.texture.use(0)
        target.draw(self.vao, clear=(0.16, 0.16, 0.18, 1.0))  # ids: 0.16 rounds to 0, no face
        self._fbo = (params, target)
        return target

    def _face_id(self, target: OffscreenTarget, x: int, y: int) -> int:
        """Face under framebuffer pixel ``(x, y)`` (origin bottom left), -1 for none."""
        raw = target.fbo.read(viewport=(x, y, 1, 1), components=1, attachment=1, dtype="f4")
        return round(float(np.frombuffer(raw, dtype="f4")[0])) - 1

    def project(self, params: ViewParams, points: npt.ArrayLike) -> FloatArray:
        """Pixel positions ``(n, 2)`` (x right, y down, pixel centres at .5) and view depth
        ``(n,)`` in normalised device units of ``points (n, 3)`` mm, stacked ``(n, 3)``."""
        ndc = self.view(params).ndc(points)
        px = (ndc[:, 0] + 1.0) * 0.5 * params.width
        py = (1.0 - ndc[:, 1]) * 0.5 * params.height
        return np.column_stack([px, py, ndc[:, 2]])

    def render(self, params: ViewParams, points: npt.ArrayLike | None = None) -> dict[str, Any]:
        """Render a view as a JPEG data URL, with the screen positions of ``points``.

        Parameters
        ----------
        params
            The view.
        points
            ``(k, 3)`` mm (rows of NaN for unplaced landmarks), or ``None``.

        Returns
        -------
        dict
            ``image`` (``data:image/jpeg;base64,...``), ``projected`` (per point
            ``[x, y, visible]`` in pixels or ``None``), ``render_ms`` (server time).
        """
        start = time.perf_counter()
        target = self._draw(params)
        image = target.read(components=3)
        ok, jpeg = cv2.imencode(".jpg", image[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 88])
        if not ok:
            raise AnnotateError("JPEG encoding of the view failed")
        projected: list[list[float] | None] = []
        if points is not None:
            pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
            placed = np.isfinite(pts).all(axis=1)
            screen = self.project(params, np.where(placed[:, None], pts, 0.0))
            for ok_point, (x, y, z) in zip(placed, screen, strict=True):
                if not ok_point:
                    projected.append(None)
                    continue
                col, row = int(np.floor(x)), int(np.floor(y))
                visible = False
                if 0 <= col < params.width and 0 <= row < params.height:
                    # occluded when the depth buffer holds something nearer at its pixel
                    raw = target.fbo.read(
                        viewport=(col, params.height - 1 - row, 1, 1),
                        components=1,
                        attachment=-1,
                        dtype="f4",
                    )
                    buffer_depth = float(np.frombuffer(raw, dtype="f4")[0]) * 2.0 - 1.0
                    visible = z <= buffer_depth + 0.01
                projected.append([float(x), float(y), bool(visible)])
        data = base64.b64encode(jpeg.tobytes()).decode("ascii")
        return {
            "image": "data:image/jpeg;base64," + data,
            "projected": projected,
            "render_ms": 1000.0 * (time.perf_counter() - start),
        }

    def pick(self, params: ViewParams, x: float, y: float) -> dict[str, Any] | None:
        """The surface point under pixel ``(x, y)`` (x right, y down), or ``None``.

        Returns
        -------
        dict or None
            ``point`` (3 floats, mm), ``face`` (index) and ``bary`` (3 floats).
        """
        col, row = int(np.floor(x)), int(np.floor(y))
        if not (0 <= col < params.width and 0 <= row < params.height):
            return None
        target = self._draw(params)
        # the faces seen in the 3 x 3 pixels around the cursor: the one the viewing ray
        # meets inside (the pixel centre's face may be a neighbour at a triangle's edge)
        x0, y0 = max(col - 1, 0), max(params.height - 2 - row, 0)
        w = min(col + 2, params.width) - x0
        h = min(params.height + 1 - row, params.height) - y0
        raw = target.fbo.read(viewport=(x0, y0, w, h), components=1, attachment=1, dtype="f4")
        ids = np.rint(np.frombuffer(raw, dtype="f4")).astype(np.int64) - 1
        centre_id = self._face_id(target, col, params.height - 1 - row)
        candidates = [centre_id] + [int(f) for f in np.unique(ids) if f != centre_id]
        candidates = [f for f in candidates if 0 <= f < len(self.faces)]
        if centre_id < 0 or not candidates:
            return None
        view = self.view(params)
        q_xy = view.unscale(2.0 * x / params.width - 1.0, 1.0 - 2.0 * y / params.height)
        rotation = view.rotation
        best: tuple[float, int, FloatArray] | None = None
        for face in candidates:
            triangle = (self.vertices[self.faces[face]] - self.centre) @ rotation.T  # view
            bary, depth = _ray_hit(triangle, q_xy)
            outside = float(-min(bary.min(), 0.0))
            key = (outside > 1e-9, outside if outside > 1e-9 else -depth)
            if best is None or key < (best[0] > 1e-9, best[0] if best[0] > 1e-9 else -best[2][3]):
                best = (outside, face, np.append(bary, depth))
        assert best is not None
        _, face, found = best
        bary = np.clip(found[:3], 0.0, 1.0)
        bary /= bary.sum()
        point = bary @ self.vertices[self.faces[face]]
        return {"point": point.tolist(), "face": face, "bary": bary.tolist()}


def _ray_hit(triangle: FloatArray, q_xy: FloatArray) -> tuple[FloatArray, float]:
    """Barycentric coordinates and view depth where the ray through ``q_xy`` (along -z in
    view space) meets the plane of ``triangle (3, 3)`` (view space, mm)."""
    normal = triangle_cross(triangle[None])[0]
    if abs(normal[2]) < 1e-12:  # seen edge-on
        z = float(triangle[:, 2].mean())
    else:
        offset = normal[0] * (q_xy[0] - triangle[0, 0]) + normal[1] * (q_xy[1] - triangle[0, 1])
        z = float(triangle[0, 2] - offset / normal[2])
    q = np.array([q_xy[0], q_xy[1], z])
    return barycentric(q[None], triangle[None])[0], z
