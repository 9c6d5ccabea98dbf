"""Rule synth_conversation: the two ELAN files of one synthetic conversation."""

from fourdface.stages.synth import synth_conversation
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
synth_conversation(
    snakemake.params.synth, snakemake.params.conv, snakemake.output.c1, snakemake.output.c2
)
