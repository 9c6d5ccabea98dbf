"""Rule initialise_landmarks: place a sequence's 28 landmarks automatically (issue #10)."""

from fourdface.stages.track import initialise_sequence
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
initialise_sequence(
    snakemake.input.qc,
    snakemake.params.frame,
    snakemake.output.landmarks,
    snakemake.output.record,
    reference_clean=snakemake.input.get("reference_qc"),
    reference_annotation=snakemake.input.get("reference_annotation"),
)
