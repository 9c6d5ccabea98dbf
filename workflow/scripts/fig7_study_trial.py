"""Rules fig7_2, fig7_8, fig7_15, fig7_16: a trial of the web study as a rater sees it."""

from fourdface.stages.figures_ch7 import fig7_study_trial
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
p, o = snakemake.params, snakemake.output
table = fig7_study_trial(
    snakemake.input.design,
    p.videos,
    p.dataset,
    p.experiment,
    o.png,
    o.csv,
    stimulus=p.stimulus,
    level=p.level,
)
log.info("frame %d of %s", table["frame"].iloc[0], table["video"].iloc[0])
