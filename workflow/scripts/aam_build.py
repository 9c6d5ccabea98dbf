"""Rule aam_build: planned, built by issue #7."""

from fourdface.workflow import stage_not_built

stage_not_built(snakemake, "the 3D AAM", issue=7)
