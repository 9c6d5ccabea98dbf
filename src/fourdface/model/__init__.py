"""Statistical models of registered sequences (thesis ch. 6): the 3D AAM, sequence curves
and their manipulation."""

from fourdface.model.aam import AAM, ArrayFrames, RegisteredFrames, read_bvectors, write_bvectors

__all__ = ["AAM", "ArrayFrames", "RegisteredFrames", "read_bvectors", "write_bvectors"]
