"""A thesis figure's files: the PNG and, beside it, the data it shows as a CSV table (or
the PNG alone, where its tables are written apart)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from fourdface.io.tables import write_table


def save_png(fig: Figure, png: str | Path, *, dpi: int = 110) -> Path:
    """Write a figure as PNG (its folder made); returns ``png``."""
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=dpi)
    return Path(png)


def save_figure(
    fig: Figure, png: str | Path, table: pd.DataFrame, csv: str | Path, *, dpi: int = 110
) -> pd.DataFrame:
    """Write a figure as PNG and the data it shows as CSV beside it (folders made).

    Returns
    -------
    pandas.DataFrame
        ``table``, as written.
    """
    save_png(fig, png, dpi=dpi)
    write_table(csv, table)
    return table
