"""Rule fig7_1_registration_mask: the registration mask, textured, and its uv layout."""

from fourdface.stages.figures_ch7 import fig7_1_registration_mask
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
table = fig7_1_registration_mask(i.mask, i.qc, i.annotation, o.png, o.csv)
log.info("mask: %s", dict(zip(table["quantity"], table["value"], strict=True)))
