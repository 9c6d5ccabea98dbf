"""The capture rig: colour cameras framed for one frame, their atlas and their images.

``views`` virtual colour cameras (:data:`VIEW_NAMES`) 1 m from the subject, each lit by its
own light: :func:`atlas_layout` places their images in the square atlas,
:func:`rig_cameras` aims and frames them, :func:`render_view` rasterises the mesh as one
sees it (moderngl, the shaders below: chart coordinate, normal and depth per pixel) and
:func:`photograph` turns that into its 8-bit image. Part of
:func:`fourdface.synth.capture.capture_frame`, whose docstring gives the conventions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fourdface.render.gl import (
    OffscreenTarget,
    PinholeCamera,
    gl_context,
    look_rotation,
    perspective_clip,
    program,
)
from fourdface.synth.sampling import ChartFn

ShadeFn = Callable[[npt.NDArray[np.float64], npt.NDArray[np.float64]], npt.NDArray[np.float64]]
"""``shade(normals (N, 3), light_dir (3,)) -> (N,)`` shading factor."""
VIEW_NAMES: dict[int, tuple[str, ...]] = {3: ("left", "centre", "right"), 2: ("left", "right")}
"""Camera names per number of views; "left" is on the subject's left (+x)."""
VIEW_AZIMUTH_DEG: dict[int, tuple[float, ...]] = {3: (40.0, 0.0, -40.0), 2: (35.0, -35.0)}
"""Camera azimuths about the vertical axis, degrees from +z toward +x."""
CAMERA_GAIN: dict[str, tuple[float, float, float]] = {
    "left": (1.04, 1.0, 0.95),
    "centre": (1.0, 1.0, 1.0),
    "right": (0.96, 1.0, 1.05),
}
"""Each camera's RGB colour gain (before a per-frame flicker of :data:`GAIN_FLICKER`)."""
GAIN_FLICKER = 0.01
"""Standard deviation of the per-frame relative change of each camera gain."""
CAMERA_DISTANCE_MM = 1000.0
"""Distance from each camera to the centre of the surface's bounding box, mm."""
LAYOUTS: tuple[str, ...] = ("side_by_side", "stacked")
"""Atlas layouts: all views in one row, or in rows of two (Fig. 4.5 a and b)."""
PIXEL_NOISE = 0.006
"""Standard deviation of the camera sensor noise (uniform), in units of full scale."""
BACKDROP = 0.08
"""Grey level of the studio backdrop behind the subject, full scale; blank atlas space is 0."""
_VERTEX_SHADER = """
#version 330
in vec4 in_clip;
in vec2 in_st;
in vec3 in_normal;
noperspective out vec2 v_st;
noperspective out float v_depth;
noperspective out vec3 v_normal;
void main() {
    gl_Position = in_clip;
    v_st = in_st;
    v_depth = in_clip.w;
    v_normal = in_normal;
}
"""
_FRAGMENT_SHADER = """
#version 330
noperspective in vec2 v_st;
noperspective in float v_depth;
noperspective in vec3 v_normal;
layout(location = 0) out vec4 out_st;
layout(location = 1) out vec4 out_normal;
void main() {
    out_st = vec4(v_st, v_depth, 1.0);
    out_normal = vec4(normalize(v_normal), 1.0);
}
"""


@dataclass(frozen=True)
class ViewCamera(PinholeCamera):
    """One colour camera of the rig, framed for one frame: a
    :class:`~fourdface.render.gl.PinholeCamera` (``position``, ``rotation``, ``focal_px``,
    ``principal_px``; ``project`` gives view-image pixels) with its place in the atlas.

    Attributes
    ----------
    name
        ``"left"``, ``"centre"`` or ``"right"`` (see :data:`VIEW_NAMES`).
    rect
        ``(x0, y0, w, h)``: the view image's place in the atlas, pixels from the top left.
    light_dir
        ``(3,)`` unit vector from the subject toward this camera's light.
    gain
        ``(3,)`` RGB gain of this frame.
    """

    name: str
    rect: tuple[int, int, int, int]
    light_dir: npt.NDArray[np.float64]
    gain: npt.NDArray[np.float64]

    def atlas_uv(self, pixels: npt.ArrayLike, atlas_size: int) -> npt.NDArray[np.float64]:
        """``(N, 2)`` view-image pixels to atlas ``uv`` (OBJ: v up, origin bottom left)."""
        pixels = np.asarray(pixels, dtype=np.float64)
        x0, y0 = self.rect[0], self.rect[1]
        return np.stack(
            [(x0 + pixels[:, 0]) / atlas_size, 1.0 - (y0 + pixels[:, 1]) / atlas_size], axis=1
        )


def atlas_layout(
    kind: str, names: tuple[str, ...], atlas_size: int, rng: np.random.Generator
) -> dict[str, Any]:
    """Random placement of the views in the atlas (see
    :attr:`fourdface.synth.capture.RawFrame.layout`).

    ``side_by_side``: one row of equal cells; ``stacked``: rows of two cells (three views:
    two above or below the third). Each view is a portrait rectangle of even size inside
    its cell, scaled and offset at random.
    """
    order = [names[k] for k in rng.permutation(len(names))]
    rows = (
        [order] if kind == "side_by_side" else [order[i : i + 2] for i in range(0, len(order), 2)]
    )
    rows = [rows[k] for k in rng.permutation(len(rows))]
    cell_h = atlas_size // len(rows)
    rects: dict[str, list[int]] = {}
    for r, row in enumerate(rows):
        cell_w = atlas_size // len(row)
        for c, name in enumerate(row):
            if kind == "side_by_side":
                w = cell_w * rng.uniform(0.86, 1.0)
                h = min(w * rng.uniform(1.25, 1.6), cell_h)
            else:
                h = cell_h * rng.uniform(0.86, 1.0)
                w = min(h * rng.uniform(0.65, 0.8), cell_w)
            w, h = 2 * int(w // 2), 2 * int(h // 2)
            x0 = c * cell_w + int(rng.integers(0, cell_w - w + 1))
            y0 = r * cell_h + int(rng.integers(0, cell_h - h + 1))
            rects[name] = [x0, y0, w, h]
    return {"kind": kind, "atlas_size": atlas_size, "order": order, "rects": rects}


def rig_cameras(
    xyz: npt.NDArray[np.float64], layout: dict[str, Any], views: int, rng: np.random.Generator
) -> list[ViewCamera]:
    """The rig's cameras aimed at the surface's bounding-box centre, each framing the
    surface inside its atlas rectangle with a random margin and offset."""
    centre = (xyz.min(axis=0) + xyz.max(axis=0)) / 2.0
    cameras = []
    for name, azimuth in zip(VIEW_NAMES[views], VIEW_AZIMUTH_DEG[views], strict=True):
        phi = np.deg2rad(azimuth)
        back = np.array([np.sin(phi), 0.0, np.cos(phi)])
        rotation = look_rotation(-back)
        position = centre + CAMERA_DISTANCE_MM * back
        q = (xyz - position) @ rotation.T
        x, y = q[:, 0] / q[:, 2], q[:, 1] / q[:, 2]
        rect = tuple(layout["rects"][name])
        w, h = rect[2], rect[3]
        focal = (1.0 - rng.uniform(0.04, 0.12)) * min(w / np.ptp(x), h / np.ptp(y))
        slack = np.array([w - focal * np.ptp(x), h - focal * np.ptp(y)])
        shift = rng.uniform(-0.4, 0.4, 2) * slack
        principal = np.array(
            [
                w / 2 - focal * (x.max() + x.min()) / 2 + shift[0],
                h / 2 + focal * (y.max() + y.min()) / 2 + shift[1],
            ]
        )
        gain = np.asarray(CAMERA_GAIN[name]) * (1.0 + rng.normal(0.0, GAIN_FLICKER, 3))
        cameras.append(
            ViewCamera(
                position=position,
                rotation=rotation,
                focal_px=float(focal),
                principal_px=principal,
                name=name,
                rect=rect,
                light_dir=back,
                gain=gain,
            )
        )
    return cameras


def render_view(
    rect: tuple[int, int, int, int],
    pixels: npt.NDArray[np.float64],
    depth: npt.NDArray[np.float64],
    st: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """Rasterise the mesh as a camera sees it (back faces culled, depth tested).

    Parameters
    ----------
    rect
        The camera's atlas rectangle ``(x0, y0, w, h)``; the image is ``w x h``.
    pixels, depth
        ``(n, 2)`` image positions (pixels, y down) and ``(n,)`` depths (mm) of the
        vertices in the camera.
    st, normals
        ``(n, 2)`` chart coordinates and ``(n, 3)`` unit surface normals of the vertices.
    faces
        ``(m, 3)`` triangles.

    Returns
    -------
    st_buffer
        ``(h, w, 4) float32``, row 0 at the top: chart ``s``, ``t`` (interpolated linearly
        in the image, as texture mapping does), depth along the camera's axis (mm),
        coverage (1 or 0).
    normal_buffer
        ``(h, w, 4) float32``: the interpolated unit surface normal, coverage.
    """
    ctx = gl_context()
    w, h = rect[2], rect[3]
    clip = perspective_clip(pixels, depth, (w, h))
    attributes = np.concatenate([clip, st, normals], axis=1).astype("f4")
    with OffscreenTarget((w, h), ((4, "f4"), (4, "f4"))) as target:
        vbo = ctx.buffer(attributes.tobytes())
        ibo = ctx.buffer(faces.astype("i4").tobytes())
        vao = ctx.vertex_array(
            program(_VERTEX_SHADER, _FRAGMENT_SHADER),
            [(vbo, "4f 2f 3f", "in_clip", "in_st", "in_normal")],
            index_buffer=ibo,
        )
        try:
            target.draw(vao, cull=True)
            st_buffer, normal_buffer = (target.read(4, k, "f4") for k in (0, 1))
        finally:
            for resource in (vao, ibo, vbo):
                resource.release()
    return st_buffer, normal_buffer


def photograph(
    st_buffer: npt.NDArray[np.float32],
    normal_buffer: npt.NDArray[np.float32],
    camera: ViewCamera,
    albedo_fn: ChartFn,
    shade_fn: ShadeFn,
    rng: np.random.Generator,
) -> npt.NDArray[np.uint8]:
    """The camera's 8-bit image: shaded albedo on the skin, backdrop elsewhere, noise.

    Returns
    -------
    numpy.ndarray
        ``(h, w, 3) uint8`` RGB, row 0 at the top.
    """
    h, w = st_buffer.shape[:2]
    texels = st_buffer.reshape(-1, 4)
    covered = np.flatnonzero(texels[:, 3] > 0.0)
    # take along axis 0 gathers the covered pixels' rows faster than fancy indexing
    st = texels.take(covered, axis=0)[:, :2].astype(np.float64)
    normals = normal_buffer.reshape(-1, 4).take(covered, axis=0)[:, :3].astype(np.float64)
    albedo = np.asarray(albedo_fn(st), dtype=np.float64)
    shade = np.asarray(shade_fn(normals, camera.light_dir), dtype=np.float64)
    image = np.full((h * w, 3), BACKDROP, dtype=np.float32)
    lit = albedo * shade[:, None]
    lit *= camera.gain
    image[covered] = lit
    # the same float32 operations as image += k * (noise - 0.5) and
    # clip(image * 255 + 0.5), in place
    noise = rng.random(image.shape, dtype=np.float32)
    noise -= np.float32(0.5)
    noise *= np.float32(np.sqrt(12.0) * PIXEL_NOISE)
    image += noise
    image *= np.float32(255.0)
    image += np.float32(0.5)
    np.clip(image, 0.0, 255.0, out=image)
    return image.astype(np.uint8).reshape(h, w, 3)
