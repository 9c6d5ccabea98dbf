"""Rule simulated_ratings: a SIMULATED ratings file of the studies (no study data)."""

from fourdface.stages.figures_ch7 import simulated_ratings
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
table = simulated_ratings(snakemake.input.design, snakemake.params.seed, snakemake.output[0])
log.info("%d SIMULATED ratings of %d participants", len(table), table["participant"].nunique())
