"""Rule experiment3: classify coupled-model predictions with an SVM trained on originals."""

from fourdface.stages.experiments import experiment3
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
experiment3(
    i.convo_smiles,
    i.interactions,
    i.convo_bvectors,
    i.exp1_confusion,
    snakemake.params.exp3,
    snakemake.params.exp1,
    snakemake.output[0],
)
