"""The 28-point landmark scheme (thesis 5.5.1) and named landmark tables.

The scheme is defined once, in the package resource ``resources/landmarks28.csv``
(columns ``index, name, group, description``): 8 points around the eyes resting on bone,
3 on the nose, 16 on the lips (outer and inner contour) and 1 on the chin. Its order is
the row order of every landmark array, ``(28, 3)`` for one frame and ``(F, 28, 3)`` for a
sequence, in millimetres. The thesis's numbered figure of the scheme is not part of its
text, so names and order are this package's own. Left and right (``_r``, ``_l``) are the
subject's own.

Landmark files are tidy CSV tables that carry landmark names, never bare numbers:

- one frame: columns ``landmark, x, y, z``, one row per landmark;
- a track: columns ``frame, landmark, x, y, z``, one row per frame and landmark, plus any
  extra per-point columns (e.g. ``u, v, score``), which are kept.

Rows may come in any order; readers return points in scheme order and frames ascending.
Every problem raises :class:`~fourdface.errors.CaptureFormatError` naming the file, the
landmark or frame, and the 1-based line where one applies.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import NoReturn

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError

SCHEME_RESOURCE = "resources/landmarks28.csv"
"""Where the scheme lives inside the ``fourdface`` package."""

COORDINATE_COLUMNS: tuple[str, str, str] = ("x", "y", "z")
LANDMARK_COLUMNS: tuple[str, ...] = ("landmark", *COORDINATE_COLUMNS)
"""Columns of a one-frame landmark table."""
TRACK_COLUMNS: tuple[str, ...] = ("frame", *LANDMARK_COLUMNS)
"""Required columns of a landmark track table (extra columns may follow)."""


def _load_scheme() -> pd.DataFrame:
    """Read the scheme resource (its ``#`` lines are comments)."""
    with (resources.files("fourdface") / SCHEME_RESOURCE).open(encoding="utf-8") as handle:
        return pd.read_csv(handle, comment="#", dtype={"name": str, "group": str})


_SCHEME = _load_scheme()

LANDMARK_NAMES: tuple[str, ...] = tuple(_SCHEME["name"])
"""The 28 landmark names in scheme order (the rows of every landmark array)."""
N_LANDMARKS: int = len(LANDMARK_NAMES)
_INDEX: dict[str, int] = {name: i for i, name in enumerate(LANDMARK_NAMES)}
_IOD_PAIR = (_INDEX["eye_r_outer"], _INDEX["eye_l_outer"])


def landmark_scheme() -> pd.DataFrame:
    """The scheme as a table with columns ``index, name, group, description`` (28 rows)."""
    return _SCHEME.copy()


def landmark_groups() -> dict[str, list[str]]:
    """Group name -> its landmark names, both in scheme order.

    The groups are ``eyes``, ``nose``, ``lips_outer``, ``lips_inner`` and ``chin``.
    """
    groups: dict[str, list[str]] = {}
    for name, group in zip(_SCHEME["name"], _SCHEME["group"], strict=True):
        groups.setdefault(group, []).append(name)
    return groups


def inter_ocular_distance(points: npt.ArrayLike) -> npt.NDArray[np.float64] | np.float64:
    """The inter-ocular distance (IOD): from outer eye corner to outer eye corner, in mm.

    The thesis states tracking errors as a percentage of the IOD (5.7.1) without naming its
    end points; this package measures it between ``eye_r_outer`` and ``eye_l_outer``.

    Parameters
    ----------
    points
        Landmarks, shape ``(..., 28, 3)``, in mm.

    Returns
    -------
    numpy.ndarray or numpy.float64
        Shape ``(...)``.
    """
    arr = np.asarray(points, dtype=np.float64)
    if arr.shape[-2:] != (N_LANDMARKS, 3):
        raise ValueError(f"points must have shape (..., {N_LANDMARKS}, 3), got {arr.shape}")
    right, left = _IOD_PAIR
    return np.linalg.norm(arr[..., left, :] - arr[..., right, :], axis=-1)


def check_landmark_array(
    points: npt.ArrayLike, source: str | Path | None = None
) -> npt.NDArray[np.float64]:
    """Check an in-memory landmark array of one frame.

    Parameters
    ----------
    points
        Shape ``(28, 3)``, in scheme order, mm.
    source
        Where the points came from or go to, named in the error.

    Returns
    -------
    numpy.ndarray
        The points as float64, shape ``(28, 3)``.

    Raises
    ------
    CaptureFormatError
        If the shape is wrong or a coordinate is NaN or infinite (naming the landmarks).
    """
    return _checked_array(points, source, track=False)


def read_landmarks(path: str | Path, *, frame: int | None = None) -> npt.NDArray[np.float64]:
    """Read the landmarks of one frame.

    Parameters
    ----------
    path
        A one-frame table (``landmark, x, y, z``) or a track (``frame, landmark, x, y, z``).
    frame
        The frame to take from a track; ``None`` requires the file to hold exactly one
        frame. The whole file is validated either way.

    Returns
    -------
    numpy.ndarray
        Shape ``(28, 3)``, float64, scheme order, mm.

    Raises
    ------
    CaptureFormatError
        See :func:`read_landmark_track`; also if ``frame`` is absent from the file, or is
        ``None`` and the file holds several frames.
    """
    path = Path(path)
    table = _read_table(path, TRACK_COLUMNS if frame is not None else LANDMARK_COLUMNS)
    has_frames = "frame" in table.columns
    if not has_frames:
        table.insert(0, "frame", 0)
    frames, points, _ = _parse_track(path, table, has_frames=has_frames)
    if frame is None:
        if len(frames) != 1:
            raise CaptureFormatError(
                path,
                f"holds {len(frames)} frames ({frames[0]}..{frames[-1]}); "
                "pass frame= to choose one",
            )
        return points[0]
    hit = np.flatnonzero(frames == frame)
    if hit.size == 0:
        raise CaptureFormatError(
            path,
            f"has no landmarks for frame {frame}; it holds {len(frames)} frames "
            f"({frames[0]}..{frames[-1]})",
            element=f"frame {frame}",
        )
    return points[hit[0]]


def read_landmark_track(
    path: str | Path,
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], pd.DataFrame]:
    """Read a landmark track: every landmark of every frame.

    Parameters
    ----------
    path
        A table with columns ``frame, landmark, x, y, z`` and optionally more.

    Returns
    -------
    frames : numpy.ndarray
        Shape ``(F,)``, int64, ascending.
    points : numpy.ndarray
        Shape ``(F, 28, 3)``, float64, scheme order, mm.
    extras : pandas.DataFrame
        Columns ``frame, landmark`` and the file's extra columns, ``F * 28`` rows in the
        order of ``points`` (frame-major, then scheme order).

    Raises
    ------
    CaptureFormatError
        If the file cannot be parsed, lacks a column, or has a non-integer frame, an
        unnamed row, an unknown or duplicated landmark name, a NaN/infinite/non-numeric
        coordinate, or a frame without all 28 landmarks.
    """
    path = Path(path)
    return _parse_track(path, _read_table(path, TRACK_COLUMNS), has_frames=True)


def is_landmark_track(path: str | Path) -> bool:
    """Whether a landmark file is a track (it has a ``frame`` column: read it with
    :func:`read_landmark_track`) rather than one frame's table (:func:`read_landmarks`);
    ``False`` for a file that does not exist (its reader says so)."""
    path = Path(path)
    if not path.is_file():
        return False
    try:
        return "frame" in pd.read_csv(path, nrows=0).columns
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError):
        return False


def read_annotation(path: str | Path, frame: int | None = None) -> tuple[int, np.ndarray]:
    """The annotated frame index and its ``(28, 3)`` landmarks from a landmark file.

    A file with a ``frame`` column names its frame (it must hold exactly one unless
    ``frame`` picks one); a file without one needs ``frame``.

    Raises
    ------
    CaptureFormatError
        If the file is malformed (missing, extra, unnamed or duplicated landmarks, bad
        coordinates), holds several frames and none is chosen, or has no frame index.
    """
    path = Path(path)
    if not is_landmark_track(path):
        if frame is None:
            raise CaptureFormatError(path, "has no frame column; say which frame it annotates")
        return int(frame), read_landmarks(path)
    frames, points, _ = read_landmark_track(path)
    if frame is None:
        if len(frames) != 1:
            raise CaptureFormatError(
                path, f"holds {len(frames)} frames ({frames[0]}..{frames[-1]}); choose one"
            )
        return int(frames[0]), points[0]
    hit = np.flatnonzero(frames == frame)
    if hit.size == 0:
        raise CaptureFormatError(path, f"has no landmarks for frame {frame}")
    return int(frame), points[hit[0]]


def write_landmarks(path: str | Path, points: npt.ArrayLike) -> Path:
    """Write one frame's landmarks as a table ``landmark, x, y, z`` in scheme order.

    Parameters
    ----------
    path
        The CSV file to write.
    points
        Shape ``(28, 3)``, scheme order, mm.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    arr = _checked_array(points, path, track=False)
    table = pd.DataFrame(arr, columns=list(COORDINATE_COLUMNS))
    table.insert(0, "landmark", LANDMARK_NAMES)
    table.to_csv(path, index=False)
    return path


def write_landmark_track(
    path: str | Path,
    frames: npt.ArrayLike,
    points: npt.ArrayLike,
    extras: pd.DataFrame | None = None,
) -> Path:
    """Write a landmark track as a table ``frame, landmark, x, y, z[, extras...]``.

    Rows are written frame by frame (ascending), each frame in scheme order.

    Parameters
    ----------
    path
        The CSV file to write.
    frames
        Shape ``(F,)``, unique integer frame indices.
    points
        Shape ``(F, 28, 3)``, scheme order, mm; ``points[i]`` belongs to ``frames[i]``.
    extras
        Extra per-point columns: a table with columns ``frame, landmark`` and the extra
        columns, exactly one row per frame and landmark of the track, in any order (as
        :func:`read_landmark_track` returns it).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    CaptureFormatError
        If frames are not unique integers, the points are malformed, or ``extras`` does not
        match the track row for row.
    """
    path = Path(path)
    frame_ids = _checked_frames(frames, path)
    arr = _checked_array(points, path, track=True)
    if arr.shape[0] != frame_ids.shape[0]:
        raise CaptureFormatError(
            path, f"{frame_ids.shape[0]} frames but points for {arr.shape[0]} frames"
        )
    order = np.argsort(frame_ids, kind="stable")
    table = pd.DataFrame(arr[order].reshape(-1, 3), columns=list(COORDINATE_COLUMNS))
    table.insert(0, "landmark", np.tile(np.array(LANDMARK_NAMES, dtype=object), len(order)))
    table.insert(0, "frame", np.repeat(frame_ids[order], N_LANDMARKS))
    if extras is not None:
        table = _with_extras(path, table, extras)
    table.to_csv(path, index=False)
    return path


def _read_table(path: Path, required: tuple[str, ...]) -> pd.DataFrame:
    """Read a landmark CSV, dropping blank lines but keeping row labels = line - 2."""
    try:
        table = pd.read_csv(
            path,
            dtype={"landmark": str},
            skip_blank_lines=False,
            skipinitialspace=True,
        )
    except OSError as exc:
        raise CaptureFormatError(path, f"cannot read the file ({exc})") from exc
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise CaptureFormatError(path, f"not a readable CSV table ({exc})") from exc
    missing = [column for column in required if column not in table.columns]
    if missing:
        raise CaptureFormatError(
            path,
            f"lacks column(s) {', '.join(missing)}; expected {', '.join(required)} "
            f"(has {', '.join(map(str, table.columns))})",
            element=missing[0],
        )
    return table.dropna(how="all")


def _parse_track(
    path: Path, table: pd.DataFrame, *, has_frames: bool
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], pd.DataFrame]:
    """Validate a table with columns ``frame, landmark, x, y, z[, ...]`` and gather it.

    ``has_frames`` says whether the file itself has a frame column (messages then name
    frames).
    """
    if table.empty:
        raise CaptureFormatError(path, "has no landmark rows")
    rows = _Rows(path, table.index.to_numpy() + 2, has_frames)
    frame = rows.integer_frames(table["frame"])
    names = rows.names(table["landmark"])
    xyz = rows.finite_coordinates(table, frame, names)
    index = rows.scheme_index(names)
    rows.unique_per_frame(frame, names, index)
    frames, frame_pos = np.unique(frame, return_inverse=True)
    rows.complete(frames, frame_pos, index)
    points = np.empty((len(frames), N_LANDMARKS, 3))
    points[frame_pos, index] = xyz
    order = np.lexsort((index, frame_pos))
    extra_columns = [c for c in table.columns if c not in TRACK_COLUMNS]
    extras = table.iloc[order][extra_columns].reset_index(drop=True)
    extras.insert(0, "landmark", names[order])
    extras.insert(0, "frame", frame[order])
    return frames, points, extras


class _Rows:
    """The row checks of one landmark table; each raises on the first offending row.

    Parameters
    ----------
    path
        The file, for messages.
    lines
        Shape ``(n,)``: the 1-based file line of each row.
    has_frames
        Whether the file has a frame column, so that messages name frames.
    """

    def __init__(self, path: Path, lines: npt.NDArray[np.int64], has_frames: bool) -> None:
        self.path = path
        self.lines = lines
        self.has_frames = has_frames

    def fail(self, bad: npt.NDArray[np.bool_], problem: str, element: str) -> NoReturn:
        """Raise for the first row flagged in ``bad``, counting all flagged rows."""
        first = int(np.flatnonzero(bad)[0])
        count = int(bad.sum())
        more = f" ({count} such rows)" if count > 1 else ""
        raise CaptureFormatError(
            self.path, problem + more, line=int(self.lines[first]), element=element
        )

    def in_frame(self, frame: int) -> str:
        """`` in frame <frame>`` for a file with frames, else nothing."""
        return f" in frame {frame}" if self.has_frames else ""

    def integer_frames(self, column: pd.Series) -> npt.NDArray[np.int64]:
        values = pd.to_numeric(column, errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(values) | (values != np.round(values))
        if bad.any():
            first = np.flatnonzero(bad)[0]
            self.fail(bad, f"frame {column.iloc[first]!r} is not an integer", "frame")
        return values.astype(np.int64)

    def names(self, column: pd.Series) -> npt.NDArray[np.object_]:
        names = column.fillna("").astype(str).str.strip().to_numpy(dtype=object)
        unnamed = names == ""
        if unnamed.any():
            self.fail(unnamed, "row without a landmark name", "landmark")
        return names

    def finite_coordinates(
        self, table: pd.DataFrame, frame: npt.NDArray[np.int64], names: npt.NDArray[np.object_]
    ) -> npt.NDArray[np.float64]:
        columns = list(COORDINATE_COLUMNS)
        xyz = np.column_stack(
            [pd.to_numeric(table[c], errors="coerce").to_numpy(np.float64) for c in columns]
        )
        bad = ~np.isfinite(xyz).all(axis=1)
        if bad.any():
            first = np.flatnonzero(bad)[0]
            raw = ", ".join(str(v) for v in table.iloc[first][columns])
            self.fail(
                bad,
                f"landmark {names[first]}{self.in_frame(frame[first])} has coordinates "
                f"({raw}); expected finite numbers",
                names[first],
            )
        return xyz

    def scheme_index(self, names: npt.NDArray[np.object_]) -> npt.NDArray[np.intp]:
        index = np.array([_INDEX.get(name, -1) for name in names], dtype=np.intp)
        unknown = index < 0
        if unknown.any():
            listed = ", ".join(map(repr, pd.unique(names[unknown])))
            self.fail(
                unknown,
                f"unknown landmark name(s) {listed}; the scheme's names are "
                f"{', '.join(LANDMARK_NAMES)}",
                names[np.flatnonzero(unknown)[0]],
            )
        return index

    def unique_per_frame(
        self,
        frame: npt.NDArray[np.int64],
        names: npt.NDArray[np.object_],
        index: npt.NDArray[np.intp],
    ) -> None:
        keys = pd.DataFrame({"frame": frame, "index": index})
        repeated = keys.duplicated().to_numpy()
        if repeated.any():
            first = np.flatnonzero(repeated)[0]
            earlier = np.flatnonzero((frame == frame[first]) & (index == index[first]))[0]
            self.fail(
                repeated,
                f"landmark {names[first]} appears more than once{self.in_frame(frame[first])} "
                f"(first on line {self.lines[earlier]})",
                names[first],
            )

    def complete(
        self,
        frames: npt.NDArray[np.int64],
        frame_pos: npt.NDArray[np.intp],
        index: npt.NDArray[np.intp],
    ) -> None:
        """With names known and unique per frame, a frame is complete iff it has 28 rows."""
        counts = np.bincount(frame_pos, minlength=len(frames))
        incomplete = np.flatnonzero(counts < N_LANDMARKS)
        if incomplete.size == 0:
            return
        first = incomplete[0]
        present = set(index[frame_pos == first].tolist())
        missing = [name for i, name in enumerate(LANDMARK_NAMES) if i not in present]
        others = ""
        if incomplete.size > 1:
            listed = ", ".join(str(f) for f in frames[incomplete[:10]])
            others = f"; {incomplete.size} frames are incomplete: {listed}"
            others += ", ..." if incomplete.size > 10 else ""
        raise CaptureFormatError(
            self.path,
            f"has {counts[first]} of the {N_LANDMARKS} landmarks{self.in_frame(frames[first])}; "
            f"missing {', '.join(missing)}{others}",
            element=f"frame {frames[first]}" if self.has_frames else missing[0],
        )


def _checked_array(
    points: npt.ArrayLike, source: str | Path | None, *, track: bool
) -> npt.NDArray[np.float64]:
    """Check the shape, ``(28, 3)`` or with ``track`` ``(F, 28, 3)``, and finiteness."""
    arr = np.asarray(points, dtype=np.float64)
    expected = "(F, 28, 3)" if track else "(28, 3)"
    if arr.ndim != (3 if track else 2) or arr.shape[-2:] != (N_LANDMARKS, 3):
        raise CaptureFormatError(
            source, f"landmark array has shape {arr.shape}, expected {expected} (scheme order)"
        )
    bad = ~np.isfinite(arr).all(axis=-1)
    if bad.any():
        frame_pos, landmark = np.argwhere(bad.reshape(-1, N_LANDMARKS))[0]
        names = [LANDMARK_NAMES[i] for i in np.flatnonzero(bad.reshape(-1, N_LANDMARKS)[frame_pos])]
        where = f" in frame {frame_pos} (0-based position)" if track else ""
        raise CaptureFormatError(
            source,
            f"NaN or infinite coordinates for landmark(s) {', '.join(names)}{where}",
            element=LANDMARK_NAMES[landmark],
        )
    return arr


def _checked_frames(frames: npt.ArrayLike, path: Path) -> npt.NDArray[np.int64]:
    """Check that ``frames`` is a 1-D array of unique integers."""
    arr = np.asarray(frames)
    if arr.ndim != 1 or not np.issubdtype(arr.dtype, np.integer):
        raise CaptureFormatError(
            path, f"frames must be a 1-D integer array, got shape {arr.shape} of {arr.dtype}"
        )
    values, counts = np.unique(arr, return_counts=True)
    if (counts > 1).any():
        raise CaptureFormatError(
            path, f"frames must be unique; repeated: {values[counts > 1].tolist()}"
        )
    return arr.astype(np.int64)


def _with_extras(path: Path, table: pd.DataFrame, extras: pd.DataFrame) -> pd.DataFrame:
    """Join per-point extra columns to a track table, one extras row per track row."""
    missing = [c for c in ("frame", "landmark") if c not in extras.columns]
    clashing = [c for c in extras.columns if c in COORDINATE_COLUMNS]
    if missing or clashing:
        raise CaptureFormatError(
            path,
            "extras must have columns frame and landmark and no x, y or z column "
            f"(has {', '.join(map(str, extras.columns))})",
        )
    if len(extras) != len(table):
        raise CaptureFormatError(
            path, f"extras has {len(extras)} rows, the track has {len(table)} (frames x 28)"
        )
    try:
        merged = table.merge(
            extras, on=["frame", "landmark"], how="left", validate="one_to_one", indicator=True
        )
    except pd.errors.MergeError as exc:
        raise CaptureFormatError(path, "extras has repeated (frame, landmark) rows") from exc
    unmatched = merged["_merge"] != "both"
    if unmatched.any():
        row = merged[unmatched].iloc[0]
        raise CaptureFormatError(
            path,
            f"extras has no row for landmark {row['landmark']} of frame {row['frame']}",
            element=row["landmark"],
        )
    return merged.drop(columns="_merge")
