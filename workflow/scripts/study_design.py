"""Rule study_design: groups and shuffled trial orders of the perceptual studies (7.4)."""

from fourdface.stages.experiments import study_design
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
study_design(
    i.psych_smiles,
    i.convo_smiles,
    i.interactions,
    snakemake.params.exp2,
    snakemake.params.seed,
    snakemake.output[0],
)
