"""Mesh cleaning of raw captures: kept/duplicate structures, repairs, holes (thesis 4.2-4.4)."""

from fourdface.mesh.clean import CleanedFrame, CleaningError, clean_frame
from fourdface.mesh.structures import KeptDuplicateStructures
from fourdface.mesh.topology import MeshCounts, count_topology

__all__ = [
    "CleanedFrame",
    "CleaningError",
    "KeptDuplicateStructures",
    "MeshCounts",
    "clean_frame",
    "count_topology",
]
