"""Automatic initialisation of a sequence's annotated frame, as the workflow runs it.

A sequence without an annotated frame (or every sequence, with
``track.initialisation: auto``) gets its 28 landmarks from
:func:`fourdface.landmarks.initialise_landmarks` on the cleaned frame that would have been
annotated, from a reference: an annotated cleaned frame of the data root, or, where none
is annotated, the synthetic template face (:func:`template_reference`). The landmark file
has the layout of a person's annotation (``frame, landmark, x, y, z``) so tracking reads
either; beside it, a one-row QC record says it was placed automatically and how well the
fit went.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.io.landmarks import LANDMARK_NAMES
from fourdface.io.obj import read_obj
from fourdface.landmarks.init import initialise_landmarks, template_reference
from fourdface.track.sequence import cleaned_frame_paths, read_annotation

log = logging.getLogger(__name__)


def initialise_sequence(
    clean_dir: str | Path,
    frame: int,
    output: str | Path,
    record: str | Path,
    *,
    reference_clean_dir: str | Path | None = None,
    reference_annotation: str | Path | None = None,
) -> np.ndarray:
    """Place the landmarks of ``frame`` of a cleaned sequence automatically.

    Parameters
    ----------
    clean_dir
        The sequence's clean-stage folder (chunks + ``qc.csv``).
    frame
        The frame to annotate (a failed frame uses its replacement, 4.7).
    output, record
        The landmark file to write (one frame, with its index) and the QC record (CSV).
    reference_clean_dir, reference_annotation
        An annotated sequence to take the reference from (its annotated cleaned frame
        and landmarks); both None for the template face.

    Returns
    -------
    numpy.ndarray
        ``(28, 3)`` landmarks on the frame's surface, mm.
    """
    target = read_obj(cleaned_frame_paths(clean_dir)[frame], load_texture=False)
    if reference_annotation is None:
        ref_v, ref_f, ref_lm = template_reference()
        source = "template face"
    else:
        ref_frame, ref_lm = read_annotation(reference_annotation)
        ref = read_obj(cleaned_frame_paths(reference_clean_dir)[ref_frame], load_texture=False)
        ref_v, ref_f = ref.vertices, ref.faces
        source = f"{reference_annotation} (frame {ref_frame})"
    points, diagnostics = initialise_landmarks(ref_v, ref_f, ref_lm, target.vertices, target.faces)
    table = pd.DataFrame(points, columns=["x", "y", "z"])
    table.insert(0, "landmark", LANDMARK_NAMES)
    table.insert(0, "frame", frame)
    table.to_csv(output, index=False)
    qc = {"frame": frame, **diagnostics.to_record(), "init_reference": source}
    pd.DataFrame([qc]).to_csv(record, index=False)
    log.info("%s: frame %d landmarks placed automatically from %s", clean_dir, frame, source)
    return points
