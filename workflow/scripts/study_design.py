"""Rule study_design: groups and shuffled trial orders of the perceptual studies (7.4)."""

from fourdface.experiments.params import Exp2Params
from fourdface.stages.experiments import study_design
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
study_design(
    i.psych_smiles,
    i.convo_smiles,
    i.interactions,
    Exp2Params.from_mapping(snakemake.params.exp2),
    snakemake.params.seed,
    snakemake.output[0],
)
