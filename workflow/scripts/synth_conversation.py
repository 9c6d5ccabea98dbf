"""Rule synth_conversation: the two ELAN files of one synthetic conversation."""

from fourdface.synth.annotate import write_conversation_eafs
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
write_conversation_eafs(
    snakemake.params.synth, snakemake.wildcards.conv, snakemake.output.c1, snakemake.output.c2
)
log.info("wrote %s and %s", snakemake.output.c1, snakemake.output.c2)
