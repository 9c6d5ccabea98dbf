"""Everything the workflow reads from a data root, checked at once.

:func:`check_data_root` lists every problem it finds (never only the first), each with
its file and, where one applies, its line; :func:`format_report` prints them one a line
and ends in a one-line verdict. ``fourdface manifest DATA_ROOT --check`` runs it with
``deep=True``; the workflow runs it at planning time (``deep=False``) and stops with the
same report.

At planning (``deep=False``) it reads the manifest, ``psych/labels.csv``, the ELAN files,
the annotation tables, the listing of every folder it checks, and the header (the lines
before the first ``v``) of the first OBJ of each sequence and that OBJ's MTL file; never
a whole mesh. On a fake data root of the thesis's size (141 sequences of 1,000 frames,
each frame an OBJ, an MTL and a BMP texture: 423,000 files) it takes 0.5-0.9 s of CPU,
0.5-1.8 s wall on a 2-core machine, idle or shared (file-system cache warm;
``benchmarks/planning_check.py``). ``deep=True`` also reads the
first frame of every sequence (the units and orientation checks).

What it checks:

- the manifest (:func:`~fourdface.io.manifest.read_manifest`): readable, valid, every
  sequence, subject and conversation ID usable as a workflow wildcard
  (:data:`~fourdface.io.manifest.ID_PATTERN`) and unique ignoring case; ``units`` one of
  mm, cm, m;
- each sequence's frames: the folder exists and holds ``n_frames`` OBJ files, all named
  by one pattern (the stem with its last run of digits replaced by a number: a
  ``Take2_0003.obj`` among ``frame_0001.obj`` ... is a stray) with consecutive numbers;
- each frame's MTL and texture, as the first frame names them: a name holding the first
  frame's stem is per frame (each frame's own, the stem replaced), else shared;
- ``psych/labels.csv`` when there are psych sequences: the columns the workflow reads,
  one row per psych sequence, and valid values on every row;
- each conversation's two sides and ELAN files ``convo/<conv>/<conv>_C1.eaf`` and
  ``_C2.eaf``, readable, with the tiers the experiments read
  (:data:`~fourdface.io.elan.EXPERIMENT_TIERS`); a root with no ELAN file at all is
  partial data (what needs the conversations' smiles is skipped, :mod:`fourdface.
  supports`), one with some of them misses the others;
- ``annotations/<dataset>/<sequence>.csv``: a readable 28-landmark table of the
  sequence's ``annotated_frame``, and no table that annotates no sequence;
- with ``deep``: the first frame's size in mm (units) and the face's orientation (y up,
  looking along +z).
"""

from __future__ import annotations

import os
import re
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import layout
from fourdface.errors import CaptureFormatError
from fourdface.io.elan import CCDB_SIDES, EXPERIMENT_TIERS, read_eaf
from fourdface.io.labels import LABEL_COLUMNS
from fourdface.io.landmarks import LANDMARK_NAMES, landmark_groups, read_landmark_track
from fourdface.io.manifest import (
    DATASETS,
    HEAD_EXTENT_MM,
    MM_PER_UNIT,
    Manifest,
    Sequence,
    _natural_key,
    annotation_path,
    guess_units,
    read_manifest,
)

SMILE_TYPES: dict[str, tuple[bool, bool]] = {
    "D_closed": (True, False),
    "D_open": (True, True),
    "ND_closed": (False, False),
    "ND_open": (False, True),
}
"""The smile types of ``psych/labels.csv`` and their ``(duchenne, open_mouth)``."""
REQUIRED_LABELS = tuple(c for c in LABEL_COLUMNS if c not in ("n_frames", "fps"))
"""The columns of ``psych/labels.csv`` the workflow reads; ``n_frames`` and ``fps`` are
optional and, where given, must agree with the manifest."""
_BOOLEAN = {"true": True, "false": False, "1": True, "0": False}
_LAST_NUMBER = re.compile(r"(.*\D|)(\d+)(\D*)", re.DOTALL)
_HEADER_LINES = 10_000
_LISTED = 3  # missing files named one by one, per sequence; more are summarised


@dataclass(frozen=True)
class Problem:
    """One problem of a data root: the file (or folder), the line where known, what is
    wrong and what to do."""

    path: Path
    message: str
    line: int | None = None

    def __str__(self) -> str:
        where = f"{self.path}:{self.line}" if self.line is not None else str(self.path)
        return f"{where}: {self.message}"

    @classmethod
    def of(cls, error: CaptureFormatError, path: Path) -> Problem:
        """The problem a library error describes (``path`` where it names no file)."""
        element = error.element if error.element and error.element not in error.problem else None
        message = f"{element}: {error.problem}" if element else error.problem
        return cls(error.path or path, message, error.line)


def check_data_root(
    root: str | Path, manifest: Manifest | None = None, *, deep: bool = False
) -> list[Problem]:
    """Every problem of a data root that would stop or mislead the workflow.

    Parameters
    ----------
    root
        The data root.
    manifest
        Its manifest if already read (its own problems are then not checked again);
        ``None`` reads ``root/manifest.yaml`` and checks it.
    deep
        Also read the first frame of every sequence: its size in mm (80-600 mm for a
        head, with the manifest's ``units``) and its orientation (y up, the face looking
        along +z: from the annotation's landmarks where there is one, else from the
        mesh's area-weighted mean normal).

    Returns
    -------
    list of Problem
        In the order: manifest, frames, textures, labels, conversations, annotations,
        units and orientation; empty when the data root is ready for the workflow.
    """
    root = Path(root)
    if not root.is_dir():
        return [Problem(root, "data root folder not found")]
    problems: list[Problem] = []
    if manifest is None:
        errors: list[CaptureFormatError] = []
        try:
            manifest = read_manifest(root, problems=errors)
        except CaptureFormatError as error:
            return [Problem.of(error, root / "manifest.yaml")]
        problems += [Problem.of(e, root / "manifest.yaml") for e in errors]
    first_frames: dict[str, Path] = {}
    for seq in manifest.sequences:
        folder, frames, found = _check_frames(root, seq)
        problems += found
        if folder is not None and frames:
            first_frames[seq.key] = folder.path / frames[0]
            problems += _check_materials(folder, frames)
    problems += _check_labels(root, manifest)
    problems += _check_conversations(root, manifest)
    annotations, found = _check_annotations(root, manifest)
    problems += found
    if deep:
        problems += _check_geometry(root, manifest, first_frames, annotations)
    return problems


def format_report(problems: Iterable[Problem], root: str | Path, manifest: Manifest | None) -> str:
    """The problems one a line, then the verdict: ``<root>: OK — 42 sequences, 5,917
    frames`` or ``<root>: 5 problems; fix them before running the workflow``."""
    lines = [str(p) for p in problems]
    if len(lines) == 1:
        lines.append(f"{root}: 1 problem; fix it before running the workflow")
    elif lines:
        lines.append(f"{root}: {len(lines)} problems; fix them before running the workflow")
    elif manifest is not None:
        n = len(manifest.sequences)
        lines.append(f"{root}: OK — {n} sequences, {manifest.n_frames:,} frames")
    else:
        lines.append(f"{root}: OK")
    return "\n".join(lines)


# --- frames -----------------------------------------------------------------------------


class _Folder:
    """A frame folder's file names, and those of the folders its MTLs and textures are
    in, each folder listed once. Names are strings: at 1,000 frames a sequence, paths
    would cost more than the listings."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._names: dict[str, set[str]] = {"": set(os.listdir(path))}

    @property
    def names(self) -> set[str]:
        return self._names[""]

    def has(self, relative: str) -> bool:
        """Whether the file ``relative`` (to the folder, ``/``-separated) exists."""
        head, _, name = relative.rpartition("/")
        if head not in self._names:
            sub = self.path / head
            self._names[head] = set(os.listdir(sub)) if sub.is_dir() else set()
        return name in self._names[head]


def _name_pattern(stem: str) -> tuple[str, int | None]:
    """A frame stem's pattern (its last run of digits replaced by ``{n}``) and number."""
    hit = _LAST_NUMBER.fullmatch(stem)
    if hit is None:
        return stem, None
    return f"{hit[1]}{{n}}{hit[3]}", int(hit[2])


def _compact(numbers: list[int], limit: int = 12) -> str:
    """``[3, 4, 5, 9]`` as ``3-5, 9`` (at most ``limit`` runs, then ``...``)."""
    runs: list[list[int]] = []
    for n in numbers:
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    text = [str(a) if a == b else f"{a}-{b}" for a, b in runs[:limit]]
    return ", ".join(text) + (", ..." if len(runs) > limit else "")


def _check_frames(root: Path, seq: Sequence) -> tuple[_Folder | None, list[str], list[Problem]]:
    """The sequence's folder, its frames of its one name pattern (file names in number
    order) and the problems of its frames."""
    path = root / seq.path
    if not path.is_dir():
        return None, [], [Problem(path, f"frame folder of sequence {seq.key} not found")]
    folder = _Folder(path)
    objs = sorted(n for n in folder.names if n.endswith(".obj"))
    problems = []
    if len(objs) != seq.n_frames:
        upper = sum(n.lower().endswith(".obj") for n in folder.names) - len(objs)
        hint = f" (and {upper} ending in another case of .obj, which it does not read)"
        problems.append(
            Problem(
                path,
                f"sequence {seq.key}: the manifest says {seq.n_frames} frames, the folder "
                f"holds {len(objs)} OBJ files" + (hint if upper else ""),
            )
        )
    if not objs:
        return folder, [], problems
    parsed = {name: _name_pattern(name[:-4]) for name in objs}
    main = Counter(pattern for pattern, _ in parsed.values()).most_common(1)[0][0]
    frames = sorted((n for n in objs if parsed[n][0] == main), key=lambda n: parsed[n][1] or 0)
    strays = [n for n in objs if parsed[n][0] != main]
    shown = f"{main.replace('{n}', '<number>')}.obj"
    why = (
        f"does not follow the frame-name pattern {shown} of the sequence's other "
        f"{len(frames)} frames; the workflow would take it for a frame: move it out"
    )
    if len(strays) <= _LISTED:
        problems += [Problem(path / n, f"stray frame: {n} {why}") for n in strays]
    else:
        names = ", ".join(strays[:3])
        problems.append(Problem(path, f"{len(strays)} stray frames ({names}, ...): each {why}"))
    numbers = sorted(parsed[n][1] for n in frames if parsed[n][1] is not None)
    if numbers:
        repeated = sorted(k for k, c in Counter(numbers).items() if c > 1)
        if repeated:
            problems.append(
                Problem(path, f"frame numbers given twice ({shown}): {_compact(repeated)}")
            )
        missing = sorted(set(range(numbers[0], numbers[-1] + 1)) - set(numbers))
        if missing:
            problems.append(
                Problem(
                    path,
                    f"frames missing from {shown} (numbers {numbers[0]}..{numbers[-1]}): "
                    f"{_compact(missing)}; the workflow needs consecutive frames",
                )
            )
    return folder, frames, problems


# --- materials and textures -------------------------------------------------------------


def _header_mtllibs(obj: Path) -> tuple[list[tuple[str, int]], list[Problem]]:
    """The ``mtllib`` names (and lines) of an OBJ's header: the lines before its first
    geometry statement."""
    out = []
    try:
        with obj.open(encoding="utf-8", errors="replace") as handle:
            for number, line in enumerate(handle, 1):
                key, _, rest = line.strip().partition(" ")
                if key in ("v", "vt", "vn", "f") or number > _HEADER_LINES:
                    break
                if key == "mtllib":
                    out.append((rest.strip(), number))
    except OSError as exc:
        return [], [Problem(obj, f"cannot read the frame ({exc.strerror})")]
    return out, []


def _per_frame(name: str, stem: str, frames: list[str]) -> list[str]:
    """The file of each frame where the first frame (``stem``) has ``name``: its own
    (the stem replaced) where ``name`` holds the first frame's stem, as 3dMD writes them;
    else the one shared file."""
    if stem not in name:
        return [name]
    return [name.replace(stem, frame[:-4]) for frame in frames]


def _missing(kind: str, folder: Path, names: list[str], n_frames: int, why: str) -> list[Problem]:
    """Problems for missing files: each named up to :data:`_LISTED`, else one summary."""
    if len(names) <= _LISTED:
        return [Problem(folder / n, f"missing: {kind} ({why})") for n in names]
    shown = ", ".join(names[:3])
    return [
        Problem(
            folder, f"{len(names)} of {n_frames} frames lack their {kind} ({shown}, ...; {why})"
        )
    ]


def _check_materials(folder: _Folder, frames: list[str]) -> list[Problem]:
    """Every frame's MTL and texture image, named as the first frame's header names
    them (only the first frame's MTL file is read)."""
    first = folder.path / frames[0]
    mtllibs, problems = _header_mtllibs(first)
    for name, line in mtllibs:
        if not name:
            problems.append(Problem(first, "mtllib without a file name", line))
            continue
        # one name with spaces, or several names (as the OBJ reader takes them)
        several = " " in name and not folder.has(name)
        for mtl in name.split() if several else [name]:
            problems += _check_mtl(
                folder, frames, mtl, f"named after {frames[0]}'s mtllib, line {line}"
            )
    return problems


def _check_mtl(folder: _Folder, frames: list[str], mtl: str, why: str) -> list[Problem]:
    """Each frame's MTL file of the first frame's ``mtl`` and its texture images."""
    from fourdface.io.mtl import read_mtl

    stem = frames[0][:-4]
    absent = sorted({m for m in _per_frame(mtl, stem, frames) if not folder.has(m)})
    problems = _missing("MTL file", folder.path, absent, len(frames), why)
    if mtl in absent:
        return problems
    try:
        materials = read_mtl(folder.path / mtl)
    except CaptureFormatError as error:
        return [*problems, Problem.of(error, folder.path / mtl)]
    for material in materials:
        if material.texture is None:
            continue
        where = f"named after {mtl}'s map_Kd, line {material.texture_line}"
        try:  # relative to the frame folder
            texture = material.texture.relative_to(folder.path).as_posix()
        except ValueError:  # outside it: one shared image
            if not material.texture.is_file():
                problems.append(Problem(material.texture, f"missing: texture image ({where})"))
            continue
        absent = sorted({t for t in _per_frame(texture, stem, frames) if not folder.has(t)})
        problems += _missing("texture image", folder.path, absent, len(frames), where)
    return problems


# --- labels ----------------------------------------------------------------------------


def _check_labels(root: Path, manifest: Manifest) -> list[Problem]:
    """``psych/labels.csv``: columns, one row per psych sequence, every value valid."""
    psych = {s.sequence: s for s in manifest.select("psych")}
    path = layout.PSYCH_LABELS.path(root)
    if not psych:
        return []
    if not path.is_file():
        return [
            Problem(
                path,
                f"missing: the labels of the {len(psych)} psych sequences (columns "
                f"{', '.join(REQUIRED_LABELS)}; `fourdface manifest --init` writes a stub)",
            )
        ]
    try:
        table = pd.read_csv(path, dtype=str, keep_default_na=False, skip_blank_lines=False)
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        return [Problem(path, f"cannot read the labels table ({exc})")]
    absent = [c for c in REQUIRED_LABELS if c not in table.columns]
    if absent:
        return [
            Problem(
                path,
                f"missing column(s) {', '.join(absent)}; the workflow reads "
                f"{', '.join(REQUIRED_LABELS)}",
                1,
            )
        ]
    problems = []
    seen: dict[str, int] = {}
    for line, row in enumerate(table.to_dict("records"), start=2):
        if not any(str(v).strip() for v in row.values()):
            continue  # a blank line
        problems += [Problem(path, m, line) for m in _label_row_problems(row, psych, manifest)]
        sequence = row["sequence"]
        if sequence in seen:
            problems.append(
                Problem(
                    path,
                    f"a second row for sequence {sequence!r} (first: line {seen[sequence]})",
                    line,
                )
            )
        seen.setdefault(sequence, line)
    unlabelled = [s for s in psych if s not in seen]
    if unlabelled:
        problems.append(
            Problem(
                path,
                f"no row for {len(unlabelled)} psych sequence(s) of the manifest: "
                f"{', '.join(unlabelled[:20])}{', ...' if len(unlabelled) > 20 else ''}",
            )
        )
    return problems


def _label_row_problems(
    row: dict[str, str], psych: dict[str, Sequence], manifest: Manifest
) -> list[str]:
    """What is wrong with one row of ``psych/labels.csv`` (as the workflow reads it: the
    flags stripped and in any case, the other values as they are)."""
    out = []
    seq = psych.get(row["sequence"])
    if seq is None:
        out.append(f"sequence {row['sequence']!r} is not a psych sequence of the manifest")
    elif row["subject"] != seq.subject:
        out.append(
            f"sequence {seq.sequence!r} has subject {row['subject']!r}; the manifest says "
            f"{seq.subject!r}"
        )
    flags = {}
    for column in ("duchenne", "open_mouth", "validated"):
        word = row[column].strip().lower()
        if word in _BOOLEAN:
            flags[column] = _BOOLEAN[word]
        elif column == "validated" and not word:
            out.append("validated is empty: fill in the FACS coder's verdict (True or False)")
        else:
            out.append(f"{column} must be True or False, got {row[column]!r}")
    smile = row["smile_type"]
    if smile not in SMILE_TYPES:
        out.append(f"smile_type must be one of {', '.join(SMILE_TYPES)}, got {smile!r}")
    elif "duchenne" in flags and "open_mouth" in flags:
        expected = dict(zip(("duchenne", "open_mouth"), SMILE_TYPES[smile], strict=True))
        out += [
            f"smile_type {smile} means {column} {value}, but the row says {flags[column]}"
            for column, value in expected.items()
            if flags[column] != value
        ]
    for column, value in (("n_frames", seq.n_frames if seq else None), ("fps", manifest.fps)):
        given = row.get(column, "").strip()
        if given and value is not None and given != str(value):
            out.append(f"{column} is {given}; the manifest says {value}")
    return out


# --- conversations ---------------------------------------------------------------------


def _check_conversations(root: Path, manifest: Manifest) -> list[Problem]:
    """Each conversation's two sides in the manifest and its two ELAN files."""
    problems = []
    sides: dict[str, list[str]] = {}
    for seq in manifest.select("convo"):
        sides.setdefault(str(seq.conversation), []).append(str(seq.side))
    eafs = {
        (conv, side): layout.CONVERSATION_EAF.path(root, conv=conv, side=side)
        for conv in sides
        for side in CCDB_SIDES
    }
    # conversations with no ELAN file at all are partial data, not a broken root: they
    # are cleaned and registered, and what needs their smiles is skipped with its reason
    # (fourdface.supports); once one file is there, every one must be
    annotated = any(path.is_file() for path in eafs.values())
    for conv, found in sides.items():
        for side in CCDB_SIDES:
            if found.count(side) != 1:
                problems.append(
                    Problem(
                        root / "manifest.yaml",
                        f"conversation {conv!r} has {found.count(side)} sequences of side "
                        f"{side}; a conversation is one C1 and one C2 sequence",
                    )
                )
            path = eafs[conv, side]
            if not annotated:
                continue
            if not path.is_file():
                problems.append(
                    Problem(
                        path,
                        f"missing: the ELAN annotation of conversation {conv!r}, side "
                        f"{side} (with the tiers {', '.join(EXPERIMENT_TIERS)})",
                    )
                )
                continue
            try:
                read_eaf(path).require_tiers(*EXPERIMENT_TIERS)
            except CaptureFormatError as error:
                problems.append(Problem.of(error, path))
    return problems


# --- annotations -----------------------------------------------------------------------


def _check_annotations(
    root: Path, manifest: Manifest
) -> tuple[dict[str, npt.NDArray[np.float64]], list[Problem]]:
    """The landmarks of every annotation table (by sequence key) and the problems."""
    points: dict[str, npt.NDArray[np.float64]] = {}
    problems = []
    for seq in manifest.sequences:
        path = annotation_path(root, seq)
        if not path.is_file():
            continue
        try:
            frames, track, _ = read_landmark_track(path)
        except CaptureFormatError as error:
            problems.append(Problem.of(error, path))
            continue
        if frames.tolist() != [seq.annotated_frame]:
            problems.append(
                Problem(
                    path,
                    f"annotates frame(s) {_compact(frames.tolist(), 4)}; an annotation is "
                    f"the one frame the manifest names (annotated_frame {seq.annotated_frame})",
                )
            )
            continue
        points[seq.key] = track[0]
    for dataset in DATASETS:
        folder = root / "annotations" / dataset
        if not folder.is_dir():
            continue
        names = {s.sequence for s in manifest.select(dataset)}
        problems += [
            Problem(
                folder / n,
                f"annotates no {dataset} sequence of the manifest (a misspelt name? "
                "the sequence would get automatic landmarks): rename or remove it",
            )
            for n in sorted(os.listdir(folder), key=_natural_key)
            if n.endswith(".csv") and n[:-4] not in names
        ]
    return points, problems


# --- units and orientation (deep) ------------------------------------------------------


def _axis(vector: npt.NDArray[np.float64]) -> str:
    """The signed axis a vector points along most: ``"+y"``, ``"-z"``, ..."""
    k = int(np.argmax(np.abs(vector)))
    return ("+" if vector[k] > 0 else "-") + "xyz"[k]


def _orientation(
    vertices: npt.NDArray[np.float64],
    faces: npt.NDArray[np.int64],
    landmarks: npt.NDArray[np.float64] | None,
) -> str | None:
    """What is wrong with a face's orientation (y up, looking along +z), or None."""
    if landmarks is not None:
        groups = landmark_groups()
        index = {name: i for i, name in enumerate(LANDMARK_NAMES)}
        eyes = landmarks[[index[n] for n in groups["eyes"]]].mean(axis=0)
        lips = groups["lips_outer"] + groups["lips_inner"]
        up = eyes - landmarks[[index[n] for n in lips]].mean(axis=0)
        forward = landmarks[index["nose_tip"]] - eyes
        forward = forward - forward @ up / (up @ up) * up
        found = (_axis(up), _axis(forward))
        if found == ("+y", "+z"):
            return None
        return (
            f"the annotation's landmarks put the face's up (eyes above the mouth) along "
            f"{found[0]} and its front (nose tip before the eyes) along {found[1]}; the "
            "workflow expects y up and the face looking along +z: rotate the captures"
        )
    corners = vertices[faces]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]).sum(axis=0)
    if not np.any(normal) or _axis(normal) == "+z":
        return None
    return (
        f"the mesh's area-weighted mean normal points along {_axis(normal)} (no annotation "
        "to say more); the workflow expects the face looking along +z: rotate the captures "
        "(or, if its faces are wound inwards, reverse them)"
    )


def _check_geometry(
    root: Path,
    manifest: Manifest,
    first_frames: dict[str, Path],
    annotations: dict[str, npt.NDArray[np.float64]],
) -> list[Problem]:
    """Units and orientation of the first frame of every sequence; a finding shared by
    every sequence is reported once, on the manifest."""
    from fourdface.io.obj import read_obj

    problems: list[Problem] = []
    sizes: dict[Path, float] = {}
    turned: dict[Path, str] = {}
    for key, obj in first_frames.items():
        try:
            mesh = read_obj(obj, load_texture=False, materials=False)
        except CaptureFormatError as error:
            problems.append(Problem.of(error, obj))
            continue
        if len(mesh.vertices) == 0:
            problems.append(Problem(obj, "a frame without vertices"))
            continue
        sizes[obj] = float(np.ptp(mesh.vertices, axis=0).max())
        finding = _orientation(mesh.vertices, mesh.faces, annotations.get(key))
        if finding is not None:
            turned[obj] = finding
    low, high = HEAD_EXTENT_MM
    mm = manifest.mm_per_unit
    off = {p: e for p, e in sizes.items() if not low <= e * mm <= high}
    manifest_path = root / "manifest.yaml"
    if off and len(off) == len(first_frames):
        lo, hi = min(off.values()), max(off.values())
        guess = guess_units(float(np.median(list(off.values()))))
        problems.append(
            Problem(
                manifest_path,
                f"units: {manifest.units}, but the first frames' heads are {_span(lo, hi)} units "
                f"across ({_span(lo * mm, hi * mm)} mm); a head is {low:.0f}-{high:.0f} mm. "
                + _units_advice(guess, manifest.units),
            )
        )
    else:
        problems += [
            Problem(
                p,
                f"the head is {_span(e, e)} units across, {_span(e * mm, e * mm)} mm with units: "
                f"{manifest.units}, unlike a head ({low:.0f}-{high:.0f} mm) or the other "
                "sequences. " + _units_advice(guess_units(e), manifest.units),
            )
            for p, e in off.items()
        ]
    findings = set(turned.values())
    if len(turned) == len(first_frames) and len(findings) == 1:
        problems.append(Problem(manifest_path, f"every sequence's first frame: {findings.pop()}"))
    else:
        problems += [Problem(p, f"first frame: {f}") for p, f in turned.items()]
    return problems


def _span(low: float, high: float) -> str:
    """``0.19-0.23``, or ``0.2`` where both round alike."""
    a, b = (f"{x:.3g}" if x < 1000 else f"{x:,.0f}" for x in (low, high))
    return a if a == b else f"{a}-{b}"


def _units_advice(guess: str, declared: str) -> str:
    if guess == declared:
        return "That is no head in mm, cm or m: check the frames"
    scale = MM_PER_UNIT[guess]
    return f"That is {guess} (x {scale:g} to mm): declare `units: {guess}` in manifest.yaml"
