"""Rule ratings (Figs. 7.3-7.7, 7.9): one panel of experiment 2's ratings figures, of the
data set and panel ``params.panel`` names."""

from fourdface.stages.figures_ch7 import fig7_ratings
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
o, p = snakemake.output, snakemake.params.panel
written = fig7_ratings(snakemake.input.ratings, p["dataset"], {p["panel"]: (o.png, o.csv)})
log.info("figures: %s", ", ".join(written))
