"""Rule track_sequence: planned, built by issue #5."""

from fourdface.workflow import stage_not_built

stage_not_built(snakemake, "landmark tracking", issue=5)
