"""Rule clean_chunk: planned, built by issue #4."""

from fourdface.workflow import stage_not_built

stage_not_built(snakemake, "mesh cleaning and the unified texture map", issue=4)
