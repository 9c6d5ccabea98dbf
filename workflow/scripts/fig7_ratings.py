"""Rules fig7_3_7_psych_ratings and fig7_9_convo_ratings: experiment 2's ratings figures."""

from fourdface.stages.figures_ch7 import fig7_ratings
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
o = snakemake.output
outputs = {
    key: (o[f"{name}_png"], o[f"{name}_csv"]) for key, name in snakemake.params.figures.items()
}
written = fig7_ratings(snakemake.input.ratings, snakemake.params.dataset, outputs)
log.info("figures: %s", ", ".join(written))
