"""Statistical models of registered sequences (thesis ch. 6): the 3D AAM, sequence curves
and their manipulation."""

from fourdface.model.aam import AAM, ArrayFrames
from fourdface.model.pca import PCA, streamed_pca

__all__ = ["AAM", "PCA", "ArrayFrames", "streamed_pca"]
