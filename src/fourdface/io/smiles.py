"""The smile table and the interaction table (thesis 3.4, 6.5.2): their columns, one
reader and one writer each.

The smile table, one row per smile::

    dataset, sequence, subject, smile, start, stop, duchenne, role, validated

``start``/``stop`` frame indices of the sequence (``stop`` exclusive), ``role`` one of
:data:`ROLES`, ``duchenne`` empty where unknown (:mod:`fourdface.experiments.smiles`
builds it). The interaction table, one row per frontchannel -> backchannel pair, columns
:data:`INTERACTION_COLUMNS` (``offset`` in frames).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.errors import CaptureFormatError
from fourdface.io.tables import boolean_column, read_text_table, require_columns, write_table

SMILE_COLUMNS: tuple[str, ...] = (
    "dataset",
    "sequence",
    "subject",
    "smile",
    "start",
    "stop",
    "duchenne",
    "role",
    "validated",
)
"""Columns of the smile table, in file order."""

INTERACTION_COLUMNS: tuple[str, ...] = (
    "interaction",
    "conversation",
    "fc_smile",
    "fc_sequence",
    "fc_subject",
    "bc_smile",
    "bc_sequence",
    "bc_subject",
    "offset",
)
"""Columns of the interaction table; ``offset`` in frames."""

ROLES: tuple[str, ...] = ("psych", "FC", "BC")
"""A smile's role: a posed psych smile, a frontchannel or a backchannel smile."""


def write_smile_table(path: str | Path, table: pd.DataFrame) -> Path:
    """Write a smile table as CSV (``duchenne`` empty where unknown)."""
    return write_table(path, table.loc[:, list(SMILE_COLUMNS)])


def read_smile_table(path: str | Path) -> pd.DataFrame:
    """Read a smile table written by :func:`write_smile_table`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SMILE_COLUMNS`; ``start``/``stop`` int64, ``validated`` bool,
        ``duchenne`` True/False or ``None`` where unknown.

    Raises
    ------
    CaptureFormatError
        If a column is missing, a role is unknown, or a smile has ``stop <= start``.
    """
    path = Path(path)
    table = read_text_table(path, "the smile table")
    require_columns(path, table, SMILE_COLUMNS)
    bad_role = ~table["role"].isin(ROLES)
    if bad_role.any():
        row = int(np.flatnonzero(bad_role.to_numpy())[0])
        raise CaptureFormatError(
            path,
            f"role {table['role'].iloc[row]!r} is not one of {', '.join(ROLES)}",
            line=row + 2,
            element="role",
        )
    try:
        start = table["start"].astype(np.int64)
        stop = table["stop"].astype(np.int64)
    except ValueError as exc:
        raise CaptureFormatError(path, f"start/stop must be integers ({exc})") from exc
    empty = stop <= start
    if empty.any():
        row = int(np.flatnonzero(empty.to_numpy())[0])
        raise CaptureFormatError(path, "smile has stop <= start", line=row + 2, element="stop")
    out = table.loc[:, list(SMILE_COLUMNS)].copy()
    out["start"], out["stop"] = start, stop
    out["validated"] = boolean_column(path, "validated", table["validated"])
    known = table["duchenne"].str.strip() != ""
    duchenne = pd.Series([None] * len(table), dtype=object, index=table.index)
    if known.any():
        duchenne[known] = boolean_column(path, "duchenne", table.loc[known, "duchenne"]).to_numpy()
    out["duchenne"] = duchenne
    return out


def write_interactions(path: str | Path, table: pd.DataFrame) -> Path:
    """Write an interaction table (columns :data:`INTERACTION_COLUMNS`)."""
    return write_table(path, table.loc[:, list(INTERACTION_COLUMNS)])


def read_interactions(path: str | Path) -> pd.DataFrame:
    """Read an interaction table written by :func:`write_interactions`: text columns,
    ``offset`` an integer.

    Raises
    ------
    CaptureFormatError
        The file cannot be read or lacks a column.
    """
    path = Path(path)
    try:
        table = pd.read_csv(path, dtype={c: str for c in INTERACTION_COLUMNS if c != "offset"})
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise CaptureFormatError(path, f"cannot read the interaction table ({exc})") from exc
    require_columns(path, table, INTERACTION_COLUMNS)
    return table.loc[:, list(INTERACTION_COLUMNS)]
