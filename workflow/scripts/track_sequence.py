"""Rule track_sequence: the 28 landmarks through every frame of a sequence (thesis 5.5)."""

from pathlib import Path

from fourdface.register.dense import DenseParams
from fourdface.track.sequence import track_cleaned_sequence
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
track_cleaned_sequence(
    Path(snakemake.input.qc).parent,
    snakemake.input.annotation,
    snakemake.output[0],
    snakemake.params.track,
    frame=snakemake.params.frame,
    dense=DenseParams.from_config(snakemake.params.dense),
)
