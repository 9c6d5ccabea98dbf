"""Synthetic 4D capture data set: the embedded default, with ground truth."""

from fourdface.synth.plan import SMILE_TYPES, plan_manifest

__all__ = ["SMILE_TYPES", "plan_manifest"]
