"""Registered frames (thesis 5.6), per chunk folder ``register/{dataset}/{sequence}/{chunk}/``:

``frame_NNNNN.npz``
    ``vertices (n_mask, 3) float32`` mm, in the mask's topology; also ``face (n_mask,)
    int32`` and ``bary (n_mask, 3) float32`` (where each vertex lies on the cleaned frame
    it was snapped to) and ``uv (n_mask, 2) float32`` (its position in that frame's UTM).
``frame_NNNNN.png``
    The registered texture map, ``(s, s, 3)`` RGB, in the mask's uv layout (row 0 is
    v = 1), black outside the mask.
``qc.csv``
    One row per frame of the chunk (:data:`REGISTER_QC_COLUMNS`); a frame that failed
    has its error there and no npz/png.

:class:`RegisteredFrames` reads them a block at a time for the AAM.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.errors import CaptureFormatError
from fourdface.io.tables import write_table
from fourdface.io.texture import read_texture, write_texture
from fourdface.model.aam import BLOCK
from fourdface.register.frames import RegisteredFrame

REGISTER_QC_COLUMNS: tuple[str, ...] = (
    "frame",
    "ok",
    "error",
    "source_frame",
    "source_chunk",
    "replaced",
    "snap_face",
    "snap_edge",
    "snap_vertex",
    "snap_mean_mm",
    "snap_max_mm",
    "seconds",
)
"""Columns of a registered chunk's ``qc.csv``: the frame, whether it was registered and
why not, the cleaned frame it was registered on (4.7), the snap case counts, the TPS
residual to the surface (mm) and the seconds it took."""


def write_registered_frame(chunk_dir: str | Path, frame: int, registered: RegisteredFrame) -> Path:
    """Write ``frame_NNNNN.npz`` (+ ``.png`` when textured) into ``chunk_dir``; returns the npz."""
    chunk_dir = Path(chunk_dir)
    chunk_dir.mkdir(parents=True, exist_ok=True)
    npz = layout.frame_file(chunk_dir, frame, ".npz")
    arrays: dict[str, np.ndarray] = {
        "vertices": registered.vertices.astype(np.float32),
        "face": registered.snapped.surface.face.astype(np.int32),
        "bary": registered.snapped.surface.bary.astype(np.float32),
    }
    if registered.uv is not None:
        arrays["uv"] = registered.uv.astype(np.float32)
    np.savez_compressed(npz, **arrays)
    if registered.texture is not None:
        write_texture(layout.frame_file(chunk_dir, frame, ".png"), registered.texture)
    return npz


def read_registered_frame(
    chunk_dir: str | Path, frame: int
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """The registered vertices and texture map of one frame.

    Parameters
    ----------
    chunk_dir
        A chunk folder ``register/{dataset}/{sequence}/{chunk}``.
    frame
        Frame index in its sequence.

    Returns
    -------
    vertices : numpy.ndarray
        ``(n_mask, 3) float32``, mm.
    texture : numpy.ndarray
        ``(s, s, 3) uint8`` in the mask's layout.

    Raises
    ------
    CaptureFormatError
        A file is missing or lacks ``vertices``.
    """
    chunk_dir = Path(chunk_dir)
    npz = layout.frame_file(chunk_dir, frame, ".npz")
    png = npz.with_suffix(".png")
    for path in (npz, png):
        if not path.is_file():
            raise CaptureFormatError(path, f"registered frame {frame} is missing this file")
    with np.load(npz) as data:
        if "vertices" not in data:
            raise CaptureFormatError(npz, "has no 'vertices' array", element="vertices")
        vertices = data["vertices"].astype(np.float32)
    return vertices, read_texture(png)


def write_register_qc(chunk_dir: str | Path, rows: Sequence[dict]) -> pd.DataFrame:
    """Write a chunk's ``qc.csv`` (columns :data:`REGISTER_QC_COLUMNS`); returns the table."""
    table = pd.DataFrame(rows, columns=list(REGISTER_QC_COLUMNS))
    write_table(layout.qc_file(chunk_dir), table)
    return table


def read_register_qc(chunk_dir: str | Path) -> pd.DataFrame:
    """A registered chunk's ``qc.csv`` (empty cells as ``""``).

    Raises
    ------
    CaptureFormatError
        The chunk folder has no ``qc.csv``.
    """
    path = layout.qc_file(chunk_dir)
    if not path.is_file():
        raise CaptureFormatError(path, "the registered chunk has no qc.csv")
    return pd.read_csv(path, keep_default_na=False)


def registered_frame_paths(chunk_dirs: Iterable[str | Path]) -> list[tuple[int, Path, Path]]:
    """``(frame, npz, png)`` of every registered frame of some chunk folders, by frame.

    Frames come from each folder's ``qc.csv`` (rows with ``ok``); failed frames have no
    files and are left out (their ``qc.csv`` row says why).

    Raises
    ------
    CaptureFormatError
        A folder has no ``qc.csv``, or a frame its QC lists as registered has no files.
    """
    out = []
    for folder in map(Path, chunk_dirs):
        qc = read_register_qc(folder)
        for frame in qc.loc[qc["ok"].astype(str) == "True", "frame"].astype(int):
            npz = layout.frame_file(folder, frame, ".npz")
            png = npz.with_suffix(".png")
            for path in (npz, png):
                if not path.is_file():
                    raise CaptureFormatError(
                        path, f"qc.csv lists frame {frame} as registered but this file is missing"
                    )
            out.append((int(frame), npz, png))
    return sorted(out, key=lambda row: row[0])


def read_shape(path: Path) -> npt.NDArray[np.float32]:
    """The ``(n, 3) float32`` vertices of a registered frame's NPZ file."""
    try:
        with np.load(path) as data:
            vertices = np.asarray(data["vertices"], dtype=np.float32)
    except (OSError, ValueError, KeyError) as exc:
        raise CaptureFormatError(
            path, f"not a registered frame NPZ with 'vertices' ({exc})"
        ) from exc
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise CaptureFormatError(path, f"'vertices' must be (n, 3), got {vertices.shape}")
    return vertices


def read_registered_uv(path: Path) -> npt.NDArray[np.float64]:
    """``(n_mask, 2)`` where each mask vertex lies in the UTM of the cleaned frame it was
    registered on, from a registered frame's NPZ file.

    Raises
    ------
    CaptureFormatError
        The file cannot be read or has no ``uv`` (it was registered without a texture).
    """
    try:
        with np.load(path) as data:
            uv = data["uv"].astype(np.float64) if "uv" in data else None
    except (OSError, ValueError) as exc:
        raise CaptureFormatError(path, f"not a registered frame NPZ ({exc})") from exc
    if uv is None:
        raise CaptureFormatError(
            path, "has no 'uv' array (registered without a texture)", element="uv"
        )
    return uv


def read_map(path: Path) -> npt.NDArray[np.uint8]:
    """The ``(s, s, 3) uint8`` RGB registered texture map of a PNG file."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise CaptureFormatError(path, "cannot be read as an image")
    return image[..., ::-1]


class RegisteredFrames:
    """Registered frames on disk, read a block at a time: the frame source
    :meth:`fourdface.model.aam.AAM.build` takes.

    Parameters
    ----------
    paths
        ``(npz, png)`` per frame, in the order the model lists them.
    """

    def __init__(self, paths: Sequence[tuple[str | Path, str | Path]]) -> None:
        self.paths = [(Path(a), Path(b)) for a, b in paths]

    def __len__(self) -> int:
        return len(self.paths)

    def shapes(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.float32]]:
        """``(b, n, 3) float32`` vertices, ``block`` frames at a time."""
        for i in range(0, len(self), block):
            yield np.stack([read_shape(p) for p, _ in self.paths[i : i + block]])

    def textures(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.uint8]]:
        """``(b, s, s, 3) uint8`` texture maps, ``block`` frames at a time."""
        for i in range(0, len(self), block):
            yield np.stack([read_map(p) for _, p in self.paths[i : i + block]])
