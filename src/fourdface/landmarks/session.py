"""The landmarking tool's state: the data root, the frames shown and the annotation files.

:class:`AnnotationSession` finds a sequence's frame (raw, or the cleaned one with
``--clean-dir``), keeps a few frames uploaded, proposes landmarks from a reference
(:func:`fourdface.landmarks.initialise_landmarks`) and saves an annotated frame atomically;
every file it reads or writes lies inside the data root or the clean folder
(:func:`inside`), every name is a manifest name (:func:`check_name`).
"""

from __future__ import annotations

import logging
import os
import re
import tempfile
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.cleaned import cleaned_frame_sources
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    N_LANDMARKS,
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
from fourdface.landmarks.errors import AnnotateError, RefusedError
from fourdface.landmarks.view import FrameView

log = logging.getLogger(__name__)

FloatArray = npt.NDArray[np.float64]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")
"""A dataset or sequence name, as the manifest allows it."""


def inside(path: Path, *folders: Path) -> Path:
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
        return inside(annotation_path(self.root, seq), self.root / "annotations")

    def frame_path(self, seq: Sequence, frame: int) -> Path:
        """The OBJ shown for ``frame``: the cleaned frame if there is one, else the raw
        (:class:`RefusedError` for a file outside the data root and the clean folder)."""
        folders = [self.root] if self.clean_dir is None else [self.root, self.clean_dir]
        return inside(self._frame_path(seq, frame), *folders)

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
        path = inside(frame_files(self.root, ref)[int(frames[0])], self.root)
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
