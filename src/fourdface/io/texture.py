"""Texture images (BMP, PNG, JPEG) as ``(H, W, 3) uint8`` RGB arrays.

3dMD and Di4D write their multi-view texture atlas as a BMP next to each frame's OBJ;
cleaned meshes carry a PNG unified texture map. OpenCV decodes and encodes them; this
module hides its BGR channel order, so every array here is RGB, row 0 at the top of the
image. Files are read and written through bytes, so paths with any characters work.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError

TEXTURE_SUFFIXES: tuple[str, ...] = (".bmp", ".png", ".jpg", ".jpeg")
"""File suffixes :func:`write_texture` can encode (any case); reading accepts more."""

JPEG_QUALITY = 95
"""JPEG quality (0-100) used by :func:`write_texture`."""


def read_texture(path: str | Path) -> npt.NDArray[np.uint8]:
    """Read a texture image as RGB.

    Parameters
    ----------
    path
        An image file OpenCV can decode (BMP, PNG, JPEG, ...). Grey images are expanded to
        three channels, an alpha channel is dropped and 16-bit images are scaled to 8 bits.

    Returns
    -------
    numpy.ndarray
        ``(H, W, 3) uint8``, RGB.

    Raises
    ------
    CaptureFormatError
        The file is missing, cannot be read, or is not a decodable image.
    """
    path = Path(path)
    try:
        data = np.fromfile(path, dtype=np.uint8)
    except FileNotFoundError:
        raise CaptureFormatError(path, "texture image not found") from None
    except OSError as error:
        raise CaptureFormatError(path, f"texture image cannot be read ({error})") from None
    try:
        bgr = cv2.imdecode(data, cv2.IMREAD_COLOR) if data.size else None
    except cv2.error:
        bgr = None
    if bgr is None:
        raise CaptureFormatError(
            path, "not a decodable image (expected a BMP, PNG or JPEG texture)"
        )
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def write_texture(path: str | Path, image: npt.ArrayLike) -> Path:
    """Write an RGB texture image; the format follows the suffix of ``path``.

    Parameters
    ----------
    path
        Destination ending in ``.bmp``, ``.png``, ``.jpg`` or ``.jpeg`` (any case). BMP and
        PNG are lossless; JPEG uses quality :data:`JPEG_QUALITY`.
    image
        ``(H, W, 3) uint8``, RGB.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ValueError
        Unsupported suffix, or ``image`` is not ``(H, W, 3) uint8``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in TEXTURE_SUFFIXES:
        raise ValueError(f"{path}: texture suffix must be one of {', '.join(TEXTURE_SUFFIXES)}")
    rgb = np.asarray(image)
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3 or 0 in rgb.shape:
        raise ValueError(
            f"{path}: texture must be a non-empty (H, W, 3) uint8 RGB array, "
            f"got {rgb.dtype} {rgb.shape}"
        )
    params = [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY] if suffix in (".jpg", ".jpeg") else []
    ok, encoded = cv2.imencode(suffix, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), params)
    if not ok:
        raise ValueError(f"{path}: OpenCV could not encode the texture as {suffix}")
    encoded.tofile(path)
    return path
