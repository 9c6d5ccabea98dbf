"""Rule experiment1: planned, built by issue #8."""

from fourdface.workflow import stage_not_built

stage_not_built(snakemake, "experiment 1", issue=8)
