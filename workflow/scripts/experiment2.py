"""Rule experiment2: amplitude-modified smiles, measured against the model and original."""

from fourdface.stages.experiments import experiment2
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
experiment2(
    i.psych_smiles,
    i.convo_smiles,
    i.interactions,
    i.psych_bvectors,
    i.convo_bvectors,
    snakemake.params.exp2,
    o.measures,
    o.summary,
)
