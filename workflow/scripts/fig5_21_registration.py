"""Rule fig5_21_registration: cleaned and registered frames of every subject (Figs 5.18, 5.21)."""

from fourdface.register.figures import registration_figure
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
table = registration_figure(
    snakemake.input.registered,
    snakemake.input.clean_qc,
    snakemake.input.landmarks,
    snakemake.input.mask,
    snakemake.output.png,
    snakemake.output.csv,
)
log.info("registration figure:\n%s", table.to_string(index=False))
