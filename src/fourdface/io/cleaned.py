"""Cleaned frames as the surfaces tracking and registration query: a cleaned OBJ (one uv
per vertex, its UTM as texture; :func:`fourdface.stages.clean.preprocess_frame` writes
them) read into a :class:`~fourdface.mesh.frame.FrameSurface`, and a sequence's cleaned
frames read one at a time as they are used."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import overload

import numpy as np
import numpy.typing as npt

from fourdface.io.obj import read_obj
from fourdface.mesh.frame import FrameSurface


def read_frame_surface(path: str | Path) -> FrameSurface:
    """Read a cleaned frame.

    Raises
    ------
    CaptureFormatError
        The file cannot be read, or it has no per-vertex uv or no UTM texture
        (:func:`~fourdface.mesh.surface.cleaned_frame_maps`).
    """
    return FrameSurface.from_mesh(read_obj(path))


def frame_index(path: str | Path) -> int:
    """The frame index in a ``frame_NNNNN.obj`` name."""
    return int(Path(path).stem.split("_")[-1])


class CleanedFrames(Sequence[FrameSurface]):
    """A sequence's cleaned frames, by frame, each read when it is asked for (never all
    in memory at once).

    Parameters
    ----------
    paths
        The cleaned OBJ of every frame, index = frame
        (:func:`fourdface.layout.cleaned_frame_paths`: a failed frame's entry is its 4.7
        replacement's file).
    """

    def __init__(self, paths: Sequence[str | Path]) -> None:
        self.paths = [Path(p) for p in paths]

    def __len__(self) -> int:
        return len(self.paths)

    @overload
    def __getitem__(self, k: int) -> FrameSurface: ...

    @overload
    def __getitem__(self, k: slice) -> list[FrameSurface]: ...

    def __getitem__(self, k: int | slice) -> FrameSurface | list[FrameSurface]:
        if isinstance(k, slice):
            return [read_frame_surface(p) for p in self.paths[k]]
        return read_frame_surface(self.paths[k])

    @property
    def source_frames(self) -> npt.NDArray[np.int64]:
        """``(F,)`` the cleaned frame each entry is (from its file name): the frame
        itself, or the replacement a failed frame is tracked and registered on."""
        return np.array([frame_index(p) for p in self.paths], dtype=np.int64)
