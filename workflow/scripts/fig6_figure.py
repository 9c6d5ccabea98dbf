"""Rules fig6_*: the entry point of fourdface.stages.figures_ch6 named as the rule, called
with the rule's named inputs, outputs and params as keyword arguments (thesis ch. 6)."""

from fourdface.stages import figures_ch6
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
arguments = {
    **dict(snakemake.input.items()),
    **dict(snakemake.output.items()),
    **dict(snakemake.params.items()),
}
table = getattr(figures_ch6, snakemake.rule)(**arguments)
log.info("%s:\n%s", snakemake.rule, table.to_string(index=False, max_rows=40))
