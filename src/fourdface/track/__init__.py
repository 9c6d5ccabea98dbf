"""Landmark tracking with local neighbourhood descriptors (thesis 5.5)."""

from fourdface.track.descriptor import (
    DescriptorParams,
    SurfacePoint,
    TrackFrame,
)
from fourdface.track.search import LandmarkTracker, SearchParams, SearchResult

__all__ = [
    "DescriptorParams",
    "LandmarkTracker",
    "SearchParams",
    "SearchResult",
    "SurfacePoint",
    "TrackFrame",
]
