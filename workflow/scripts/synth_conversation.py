"""Rule synth_conversation: planned, built by issue #3."""

from fourdface.workflow import stage_not_built

stage_not_built(snakemake, "synthetic data generation", issue=3)
