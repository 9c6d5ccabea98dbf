"""Rule track_sequence: the 28 landmarks through every frame of a sequence (thesis 5.5)."""

from fourdface.stages.track import track_cleaned_sequence
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
track_cleaned_sequence(
    snakemake.input.qc,
    snakemake.input.annotation,
    snakemake.output[0],
    snakemake.params.track,
    frame=snakemake.params.frame,
    dense=snakemake.params.dense,
)
