"""Table 7.1: the experiment sequences' counts and lengths."""

from __future__ import annotations

import numpy as np
import pandas as pd

TABLE7_1_COLUMNS: tuple[str, ...] = (
    "group",
    "n_sequences",
    "n_frames",
    "mean_s",
    "sd_s",
    "min_s",
    "max_s",
)


def _row(group: str, lengths: np.ndarray, fps: float) -> dict:
    seconds = lengths / fps
    return {
        "group": group,
        "n_sequences": int(lengths.size),
        "n_frames": int(lengths.sum()),
        "mean_s": float(seconds.mean()) if lengths.size else np.nan,
        "sd_s": float(seconds.std(ddof=1)) if lengths.size > 1 else np.nan,
        "min_s": float(seconds.min()) if lengths.size else np.nan,
        "max_s": float(seconds.max()) if lengths.size else np.nan,
    }


def table7_1(psych: pd.DataFrame | None, convo: pd.DataFrame | None, fps: float) -> pd.DataFrame:
    """Counts and lengths of the frontchannel, backchannel and D/ND smile sequences.

    Parameters
    ----------
    psych
        The psych smiles used (validated, by default); ``None`` for a data root without
        posed smiles.
    convo
        The FC and BC smiles that form interactions; ``None`` for a data root without
        annotated conversations.
    fps
        Capture rate, frames per second.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`TABLE7_1_COLUMNS`; rows ``frontchannel``, ``backchannel``,
        ``D/ND`` (the thesis's order), those of an absent data set left out. The standard
        deviation is the sample one.
    """
    lengths = {}
    if convo is not None:
        lengths["frontchannel"] = convo.loc[convo["role"] == "FC"]
        lengths["backchannel"] = convo.loc[convo["role"] == "BC"]
    if psych is not None:
        lengths["D/ND"] = psych
    rows = [
        _row(group, (t["stop"] - t["start"]).to_numpy(np.int64), fps)
        for group, t in lengths.items()
    ]
    return pd.DataFrame(rows, columns=list(TABLE7_1_COLUMNS))
