"""``psych/labels.csv``: one row per psych capture, the smile type the subject was asked
for and the FACS coder's verdict (thesis 3.4)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from fourdface.io.tables import boolean_column, read_text_table, require_columns, write_table

LABEL_COLUMNS: tuple[str, ...] = (
    "subject",
    "sequence",
    "smile_type",
    "duchenne",
    "open_mouth",
    "validated",
    "n_frames",
    "fps",
)
"""Columns of ``psych/labels.csv``, in file order (the synthetic set's and the stub's)."""

SMILE_LABEL_COLUMNS: tuple[str, ...] = ("subject", "sequence", "duchenne", "validated")
"""The columns the smile table is built from (:func:`read_labels` needs these only)."""


def read_labels(path: str | Path) -> pd.DataFrame:
    """Read a labels table for the smile table.

    Returns
    -------
    pandas.DataFrame
        Every column as text, but ``duchenne`` and ``validated`` as booleans.

    Raises
    ------
    CaptureFormatError
        The file cannot be read, lacks one of :data:`SMILE_LABEL_COLUMNS`, or has a
        ``duchenne``/``validated`` value that is no True/False word.
    """
    table = read_text_table(path, "the labels table")
    require_columns(path, table, SMILE_LABEL_COLUMNS)
    duchenne = boolean_column(path, "duchenne", table["duchenne"])
    validated = boolean_column(path, "validated", table["validated"])
    return table.assign(duchenne=duchenne, validated=validated)


def write_labels(path: str | Path, table: pd.DataFrame) -> Path:
    """Write a labels table (columns :data:`LABEL_COLUMNS`); returns ``path``."""
    return write_table(path, table.loc[:, list(LABEL_COLUMNS)])
