"""Rules fig4_* of figures_ch4.smk: the thesis figure that ``params.figure`` names, drawn
by its entry point in :mod:`fourdface.stages.figures_ch4` from the rule's named inputs,
params and outputs (those the function takes)."""

import inspect

from fourdface.stages import figures_ch4
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
draw = figures_ch4.entry_point(snakemake.params.figure)
named = {
    **dict(snakemake.input.items()),
    **dict(snakemake.params.items()),
    **dict(snakemake.output.items()),
}
table = draw(**{k: v for k, v in named.items() if k in inspect.signature(draw).parameters})
log.info("%s: %d rows\n%s", snakemake.params.figure, len(table), table.head(12).to_string())
