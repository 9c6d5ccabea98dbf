"""Rules synth_psych_sequence and synth_convo_side: one synthetic sequence's raw frames,
annotated frame and ground truth."""

from fourdface.synth.generate import generate_sequence
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
wc = snakemake.wildcards
if "sequence" in wc.keys():
    dataset, sequence = "psych", wc.sequence
else:
    dataset, sequence = "convo", f"{wc.conv}_{wc.side}"
generate_sequence(
    snakemake.params.synth,
    dataset,
    sequence,
    snakemake.output.frames,
    snakemake.output.annotation,
    snakemake.output.truth,
)
