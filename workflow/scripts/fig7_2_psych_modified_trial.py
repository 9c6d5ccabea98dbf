"""Rule fig7_2_psych_modified_trial: an amplitude-modified smile as a rater sees it."""

import pandas as pd

from fourdface.stages.figures_ch7 import fig7_trial_page, trial_heading
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
stimulus = snakemake.params.stimulus
table = fig7_trial_page(
    [i.video],
    [stimulus],
    2,
    trial_heading(pd.read_csv(i.design), stimulus),
    "Watch the video, then rate the smile.",
    o.png,
    o.csv,
)
log.info("frame %d of %s", table["frame"].iloc[0], i.video)
