"""Rule clean_qc: a sequence's QC table, with the failed-frame replacements of 4.7."""

from fourdface.stages.clean import clean_qc
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
clean_qc(snakemake.input, snakemake.output[0])
