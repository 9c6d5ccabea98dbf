"""The data root's manifest: which sequences exist, their frames, subjects and annotation.

A data root (real captures or the synthetic set) holds ``manifest.yaml``::

    format: fourdface-manifest/1
    name: cardiff-ccdb            # free text
    fps: 60                       # capture rate, frames per second
    subjects: [A, B, C, D]
    generator: {...}              # synthetic data only: name, version, preset, seed
    sequences:
      - {dataset: psych, sequence: A_01, subject: A, n_frames: 301,
         path: psych/A_01, annotated_frame: 0}
      - {dataset: convo, sequence: AB_1_C1, subject: A, n_frames: 3600,
         path: convo/AB_1/AB_1_C1, annotated_frame: 1800,
         conversation: AB_1, side: C1}

``path`` is the folder of the sequence's per-frame OBJ files (relative to the root); the
frames are its ``*.obj`` files in natural order (``frame_00002.obj`` before
``frame_00010.obj``), frame index = position. The one annotated frame of a sequence is
``annotations/<dataset>/<sequence>.csv`` (a named landmark table, see
:mod:`fourdface.io.landmarks`). The job graph is planned from this file alone, so
``snakemake -n`` is fast at the thesis's 135,000 frames and works before frames exist.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from fourdface.errors import CaptureFormatError

FORMAT = "fourdface-manifest/1"
DATASETS = ("psych", "convo")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")


@dataclass(frozen=True)
class Sequence:
    """One captured sequence (a psych smile, or one side of a conversation capture).

    Attributes
    ----------
    dataset
        ``"psych"`` or ``"convo"``.
    sequence
        Identifier, unique within the dataset; used in file names and wildcards.
    subject
        Subject identifier (``A``-``D`` in the thesis).
    n_frames
        Number of frames.
    path
        Folder of the per-frame OBJ files, relative to the data root.
    annotated_frame
        Index of the one frame annotated with the 28 landmarks.
    conversation, side
        For convo sequences: the conversation identifier and the side (``C1``/``C2``).
    """

    dataset: str
    sequence: str
    subject: str
    n_frames: int
    path: str
    annotated_frame: int = 0
    conversation: str | None = None
    side: str | None = None

    @property
    def key(self) -> str:
        """``<dataset>/<sequence>``, the form used in workflow paths."""
        return f"{self.dataset}/{self.sequence}"


@dataclass
class Manifest:
    """Everything the workflow needs to plan the jobs of a data root."""

    fps: int
    subjects: list[str]
    sequences: list[Sequence]
    name: str = ""
    generator: dict[str, Any] | None = None
    _index: dict[tuple[str, str], Sequence] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._index = {(s.dataset, s.sequence): s for s in self.sequences}

    def get(self, dataset: str, sequence: str) -> Sequence:
        """The sequence ``dataset/sequence``; KeyError naming it if absent."""
        try:
            return self._index[(dataset, sequence)]
        except KeyError:
            raise KeyError(f"no sequence {dataset}/{sequence} in the manifest") from None

    def select(self, dataset: str | None = None, subject: str | None = None) -> list[Sequence]:
        """Sequences of one dataset and/or subject, in manifest order."""
        return [
            s
            for s in self.sequences
            if (dataset is None or s.dataset == dataset)
            and (subject is None or s.subject == subject)
        ]

    @property
    def n_frames(self) -> int:
        """Total number of frames over all sequences."""
        return sum(s.n_frames for s in self.sequences)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form, as written to ``manifest.yaml``."""
        out: dict[str, Any] = {"format": FORMAT, "name": self.name, "fps": self.fps}
        out["subjects"] = list(self.subjects)
        if self.generator is not None:
            out["generator"] = dict(self.generator)
        out["sequences"] = [
            {k: v for k, v in asdict(s).items() if v is not None} for s in self.sequences
        ]
        return out


def chunks(n_frames: int, chunk_frames: int) -> list[str]:
    """Chunk identifiers of a sequence: ``"0000"``, ``"0001"``, ... .

    Chunk ``c`` holds frames ``[c * chunk_frames, min((c + 1) * chunk_frames, n_frames))``.
    """
    if chunk_frames < 1:
        raise ValueError(f"chunk_frames must be positive, got {chunk_frames}")
    return [f"{c:04d}" for c in range(-(-n_frames // chunk_frames))]


def chunk_frames_range(chunk: str | int, chunk_frames: int, n_frames: int) -> range:
    """Frame indices of one chunk (see :func:`chunks`)."""
    c = int(chunk)
    start = c * chunk_frames
    if not 0 <= start < n_frames:
        raise ValueError(f"chunk {chunk} is outside a sequence of {n_frames} frames")
    return range(start, min(start + chunk_frames, n_frames))


def frame_name(index: int) -> str:
    """File stem of frame ``index`` in every per-frame output: ``frame_00042``."""
    return f"frame_{index:05d}"


def _natural_key(path: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def frame_files(root: str | Path, sequence: Sequence) -> list[Path]:
    """The per-frame OBJ files of ``sequence`` in natural order, checked against the manifest.

    Raises
    ------
    CaptureFormatError
        If the folder is missing or holds a different number of OBJ files than the
        manifest says.
    """
    folder = Path(root) / sequence.path
    if not folder.is_dir():
        raise CaptureFormatError(folder, f"frame folder of sequence {sequence.key} not found")
    files = sorted(folder.glob("*.obj"), key=_natural_key)
    if len(files) != sequence.n_frames:
        raise CaptureFormatError(
            folder,
            f"sequence {sequence.key}: manifest says {sequence.n_frames} frames, "
            f"folder holds {len(files)} OBJ files",
        )
    return files


def annotation_path(root: str | Path, sequence: Sequence) -> Path:
    """The annotated-frame landmark table of ``sequence``."""
    return Path(root) / "annotations" / sequence.dataset / f"{sequence.sequence}.csv"


def _sequence_from(entry: Any, path: Path, i: int) -> Sequence:
    where = f"sequences[{i}]"
    if not isinstance(entry, dict):
        raise CaptureFormatError(path, "expected a mapping", element=where)
    required = ("dataset", "sequence", "subject", "n_frames", "path")
    missing = [k for k in required if k not in entry]
    if missing:
        raise CaptureFormatError(path, f"missing key(s) {', '.join(missing)}", element=where)
    known = {f for f in Sequence.__dataclass_fields__}
    unknown = sorted(set(entry) - known)
    if unknown:
        raise CaptureFormatError(path, f"unknown key(s) {', '.join(unknown)}", element=where)
    seq = Sequence(**entry)
    if seq.dataset not in DATASETS:
        raise CaptureFormatError(
            path, f"dataset {seq.dataset!r} is not one of {', '.join(DATASETS)}", element=where
        )
    if not _NAME.match(str(seq.sequence)):
        raise CaptureFormatError(
            path,
            f"sequence name {seq.sequence!r} must be letters, digits, '_' and '-'",
            element=where,
        )
    if not isinstance(seq.n_frames, int) or seq.n_frames < 1:
        raise CaptureFormatError(path, "n_frames must be a positive integer", element=where)
    if not isinstance(seq.annotated_frame, int) or not 0 <= seq.annotated_frame < seq.n_frames:
        raise CaptureFormatError(
            path,
            f"annotated_frame {seq.annotated_frame!r} is outside the sequence's "
            f"{seq.n_frames} frames",
            element=where,
        )
    if seq.dataset == "convo" and (seq.conversation is None or seq.side is None):
        raise CaptureFormatError(
            path, "convo sequences need 'conversation' and 'side'", element=where
        )
    return seq


def manifest_from_dict(data: Any, path: str | Path = "manifest.yaml") -> Manifest:
    """Build and check a :class:`Manifest` from its plain-data form."""
    path = Path(path)
    if not isinstance(data, dict):
        raise CaptureFormatError(path, "expected a mapping with keys format, fps, sequences")
    if data.get("format") != FORMAT:
        raise CaptureFormatError(
            path, f"format is {data.get('format')!r}, expected {FORMAT!r}", element="format"
        )
    for key in ("fps", "sequences"):
        if key not in data:
            raise CaptureFormatError(path, f"missing key {key!r}", element=key)
    if not isinstance(data["fps"], int) or data["fps"] < 1:
        raise CaptureFormatError(path, "fps must be a positive integer", element="fps")
    sequences = [_sequence_from(e, path, i) for i, e in enumerate(data["sequences"] or [])]
    if not sequences:
        raise CaptureFormatError(path, "no sequences", element="sequences")
    seen: set[tuple[str, str]] = set()
    for i, s in enumerate(sequences):
        if (s.dataset, s.sequence) in seen:
            raise CaptureFormatError(path, f"duplicate sequence {s.key}", element=f"sequences[{i}]")
        seen.add((s.dataset, s.sequence))
    subjects = list(data.get("subjects") or sorted({s.subject for s in sequences}))
    stray = sorted({s.subject for s in sequences} - set(subjects))
    if stray:
        raise CaptureFormatError(
            path, f"sequences name subjects not listed: {', '.join(stray)}", element="subjects"
        )
    return Manifest(
        fps=data["fps"],
        subjects=subjects,
        sequences=sequences,
        name=str(data.get("name", "")),
        generator=data.get("generator"),
    )


def read_manifest(root_or_file: str | Path) -> Manifest:
    """Read ``manifest.yaml`` of a data root (or the file itself)."""
    path = Path(root_or_file)
    if path.is_dir():
        path = path / "manifest.yaml"
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise CaptureFormatError(path, f"cannot read manifest ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise CaptureFormatError(path, f"not valid YAML ({exc})") from exc
    return manifest_from_dict(data, path)


def write_manifest(manifest: Manifest, root_or_file: str | Path) -> Path:
    """Write ``manifest.yaml`` (into a data root folder, or to the given file)."""
    path = Path(root_or_file)
    if path.suffix not in (".yaml", ".yml"):
        path = path / "manifest.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(manifest.to_dict(), sort_keys=False))
    return path
