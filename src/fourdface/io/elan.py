"""ELAN ``.eaf`` annotation files of the Cardiff Conversation Database (thesis 3.3.2).

Each side of a CCDb conversation has one ELAN file, ``<conv>/<conv>_C1.eaf`` and
``<conv>/<conv>_C2.eaf``, holding the tiers of :data:`CCDB_TIERS` (Frontchannel,
Backchannel, Smile, Head Nodding, ...). An annotation is a time interval on one tier with a
text value; times are integer milliseconds from the start of the media, as ELAN stores
them. Reading and writing go through pympi-ling's :class:`pympi.Elan.Eaf`; every problem
with a file raises :class:`~fourdface.errors.CaptureFormatError` naming the file and the
tier.

Within one tier the annotations must not overlap (intervals that only touch, one ending
where the next starts, are fine) and each must end after it starts; files that break this
are rejected rather than repaired.

Time in milliseconds and capture frames are related by :func:`ms_to_frame` and
:func:`frame_to_ms`: frame ``k`` covers the half-open interval ``[k/fps, (k+1)/fps)``
seconds.
"""

from __future__ import annotations

import mimetypes
import operator
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from pathlib import Path
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
import pandas as pd
import pympi

from fourdface.errors import CaptureFormatError

CCDB_TIERS: tuple[str, ...] = (
    "Frontchannel",
    "Backchannel",
    "Utterance",
    "Verbal",
    "Non-Verbal",
    "Happy",
    "Smile",
    "Laugh",
    "Confusion",
    "Thinking",
    "Surprised-Positive",
    "Surprised-Negative",
    "Head Tilt",
    "Head Nodding",
    "Head Shake",
    "Agree",
    "Disagree",
    "Other",
)
"""The annotation tiers of a CCDb ELAN file, in the order :func:`write_eaf` creates them."""

EXPERIMENT_TIERS: tuple[str, ...] = ("Smile", "Frontchannel", "Backchannel")
"""The tiers the experiments read (:func:`fourdface.experiments.smiles.convo_smiles`)."""

ANNOTATION_COLUMNS: tuple[str, ...] = ("tier", "start_ms", "end_ms", "value")
"""Columns of the tidy annotation table (:meth:`EafAnnotations.to_frame`)."""

CCDB_SIDES: tuple[str, str] = ("C1", "C2")
"""The two sides of a CCDb conversation, as they appear in the ELAN file names."""


class Annotation(NamedTuple):
    """One annotated interval of one tier.

    Attributes
    ----------
    tier
        Tier name, e.g. ``"Smile"``.
    start_ms, end_ms
        Start and end time in integer milliseconds, ``0 <= start_ms < end_ms``.
    value
        The annotation's text (often empty).
    """

    tier: str
    start_ms: int
    end_ms: int
    value: str


@dataclass(frozen=True)
class EafAnnotations:
    """The annotations of one ELAN file, validated and sorted per tier.

    Attributes
    ----------
    path
        The file they were read from (``None`` for annotations built in memory).
    by_tier
        Tier name -> its annotations sorted by start time, in the file's tier order;
        tiers without annotations map to an empty tuple.
    media
        The media URLs the file links to (``MEDIA_DESCRIPTOR``), possibly empty.
    """

    path: Path | None
    by_tier: Mapping[str, tuple[Annotation, ...]]
    media: tuple[str, ...] = ()

    @property
    def tiers(self) -> tuple[str, ...]:
        """Names of all tiers in the file, in file order."""
        return tuple(self.by_tier)

    def require_tiers(self, *tiers: str) -> None:
        """Check that every one of ``tiers`` exists (it may be empty).

        Raises
        ------
        CaptureFormatError
            Naming the file and the missing tier(s) and listing the tiers that exist.
        """
        missing = [tier for tier in tiers if tier not in self.by_tier]
        if missing:
            raise CaptureFormatError(
                self.path,
                f"missing tier(s) {', '.join(map(repr, missing))}; "
                f"the file has {', '.join(map(repr, self.tiers)) or 'no tiers'}",
                element=missing[0],
            )

    def annotations(self, tier: str) -> list[Annotation]:
        """The annotations of ``tier``, sorted by start time.

        Raises
        ------
        CaptureFormatError
            If the file has no tier of that name (see :meth:`require_tiers`).
        """
        self.require_tiers(tier)
        return list(self.by_tier[tier])

    def to_frame(self) -> pd.DataFrame:
        """All annotations as a tidy table with columns :data:`ANNOTATION_COLUMNS`.

        Rows are in tier order, then by start time; ``start_ms`` and ``end_ms`` are int64.
        Empty tiers contribute no rows.
        """
        rows = [ann for anns in self.by_tier.values() for ann in anns]
        frame = pd.DataFrame(rows, columns=list(ANNOTATION_COLUMNS))
        return frame.astype({"start_ms": np.int64, "end_ms": np.int64})


def read_eaf(path: str | Path) -> EafAnnotations:
    """Read an ELAN ``.eaf`` file.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    EafAnnotations
        Every tier of the file (not only the CCDb ones) with its annotations.

    Raises
    ------
    CaptureFormatError
        If the file cannot be read, is not XML, is not an EAF document, has an annotation
        without a time, or a tier with overlapping or non-positive-length annotations.
    """
    path = Path(path)
    _check_eaf_root(path)
    try:
        eaf = pympi.Elan.Eaf(str(path))
        rows = {tier: eaf.get_annotation_data_for_tier(tier) for tier in eaf.get_tier_names()}
        media = tuple(str(m["MEDIA_URL"]) for m in eaf.media_descriptors)
    except Exception as exc:  # pympi signals malformed documents with Exception, KeyError, ...
        raise CaptureFormatError(
            path, f"not a valid ELAN document ({type(exc).__name__}: {exc})"
        ) from exc
    by_tier = {
        tier: _validated(path, tier, [(row[0], row[1], row[2]) for row in tier_rows])
        for tier, tier_rows in rows.items()
    }
    return EafAnnotations(path=path, by_tier=by_tier, media=media)


def write_eaf(
    path: str | Path,
    annotations: Mapping[str, Iterable[tuple[int, int, str]]] | pd.DataFrame,
    *,
    tiers: Sequence[str] = CCDB_TIERS,
    media_url: str | Path | None = None,
    author: str = "fourdface",
    date: str | None = None,
) -> Path:
    """Write annotations as an ELAN ``.eaf`` file (EAF 2.8, opens in ELAN).

    Every tier of ``tiers`` is created, in that order, even when it has no annotations.
    All tiers are top-level time-aligned tiers of one linguistic type. An existing file is
    overwritten.

    Parameters
    ----------
    path
        The file to write.
    annotations
        Either a mapping tier -> iterable of ``(start_ms, end_ms, value)``, or a table with
        columns :data:`ANNOTATION_COLUMNS` (as :meth:`EafAnnotations.to_frame` returns).
        Times are integer milliseconds (Python or NumPy integers); values are strings.
    tiers
        The tiers to create; annotations for a tier not listed are an error, which
        catches misspelt tier names.
    media_url
        The media file the annotations describe; a :class:`~pathlib.Path` is written as an
        absolute ``file://`` URL, a string as given.
    author
        The document's author attribute.
    date
        The document's DATE attribute (ISO 8601, e.g. ``2014-05-20T10:00:00+01:00``);
        ``None`` for the current time. A fixed date makes the file byte-reproducible.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    CaptureFormatError
        If an annotation is for an unlisted tier, has non-integer or negative times, ends
        at or before its start, or overlaps another annotation of its tier.
    ValueError
        If ``tiers`` names a tier twice.
    """
    path = Path(path)
    if len(set(tiers)) != len(tiers):
        raise ValueError(f"tiers must be unique, got {list(tiers)}")
    rows = _rows_by_tier(path, annotations)
    unknown = [tier for tier in rows if tier not in tiers]
    if unknown:
        raise CaptureFormatError(
            path,
            f"annotations for tier(s) {', '.join(map(repr, unknown))} that are not among "
            f"the tiers to write ({', '.join(map(repr, tiers))})",
            element=unknown[0],
        )
    eaf = pympi.Elan.Eaf(author=author)
    if date is not None:
        eaf.adocument["DATE"] = date
    eaf.remove_tier("default")
    for tier in tiers:
        eaf.add_tier(tier)
        for ann in _validated(path, tier, rows.get(tier, [])):
            eaf.add_annotation(tier, ann.start_ms, ann.end_ms, ann.value)
    if media_url is not None:
        url = media_url.absolute().as_uri() if isinstance(media_url, Path) else media_url
        eaf.add_linked_file(url, mimetype=mimetypes.guess_type(url)[0] or "unknown")
    last_id = max((int(aid.lstrip("a")) for aid in eaf.annotations), default=0)
    eaf.properties = [("lastUsedAnnotation", last_id)]
    ET.ElementTree(pympi.Elan.to_adocument(eaf)).write(path, encoding="UTF-8", xml_declaration=True)
    return path


def conversation_eaf_paths(root: str | Path, conv: str) -> tuple[Path, Path]:
    """The two ELAN files of a CCDb conversation, ``<root>/<conv>/<conv>_C1.eaf`` and ``_C2``.

    Parameters
    ----------
    root
        The folder holding one sub-folder per conversation.
    conv
        The conversation's name: its folder's name and the prefix of its file names.

    Returns
    -------
    tuple of Path
        The C1 file and the C2 file.

    Raises
    ------
    CaptureFormatError
        If either file is missing (both are named when both are).
    """
    folder = Path(root) / conv
    c1, c2 = (folder / f"{conv}_{side}.eaf" for side in CCDB_SIDES)
    missing = [p.name for p in (c1, c2) if not p.is_file()]
    if missing:
        raise CaptureFormatError(
            folder,
            f"missing ELAN file(s) {', '.join(missing)} of conversation {conv!r}; the CCDb "
            f"layout is <conv>/<conv>_C1.eaf and <conv>/<conv>_C2.eaf",
        )
    return c1, c2


def ms_to_frame(ms: npt.ArrayLike, fps: float) -> npt.NDArray[np.int64] | np.int64:
    """The capture frame that contains each time.

    Frame ``k`` covers ``[k/fps, (k+1)/fps)`` seconds, so a time maps to
    ``floor(ms * fps / 1000)``.

    Parameters
    ----------
    ms
        Time(s) in milliseconds, any shape.
    fps
        Capture rate in frames per second (the thesis captures at 60).

    Returns
    -------
    numpy.ndarray or numpy.int64
        Frame index(es), same shape as ``ms``.
    """
    _check_fps(fps)
    return np.floor(np.asarray(ms, dtype=np.float64) * fps / 1000.0).astype(np.int64)


def frame_to_ms(frame: npt.ArrayLike, fps: float) -> npt.NDArray[np.int64] | np.int64:
    """The first whole millisecond inside each frame.

    That is ``ceil(frame * 1000 / fps)``, the inverse of :func:`ms_to_frame`:
    ``ms_to_frame(frame_to_ms(k, fps), fps) == k`` for capture rates below 1000 fps.

    Parameters
    ----------
    frame
        Frame index(es), any shape.
    fps
        Capture rate in frames per second.

    Returns
    -------
    numpy.ndarray or numpy.int64
        Time(s) in integer milliseconds, same shape as ``frame``.
    """
    _check_fps(fps)
    return np.ceil(np.asarray(frame, dtype=np.float64) * 1000.0 / fps).astype(np.int64)


def _check_fps(fps: float) -> None:
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")


def _check_eaf_root(path: Path) -> None:
    """Raise unless ``path`` is a readable, well-formed XML file rooted in an EAF element."""
    try:
        root = ET.parse(path).getroot()
    except OSError as exc:
        raise CaptureFormatError(path, f"cannot read the file ({exc.strerror})") from exc
    except ET.ParseError as exc:
        raise CaptureFormatError(
            path,
            f"not well-formed XML ({exc.msg}), so not an ELAN .eaf file",
            line=exc.position[0],
        ) from exc
    if root.tag != "ANNOTATION_DOCUMENT":
        raise CaptureFormatError(
            path,
            f"root element is <{root.tag}>, expected <ANNOTATION_DOCUMENT> (an ELAN .eaf file)",
            element=root.tag,
        )


def _rows_by_tier(
    path: Path, annotations: Mapping[str, Iterable[tuple[int, int, str]]] | pd.DataFrame
) -> dict[str, list[tuple[object, ...]]]:
    """Group the input of :func:`write_eaf` as tier -> list of (start_ms, end_ms, value)."""
    if not isinstance(annotations, pd.DataFrame):
        return {tier: [tuple(row) for row in rows] for tier, rows in annotations.items()}
    missing = [c for c in ANNOTATION_COLUMNS if c not in annotations.columns]
    if missing:
        raise CaptureFormatError(
            path, f"annotation table lacks column(s) {', '.join(missing)}", element=missing[0]
        )
    rows: dict[str, list[tuple[object, ...]]] = {}
    for tier, start, end, value in annotations[list(ANNOTATION_COLUMNS)].itertuples(index=False):
        rows.setdefault(tier, []).append((start, end, value))
    return rows


def _validated(
    path: Path | None, tier: str, rows: Sequence[Sequence[object]]
) -> tuple[Annotation, ...]:
    """Check one tier's ``(start_ms, end_ms, value)`` rows and return them sorted."""
    anns = sorted(_annotation(path, tier, row) for row in rows)
    for ann in anns:
        if ann.start_ms < 0 or ann.end_ms <= ann.start_ms:
            raise CaptureFormatError(
                path,
                f"annotation {ann.start_ms}-{ann.end_ms} ms must satisfy 0 <= start < end",
                element=tier,
            )
    for before, after in pairwise(anns):
        if after.start_ms < before.end_ms:
            raise CaptureFormatError(
                path,
                f"annotations {before.start_ms}-{before.end_ms} ms and "
                f"{after.start_ms}-{after.end_ms} ms overlap",
                element=tier,
            )
    return tuple(anns)


def _annotation(path: Path | None, tier: str, row: Sequence[object]) -> Annotation:
    """Build one :class:`Annotation`, insisting on integer times and a text value."""
    if len(row) != 3:
        raise CaptureFormatError(
            path, f"annotation {row!r} is not a (start_ms, end_ms, value) triple", element=tier
        )
    start, end, value = row
    try:
        start_ms, end_ms = operator.index(start), operator.index(end)
    except TypeError as exc:
        raise CaptureFormatError(
            path,
            f"annotation times must be integer milliseconds, got {start!r}-{end!r} "
            "(an unaligned ELAN time slot has no time)",
            element=tier,
        ) from exc
    if not isinstance(value, str):
        raise CaptureFormatError(
            path,
            f"annotation {start_ms}-{end_ms} ms has value {value!r}, expected a string",
            element=tier,
        )
    return Annotation(tier, start_ms, end_ms, value)
