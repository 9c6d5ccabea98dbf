"""Rule thesis_figure: the thesis figure ``{figure}`` (its entry point ``params.figure``,
fourdface.figure_table), drawn by :func:`fourdface.stages.figures.draw_figure` from the
rule's named inputs, the figure's params (``params.named``) and the outputs."""

from fourdface.stages.figures import draw_figure
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
figure = snakemake.params.figure
named = {
    **dict(snakemake.input.items()),
    **snakemake.params.named,
    **dict(snakemake.output.items()),
}
table = draw_figure(figure, named)
log.info("%s: %d rows\n%s", figure, len(table), table.head(12).to_string())
