"""Experiment 2 (7.5), measured without observers: amplitude-modified smiles.

Each smile's first ``n_pcs`` b-vector curves are fitted by a polynomial of ``degree``
without normalisation (7.5: degree 14, 3 PCs) and scaled to each amplitude level, start
aligned (:func:`fourdface.model.manipulate.scale_amplitude`). Two measures per smile and
level replace what observers judged:

- how far the synthesised frames fall outside the model's training distribution: each
  frame's Mahalanobis radius over the modelled PCs (b-vectors divided by the PC's standard
  deviation over the training frames), the share of frames beyond the 99th percentile of
  the training frames' radius, and the largest radius relative to it;
- how far they deviate from the original: the RMS difference between the modified and the
  unmodified (100 %) curves, in PC standard deviations.

The thesis builds one AAM per sequence for the stimuli; the measures here use the
b-vectors of the all-sequence AAM, whose training frames define the distribution. A smile
shorter than ``degree + 1`` frames is fitted with degree ``n_frames - 1`` (recorded in the
``degree`` column).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from fourdface.experiments.features import BVectors, smile_curves
from fourdface.model.curves import fit_polynomials
from fourdface.model.manipulate import scale_amplitude

AMPLITUDE_COLUMNS: tuple[str, ...] = (
    "dataset",
    "role",
    "smile",
    "subject",
    "level",
    "degree",
    "n_frames",
    "share_outside",
    "max_radius_ratio",
    "rms_from_original_sd",
)


def training_scale(bvectors: BVectors, n_pcs: int) -> tuple[np.ndarray, float]:
    """Per-PC standard deviations of all training frames and their radius' 99th percentile.

    Returns
    -------
    tuple
        ``(n_pcs,)`` standard deviations and the 99th percentile of the frames' radius
        ``|b / sd|``.
    """
    frames = np.vstack([b[:, :n_pcs] for _, b in bvectors.values()])
    sd = frames.std(axis=0)
    sd[sd == 0] = 1.0
    radius = np.linalg.norm(frames / sd, axis=1)
    return sd, float(np.percentile(radius, 99))


def amplitude_measures(
    smiles: pd.DataFrame,
    bvectors: BVectors,
    *,
    degree: int,
    n_pcs: int,
    amplitudes: list[float],
) -> pd.DataFrame:
    """The measures of every smile at every amplitude level.

    Parameters
    ----------
    smiles
        The smiles to modify (validated psych smiles, or backchannels of interactions).
    bvectors
        The all-sequence AAM's b-vectors (training frames and smiles).
    degree, n_pcs, amplitudes
        Config ``exp2``.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`AMPLITUDE_COLUMNS`, one row per smile and level.
    """
    sd, limit = training_scale(bvectors, n_pcs)
    rows = []
    for smile, B in zip(
        smiles.itertuples(index=False), smile_curves(smiles, bvectors), strict=True
    ):
        used = min(degree, B.shape[0] - 1)
        curves = fit_polynomials(B[:, :n_pcs], used, normalise=False)
        original = curves.evaluate()
        for level in amplitudes:
            modified = scale_amplitude(curves, level).evaluate()
            radius = np.linalg.norm(modified / sd, axis=1)
            rows.append(
                {
                    "dataset": smile.dataset,
                    "role": smile.role,
                    "smile": smile.smile,
                    "subject": smile.subject,
                    "level": level,
                    "degree": used,
                    "n_frames": B.shape[0],
                    "share_outside": float(np.mean(radius > limit)),
                    "max_radius_ratio": float(radius.max() / limit),
                    "rms_from_original_sd": float(
                        np.sqrt(np.mean(((modified - original) / sd) ** 2))
                    ),
                }
            )
    return pd.DataFrame(rows, columns=list(AMPLITUDE_COLUMNS))


def summarise_levels(measures: pd.DataFrame) -> pd.DataFrame:
    """Per data set and level: the mean of each measure over the smiles."""
    cols = ["share_outside", "max_radius_ratio", "rms_from_original_sd"]
    out = measures.groupby(["dataset", "level"])[cols].mean().reset_index()
    return out.assign(n_smiles=measures.groupby(["dataset", "level"]).size().to_numpy())
