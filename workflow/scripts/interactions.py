"""Rule interactions: frontchannel smile -> backchannel smile pairs within the window."""

from fourdface.stages.experiments import interactions
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
interactions(
    snakemake.input.manifest,
    snakemake.input.smiles,
    snakemake.output[0],
    window_s=snakemake.params.interactions.window_s,
)
