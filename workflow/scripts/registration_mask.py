"""Rule registration_mask: cut, flatten and annotate the registration mask (thesis 5.6.1)."""

from fourdface.stages.register import registration_mask
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
registration_mask(
    i.qc,
    i.annotation,
    o.mask,
    o.landmarks,
    snakemake.params.register,
    truth=i.get("truth"),
    subject_annotations=i.get("subject_annotations"),
    sequence=snakemake.params.sequence,
    mm_per_unit=snakemake.params.mm_per_unit,
)
