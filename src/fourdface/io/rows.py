"""Float32 rows cached on disk while a model is built (:class:`fourdface.model.pca.RowCache`):
raw little-endian float32 values, row-major, one file per kind of row, read back by
slices so only the block being read is in memory. A build caching ``N`` frames of ``n``
vertices and ``n_valid`` texels needs about ``4 N (3 n + 3 n_valid) * 1.5`` bytes."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from fourdface.errors import FourDFaceError


class RowFile:
    """``(n, p)`` float32 rows in a raw file, read back by slices (plain reads, no memory
    map, so only the block being read is in memory).

    Parameters
    ----------
    path
        The file (``n * p`` little-endian float32 values, row-major).
    shape
        ``(n, p)``.
    """

    def __init__(self, path: Path, shape: tuple[int, int]) -> None:
        self.path, self.shape = Path(path), shape

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, rows: slice) -> np.ndarray:
        start, stop, _ = rows.indices(self.shape[0])
        count = max(stop - start, 0) * self.shape[1]
        offset = start * self.shape[1] * 4
        values = np.fromfile(self.path, dtype="<f4", count=count, offset=offset)
        return values.reshape(-1, self.shape[1])


def write_rows(path: Path, n: int, blocks: Iterator[np.ndarray]) -> RowFile:
    """Write ``n`` rows, given in blocks, to a raw float32 file.

    Raises
    ------
    FourDFaceError
        The blocks hold another number of rows than ``n``.
    """
    width = None
    start = 0
    with path.open("wb") as handle:
        for block in blocks:
            block = np.ascontiguousarray(block, dtype="<f4")
            width = block.shape[1] if width is None else width
            block.tofile(handle)
            start += len(block)
    if width is None or start != n:
        raise FourDFaceError(f"expected {n} frames, the frame source gave {start}")
    return RowFile(path, (n, width))


class RowFiles:
    """A :class:`~fourdface.model.pca.RowCache` in a folder: rows ``name`` go to
    ``<folder>/<name>.f4`` (:func:`write_rows`)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)

    def store(self, name: str, n: int, blocks: Iterator[np.ndarray]) -> RowFile:
        """Write ``n`` rows given in blocks; they read back as a :class:`RowFile`."""
        return write_rows(self.folder / f"{name}.f4", n, blocks)
