"""Rule table7_1: counts and lengths of the experiment sequences."""

from fourdface.stages.experiments import table7_1
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
table7_1(
    i.manifest,
    i.get("psych_smiles"),
    i.get("convo_smiles"),
    i.get("interactions"),
    snakemake.output[0],
)
