"""From b-vectors to one feature vector per smile (6.4, 7.3).

A smile's ``B`` (Eq. 6.3, frames as rows here) is the b-vector rows of frames
``start..stop`` of its sequence; its feature vector is
:func:`fourdface.model.curves.polynomial_features` of the first ``n_pcs`` columns.
Every function that makes features takes the featuriser as an argument (default: that
function), so the experiments can be tested on any stand-in of the same signature.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError
from fourdface.model.curves import polynomial_features

Featuriser = Callable[..., npt.NDArray[np.float64]]
"""``f(B (n_frames, n_pcs), degree, *, use_mu, use_frames) -> (n_features,)``."""

BVectors = Mapping[tuple[str, str], tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]]
"""``(dataset, sequence) -> (frames (n,), B (n, k))``, frames ascending."""


def default_featuriser() -> Featuriser:
    """:func:`fourdface.model.curves.polynomial_features`."""
    return polynomial_features


def smile_curves(smiles: pd.DataFrame, bvectors: BVectors, *, source: str = "b-vectors") -> list:
    """Each smile's ``B``: the b-vector rows of frames ``start <= frame < stop``.

    Parameters
    ----------
    smiles
        Smile table rows.
    bvectors
        :func:`fourdface.io.bvectors.read_bvectors` output.
    source
        Names the b-vector file in errors.

    Returns
    -------
    list of numpy.ndarray
        One ``(n_frames, k)`` array per smile, in table order.

    Raises
    ------
    CaptureFormatError
        If a smile's sequence has no b-vectors, or none in the smile's frame range.
    """
    curves = []
    for row in smiles.itertuples(index=False):
        key = (row.dataset, row.sequence)
        if key not in bvectors:
            raise CaptureFormatError(
                source, f"no b-vectors of sequence {row.dataset}/{row.sequence}"
            )
        frames, values = bvectors[key]
        keep = (frames >= row.start) & (frames < row.stop)
        if keep.sum() < 2:
            raise CaptureFormatError(
                source,
                f"smile {row.smile}: fewer than 2 b-vector frames in [{row.start}, {row.stop})",
            )
        curves.append(values[keep])
    return curves


def feature_matrix(
    curves: list[npt.NDArray[np.float64]],
    degree: int,
    n_pcs: int,
    *,
    use_mu: bool = True,
    use_frames: bool = True,
    featuriser: Featuriser | None = None,
) -> npt.NDArray[np.float64]:
    """Stack the feature vectors of the smiles' first ``n_pcs`` PCs.

    Returns
    -------
    numpy.ndarray
        ``(n_smiles, n_features)``.

    Raises
    ------
    ValueError
        If a curve has fewer than ``n_pcs`` PCs.
    """
    featuriser = featuriser or default_featuriser()
    rows = []
    for B in curves:
        if B.shape[1] < n_pcs:
            raise ValueError(f"a smile's b-vectors have {B.shape[1]} PCs, {n_pcs} requested")
        rows.append(featuriser(B[:, :n_pcs], degree, use_mu=use_mu, use_frames=use_frames))
    return np.vstack(rows).astype(np.float64)
