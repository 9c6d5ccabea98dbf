"""Rule study_trial (Figs. 7.2, 7.8, 7.15, 7.16): a trial of the web study as a rater
sees it."""

from fourdface.stages.figures_ch7 import fig7_study_trial
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
p, o = snakemake.params.trial, snakemake.output
table = fig7_study_trial(
    snakemake.input.design,
    p["videos"],
    p["dataset"],
    p["experiment"],
    o.png,
    o.csv,
    stimulus=p["stimulus"],
    level=p["level"],
)
log.info("frame %d of %s", table["frame"].iloc[0], table["video"].iloc[0])
