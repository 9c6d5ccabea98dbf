"""Rule register_chunk: planned, built by issue #6."""

from fourdface.workflow import stage_not_built

stage_not_built(snakemake, "dense registration", issue=6)
