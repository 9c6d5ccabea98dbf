"""Frames to MP4 video (imageio-ffmpeg, H.264) at the capture rate, and the side-by-side
composite of an interaction (frontchannel beside backchannel, offset preserved; 6.5.2)."""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import numpy.typing as npt

from fourdface.errors import FourDFaceError
from fourdface.render.scene import Camera, SceneRenderer

log = logging.getLogger("fourdface.render.video")


def write_video(
    path: str | Path,
    frames: Iterable[npt.NDArray[np.uint8]],
    fps: float,
    *,
    n_frames: int | None = None,
    quality: float = 7.0,
    progress_every_s: float = 10.0,
) -> int:
    """Write RGB frames to an H.264 MP4 file.

    Parameters
    ----------
    path
        Output ``.mp4``.
    frames
        ``(h, w, 3) uint8`` images, all the same size; ``h`` and ``w`` even (yuv420p).
    fps
        Frame rate: the capture rate, so the video plays in real time.
    n_frames
        Number of frames, if known (for progress messages).
    quality
        imageio-ffmpeg quality, 0-10.
    progress_every_s
        Seconds between progress messages on logger ``fourdface.render.video``.

    Returns
    -------
    int
        Frames written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    count = 0
    started = last = time.monotonic()
    try:
        for frame in frames:
            image = np.ascontiguousarray(frame, dtype=np.uint8)
            if writer is None:
                height, width = image.shape[:2]
                if image.ndim != 3 or image.shape[2] != 3 or height % 2 or width % 2:
                    raise FourDFaceError(
                        f"{path}: video frames must be (h, w, 3) with even h and w, "
                        f"got {image.shape}"
                    )
                shape = image.shape
                writer = imageio_ffmpeg.write_frames(
                    str(path), (width, height), fps=fps, quality=quality, macro_block_size=1
                )
                writer.send(None)
            elif image.shape != shape:
                raise FourDFaceError(f"{path}: frame {count} is {image.shape}, not {shape}")
            writer.send(image)
            count += 1
            now = time.monotonic()
            if now - last >= progress_every_s:
                last = now
                total = f"/{n_frames}" if n_frames else ""
                log.info(
                    "%s: %d%s frames, %.1f frames/s",
                    path.name,
                    count,
                    total,
                    count / (now - started),
                )
    finally:
        if writer is not None:
            writer.close()
    if count == 0:
        raise FourDFaceError(f"{path}: no frames to write")
    log.info("%s: %d frames at %g fps in %.1f s", path, count, fps, time.monotonic() - started)
    return count


def render_frames(
    renderer: SceneRenderer,
    vertices: Iterable[npt.ArrayLike],
    textures: Iterable[npt.ArrayLike],
) -> Iterator[npt.NDArray[np.uint8]]:
    """Render ``(n, 3)`` meshes with their ``(s, s, 3)`` texture maps one after another."""
    for v, t in zip(vertices, textures, strict=True):
        yield renderer.render(v, t)


def side_by_side(
    front: list[npt.NDArray[np.uint8]] | npt.NDArray[np.uint8],
    back: list[npt.NDArray[np.uint8]] | npt.NDArray[np.uint8],
    offset: int,
    *,
    gap: int = 0,
) -> Iterator[npt.NDArray[np.uint8]]:
    """Composite an interaction: frontchannel on the left, backchannel on the right.

    The backchannel's first frame is shown at composite frame ``offset`` (frames from the
    frontchannel's start; negative: it started first), so the interaction keeps its timing.
    Before a side starts it shows its first frame, after it ends its last (a still face).

    Parameters
    ----------
    front, back
        ``(F, h, w, 3) uint8`` frames of each side (same height).
    offset
        Backchannel start minus frontchannel start, frames.
    gap
        Pixels of background between the two (keep the total width even).

    Yields
    ------
    numpy.ndarray
        ``(h, w_front + gap + w_back, 3) uint8`` frames; ``max(len(front), offset +
        len(back)) - min(0, offset)`` of them.
    """
    if len(front) == 0 or len(back) == 0:
        raise FourDFaceError("side-by-side needs frames on both sides")
    if front[0].shape[0] != back[0].shape[0]:
        raise FourDFaceError(
            f"side-by-side frames differ in height: {front[0].shape[0]} and {back[0].shape[0]}"
        )
    start_front, start_back = max(0, -offset), max(0, offset)
    total = max(start_front + len(front), start_back + len(back))
    spacer = np.zeros((front[0].shape[0], gap, 3), dtype=np.uint8)
    for i in range(total):
        f = front[min(max(i - start_front, 0), len(front) - 1)]
        b = back[min(max(i - start_back, 0), len(back) - 1)]
        yield np.concatenate([f, spacer, b], axis=1)


def count_video_frames(path: str | Path) -> int:
    """Frames of a video file (decoded by ffmpeg)."""
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    return int(frames)


def amplitude_videos(
    model_path: str | Path,
    bvectors_path: str | Path,
    registered: Iterable[str | Path],
    registered_video: str | Path,
    level_videos: list[str | Path],
    stills: str | Path,
    *,
    levels: list[float],
    degree: int,
    n_pcs: int,
    fps: float,
    size: tuple[int, int] = (512, 512),
) -> dict[float, int]:
    """Experiment 2's stimuli of one sequence (6.5.1, 7.5, Fig. 6.12).

    The sequence's smile frames, rendered as registered, and its smile at every amplitude
    level: the polynomial fit of its first ``n_pcs`` b-vector curves (no normalisation)
    scaled with the start aligned, unprojected from the sequence's own AAM; all with one
    fixed camera and light. The stills image shows the peak frame (PC 1's largest
    deviation from the start, the same frame at every level) of each level side by side.

    Parameters
    ----------
    model_path, bvectors_path
        The sequence's AAM and b-vectors (rule ``aam_per_sequence``).
    registered
        The sequence's registered chunk folders.
    registered_video, level_videos, stills
        Outputs: one MP4, one MP4 per level (same order as ``levels``), one PNG.
    levels, degree, n_pcs
        Amplitude levels (%), polynomial degree, PCs fitted (config ``exp2``).
    fps
        Capture rate.
    size
        ``(width, height)`` of the videos, pixels.

    Returns
    -------
    dict
        ``level -> frames written``.
    """
    from fourdface.io.texture import write_texture
    from fourdface.model.aam import AAM
    from fourdface.model.bvectors import read_bvectors
    from fourdface.model.manipulate import amplitude_levels
    from fourdface.model.procrustes import similarity_to
    from fourdface.register import registered_frame_paths
    from fourdface.stages.model import RegisteredFrames
    from fourdface.utm.render import dilate

    if len(level_videos) != len(levels):
        raise FourDFaceError(f"{len(levels)} amplitude levels but {len(level_videos)} videos")
    model = AAM.load(model_path)
    table = read_bvectors(bvectors_path)
    if len(table) != 1:
        raise FourDFaceError(f"{bvectors_path}: expected one sequence, got {len(table)}")
    (frames, B), *_ = table.values()
    synthesised = amplitude_levels(B, degree, n_pcs, list(levels))
    meshes = {}
    for level, b in synthesised.items():
        vertices, maps = model.unproject(b)
        meshes[level] = (vertices, np.stack([dilate(m, model.valid, 3) for m in maps]))
    wanted = set(frames.tolist())
    source = RegisteredFrames(
        [(npz, png) for f, npz, png in registered_frame_paths(registered) if f in wanted]
    )
    shapes = np.concatenate(list(source.shapes()))
    aligned = np.stack([similarity_to(s, model.reference).apply(s) for s in shapes])
    everything = np.concatenate([aligned, *(v for v, _ in meshes.values())])
    camera = Camera.fit(everything, size)
    written = {}
    with SceneRenderer(model.faces, model.uv, camera) as renderer:
        textures = (t for block in source.textures() for t in block)
        write_video(registered_video, render_frames(renderer, aligned, textures), fps)
        curve = synthesised[levels[0]][:, 0]
        peak = int(np.argmax(np.abs(curve - curve[0])))
        still = []
        for level, path in zip(levels, level_videos, strict=True):
            vertices, maps = meshes[level]
            written[level] = write_video(
                path, render_frames(renderer, vertices, maps), fps, n_frames=len(vertices)
            )
            still.append(renderer.render(vertices[peak], maps[peak]))
    write_texture(stills, np.concatenate(still, axis=1))
    log.info("peak frame %d (of %d) at levels %s", peak, len(B), levels)
    return written
