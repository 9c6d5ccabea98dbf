"""Experiment 4 (7.8): predicted vs original sequences, measured without observers.

Psych (7.8.1): a one-sided model, one column per validated smile (degree 6, 3 PCs); each
smile's coefficients are imputed PC by PC from the other smiles (k = 15). Convo (7.8.2):
the coupled model of the interactions (degree 7, 3 PCs); each backchannel is predicted
from its frontchannel. The thesis asks people how similar the synthesised predicted
sequence looks to the original; here each predicted curve is compared with the original
curve (the fitted polynomial of the original sequence, in b-vector units, with the
original's frame count and normalisation, which are not imputed, 7.6): the RMS difference
(b-vector units, and in the original's standard deviations) and the Pearson correlation,
per PC. The data behind Figures 7.11-7.14 (b-vectors, original and predicted curves of one
FC and one BC smile) comes with it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from fourdface.experiments.exp3 import CoupledModel
from fourdface.experiments.features import BVectors, smile_curves
from fourdface.model.coupled import predict_side
from fourdface.model.curves import unfeature

SIMILARITY_COLUMNS: tuple[str, ...] = (
    "dataset",
    "role",
    "smile",
    "sequence",
    "subject",
    "pc",
    "n_frames",
    "curve_rms",
    "curve_rms_sd",
    "curve_correlation",
)
CURVE_COLUMNS: tuple[str, ...] = (
    "dataset",
    "role",
    "smile",
    "pc",
    "frame",
    "b",
    "original",
    "predicted",
)


def _curves(features: np.ndarray, degree: int) -> np.ndarray:
    return unfeature(features, degree, use_mu=True, use_frames=True)


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    if a.std() == 0 or b.std() == 0:
        return float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def predicted_vs_original(
    model: CoupledModel,
    side: str,
    smiles: pd.DataFrame,
    *,
    k: int = 15,
    imputation: str = "pc_by_pc",
    dataset: str = "convo",
) -> tuple[pd.DataFrame, np.ndarray]:
    """Predict one side of every column and compare its curves with the originals.

    Parameters
    ----------
    model
        Coupled (convo) or one-sided (psych) model.
    side
        ``"BC"`` or ``"FC"`` for a coupled model; ``"psych"`` for a one-sided one.
    smiles
        The smile table (for sequence and subject of each column).
    k, imputation
        Of the kNN imputation.
    dataset
        Written into the rows.

    Returns
    -------
    tuple
        The similarity table (:data:`SIMILARITY_COLUMNS`, one row per column and PC) and
        the ``(n_columns, side_length)`` predicted feature vectors.
    """
    layout_side = "FC" if side == "psych" else side
    original = model.side(layout_side)
    predicted = predict_side(
        model.vectors, model.layout, layout_side, k=k, imputation=imputation, related=model.related
    )
    if side == "psych":
        ids = model.pairs["smile"].tolist()
    else:
        ids = model.pairs["fc_smile" if side == "FC" else "bc_smile"].tolist()
    by_id = smiles.set_index("smile")
    rows = []
    sigma_index = model.layout.n_coefficients + 2  # [c.., frames, mu, sigma, shift]
    for i, smile in enumerate(ids):
        a = _curves(original[i], model.degree)
        b = _curves(predicted[i], model.degree)
        for p in range(model.layout.n_pcs):
            sigma = original[i, p * model.layout.pc_length + sigma_index]
            rms = float(np.sqrt(np.mean((a[:, p] - b[:, p]) ** 2)))
            rows.append(
                {
                    "dataset": dataset,
                    "role": side,
                    "smile": smile,
                    "sequence": by_id.loc[smile, "sequence"],
                    "subject": by_id.loc[smile, "subject"],
                    "pc": p + 1,
                    "n_frames": a.shape[0],
                    "curve_rms": rms,
                    "curve_rms_sd": rms / sigma if sigma > 0 else np.nan,
                    "curve_correlation": _correlation(a[:, p], b[:, p]),
                }
            )
    return pd.DataFrame(rows, columns=list(SIMILARITY_COLUMNS)), predicted


def curve_figure_data(
    model: CoupledModel,
    side: str,
    predicted: np.ndarray,
    smiles: pd.DataFrame,
    bvectors: BVectors,
    column: int,
    *,
    dataset: str = "convo",
) -> pd.DataFrame:
    """Figures 7.11-7.14: one smile's b-vectors with its original and predicted curves.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`CURVE_COLUMNS`, one row per frame and PC (``frame`` counts from the
        smile's start).
    """
    layout_side = "FC" if side == "psych" else side
    key = "smile" if side == "psych" else ("fc_smile" if side == "FC" else "bc_smile")
    smile = model.pairs[key].iloc[column]
    row = smiles[smiles["smile"] == smile]
    B = smile_curves(row, bvectors)[0]
    a = _curves(model.side(layout_side)[column], model.degree)
    b = _curves(predicted[column], model.degree)
    out = []
    for p in range(model.layout.n_pcs):
        for f in range(a.shape[0]):
            out.append([dataset, side, smile, p + 1, f, B[f, p], a[f, p], b[f, p]])
    return pd.DataFrame(out, columns=list(CURVE_COLUMNS))


def plot_curves(data: pd.DataFrame, pcs: tuple[int, ...] = (1, 3)) -> Figure:
    """Figures 7.11-7.14 as one figure: per smile (rows) and PC (columns), the b-vectors,
    the original curve and the predicted curve against the frame (``data``: rows of
    :func:`curve_figure_data`)."""
    smiles = list(dict.fromkeys(data["smile"]))
    fig = Figure(figsize=(5 * len(pcs), 3.2 * len(smiles)))
    axes = fig.subplots(len(smiles), len(pcs), squeeze=False)
    for r, smile in enumerate(smiles):
        for c, pc in enumerate(pcs):
            ax = axes[r, c]
            part = data[(data["smile"] == smile) & (data["pc"] == pc)]
            ax.plot(part["frame"], part["b"], ".", color="0.5", label="b-vectors")
            ax.plot(part["frame"], part["original"], "-", label="original curve")
            ax.plot(part["frame"], part["predicted"], "--", label="predicted curve")
            role = part["role"].iloc[0] if len(part) else ""
            ax.set_title(f"{role} {smile}, PC {pc}")
            ax.set_xlabel("frame")
            ax.set_ylabel("b-vector value")
    axes[0, 0].legend()
    fig.tight_layout()
    return fig
