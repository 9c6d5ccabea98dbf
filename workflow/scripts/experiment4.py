"""Rule experiment4: predicted vs original sequences, curve measures and Figs 7.11-7.14."""

from fourdface.stages.experiments import experiment4
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, o, p = snakemake.input, snakemake.output, snakemake.params
experiment4(
    i.psych_smiles,
    i.convo_smiles,
    i.interactions,
    i.psych_bvectors,
    i.convo_bvectors,
    p.exp4,
    o.similarity,
    o.curves_csv,
    o.curves_png,
)
