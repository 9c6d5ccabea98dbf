"""Bayer demosaicing of the raw colour-camera frames (thesis 3.2.1).

To reach 60 fps the capture system's colour cameras skipped colourisation and wrote raw
Bayer-mosaic BMPs: one single-channel image per frame in which each pixel holds one colour
sample, laid out in a repeating 2x2 pattern. The colour (texture) images are reconstructed
offline by demosaicing, here with OpenCV; :func:`bayer_mosaic` is the inverse, the raw
image a camera records of an RGB image (the synthetic captures' raw frames).

Patterns are named as sensor data sheets name them: by the first two pixels of the
image's first row, so ``"RG"`` is the layout ::

    R G R G ...
    G B G B ...

and ``"BG"``, ``"GR"``, ``"GB"`` are its three shifts. (OpenCV's ``COLOR_Bayer*`` codes
name each pattern by the second and third pixels of the second row instead, so sensor
``"RG"`` is OpenCV's ``BayerBG``; this module does that translation.)
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError

BAYER_PATTERNS: tuple[str, ...] = ("RG", "BG", "GR", "GB")
"""Sensor patterns: the first two pixels of the first row."""

DEMOSAIC_METHODS: tuple[str, ...] = ("bilinear", "vng", "ea")
"""OpenCV's demosaicing methods: bilinear interpolation, variable number of gradients
(8-bit images only) and edge-aware interpolation."""

_OPENCV_PATTERN = {"RG": "BG", "BG": "RG", "GR": "GB", "GB": "GR"}
_OPENCV_SUFFIX = {"bilinear": "", "vng": "_VNG", "ea": "_EA"}


def demosaic(
    raw: npt.ArrayLike,
    pattern: str,
    method: str = "bilinear",
    *,
    source: str | Path | None = None,
) -> npt.NDArray[np.uint8] | npt.NDArray[np.uint16]:
    """Reconstruct a colour image from a raw Bayer mosaic.

    Parameters
    ----------
    raw
        Shape ``(H, W)``, uint8 or uint16, ``H`` and ``W`` even.
    pattern
        The sensor's pattern, one of :data:`BAYER_PATTERNS`.
    method
        One of :data:`DEMOSAIC_METHODS`; ``"vng"`` needs a uint8 image.
    source
        The file the mosaic came from, named in errors.

    Returns
    -------
    numpy.ndarray
        Shape ``(H, W, 3)``, channels R, G, B, the dtype of ``raw``.

    Raises
    ------
    CaptureFormatError
        If ``raw`` is not a single-channel uint8/uint16 image of even size, or is 16-bit
        and ``method`` is ``"vng"``.
    ValueError
        If ``pattern`` or ``method`` is unknown.
    """
    return _demosaic(np.ascontiguousarray(raw), pattern, method, source, "RGB")


def bayer_mosaic(rgb: npt.ArrayLike, pattern: str = "RG") -> npt.NDArray[np.uint8]:
    """The raw Bayer-mosaic image a colour camera records before colourisation (3.2.1).

    Parameters
    ----------
    rgb
        ``(H, W, 3) uint8`` RGB image, e.g. a synthetic camera's
        (:meth:`fourdface.synth.capture.RawFrame.view_image`).
    pattern
        Sensor pattern, named by the first two pixels of the first row, one of
        :data:`BAYER_PATTERNS` (``"RG"``: R G / G B).

    Returns
    -------
    numpy.ndarray
        ``(H, W) uint8``: each pixel's sample of its filter's colour;
        :func:`demosaic` with the same pattern inverts it.
    """
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"pattern must be one of {BAYER_PATTERNS}, got {pattern!r}")
    image = np.asarray(rgb)
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"rgb must be an (H, W, 3) uint8 image, got {image.dtype} {image.shape}")
    channel_of = {"R": 0, "G": 1, "B": 2}
    second_row = {"RG": "GB", "BG": "GR", "GR": "BG", "GB": "RG"}[pattern]
    raw = np.empty(image.shape[:2], dtype=np.uint8)
    for row, letters in enumerate((pattern, second_row)):
        for col, letter in enumerate(letters):
            raw[row::2, col::2] = image[row::2, col::2, channel_of[letter]]
    return raw


def demosaic_file(
    in_path: str | Path, out_path: str | Path, pattern: str, method: str = "bilinear"
) -> Path:
    """Demosaic a raw Bayer image file (e.g. a capture BMP) into a colour image file.

    Parameters
    ----------
    in_path
        A single-channel 8- or 16-bit image file OpenCV can read.
    out_path
        The colour image to write; its extension picks the format (``.png`` keeps 16 bits).
    pattern, method
        As for :func:`demosaic`.

    Returns
    -------
    Path
        ``out_path``.

    Raises
    ------
    CaptureFormatError
        If ``in_path`` cannot be read as an image or is not a valid mosaic (see
        :func:`demosaic`).
    OSError
        If ``out_path`` cannot be written.
    """
    in_path, out_path = Path(in_path), Path(out_path)
    raw = cv2.imread(str(in_path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise CaptureFormatError(in_path, "cannot be read as an image")
    bgr = _demosaic(raw, pattern, method, in_path, "BGR")
    try:
        written = cv2.imwrite(str(out_path), bgr)
    except cv2.error as exc:
        raise OSError(f"cannot write {out_path}: {exc}") from exc
    if not written:
        raise OSError(f"cannot write {out_path}")
    return out_path


def _demosaic(
    raw: np.ndarray, pattern: str, method: str, source: str | Path | None, order: str
) -> np.ndarray:
    """Check the mosaic and run OpenCV's conversion to channel ``order`` (RGB or BGR)."""
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"pattern must be one of {BAYER_PATTERNS}, got {pattern!r}")
    if method not in DEMOSAIC_METHODS:
        raise ValueError(f"method must be one of {DEMOSAIC_METHODS}, got {method!r}")
    _check_mosaic(raw, method, source)
    code = getattr(cv2, f"COLOR_Bayer{_OPENCV_PATTERN[pattern]}2{order}{_OPENCV_SUFFIX[method]}")
    return cv2.cvtColor(raw, code)


def _check_mosaic(raw: np.ndarray, method: str, source: str | Path | None) -> None:
    """Raise unless ``raw`` is a single-channel 8/16-bit image of even size ``method`` takes."""
    if raw.ndim != 2:
        layout = f"{raw.shape[2]} channels" if raw.ndim == 3 else f"{raw.ndim} dimensions"
        raise CaptureFormatError(
            source,
            f"image has shape {raw.shape} ({layout}); a raw Bayer frame is a single-channel "
            "(H, W) image",
        )
    if raw.dtype not in (np.uint8, np.uint16):
        raise CaptureFormatError(
            source, f"raw Bayer frame has dtype {raw.dtype}, expected uint8 or uint16"
        )
    height, width = raw.shape
    if height == 0 or width == 0 or height % 2 or width % 2:
        raise CaptureFormatError(
            source, f"raw Bayer frame is {width} x {height} pixels; both must be even and > 0"
        )
    if method == "vng" and raw.dtype != np.uint8:
        raise CaptureFormatError(
            source,
            "16-bit raw frame: OpenCV's 'vng' demosaicing needs 8 bits; use 'bilinear' or 'ea'",
        )
