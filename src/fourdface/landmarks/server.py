"""The browser landmarking tool behind ``fourdface annotate DATA_ROOT`` (thesis 5.5.3).

The thesis annotated one frame per sequence in Blender (5.5.3) after a projected 2D tool
proved too slow and too limiting (5.5.2). This tool keeps what made the 3D approach work,
full control of the view (rotate, zoom, pan) while the 28 points are placed in scheme
order, and needs nothing but a browser: a local HTTP server (standard library,
``127.0.0.1`` only) serves one page and a small JSON API.

Rendering happens on the server, with moderngl on the library's one shared EGL context
(:func:`fourdface.render.offscreen.gl_context`; Mesa's llvmpipe where there is no GPU):
each view change renders the textured frame into a colour buffer and a *face-id buffer*
(``gl_PrimitiveID``) and returns a JPEG plus the screen positions and visibility of the
landmarks. A click is turned into a surface point by reading the face id under the
cursor and intersecting the viewing ray with that triangle (exact barycentric
coordinates, so the saved point lies on the mesh). The page needs no WebGL, which makes
it work the same in a headless browser without a GPU.

Which mesh is shown
    The frame's raw OBJ from the data root (always there), or with ``--clean-dir`` the
    cleaned frame the workflow wrote (``work/<preset>/clean``), following ``qc.csv``'s
    ``source_chunk/source_frame`` for a replaced frame. Cleaning never moves a vertex, so
    points placed on either lie on the same surface in the same millimetre coordinates.

What is saved
    ``annotations/<dataset>/<sequence>.csv`` in the data root, the format the pipeline
    reads (:func:`fourdface.io.landmarks.write_landmark_track` with one frame: columns
    ``frame, landmark, x, y, z``), written to a temporary file in the same folder, read
    back and checked, then renamed over the old file (atomic). Opening the sequence again
    resumes from it.

The automatic initialisation
    :func:`fourdface.landmarks.initialise_landmarks` from a reference: ``--reference`` OBJ
    with ``--reference-landmarks`` CSV, or else the annotated frame of another sequence of
    the data root (the same subject's first, if there is one), or, while nothing is
    annotated, the synthetic template face
    (:func:`fourdface.landmarks.init.template_reference`). Its points appear as proposals
    (drawn hollow) to accept or correct; only unplaced landmarks are filled.

API (all JSON)
    ``GET /api/scheme``, ``GET /api/sequences``, ``GET /api/sequence?dataset=&sequence=``,
    ``POST /api/render``, ``POST /api/pick``, ``POST /api/auto``, ``POST /api/save``.
"""

from __future__ import annotations

import base64
import json
import logging
import os
import tempfile
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, urlparse

import cv2
import moderngl
import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    N_LANDMARKS,
    landmark_scheme,
    read_landmark_track,
    read_landmarks,
    write_landmark_track,
)
from fourdface.io.manifest import (
    Manifest,
    Sequence,
    annotation_path,
    frame_files,
    frame_name,
    read_manifest,
)
from fourdface.io.obj import CaptureMesh, read_obj
from fourdface.mesh.surface import barycentric
from fourdface.preprocess import cleaned_frame_sources
from fourdface.render.offscreen import gl_context

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

STATIC = "landmarks/static"
"""The page's files inside the ``fourdface`` package."""
_CONTENT_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css"}


class AnnotateError(FourDFaceError):
    """A request the tool cannot serve (unknown sequence or frame, incomplete landmarks)."""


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


_VERTEX = """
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
_FRAGMENT = """
#version 330
uniform sampler2D image;
uniform float ambient;
in vec3 normal;
in vec2 uv;
layout(location = 0) out vec4 colour;
layout(location = 1) out float face_id;
void main() {
    float light = ambient + (1.0 - ambient) * abs(normalize(normal).z);
    colour = vec4(texture(image, uv).rgb * light, 1.0);
    face_id = float(gl_PrimitiveID + 1);  // 0 = background (exact in float32 to 2^24)
}
"""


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
        normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        uv = mesh.corner_uv
        texture = mesh.texture
        if uv is None or texture is None:
            uv = np.zeros((len(self.faces), 3, 2))
            texture = np.full((2, 2, 3), 200, dtype=np.uint8)
        attributes = np.concatenate(
            [corners.reshape(-1, 3), np.repeat(normal, 3, axis=0), uv.reshape(-1, 2)], axis=1
        ).astype("f4")
        image = np.ascontiguousarray(np.asarray(texture, dtype=np.uint8)[::-1, :, :3])
        self.ctx = gl_context()
        self.program = self.ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        self.program["ambient"].value = float(ambient)
        self.texture = self.ctx.texture((image.shape[1], image.shape[0]), 3, image.tobytes())
        self.texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.vbo = self.ctx.buffer(attributes.tobytes())
        self.vao = self.ctx.vertex_array(
            self.program, [(self.vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv")]
        )
        self._fbo: tuple[ViewParams, Any, list[Any]] | None = None

    def release(self) -> None:
        """Free the GPU resources."""
        self._release_fbo()
        for resource in (self.vao, self.vbo, self.texture, self.program):
            resource.release()

    def _release_fbo(self) -> None:
        if self._fbo is not None:
            for resource in reversed(self._fbo[2]):
                resource.release()
            self._fbo = None

    def _scale(self, params: ViewParams) -> tuple[float, tuple[float, float]]:
        """Model mm -> normalised device units, and the per-axis aspect factors."""
        scale = params.zoom / (self.radius * 1.02)
        w, h = params.size
        aspect = (min(1.0, h / w), min(1.0, w / h))
        return scale, aspect

    def _draw(self, params: ViewParams) -> Any:
        """Render ``params`` into a (cached) framebuffer with colour + face id + depth."""
        if self._fbo is not None and self._fbo[0] == params:
            return self._fbo[1]
        self._release_fbo()
        ctx = self.ctx
        resources_ = [
            colour := ctx.renderbuffer(params.size, 4),
            ids := ctx.renderbuffer(params.size, 1, dtype="f4"),
            depth := ctx.depth_renderbuffer(params.size),
            fbo := ctx.framebuffer([colour, ids], depth),
        ]
        scale, aspect = self._scale(params)
        self.program["rotation"].write(params.rotation().T.astype("f4").tobytes())
        self.program["centre"].value = tuple(self.centre)
        self.program["scale"].value = scale
        self.program["depth_scale"].value = 1.0 / (self.radius * 1.05)
        self.program["aspect"].value = aspect
        self.program["pan"].value = (params.pan_x, params.pan_y)
        fbo.use()
        fbo.clear(0.16, 0.16, 0.18, 1.0, depth=1.0)  # ids: 0.16 rounds to 0, no face
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        self.texture.use(0)
        self.vao.render(moderngl.TRIANGLES)
        self._fbo = (params, fbo, resources_)
        return fbo

    def _face_id(self, fbo: Any, x: int, y: int) -> int:
        """Face under framebuffer pixel ``(x, y)`` (origin bottom left), -1 for none."""
        raw = fbo.read(viewport=(x, y, 1, 1), components=1, attachment=1, dtype="f4")
        return round(float(np.frombuffer(raw, dtype="f4")[0])) - 1

    def project(self, params: ViewParams, points: npt.ArrayLike) -> FloatArray:
        """Pixel positions ``(n, 2)`` (x right, y down, pixel centres at .5) and view depth
        ``(n,)`` in normalised device units of ``points (n, 3)`` mm, stacked ``(n, 3)``."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        q = (p - self.centre) @ params.rotation().T
        scale, aspect = self._scale(params)
        ndc_x = q[:, 0] * scale * aspect[0] + params.pan_x
        ndc_y = q[:, 1] * scale * aspect[1] + params.pan_y
        depth = -q[:, 2] / (self.radius * 1.05)
        px = (ndc_x + 1.0) * 0.5 * params.width
        py = (1.0 - ndc_y) * 0.5 * params.height
        return np.column_stack([px, py, depth])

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
        fbo = self._draw(params)
        pixels = np.frombuffer(fbo.read(components=3, attachment=0), dtype=np.uint8)
        image = pixels.reshape(params.height, params.width, 3)[::-1]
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
                    raw = fbo.read(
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
        fbo = self._draw(params)
        # the faces seen in the 3 x 3 pixels around the cursor: the one the viewing ray
        # meets inside (the pixel centre's face may be a neighbour at a triangle's edge)
        x0, y0 = max(col - 1, 0), max(params.height - 2 - row, 0)
        w = min(col + 2, params.width) - x0
        h = min(params.height + 1 - row, params.height) - y0
        raw = fbo.read(viewport=(x0, y0, w, h), components=1, attachment=1, dtype="f4")
        ids = np.rint(np.frombuffer(raw, dtype="f4")).astype(np.int64) - 1
        centre_id = self._face_id(fbo, col, params.height - 1 - row)
        candidates = [centre_id] + [int(f) for f in np.unique(ids) if f != centre_id]
        candidates = [f for f in candidates if 0 <= f < len(self.faces)]
        if centre_id < 0 or not candidates:
            return None
        scale, aspect = self._scale(params)
        q_xy = np.array(
            [
                (2.0 * x / params.width - 1.0 - params.pan_x) / (scale * aspect[0]),
                (1.0 - 2.0 * y / params.height - params.pan_y) / (scale * aspect[1]),
            ]
        )
        rotation = params.rotation()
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
    normal = np.cross(triangle[1] - triangle[0], triangle[2] - triangle[0])
    if abs(normal[2]) < 1e-12:  # seen edge-on
        z = float(triangle[:, 2].mean())
    else:
        offset = normal[0] * (q_xy[0] - triangle[0, 0]) + normal[1] * (q_xy[1] - triangle[0, 1])
        z = float(triangle[0, 2] - offset / normal[2])
    q = np.array([q_xy[0], q_xy[1], z])
    return barycentric(q[None], triangle[None])[0], z


class AnnotationSession:
    """The data root, its frames (read and uploaded on demand) and the reference frame.

    Parameters
    ----------
    data_root
        Folder with ``manifest.yaml``, the raw frames and ``annotations/``.
    clean_dir
        The workflow's cleaned frames (``work/<preset>/clean``) to show instead of the
        raw frames, where they exist.
    reference, reference_landmarks
        The annotated reference frame for the automatic initialisation (an OBJ and its
        landmark CSV); ``None`` takes an annotated frame of the data root.
    cache_frames
        How many frames stay uploaded.
    """

    def __init__(
        self,
        data_root: str | Path,
        *,
        clean_dir: str | Path | None = None,
        reference: str | Path | None = None,
        reference_landmarks: str | Path | None = None,
        cache_frames: int = 4,
    ) -> None:
        self.root = Path(data_root)
        self.manifest: Manifest = read_manifest(self.root)
        self.clean_dir = Path(clean_dir) if clean_dir is not None else None
        if (reference is None) != (reference_landmarks is None):
            raise AnnotateError("give both --reference and --reference-landmarks, or neither")
        self.reference = (Path(reference), Path(reference_landmarks)) if reference else None
        self.cache_frames = cache_frames
        self._views: OrderedDict[tuple[str, str, int], tuple[FrameView, Path]] = OrderedDict()
        self._reference_mesh: tuple[Any, ...] | None = None

    # -- sequences and files ------------------------------------------------------------
    def sequence(self, dataset: str, sequence: str) -> Sequence:
        """The manifest entry, or :class:`AnnotateError` naming the manifest."""
        try:
            return self.manifest.get(dataset, sequence)
        except KeyError as exc:
            raise AnnotateError(
                f"{self.root / 'manifest.yaml'}: no sequence {dataset}/{sequence}"
            ) from exc

    def sequences(self) -> list[dict[str, Any]]:
        """Every sequence of the manifest with its annotation status."""
        rows = []
        for seq in self.manifest.sequences:
            path = annotation_path(self.root, seq)
            rows.append(
                {
                    "dataset": seq.dataset,
                    "sequence": seq.sequence,
                    "subject": seq.subject,
                    "n_frames": seq.n_frames,
                    "annotated_frame": seq.annotated_frame,
                    "annotated": path.is_file(),
                    "file": str(path.relative_to(self.root)),
                }
            )
        return rows

    def frame_path(self, seq: Sequence, frame: int) -> Path:
        """The OBJ shown for ``frame``: the cleaned frame if there is one, else the raw."""
        if not 0 <= frame < seq.n_frames:
            raise AnnotateError(f"sequence {seq.key} has frames 0..{seq.n_frames - 1}, not {frame}")
        if self.clean_dir is not None:
            folder = self.clean_dir / seq.dataset / seq.sequence
            qc = folder / "qc.csv"
            if qc.is_file():
                try:
                    sources = cleaned_frame_sources(qc)["path"]
                except FourDFaceError as exc:  # nothing cleaned to show: the raw frame
                    log.warning("%s; showing the raw frame", exc)
                else:
                    if frame in sources.index and sources[frame].is_file():
                        return sources[frame]
            hits = sorted(folder.glob(f"*/{frame_name(frame)}.obj"))
            if hits:
                return hits[0]
        return frame_files(self.root, seq)[frame]

    def view(self, dataset: str, sequence: str, frame: int) -> tuple[FrameView, Path]:
        """The uploaded frame (read on first use, least recently used ones released)."""
        key = (dataset, sequence, int(frame))
        if key in self._views:
            self._views.move_to_end(key)
            return self._views[key]
        seq = self.sequence(dataset, sequence)
        path = self.frame_path(seq, int(frame))
        entry = (FrameView(read_obj(path)), path)
        self._views[key] = entry
        while len(self._views) > self.cache_frames:
            _, (old, _) = self._views.popitem(last=False)
            old.release()
        return entry

    def open(self, dataset: str, sequence: str) -> dict[str, Any]:
        """What the page needs to start (or resume) a sequence."""
        seq = self.sequence(dataset, sequence)
        path = annotation_path(self.root, seq)
        points: list[list[float] | None] = [None] * N_LANDMARKS
        frame, status = seq.annotated_frame, "new"
        if path.is_file():
            frames, saved, _ = read_landmark_track(path)
            frame, status = int(frames[0]), "saved"
            points = saved[0].tolist()
        _, mesh_path = self.view(dataset, sequence, frame)
        return {
            "dataset": dataset,
            "sequence": sequence,
            "frame": frame,
            "n_frames": seq.n_frames,
            "status": status,
            "points": points,
            "mesh": str(mesh_path),
            "file": str(path.relative_to(self.root)),
        }

    # -- automatic initialisation ---------------------------------------------------------
    def reference_frame(self, exclude: Sequence) -> tuple[FloatArray, Any, FloatArray, str]:
        """(vertices, faces, landmarks, description) of the reference frame."""
        if self.reference is not None:
            obj, csv = self.reference
            mesh = read_obj(obj, load_texture=False)
            return mesh.vertices, mesh.faces, read_landmarks(csv), str(obj)
        candidates = [
            s
            for s in self.manifest.sequences
            if s.key != exclude.key and annotation_path(self.root, s).is_file()
        ]
        candidates.sort(key=lambda s: s.subject != exclude.subject)
        if not candidates:  # nothing annotated yet: the synthetic template face
            from fourdface.landmarks.init import template_reference

            vertices, faces, landmarks = template_reference()
            return vertices, faces, landmarks, "the synthetic template face"
        ref = candidates[0]
        frames, points, _ = read_landmark_track(annotation_path(self.root, ref))
        path = frame_files(self.root, ref)[int(frames[0])]
        mesh = read_obj(path, load_texture=False)
        return mesh.vertices, mesh.faces, points[0], f"{ref.key} frame {int(frames[0])}"

    def auto(self, dataset: str, sequence: str, frame: int) -> dict[str, Any]:
        """The automatic initialisation of a frame, as proposals."""
        from fourdface.landmarks.init import initialise_landmarks

        seq = self.sequence(dataset, sequence)
        ref_v, ref_f, ref_lm, described = self.reference_frame(seq)
        view, _ = self.view(dataset, sequence, frame)
        points, diagnostics = initialise_landmarks(ref_v, ref_f, ref_lm, view.vertices, view.faces)
        record = diagnostics.to_record()
        record["init_reference"] = described
        return {"points": points.tolist(), "diagnostics": record}

    # -- saving ---------------------------------------------------------------------------
    def save(self, dataset: str, sequence: str, frame: int, points: Any) -> dict[str, Any]:
        """Write the annotated frame atomically; returns the file and the points read back."""
        seq = self.sequence(dataset, sequence)
        if not 0 <= frame < seq.n_frames:
            raise AnnotateError(f"sequence {seq.key} has frames 0..{seq.n_frames - 1}, not {frame}")
        if not isinstance(points, list) or len(points) != N_LANDMARKS:
            raise AnnotateError(f"expected {N_LANDMARKS} landmarks, got {points!r:.80}")
        missing = [name for name, p in zip(LANDMARK_NAMES, points, strict=True) if p is None]
        if missing:
            raise AnnotateError(f"{len(missing)} landmark(s) not placed yet: {', '.join(missing)}")
        array = np.asarray(points, dtype=np.float64)
        path = annotation_path(self.root, seq)
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".csv", dir=path.parent)
        os.close(handle)
        tmp = Path(tmp_name)
        try:
            write_landmark_track(tmp, [int(frame)], array[None])
            back = read_landmarks(tmp, frame=int(frame))
            os.replace(tmp, path)
        except (CaptureFormatError, OSError):
            tmp.unlink(missing_ok=True)
            raise
        log.info("saved %s (frame %d)", path, frame)
        return {"file": str(path), "frame": int(frame), "points": back.tolist()}


def scheme_payload() -> dict[str, Any]:
    """The scheme for the page: names, groups, descriptions and diagram positions.

    The diagram places each landmark at its point of the synthetic generator's canonical
    face chart (:data:`fourdface.synth.face.LANDMARK_ST`, a frontal layout of the face in
    -1..1), so it shows where each point goes on a schematic frontal face.
    """
    from fourdface.synth.face import LANDMARK_ST

    scheme = landmark_scheme()
    return {
        "landmarks": [
            {
                "index": int(row["index"]),
                "name": row["name"],
                "group": row["group"],
                "description": row["description"],
                "diagram": [float(LANDMARK_ST[i, 0]), float(LANDMARK_ST[i, 1])],
            }
            for i, row in scheme.iterrows()
        ]
    }


def _static(name: str) -> bytes:
    return (resources.files("fourdface") / STATIC / name).read_bytes()


def _post(session: AnnotationSession, path: str, body: dict[str, Any]) -> Any:
    """The JSON answer to ``POST path`` (runs on the session's one GL thread)."""
    dataset, sequence = str(body.get("dataset", "")), str(body.get("sequence", ""))
    frame = int(body.get("frame", 0))
    if path == "/api/render":
        view, _ = session.view(dataset, sequence, frame)
        points = body.get("points") or []
        array = np.array(
            [p if p is not None else [np.nan] * 3 for p in points], dtype=np.float64
        ).reshape(-1, 3)
        return view.render(ViewParams.from_json(body.get("view")), array)
    if path == "/api/pick":
        view, _ = session.view(dataset, sequence, frame)
        params = ViewParams.from_json(body.get("view"))
        return {"hit": view.pick(params, float(body["x"]), float(body["y"]))}
    if path == "/api/auto":
        return session.auto(dataset, sequence, frame)
    if path == "/api/save":
        return session.save(dataset, sequence, frame, body.get("points"))
    raise FileNotFoundError(f"no such call {path}")


def _get(session: AnnotationSession, path: str, query: dict[str, str]) -> Any:
    """The JSON answer to ``GET path`` (runs on the session's one GL thread)."""
    if path == "/api/scheme":
        return scheme_payload()
    if path == "/api/sequences":
        return {"root": str(session.root), "sequences": session.sequences()}
    if path == "/api/sequence":
        return session.open(query.get("dataset", ""), query.get("sequence", ""))
    raise FileNotFoundError(f"no such page {path}")


def make_handler(
    session: AnnotationSession, worker: ThreadPoolExecutor
) -> type[BaseHTTPRequestHandler]:
    """The request handler class serving ``session``.

    Connections are handled on threads of their own (a browser's idle pre-connections
    cannot block the page), but every API call runs on ``worker``, one thread, which owns
    the OpenGL context and the session's state.
    """

    class Handler(BaseHTTPRequestHandler):
        server_version = "fourdface-annotate"

        def log_message(self, format: str, *args: Any) -> None:
            log.debug("%s " + format, self.address_string(), *args)

        def _send(self, status: int, body: bytes, content_type: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, payload: Any, status: int = HTTPStatus.OK) -> None:
            self._send(status, json.dumps(payload).encode("utf-8"), "application/json")

        def _answer(self, job: Any) -> None:
            try:
                self._json(worker.submit(job).result())
            except FileNotFoundError as exc:
                self._json({"error": str(exc)}, HTTPStatus.NOT_FOUND)
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                problem = AnnotateError(f"bad request to {urlparse(self.path).path}: {exc}")
                self._json({"error": str(problem)}, HTTPStatus.BAD_REQUEST)
            except FourDFaceError as exc:
                self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)

        def do_GET(self) -> None:
            url = urlparse(self.path)
            suffix = Path(url.path).suffix
            if url.path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, _static("index.html"), "text/html; charset=utf-8")
            elif url.path.startswith("/static/") and suffix in _CONTENT_TYPES:
                try:
                    body = _static(Path(url.path).name)
                except FileNotFoundError:
                    self._json({"error": f"no such file {url.path}"}, HTTPStatus.NOT_FOUND)
                    return
                self._send(HTTPStatus.OK, body, _CONTENT_TYPES[suffix])
            elif url.path == "/favicon.ico":
                self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            else:
                query = {k: v[0] for k, v in parse_qs(url.query).items()}
                self._answer(lambda: _get(session, url.path, query))

        def do_POST(self) -> None:
            path = urlparse(self.path).path
            try:
                length = int(self.headers.get("Content-Length", "0"))
                body = json.loads(self.rfile.read(length) or b"{}")
            except (ValueError, json.JSONDecodeError) as exc:
                self._json({"error": f"bad request to {path}: {exc}"}, HTTPStatus.BAD_REQUEST)
                return
            if not isinstance(body, dict):
                self._json(
                    {"error": f"bad request to {path}: the body must be a JSON object"},
                    HTTPStatus.BAD_REQUEST,
                )
                return
            self._answer(lambda: _post(session, path, body))

    return Handler


def serve(session: AnnotationSession, port: int = 8765, *, announce: bool = True) -> None:
    """Serve the tool on ``127.0.0.1:port`` until interrupted (``port=0``: any free port).

    API calls run one at a time on one worker thread (the OpenGL context is created and
    used there only); the page keeps at most one render in flight.
    """
    worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fourdface-annotate-gl")
    httpd = ThreadingHTTPServer(("127.0.0.1", port), make_handler(session, worker))
    httpd.daemon_threads = True
    if announce:
        host, bound = httpd.server_address[:2]
        print(f"fourdface annotate: serving {session.root} on http://{host}:{bound}/", flush=True)
    try:
        httpd.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        httpd.server_close()
        worker.shutdown(wait=True)
