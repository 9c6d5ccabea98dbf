"""Rule subject_annotations: a subject's annotations averaged through the dense maps."""

from fourdface.stages.register import subject_annotations
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, p = snakemake.input, snakemake.params
subject_annotations(
    i.qc,
    i.annotations,
    p.sequences,
    snakemake.output[0],
    dense=p.dense,
)
