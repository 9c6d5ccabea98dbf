"""Rule registration_eval: registration errors against the synthetic ground truth."""

from fourdface.stages.register_eval import registration_eval
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, p, o = snakemake.input, snakemake.params, snakemake.output
registration_eval(
    p.data_root,
    p.sequences,
    i.registered,
    i.clean_qc,
    i.truth,
    i.mask,
    p.reference,
    i.reference_qc,
    i.reference_truth,
    o.frames,
    o.summary,
)
