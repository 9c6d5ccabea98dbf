"""What every tidy CSV table of the workflow shares: reading it as text, checking its
columns, its True/False flags, writing it with one header row and no index."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.errors import CaptureFormatError

BOOLEAN_WORDS = {"true": True, "false": False, "1": True, "0": False}
"""The words a True/False column may hold (any case, surrounding spaces ignored)."""


def read_text_table(path: str | Path, what: str) -> pd.DataFrame:
    """A CSV table with every value as text (empty cells ``""``, not NaN).

    Raises
    ------
    CaptureFormatError
        The file cannot be read or parsed (``what`` names the table in the message).
    """
    path = Path(path)
    try:
        return pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise CaptureFormatError(path, f"cannot read {what} ({exc})") from exc


def require_columns(path: str | Path, table: pd.DataFrame, columns: Iterable[str]) -> None:
    """Raise :class:`CaptureFormatError` naming the first of ``columns`` ``table`` lacks."""
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise CaptureFormatError(
            Path(path), f"missing column(s) {', '.join(missing)}", element=missing[0]
        )


def boolean_column(path: str | Path, column: str, values: pd.Series) -> pd.Series:
    """A column of True/False words (any case, or 1/0) as booleans.

    Raises
    ------
    CaptureFormatError
        A value is no such word (its line: the header is line 1).
    """
    words = values.astype(str).str.strip().str.lower()
    bad = ~words.isin(list(BOOLEAN_WORDS))
    if bad.any():
        row = int(np.flatnonzero(bad.to_numpy())[0])
        raise CaptureFormatError(
            Path(path),
            f"column {column!r} must be True or False, got {values.iloc[row]!r}",
            line=row + 2,
            element=column,
        )
    return words.map(BOOLEAN_WORDS).astype(bool)


def write_table(path: str | Path, table: pd.DataFrame) -> Path:
    """Write ``table`` as CSV (one header row, no index), creating its folder; returns it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(path, index=False)
    return path
