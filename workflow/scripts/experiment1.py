"""Rule experiment1: nu-SVM leave-one-subject-out classification of smiles (7.3)."""

from fourdface.experiments.params import Exp1Params
from fourdface.stages.experiments import experiment1
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
experiment1(
    i.psych_smiles,
    i.convo_smiles,
    i.interactions,
    {"psych": list(i.psych_bvectors), "convo": list(i.convo_bvectors)},
    Exp1Params.from_mapping(snakemake.params.exp1),
    snakemake.output.classification,
    snakemake.output.confusion,
    n_jobs=snakemake.threads,
)
