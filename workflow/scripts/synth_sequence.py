"""Rules synth_psych_sequence and synth_convo_side: one synthetic sequence's raw frames,
annotated frame and ground truth."""

from fourdface.stages.synth import synth_sequence
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
synth_sequence(
    snakemake.params.synth,
    snakemake.params.dataset,
    snakemake.params.sequence,
    snakemake.output.frames,
    snakemake.output.annotation,
    snakemake.output.truth,
)
