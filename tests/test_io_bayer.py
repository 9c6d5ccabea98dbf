"""Tests of Bayer demosaicing (fourdface.io.bayer)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from fourdface.errors import CaptureFormatError
from fourdface.io.bayer import BAYER_PATTERNS, DEMOSAIC_METHODS, demosaic, demosaic_file

HEIGHT, WIDTH = 48, 64
BORDER = 4  # OpenCV's border handling differs between methods; compare the interior

# Where the red and the blue sample sit in each 2x2 cell (row, column); green fills the rest.
RED_BLUE = {
    "RG": ((0, 0), (1, 1)),
    "BG": ((1, 1), (0, 0)),
    "GR": ((0, 1), (1, 0)),
    "GB": ((1, 0), (0, 1)),
}


def _smooth_rgb(scale: float) -> np.ndarray:
    """A smooth test image whose three channels differ clearly, shape (H, W, 3), float."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float64)
    red = 40 + 150 * x / WIDTH
    green = 120 + 60 * np.sin(2 * np.pi * (x + y) / 80)
    blue = 200 - 150 * y / HEIGHT
    return np.stack([red, green, blue], axis=-1) * scale


def _mosaic(rgb: np.ndarray, pattern: str, dtype: type[np.integer]) -> np.ndarray:
    """Sample ``rgb`` as a sensor with ``pattern`` would, shape (H, W)."""
    raw = rgb[..., 1].copy()
    for channel, (row, col) in zip((0, 2), RED_BLUE[pattern], strict=True):
        raw[row::2, col::2] = rgb[row::2, col::2, channel]
    return np.round(raw).astype(dtype)


def _interior_error(out: np.ndarray, rgb: np.ndarray, scale: float) -> float:
    inner = (slice(BORDER, -BORDER), slice(BORDER, -BORDER))
    return float(np.abs(out[inner].astype(np.float64) - rgb[inner]).max() / scale)


CASES = [
    (dtype, method)
    for dtype in (np.uint8, np.uint16)
    for method in DEMOSAIC_METHODS
    if not (dtype is np.uint16 and method == "vng")
]


def test_mosaic_helper_puts_one_sample_per_pixel() -> None:
    rgb = _smooth_rgb(1.0)
    raw = _mosaic(rgb, "RG", np.uint8)
    expected = np.round([rgb[0, 0, 0], rgb[0, 1, 1], rgb[1, 0, 1], rgb[1, 1, 2]])
    np.testing.assert_array_equal(raw[:2, :2].ravel(), expected)


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
@pytest.mark.parametrize(("dtype", "method"), CASES)
def test_demosaic_recovers_a_smooth_image(
    pattern: str, dtype: type[np.integer], method: str
) -> None:
    scale = 1.0 if dtype is np.uint8 else 256.0
    rgb = _smooth_rgb(scale)
    out = demosaic(_mosaic(rgb, pattern, dtype), pattern, method)
    assert out.shape == (HEIGHT, WIDTH, 3) and out.dtype == dtype
    assert _interior_error(out, rgb, scale) < 3.0  # grey levels of 8 bits


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
@pytest.mark.parametrize("method", DEMOSAIC_METHODS)
def test_a_wrong_pattern_does_not_recover_the_image(pattern: str, method: str) -> None:
    rgb = _smooth_rgb(1.0)
    raw = _mosaic(rgb, pattern, np.uint8)
    for wrong in BAYER_PATTERNS:
        if wrong != pattern:
            assert _interior_error(demosaic(raw, wrong, method), rgb, 1.0) > 40.0


def test_output_is_rgb_not_bgr() -> None:
    red = np.zeros((HEIGHT, WIDTH, 3))
    red[..., 0] = 200.0
    out = demosaic(_mosaic(red, "GB", np.uint8), "GB")
    assert out[10, 10].tolist() == [200, 0, 0]


def test_demosaic_file_writes_a_colour_image(tmp_path: Path) -> None:
    rgb = _smooth_rgb(1.0)
    raw_path = tmp_path / "frame_0001.bmp"
    assert cv2.imwrite(str(raw_path), _mosaic(rgb, "BG", np.uint8))
    out_path = demosaic_file(raw_path, tmp_path / "frame_0001.png", "BG", "ea")
    bgr = cv2.imread(str(out_path), cv2.IMREAD_UNCHANGED)
    assert bgr.shape == (HEIGHT, WIDTH, 3)
    assert _interior_error(bgr[..., ::-1], rgb, 1.0) < 3.0


def test_demosaic_file_keeps_16_bits_in_png(tmp_path: Path) -> None:
    rgb = _smooth_rgb(256.0)
    raw_path = tmp_path / "raw16.png"
    assert cv2.imwrite(str(raw_path), _mosaic(rgb, "GR", np.uint16))
    out = cv2.imread(str(demosaic_file(raw_path, tmp_path / "rgb16.png", "GR")), -1)
    assert out.dtype == np.uint16
    assert _interior_error(out[..., ::-1], rgb, 256.0) < 3.0


def test_colour_input_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "colour.bmp"
    assert cv2.imwrite(str(path), np.zeros((8, 8, 3), np.uint8))
    with pytest.raises(CaptureFormatError, match="3 channels") as info:
        demosaic_file(path, tmp_path / "out.png", "RG")
    assert info.value.path == path
    assert not (tmp_path / "out.png").exists()


def test_unreadable_input_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "broken.bmp"
    path.write_bytes(b"not an image")
    with pytest.raises(CaptureFormatError, match="cannot be read as an image"):
        demosaic_file(path, tmp_path / "out.png", "RG")


def test_unwritable_output_is_an_os_error(tmp_path: Path) -> None:
    path = tmp_path / "raw.png"
    assert cv2.imwrite(str(path), np.zeros((8, 8), np.uint8))
    with pytest.raises(OSError, match="cannot write"):
        demosaic_file(path, tmp_path / "out.unknown-format", "RG")


@pytest.mark.parametrize(
    ("raw", "match"),
    [
        (np.zeros((8, 8, 3), np.uint8), "3 channels"),
        (np.zeros((7, 8), np.uint8), "8 x 7 pixels"),
        (np.zeros((8, 5), np.uint8), "5 x 8 pixels"),
        (np.zeros((0, 8), np.uint8), "both must be even and > 0"),
        (np.zeros(16, np.uint8), "1 dimensions"),
        (np.zeros((8, 8), np.float32), "dtype float32"),
        (np.zeros((8, 8), np.uint16), "'vng' demosaicing needs 8 bits"),
    ],
)
def test_invalid_mosaic_is_a_capture_format_error(raw: np.ndarray, match: str) -> None:
    method = "vng" if raw.dtype == np.uint16 else "bilinear"
    with pytest.raises(CaptureFormatError, match=match) as info:
        demosaic(raw, "RG", method, source="cam3/frame_0007.bmp")
    assert "cam3/frame_0007.bmp" in str(info.value)


def test_unknown_pattern_or_method_is_a_value_error() -> None:
    raw = np.zeros((8, 8), np.uint8)
    with pytest.raises(ValueError, match="pattern"):
        demosaic(raw, "RGGB")
    with pytest.raises(ValueError, match="method"):
        demosaic(raw, "RG", "nearest")


def test_non_contiguous_input_is_accepted() -> None:
    rgb = _smooth_rgb(1.0)
    wide = np.repeat(_mosaic(rgb, "RG", np.uint8), 2, axis=1)  # each column twice
    view = wide[:, ::2]
    assert not view.flags.c_contiguous
    assert _interior_error(demosaic(view, "RG"), rgb, 1.0) < 3.0
