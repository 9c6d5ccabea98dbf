"""Experiment 1's confusion table (``results/experiment1/exp1_confusion.csv``): per data
set and test subject, how many smiles of each actual class were predicted as each class
(columns :data:`~fourdface.experiments.exp1.CONFUSION_COLUMNS`); experiment 3 reads it
back for Table 7.16."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from fourdface.errors import CaptureFormatError
from fourdface.experiments.exp1 import CONFUSION_COLUMNS
from fourdface.io.tables import require_columns, write_table


def write_confusion(path: str | Path, counts: pd.DataFrame) -> Path:
    """Write experiment 1's confusion counts (:data:`~fourdface.experiments.exp1.
    CONFUSION_COLUMNS`); returns ``path``."""
    return write_table(path, counts)


def read_confusion(path: str | Path) -> pd.DataFrame:
    """Experiment 1's confusion counts.

    Raises
    ------
    CaptureFormatError
        The file cannot be read or lacks one of
        :data:`~fourdface.experiments.exp1.CONFUSION_COLUMNS`.
    """
    path = Path(path)
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise CaptureFormatError(
            path, f"cannot read experiment 1's confusion table ({exc})"
        ) from exc
    require_columns(path, table, CONFUSION_COLUMNS)
    return table
