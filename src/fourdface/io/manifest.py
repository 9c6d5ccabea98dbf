"""The data root's manifest: which sequences exist, their frames, subjects and annotation.

A data root (real captures or the synthetic set) holds ``manifest.yaml``::

    format: fourdface-manifest/1
    name: cardiff-ccdb            # free text
    fps: 60                       # capture rate, frames per second
    units: mm                     # of the OBJ vertices and annotations: mm, cm or m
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

:func:`init_manifest` writes a first manifest for a folder of captures from its folder
names (``fourdface manifest --init DATA_ROOT``; the rule is in ``docs/manifest.md``).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from fourdface.errors import CaptureFormatError
from fourdface.io.elan import CCDB_SIDES
from fourdface.io.labels import LABEL_COLUMNS, write_labels

FORMAT = "fourdface-manifest/1"
DATASETS = ("psych", "convo")
#: Millimetres per unit of the length units a manifest may declare (``units``); every
#: stage works in millimetres, so frames and annotations are scaled by this on read.
MM_PER_UNIT = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
#: What every sequence, subject and conversation ID must match (whole): a letter or digit,
#: then letters, digits, ``_`` and ``-``. IDs are workflow wildcards and folder names, and
#: the workflow's wildcard constraints are exactly this.
ID_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_-]*"
_ID_RULE = f"an ID is a letter or digit, then letters, digits, '_' or '-' ({ID_PATTERN})"
#: The extent of a head, mm (the largest side of a frame's bounding box): what
#: :func:`guess_units` fits the units to, and what ``manifest --check`` expects.
HEAD_EXTENT_MM = (80.0, 600.0)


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
    units: str = "mm"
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
    def mm_per_unit(self) -> float:
        """Millimetres per unit of the data root's coordinates (:data:`MM_PER_UNIT`)."""
        return MM_PER_UNIT[self.units]

    @property
    def n_frames(self) -> int:
        """Total number of frames over all sequences."""
        return sum(s.n_frames for s in self.sequences)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form, as written to ``manifest.yaml``."""
        out: dict[str, Any] = {"format": FORMAT, "name": self.name, "fps": self.fps}
        out["units"] = self.units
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


def _natural_key(path: str | Path) -> list[Any]:
    """Sort key of a file name (or a path's name): its runs of digits as numbers."""
    name = path if isinstance(path, str) else path.name
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name)]


def obj_files(folder: str | Path) -> list[Path]:
    """The ``*.obj`` files of a folder in natural order (``frame_2`` before ``frame_10``)."""
    return sorted((p for p in Path(folder).glob("*.obj") if p.is_file()), key=_natural_key)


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
    files = obj_files(folder)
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


def _refuse(problems: list[CaptureFormatError] | None, error: CaptureFormatError) -> None:
    """Raise ``error``, or collect it where a check lists every problem (``problems``)."""
    if problems is None:
        raise error
    problems.append(error)


def _id_problem(what: str, value: Any) -> str | None:
    """Why ``value`` cannot be a workflow ID (:data:`ID_PATTERN`); None if it can.

    ``what`` names the ID in the message (``"subject"``, ``"sequence name"``, ...).
    """
    if not isinstance(value, str):
        return (
            f"{what} {value!r} is a YAML {type(value).__name__}, not text: quote it in "
            "manifest.yaml as the folders spell it ('007', not 007)"
        )
    if re.fullmatch(ID_PATTERN, value) is None:
        return f"{what} {value!r} cannot be a workflow wildcard or folder name: {_ID_RULE}"
    return None


def _sequence_from(
    entry: Any, path: Path, i: int, problems: list[CaptureFormatError] | None
) -> Sequence:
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
    if not isinstance(seq.n_frames, int) or seq.n_frames < 1:
        raise CaptureFormatError(path, "n_frames must be a positive integer", element=where)
    if seq.dataset == "convo" and (seq.conversation is None or seq.side is None):
        raise CaptureFormatError(
            path, "convo sequences need 'conversation' and 'side'", element=where
        )
    if (why := _id_problem("sequence name", seq.sequence)) is not None:
        _refuse(problems, CaptureFormatError(path, why, element=where))
    if seq.dataset == "convo" and seq.side not in CCDB_SIDES:
        error = CaptureFormatError(
            path, f"side {seq.side!r} is not one of {', '.join(CCDB_SIDES)}", element=where
        )
        _refuse(problems, error)
    if not isinstance(seq.annotated_frame, int) or not 0 <= seq.annotated_frame < seq.n_frames:
        _refuse(
            problems,
            CaptureFormatError(
                path,
                f"annotated_frame {seq.annotated_frame!r} is outside the sequence's "
                f"{seq.n_frames} frames",
                element=where,
            ),
        )
    return seq


def _case_clashes(path: Path, manifest: Manifest) -> list[CaptureFormatError]:
    """IDs that differ only in case: one folder on macOS's and Windows's file systems."""
    groups = [("subjects", manifest.subjects)]
    groups += [(f"{d} sequences", [s.sequence for s in manifest.select(d)]) for d in DATASETS]
    groups.append(
        ("conversations", sorted({str(s.conversation) for s in manifest.select("convo")}))
    )
    out = []
    for what, names in groups:
        seen: dict[str, str] = {}
        for name in map(str, names):
            first = seen.setdefault(name.lower(), name)
            if first != name:
                out.append(
                    CaptureFormatError(
                        path,
                        f"{what} {first!r} and {name!r} differ only in case; file systems "
                        "of macOS and Windows take them for the same folder: rename one",
                        element=what.split()[-1],
                    )
                )
    return out


def manifest_from_dict(
    data: Any,
    path: str | Path = "manifest.yaml",
    *,
    problems: list[CaptureFormatError] | None = None,
) -> Manifest:
    """Build and check a :class:`Manifest` from its plain-data form.

    Raises
    ------
    CaptureFormatError
        Naming the element of the first problem. Where ``problems`` is a list, the
        problems that leave a manifest to check the data root with (an ID the workflow
        cannot use, :data:`ID_PATTERN`; IDs differing only in case; a side other than
        C1/C2; an ``annotated_frame`` outside its sequence; a duplicate sequence) are
        appended to it instead, every one of them; the others still raise.
    """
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
    units = data.get("units", "mm")
    if units not in MM_PER_UNIT:
        raise CaptureFormatError(
            path, f"units {units!r} is not one of {', '.join(MM_PER_UNIT)}", element="units"
        )
    entries = data["sequences"] or []
    sequences = [_sequence_from(e, path, i, problems) for i, e in enumerate(entries)]
    if not sequences:
        raise CaptureFormatError(path, "no sequences", element="sequences")
    seen: set[tuple[str, str]] = set()
    for i, s in enumerate(sequences):
        if (s.dataset, s.sequence) in seen:
            error = CaptureFormatError(
                path, f"duplicate sequence {s.key}", element=f"sequences[{i}]"
            )
            _refuse(problems, error)
        seen.add((s.dataset, s.sequence))
    subjects = list(data.get("subjects") or sorted({s.subject for s in sequences}, key=str))
    stray = sorted(map(str, {s.subject for s in sequences} - set(subjects)))
    if stray:
        raise CaptureFormatError(
            path, f"sequences name subjects not listed: {', '.join(stray)}", element="subjects"
        )
    for i, subject in enumerate(subjects):
        if (why := _id_problem("subject", subject)) is not None:
            _refuse(problems, CaptureFormatError(path, why, element=f"subjects[{i}]"))
    conversations: set[Any] = set()
    for i, s in enumerate(sequences):
        if s.conversation is None or s.conversation in conversations:
            continue
        conversations.add(s.conversation)
        if (why := _id_problem("conversation", s.conversation)) is not None:
            _refuse(problems, CaptureFormatError(path, why, element=f"sequences[{i}]"))
    manifest = Manifest(
        fps=data["fps"],
        subjects=subjects,
        sequences=sequences,
        name=str(data.get("name", "")),
        generator=data.get("generator"),
        units=units,
    )
    for error in _case_clashes(path, manifest):
        _refuse(problems, error)
    return manifest


def read_manifest(
    root_or_file: str | Path, *, problems: list[CaptureFormatError] | None = None
) -> Manifest:
    """Read ``manifest.yaml`` of a data root (or the file itself).

    ``problems``: see :func:`manifest_from_dict`.
    """
    path = Path(root_or_file)
    if path.is_dir():
        path = path / "manifest.yaml"
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise CaptureFormatError(path, f"cannot read manifest ({exc.strerror})") from exc
    except yaml.YAMLError as exc:
        raise CaptureFormatError(path, f"not valid YAML ({exc})") from exc
    return manifest_from_dict(data, path, problems=problems)


def write_manifest(manifest: Manifest, root_or_file: str | Path) -> Path:
    """Write ``manifest.yaml`` (into a data root folder, or to the given file)."""
    path = Path(root_or_file)
    if path.suffix not in (".yaml", ".yml"):
        path = path / "manifest.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(manifest.to_dict(), sort_keys=False))
    return path


DEFAULT_SUBJECT_PATTERN = r"(?P<subject>[A-Za-z0-9-]+)_.+"
"""A psych sequence's subject is its folder name up to the first ``_`` (``A_D_closed_01``)."""

DEFAULT_FPS = 60
"""The 3dMD systems' capture rate (thesis 3.2); the folder layout cannot say it."""

_SIDE = re.compile(r"^(?P<conversation>.+)_(?P<side>C[12])$")
_SMILE_TYPE = re.compile(r"(?:^|_)(?P<type>(?P<nd>N?D)_(?P<mouth>closed|open))(?:_|$)")


def _regex(pattern: str, alternatives: list[tuple[str, ...]], option: str) -> re.Pattern[str]:
    """Compile a user's folder-name pattern; ValueError naming ``option`` if unusable.

    ``alternatives``: the sets of named groups it may have; it needs one of them.
    """
    try:
        regex = re.compile(pattern)
    except re.error as exc:
        raise ValueError(f"{option}: {pattern!r} is not a regular expression ({exc})") from None
    if not any(set(g) <= set(regex.groupindex) for g in alternatives):
        wanted = " or ".join("(" + ", ".join(g) + ")" for g in alternatives)
        raise ValueError(f"{option}: {pattern!r} needs the named group(s) {wanted}")
    return regex


def default_conversation_pattern(subjects: Iterable[str]) -> str:
    """The conversation folder rule: the two subjects' names, joined directly or by one
    ``_`` or ``-``, then ``_`` and the session.

    ``AB_2`` is subjects ``A`` and ``B``, session 2; so are ``A_B_2`` and ``A-B_2``
    (``P-07_p-12_1``: subjects ``P-07`` and ``p-12``). A subject's name is one of
    ``subjects`` (the psych subjects, longest first) or any one letter or digit.
    """
    names = sorted(set(subjects), key=lambda s: (-len(s), s))
    one = "|".join([*(re.escape(s) for s in names), "[A-Za-z0-9]"])
    return rf"(?P<first>{one})[_-]?(?P<second>{one})_(?P<session>\d+)"


def _stray_objs(folder: Path, why: str) -> None:
    objs = obj_files(folder)
    if objs:
        raise CaptureFormatError(objs[0], f"{why}; cannot place its {len(objs)} OBJ file(s)")


def _annotated_frame(root: Path, seq: Sequence) -> int:
    """The frame of the sequence's annotation file, else 0 (psych) or the middle (convo)."""
    path = annotation_path(root, seq)
    if not path.is_file():
        return 0 if seq.dataset == "psych" else seq.n_frames // 2
    try:
        frames = pd.read_csv(path, usecols=["frame"])["frame"].dropna().unique()
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise CaptureFormatError(path, f"cannot read its frame column ({exc})") from None
    if len(frames) != 1 or float(frames[0]) != int(frames[0]):
        raise CaptureFormatError(path, "an annotated frame is one frame index", element="frame")
    frame = int(frames[0])
    if not 0 <= frame < seq.n_frames:
        raise CaptureFormatError(
            path,
            f"annotated frame {frame} is outside the sequence's {seq.n_frames} frames",
            element="frame",
        )
    return frame


def _psych_sequences(root: Path, subject_re: re.Pattern[str]) -> list[Sequence]:
    folder = root / "psych"
    if not folder.is_dir():
        return []
    _stray_objs(folder, "OBJ files directly in psych/ (each sequence needs its own folder)")
    out = []
    for sub in sorted((p for p in folder.iterdir() if p.is_dir()), key=_natural_key):
        n = len(obj_files(sub))
        if n == 0:
            raise CaptureFormatError(sub, "a psych folder without OBJ frames")
        if (why := _id_problem("sequence name", sub.name)) is not None:
            raise CaptureFormatError(sub, why)
        match = subject_re.fullmatch(sub.name)
        if match is None:
            raise CaptureFormatError(
                sub, f"folder name does not match the subject pattern {subject_re.pattern!r}"
            )
        subject = match["subject"]
        if (why := _id_problem("subject", subject)) is not None:
            raise CaptureFormatError(sub, f"{why} (from --subject-pattern)")
        seq = Sequence("psych", sub.name, subject, n, f"psych/{sub.name}")
        out.append(seq)
    return out


def _convo_sides(root: Path, conversation_re: re.Pattern[str]) -> list[tuple[int, Sequence]]:
    folder = root / "convo"
    if not folder.is_dir():
        return []
    _stray_objs(folder, "OBJ files directly in convo/ (expected convo/<conv>/<conv>_C1/)")
    out = []
    for conv in sorted((p for p in folder.iterdir() if p.is_dir()), key=_natural_key):
        _stray_objs(conv, "OBJ files directly in a conversation folder (expected <conv>_C1/)")
        sides = [p for p in conv.iterdir() if p.is_dir()]
        if not sides:
            raise CaptureFormatError(conv, "a conversation folder without side folders")
        match = conversation_re.fullmatch(conv.name)
        if match is None:
            raise CaptureFormatError(
                conv,
                f"conversation name does not match the pattern {conversation_re.pattern!r}",
            )
        if (why := _id_problem("conversation", conv.name)) is not None:
            raise CaptureFormatError(conv, why)
        groups = match.groupdict()
        if groups.get("c1") is not None:
            by_side, session = {"C1": groups["c1"], "C2": groups["c2"]}, 0
        else:
            session = int(groups["session"])
            pair = (groups["first"], groups["second"])
            if pair[0] == pair[1]:
                raise CaptureFormatError(conv, f"both sides are subject {pair[0]!r}")
            if session % 2 == 0:
                pair = pair[::-1]
            by_side = dict(zip(("C1", "C2"), pair, strict=True))
        for subject in by_side.values():
            if (why := _id_problem("subject", subject)) is not None:
                raise CaptureFormatError(conv, f"{why} (from --conversation-pattern)")
        for side in sorted(sides, key=_natural_key):
            parsed = _SIDE.match(side.name)
            if parsed is None or parsed["conversation"] != conv.name:
                raise CaptureFormatError(
                    side, f"a side folder of {conv.name} is {conv.name}_C1 or {conv.name}_C2"
                )
            n = len(obj_files(side))
            if n == 0:
                raise CaptureFormatError(side, "a conversation side without OBJ frames")
            s = parsed["side"]
            seq = Sequence(
                "convo",
                side.name,
                by_side[s],
                n,
                f"convo/{conv.name}/{side.name}",
                conversation=conv.name,
                side=s,
            )
            out.append((session, seq))
    return out


def init_manifest(
    root: str | Path,
    *,
    fps: int = DEFAULT_FPS,
    name: str | None = None,
    subject_pattern: str | None = None,
    conversation_pattern: str | None = None,
    units: str | None = None,
) -> Manifest:
    """A first manifest of a data root of captures, from its folder names.

    The rule (``docs/manifest.md``): every folder ``psych/<sequence>/`` holding ``*.obj``
    files is a psych sequence whose subject is the named group ``subject`` of
    ``subject_pattern`` matched against the whole folder name; every folder
    ``convo/<conv>/<conv>_C1/`` (and ``_C2``) is one side of conversation ``<conv>``,
    whose name ``conversation_pattern`` matches: its groups ``c1`` and ``c2`` name the
    subject on each side, or ``first``, ``second`` and ``session`` name the pair and the
    session, the subjects swapping systems every session (C1 is ``first`` in odd
    sessions, ``second`` in even ones: the thesis's rotation, 3.3). ``n_frames`` counts
    the OBJ files; ``annotated_frame`` is the frame of
    ``annotations/<dataset>/<sequence>.csv`` where it exists, else 0 (psych) or the
    middle frame (convo). Psych sequences come in name order, conversations by session,
    then name. ``units`` are guessed from the size of the first sequence's first frame
    (:func:`guess_units`) unless given.

    Parameters
    ----------
    root
        The data root.
    fps
        Capture rate, frames per second (not in the files).
    name
        The manifest's ``name`` (default: the root folder's name).
    subject_pattern
        Regular expression with the named group ``subject``; default
        :data:`DEFAULT_SUBJECT_PATTERN`.
    conversation_pattern
        Regular expression with the named groups ``c1, c2`` or ``first, second,
        session``; default :func:`default_conversation_pattern` of the psych subjects.

    Raises
    ------
    CaptureFormatError
        Naming the first folder or file the rule cannot place: OBJ files outside a
        sequence folder, a sequence folder without frames, a name the patterns do not
        match, an ID the workflow cannot use (:data:`ID_PATTERN`) or two differing only
        in case, an annotation file naming no single frame of its sequence, or (guessing
        units) a first frame that cannot be read.
    ValueError
        If a pattern is not a regular expression with the groups it needs.
    """
    root = Path(root)
    if not root.is_dir():
        raise CaptureFormatError(root, "data root folder not found")
    subject_re = _regex(
        subject_pattern or DEFAULT_SUBJECT_PATTERN, [("subject",)], "--subject-pattern"
    )
    psych = _psych_sequences(root, subject_re)
    if conversation_pattern is None:
        conversation_pattern = default_conversation_pattern(s.subject for s in psych)
    conversation_re = _regex(
        conversation_pattern,
        [("c1", "c2"), ("first", "second", "session")],
        "--conversation-pattern",
    )
    convo = [s for _, s in sorted(_convo_sides(root, conversation_re), key=lambda t: t[0])]
    _stray_objs(root, "OBJ files directly in the data root (expected psych/ and convo/)")
    sequences = [replace(s, annotated_frame=_annotated_frame(root, s)) for s in psych + convo]
    if not sequences:
        raise CaptureFormatError(
            root, "no sequences: expected psych/<sequence>/*.obj or convo/<conv>/<conv>_C1/*.obj"
        )
    subjects = sorted({s.subject for s in sequences}, key=_natural_key)
    if units is None:
        units = guess_units(head_extent(frame_files(root, sequences[0])[0]))
    if units not in MM_PER_UNIT:
        raise ValueError(f"--units: {units!r} is not one of {', '.join(MM_PER_UNIT)}")
    manifest = Manifest(
        fps=fps,
        subjects=subjects,
        sequences=sequences,
        name=name or root.resolve().name,
        units=units,
    )
    for error in _case_clashes(root, manifest):
        raise error
    return manifest


def head_extent(obj: str | Path) -> float:
    """The largest side of a frame's vertex bounding box, in the file's own units.

    Reads the geometry only (no MTL or texture). Raises CaptureFormatError for an
    unreadable frame or one without vertices.
    """
    from fourdface.io.obj import read_obj

    vertices = read_obj(obj, load_texture=False, materials=False).vertices
    if len(vertices) == 0:
        raise CaptureFormatError(obj, "a frame without vertices")
    return float(np.ptp(vertices, axis=0).max())


def guess_units(extent: float) -> str:
    """The units in which a head ``extent`` units across is :data:`HEAD_EXTENT_MM` long.

    The three ranges do not overlap; an extent in none of them gets the units that bring
    it nearest (in ratio) to a 200 mm head.
    """
    low, high = HEAD_EXTENT_MM
    fits = [u for u, mm in MM_PER_UNIT.items() if low <= extent * mm <= high]
    if fits:
        return fits[0]
    return min(MM_PER_UNIT, key=lambda u: abs(np.log(max(extent, 1e-12) * MM_PER_UNIT[u] / 200)))


def labels_stub(manifest: Manifest) -> pd.DataFrame:
    """The ``psych/labels.csv`` of a manifest's psych sequences, to fill in.

    Columns those of the synthetic set's labels (``subject, sequence, smile_type,
    duchenne, open_mouth, validated, n_frames, fps``). ``smile_type``, ``duchenne`` and
    ``open_mouth`` are filled where the sequence name holds a smile type of Table 3.1 as
    ``_``-separated parts (``D_closed``, ``D_open``, ``ND_closed``, ``ND_open``), and empty
    otherwise; ``validated`` (the FACS coder's verdict) is always empty.
    """
    rows = []
    for seq in manifest.select("psych"):
        hit = _SMILE_TYPE.search(seq.sequence[len(seq.subject) :])
        smile, duchenne, open_mouth = "", "", ""
        if hit is not None:
            smile = hit["type"]
            duchenne, open_mouth = str(hit["nd"] == "D"), str(hit["mouth"] == "open")
        rows.append(
            (seq.subject, seq.sequence, smile, duchenne, open_mouth, "", seq.n_frames, manifest.fps)
        )
    return pd.DataFrame(rows, columns=list(LABEL_COLUMNS))


def write_manifest_stubs(
    manifest: Manifest, root: str | Path, *, force: bool = False
) -> tuple[Path, Path | None]:
    """Write ``manifest.yaml`` and (where there are psych sequences) ``psych/labels.csv``.

    Refuses (FileExistsError naming it) to overwrite either unless ``force``.
    """
    root = Path(root)
    targets = [root / "manifest.yaml"]
    if manifest.select("psych"):
        targets.append(root / "psych" / "labels.csv")
    existing = [p for p in targets if p.exists()]
    if existing and not force:
        raise FileExistsError(f"{existing[0]} exists (--force overwrites it)")
    path = write_manifest(manifest, targets[0])
    if len(targets) == 1:
        return path, None
    return path, write_labels(targets[1], labels_stub(manifest))
