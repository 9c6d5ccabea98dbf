"""Landmark tracking with local neighbourhood descriptors (thesis 5.5) on
:class:`fourdface.mesh.frame.FrameSurface` frames."""

from fourdface.track.descriptor import DescriptorParams
from fourdface.track.search import LandmarkTracker, SearchParams, SearchResult

__all__ = ["DescriptorParams", "LandmarkTracker", "SearchParams", "SearchResult"]
