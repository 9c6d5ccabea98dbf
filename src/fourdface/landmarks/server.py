"""The browser landmarking tool behind ``fourdface annotate DATA_ROOT`` (thesis 5.5.3).

The thesis annotated one frame per sequence in Blender (5.5.3) after a projected 2D tool
proved too slow and too limiting (5.5.2). This tool keeps what made the 3D approach work,
full control of the view (rotate, zoom, pan) while the 28 points are placed in scheme
order, and needs nothing but a browser: a local HTTP server (standard library,
``127.0.0.1`` only) serves one page and a small JSON API.

Rendering happens on the server, through the library's rendering core
(:mod:`fourdface.render.gl`: the one shared EGL context, Mesa's llvmpipe where there is no
GPU, and its textured-mesh program): each view change renders the textured frame into a
colour buffer and the program's *face-id buffer* (``gl_PrimitiveID``) and returns a
JPEG plus the screen positions and visibility of the landmarks. A click is turned into a
surface point by reading the face id under the cursor and intersecting the viewing ray
with that triangle (exact barycentric coordinates, so the saved point lies on the mesh).
The page needs no WebGL, which makes it work the same in a headless browser without a
GPU.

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

Who may call it
    Listening on ``127.0.0.1`` only keeps other machines out, but not the other web pages
    open in the same browser: any of them can send requests to a loopback port (a form or
    a ``text/plain`` "simple" request needs no CORS preflight), and a page whose name is
    rebound to 127.0.0.1 (DNS rebinding) can even read the answers. As Jupyter does, the
    server therefore checks every request:

    - ``Host`` must be the server's own address: ``127.0.0.1:PORT`` or ``localhost:PORT``
      (it listens on IPv4 only, so ``[::1]`` never reaches it). A rebound name fails here.
    - A token, new at every start (:func:`secrets.token_urlsafe`), is part of the URL the
      server prints when it starts: ``http://127.0.0.1:PORT/?token=...``. The page is
      served only with that token, in the query or in the cookie ``fourdface-annotate-PORT``
      that opening the URL sets (``HttpOnly``, ``SameSite=Strict``; it lets ``/`` be
      reopened in the same browser). The served page holds the token in
      ``<meta name="fourdface-token">`` and its script removes it from the address bar.
    - Every API call (``/api/...``, ``GET`` or ``POST``) must send the token in the header
      ``X-FourDFace-Token``; the cookie alone is not enough. Only the page's own script
      sets it: another origin cannot read the token, and sending a custom header from
      another origin needs a CORS preflight, which is refused (the server never sends CORS
      headers).
    - Every ``POST`` (the state-changing requests) must also carry an ``Origin`` (without
      one, a ``Referer``) of this server, ``http://127.0.0.1:PORT`` or
      ``http://localhost:PORT``, and ``Content-Type: application/json``.
    - ``dataset`` and ``sequence`` must be manifest names (letters, digits, ``_``, ``-``),
      and every frame read and annotation written must lie inside the data root (or the
      ``--clean-dir``); a static file is one of the page's own files, named without a path.

    A refusal answers ``403`` with a JSON body ``{"error": "refused: ...", "refused":
    true}`` (``404`` for a static path that is not one of the page's files), is logged as
    a warning and reads or writes no file. Every answer forbids framing
    (``frame-ancestors 'none'``), so no other page can overlay the tool to steer clicks.
"""

from __future__ import annotations

import base64
import hmac
import html
import json
import logging
import os
import re
import secrets
import tempfile
import time
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

import cv2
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
from fourdface.io.obj import read_obj
from fourdface.layout import cleaned_frame_sources
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.geometry import face_normals
from fourdface.mesh.surface import barycentric
from fourdface.render.gl import MeshView, OffscreenTarget, gl_context, mesh_program, rgb_texture
from fourdface.synth.chart import LANDMARK_ST

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

STATIC = "landmarks/static"
"""The page's files inside the ``fourdface`` package."""
_CONTENT_TYPES = {".html": "text/html", ".js": "text/javascript", ".css": "text/css"}
_STATIC_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*\.(?:html|js|css)")
"""A static file's name: no folder, no dot-dot, one of the served suffixes."""
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
"""A dataset or sequence name, as the manifest allows it."""

TOKEN_HEADER = "X-FourDFace-Token"
"""The request header every API call carries the session's token in."""
TOKEN_META = "__FOURDFACE_TOKEN__"
"""The placeholder in ``index.html`` the server replaces with the token."""
MAX_BODY = 16 * 1024 * 1024
"""The largest request body accepted, bytes."""
_SECURITY_HEADERS = {
    "Content-Security-Policy": (
        "default-src 'self'; img-src 'self' data:; object-src 'none'; base-uri 'none'; "
        "form-action 'none'; frame-ancestors 'none'"
    ),
    "X-Frame-Options": "DENY",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "same-origin",
}


class AnnotateError(FourDFaceError):
    """A request the tool cannot serve (unknown sequence or frame, incomplete landmarks)."""


class RefusedError(AnnotateError):
    """A request refused for the server's safety (answered 403, nothing read or written)."""


def _inside(path: Path, *folders: Path) -> Path:
    """``path`` if it lies inside one of ``folders`` (lexically, after making both
    absolute: ``..`` cannot leave them; links the user put there are followed), else
    :class:`RefusedError`."""
    target = Path(os.path.abspath(path))
    for folder in folders:
        if target.is_relative_to(os.path.abspath(folder)):
            return path
    raise RefusedError(f"{path} lies outside {', '.join(str(f) for f in folders)}")


def check_name(what: str, value: str) -> str:
    """``value`` if it can be a manifest's dataset or sequence name (or is empty), else
    :class:`RefusedError`: no path separators, no ``..``."""
    if value and not _NAME.fullmatch(value):
        raise RefusedError(f"{what} {value!r} is not a dataset or sequence name")
    return value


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
        """The manifest entry, or :class:`AnnotateError` naming the manifest
        (:class:`RefusedError` for a name that is no manifest name, such as ``../x``)."""
        check_name("dataset", dataset)
        check_name("sequence", sequence)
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

    def annotation_file(self, seq: Sequence) -> Path:
        """The annotation of ``seq`` (:func:`annotation_path`), refused outside the root."""
        return _inside(annotation_path(self.root, seq), self.root / "annotations")

    def frame_path(self, seq: Sequence, frame: int) -> Path:
        """The OBJ shown for ``frame``: the cleaned frame if there is one, else the raw
        (:class:`RefusedError` for a file outside the data root and the clean folder)."""
        folders = [self.root] if self.clean_dir is None else [self.root, self.clean_dir]
        return _inside(self._frame_path(seq, frame), *folders)

    def _frame_path(self, seq: Sequence, frame: int) -> Path:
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
        path = self.annotation_file(seq)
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
        frames, points, _ = read_landmark_track(self.annotation_file(ref))
        path = _inside(frame_files(self.root, ref)[int(frames[0])], self.root)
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
        path = self.annotation_file(seq)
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
    face chart (:data:`fourdface.synth.chart.LANDMARK_ST`, a frontal layout of the face in
    -1..1), so it shows where each point goes on a schematic frontal face.
    """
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


def _static(name: str) -> bytes | None:
    """A file of the page (``index.html``, ``app.js``, ...), or ``None`` for any other name
    (a path, ``..``, a file that is not there): never a file outside the static folder."""
    if not _STATIC_NAME.fullmatch(name):
        return None
    folder = resources.files("fourdface") / STATIC
    if name not in {entry.name for entry in folder.iterdir() if entry.is_file()}:
        return None
    return (folder / name).read_bytes()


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
    session: AnnotationSession, worker: ThreadPoolExecutor, token: str
) -> type[BaseHTTPRequestHandler]:
    """The request handler class serving ``session`` to callers that hold ``token``.

    Connections are handled on threads of their own (a browser's idle pre-connections
    cannot block the page), but every API call runs on ``worker``, one thread, which owns
    the OpenGL context and the session's state. What a request must carry is in the
    module's docstring ("Who may call it"); the checks run before anything is read.
    """

    class Handler(BaseHTTPRequestHandler):
        server_version = "fourdface-annotate"
        _body_read = False  # set once a request's body has been read

        def log_message(self, format: str, *args: Any) -> None:
            log.debug("%s " + format, self.address_string(), *args)

        def parse_request(self) -> bool:
            self._body_read = False  # a new request on the connection
            return super().parse_request()

        # -- answers ------------------------------------------------------------------
        def _send(
            self,
            status: int,
            body: bytes,
            content_type: str,
            headers: dict[str, str] | None = None,
        ) -> None:
            self.send_response(status)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            for name, value in {**_SECURITY_HEADERS, **(headers or {})}.items():
                self.send_header(name, value)
            self.end_headers()
            self.wfile.write(body)

        def _json(
            self,
            payload: Any,
            status: int = HTTPStatus.OK,
            headers: dict[str, str] | None = None,
        ) -> None:
            body = json.dumps(payload).encode("utf-8")
            self._send(status, body, "application/json", headers)

        def _refuse(self, reason: str, status: int = HTTPStatus.FORBIDDEN) -> None:
            """Answer a refused request (nothing read or written) and log it."""
            log.warning(
                "refused %s %r from %s: %s",
                self.command,
                self.path[:300],
                self.client_address[0],
                reason,
            )
            # the body is read (a small one) only to be dropped: closing a socket with
            # unread data resets the connection and could lose the answer
            try:
                length = int(self.headers.get("Content-Length") or 0)
            except ValueError:
                length = 0
            if 0 < length <= 1 << 20 and not self._body_read:
                self.rfile.read(length)
            self._body_read = True
            self.close_connection = True
            self._json(
                {"error": f"refused: {reason}", "refused": True},
                status,
                {"Connection": "close"},
            )

        def _answer(self, job: Any) -> None:
            try:
                self._json(worker.submit(job).result())
            except FileNotFoundError as exc:
                self._json({"error": str(exc)}, HTTPStatus.NOT_FOUND)
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                problem = AnnotateError(f"bad request to {urlsplit(self.path).path}: {exc}")
                self._json({"error": str(problem)}, HTTPStatus.BAD_REQUEST)
            except RefusedError as exc:
                self._refuse(str(exc))
            except FourDFaceError as exc:
                self._json({"error": str(exc)}, HTTPStatus.BAD_REQUEST)

        # -- checks -------------------------------------------------------------------
        def _own_hosts(self) -> set[str]:
            port = self.server.server_address[1]
            return {f"127.0.0.1:{port}", f"localhost:{port}"}

        def _host_problem(self) -> str | None:
            hosts = self.headers.get_all("Host") or []
            if len(hosts) != 1:
                return f"expected one Host header, got {len(hosts)}"
            own = sorted(self._own_hosts())
            if hosts[0].strip().lower() not in own:
                return f"Host {hosts[0]!r} is not this server ({' or '.join(own)})"
            return None

        def _token_ok(self, given: str | None) -> bool:
            if not given:
                return False
            return hmac.compare_digest(given.encode("utf-8", "replace"), token.encode("ascii"))

        def _api_token_problem(self) -> str | None:
            given = self.headers.get_all(TOKEN_HEADER) or []
            if not given:
                return f"no {TOKEN_HEADER} header (open the URL with ?token= printed at start)"
            if len(given) != 1 or not self._token_ok(given[0]):
                return f"wrong {TOKEN_HEADER}"
            return None

        def _cookie_token(self) -> str | None:
            cookie = SimpleCookie()
            try:
                cookie.load("; ".join(self.headers.get_all("Cookie") or []))
            except CookieError:
                return None
            morsel = cookie.get(_cookie_name(self.server.server_address[1]))
            return morsel.value if morsel is not None else None

        def _origin_problem(self) -> str | None:
            own = self._own_hosts()
            origins = self.headers.get_all("Origin") or []
            if origins:
                origin = origins[0].strip().lower()
                if len(origins) == 1 and origin in {f"http://{h}" for h in own}:
                    return None
                return f"Origin {origins[0]!r} is not this server's"
            referer = self.headers.get("Referer")
            if referer is None:
                return "a POST needs an Origin or Referer of this server"
            parts = urlsplit(referer.strip())
            if parts.scheme.lower() == "http" and parts.netloc.lower() in own:
                return None
            return f"Referer {referer[:200]!r} is not this server's"

        def _content_type_problem(self) -> str | None:
            raw = self.headers.get("Content-Type")
            if raw is None or raw.split(";", 1)[0].strip().lower() != "application/json":
                return f"Content-Type {raw!r} is not application/json"
            return None

        # -- methods ------------------------------------------------------------------
        def do_GET(self) -> None:
            problem = self._host_problem()
            if problem:
                self._refuse(problem)
                return
            url = urlsplit(self.path)
            if url.path in ("/", "/index.html"):
                self._page(url.query)
            elif url.path.startswith("/static/"):
                name = unquote(url.path[len("/static/") :])
                body = _static(name)
                if body is None:
                    self._refuse(f"no such file {url.path!r}", HTTPStatus.NOT_FOUND)
                    return
                content_type = _CONTENT_TYPES[Path(name).suffix]
                self._send(HTTPStatus.OK, body, content_type)
            elif url.path == "/favicon.ico":
                self._send(HTTPStatus.NO_CONTENT, b"", "image/x-icon")
            elif url.path.startswith("/api/"):
                problem = self._api_token_problem()
                if problem:
                    self._refuse(problem)
                    return
                query = {k: v[0] for k, v in parse_qs(url.query).items()}
                try:
                    check_name("dataset", query.get("dataset", ""))
                    check_name("sequence", query.get("sequence", ""))
                except RefusedError as exc:
                    self._refuse(str(exc))
                    return
                self._answer(lambda: _get(session, url.path, query))
            else:
                self._json({"error": f"no such page {url.path}"}, HTTPStatus.NOT_FOUND)

        def _page(self, query: str) -> None:
            """The page, for the token in the query (which also sets the cookie) or in
            the cookie."""
            given = parse_qs(query).get("token")
            headers = {}
            if given is not None:
                if len(given) != 1 or not self._token_ok(given[0]):
                    self._refuse("wrong token in the URL")
                    return
                name = _cookie_name(self.server.server_address[1])
                headers["Set-Cookie"] = f"{name}={token}; Path=/; HttpOnly; SameSite=Strict"
            elif not self._token_ok(self._cookie_token()):
                self._refuse(
                    "no token: open the URL with ?token= that `fourdface annotate` printed"
                )
                return
            page = _static("index.html") or b""
            page = page.replace(TOKEN_META.encode(), html.escape(token).encode("ascii"))
            self._send(HTTPStatus.OK, page, "text/html; charset=utf-8", headers)

        def do_POST(self) -> None:
            problem = (
                self._host_problem()
                or self._api_token_problem()
                or self._origin_problem()
                or self._content_type_problem()
            )
            if problem:
                self._refuse(problem)
                return
            path = urlsplit(self.path).path
            try:
                length = int(self.headers.get("Content-Length", "0"))
                if not 0 <= length <= MAX_BODY:
                    raise ValueError(f"Content-Length {length} outside 0..{MAX_BODY}")
                raw, self._body_read = self.rfile.read(length), True
                body = json.loads(raw or b"{}")
            except (ValueError, json.JSONDecodeError) as exc:
                self.close_connection = True
                self._json({"error": f"bad request to {path}: {exc}"}, HTTPStatus.BAD_REQUEST)
                return
            if not isinstance(body, dict):
                self._json(
                    {"error": f"bad request to {path}: the body must be a JSON object"},
                    HTTPStatus.BAD_REQUEST,
                )
                return
            try:
                check_name("dataset", str(body.get("dataset", "")))
                check_name("sequence", str(body.get("sequence", "")))
            except RefusedError as exc:
                self._refuse(str(exc))
                return
            self._answer(lambda: _post(session, path, body))

        def _not_allowed(self) -> None:
            self._refuse(f"method {self.command} not allowed (no CORS)")

        do_OPTIONS = do_PUT = do_PATCH = do_DELETE = _not_allowed

    return Handler


def _cookie_name(port: int) -> str:
    """The token cookie of the server on ``port`` (cookies are shared between the ports
    of a host: one name per port)."""
    return f"fourdface-annotate-{port}"


class AnnotateServer(ThreadingHTTPServer):
    """The tool's HTTP server on ``127.0.0.1:port`` (``port=0``: any free port).

    Parameters
    ----------
    session
        What it serves.
    port
        The loopback port.
    token
        The session's token (module docstring, "Who may call it"); ``None`` draws a new
        one (:func:`secrets.token_urlsafe`, 32 bytes).

    API calls run one at a time on one worker thread (the OpenGL context is created and
    used there only); :meth:`server_close` stops it.
    """

    daemon_threads = True

    def __init__(
        self, session: AnnotationSession, port: int = 8765, *, token: str | None = None
    ) -> None:
        self.token = token if token else secrets.token_urlsafe(32)
        if not re.fullmatch(r"[A-Za-z0-9_-]{16,}", self.token):
            raise AnnotateError("the token must be 16 or more letters, digits, '_' or '-'")
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fourdface-annotate-gl")
        self.session = session
        super().__init__(("127.0.0.1", port), make_handler(session, self.worker, self.token))

    @property
    def port(self) -> int:
        """The port it listens on."""
        return int(self.server_address[1])

    @property
    def url(self) -> str:
        """The URL to open: the page with the token."""
        return f"http://127.0.0.1:{self.port}/?token={self.token}"

    def server_close(self) -> None:
        super().server_close()
        self.worker.shutdown(wait=True)


def remote_hint(port: int | str) -> str:
    """How to open the tool of a remote machine (it listens on its loopback only): an SSH
    tunnel from one's own machine with the same port on both sides (the server checks
    ``Host``), then the printed URL there."""
    return (
        f"on a remote machine, run `ssh -L {port}:localhost:{port} HOST` on your own "
        "computer (the same port on both sides) and open the URL there"
    )


def serve(
    session: AnnotationSession,
    port: int = 8765,
    *,
    announce: bool = True,
    token: str | None = None,
) -> None:
    """Serve the tool on ``127.0.0.1:port`` until interrupted (``port=0``: any free port).

    With ``announce`` it prints ``fourdface annotate: serving ROOT on URL``, the URL to
    open with the session's token (``http://127.0.0.1:PORT/?token=...``, as Jupyter
    prints its own), and how to reach it from another machine (:func:`remote_hint`);
    ``token=None`` draws a new one. API calls run one at a time on one
    worker thread (the OpenGL context is created and used there only); the page keeps at
    most one render in flight.
    """
    httpd = AnnotateServer(session, port, token=token)
    if announce:
        print(f"fourdface annotate: serving {session.root} on {httpd.url}", flush=True)
        print(f"fourdface annotate: {remote_hint(httpd.port)}", flush=True)
    else:
        log.info("serving %s on http://127.0.0.1:%d/", session.root, httpd.port)
    try:
        httpd.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        httpd.server_close()
