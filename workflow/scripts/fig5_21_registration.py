"""Rule fig5_21_registration: each subject's UTM and registered texture map (Fig. 5.21)."""

from fourdface.stages.figures_ch5 import fig5_21_registered_frames
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
table = fig5_21_registered_frames(
    snakemake.input.registered,
    snakemake.input.clean_qc,
    snakemake.input.mask,
    snakemake.output.png,
    snakemake.output.csv,
)
log.info("registration figure:\n%s", table.to_string(index=False))
