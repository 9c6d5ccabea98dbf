"""Rules fig4_* to fig6_* (figures_ch4.smk .. figures_ch6.smk): the thesis figure that
``params.figure`` names (the rule's own name where it names none), drawn by
:func:`fourdface.stages.figures.draw_figure` from the rule's named inputs, params and
outputs."""

from fourdface.stages.figures import draw_figure
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
figure = snakemake.params.get("figure", snakemake.rule)
named = {
    **dict(snakemake.input.items()),
    **dict(snakemake.params.items()),
    **dict(snakemake.output.items()),
}
table = draw_figure(figure, named)
log.info("%s: %d rows\n%s", figure, len(table), table.head(12).to_string())
