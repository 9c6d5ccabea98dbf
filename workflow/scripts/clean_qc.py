"""Rule clean_qc: a sequence's QC table, with the failed-frame replacements of 4.7."""

from fourdface.preprocess import sequence_qc
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
qc = sequence_qc(snakemake.input)
qc.to_csv(snakemake.output[0], index=False)
log.info("%d frames, %d failed and replaced", len(qc), int(qc["replaced"].sum()))
