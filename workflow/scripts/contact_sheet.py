"""Rule contact_sheet: every thesis figure at thumbnail size with its number."""

from fourdface.stages.figures import contact_sheet
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
table = contact_sheet(list(snakemake.input), snakemake.output.png, snakemake.output.csv)
log.info("%d figures: %s", len(table), ", ".join(table["figure"]))
