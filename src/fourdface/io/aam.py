"""An AAM (:class:`fourdface.model.aam.AAM`) as one uncompressed ``.npz`` file
(``format = "fourdface-aam-1"``): the mean, modes, variances and total variance of the
shape, texture and combined PCAs, the combined weighting, the valid texels, the
intensity normalisation, the mask's topology and uv layout, the energy kept and the
Procrustes reference shape."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fourdface.errors import CaptureFormatError
from fourdface.model.aam import AAM
from fourdface.model.pca import PCA

AAM_FORMAT = "fourdface-aam-1"
"""The ``format`` entry of the files :func:`write_aam` writes."""

_PCAS = ("shape", "texture", "combined")


def write_aam(path: str | Path, model: AAM) -> Path:
    """Write ``model`` to an ``.npz`` file (uncompressed float32 arrays); returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for name in _PCAS:
        pca = getattr(model, name)
        arrays.update(
            {
                f"{name}_mean": pca.mean,
                f"{name}_modes": pca.modes,
                f"{name}_variances": pca.variances,
                f"{name}_total_variance": np.float64(pca.total_variance),
            }
        )
    with path.open("wb") as handle:
        np.savez(
            handle,
            format=np.array(AAM_FORMAT),
            weight=np.float64(model.weight),
            valid=model.valid,
            alpha=np.float64(model.alpha),
            beta=np.float64(model.beta),
            faces=model.faces,
            uv=model.uv,
            energy=np.float64(model.energy),
            reference=model.reference,
            **arrays,
        )
    return path


def read_aam(path: str | Path) -> AAM:
    """Read a model written by :func:`write_aam`.

    Raises
    ------
    CaptureFormatError
        The file is no such model.
    """
    path = Path(path)
    try:
        with np.load(path) as d:
            if str(d["format"]) != AAM_FORMAT:
                raise CaptureFormatError(path, f"unknown AAM format {d['format']}")
            pcas = {
                name: PCA(
                    d[f"{name}_mean"],
                    d[f"{name}_modes"],
                    d[f"{name}_variances"],
                    float(d[f"{name}_total_variance"]),
                )
                for name in _PCAS
            }
            return AAM(
                **pcas,
                weight=float(d["weight"]),
                valid=d["valid"].astype(bool),
                alpha=float(d["alpha"]),
                beta=float(d["beta"]),
                faces=d["faces"].astype(np.int64),
                uv=d["uv"].astype(np.float64),
                energy=float(d["energy"]),
                reference=d["reference"].astype(np.float64),
            )
    except (OSError, ValueError, KeyError) as exc:
        raise CaptureFormatError(path, f"not an AAM file written by write_aam ({exc})") from exc
