"""Landmarks for a new sequence (thesis 5.5.1-5.5.3, extended).

- :func:`initialise_landmarks` (:mod:`fourdface.landmarks.init`): place the 28 landmarks of
  the scheme on a frame automatically, from one annotated reference frame of any subject
  (or, while nothing is annotated, :func:`template_reference`, a synthetic face).
- :func:`fourdface.stages.track.initialise_sequence`: the same for a workflow
  sequence, with the QC record saying it was automatic.
- :mod:`fourdface.landmarks.server`: the browser landmarking tool behind
  ``fourdface annotate DATA_ROOT`` (a local page on 127.0.0.1): its HTTP server, over
  :mod:`fourdface.landmarks.session` (the data root, frames and annotation files) and
  :mod:`fourdface.landmarks.view` (a frame on the GPU: views, images, picked points).
"""

from fourdface.landmarks.init import (
    InitDiagnostics,
    LandmarkInitError,
    initialise_landmarks,
    landmark_errors_pct_iod,
    template_reference,
)

__all__ = [
    "InitDiagnostics",
    "LandmarkInitError",
    "initialise_landmarks",
    "landmark_errors_pct_iod",
    "template_reference",
]
