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
from fourdface.render.scene import SceneRenderer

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
