"""A thesis figure's files: the PNG and, beside it, the data it shows as a CSV table."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure


def save_figure(
    fig: Figure, png: str | Path, table: pd.DataFrame, csv: str | Path, *, dpi: int = 110
) -> pd.DataFrame:
    """Write a figure as PNG and the data it shows as CSV beside it (folders made).

    Returns
    -------
    pandas.DataFrame
        ``table``, as written.
    """
    for path in (png, csv):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=dpi)
    table.to_csv(csv, index=False)
    return table
