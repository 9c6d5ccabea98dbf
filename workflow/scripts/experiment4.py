"""Rule experiment4: predicted vs original sequences, curve measures and Figs 7.11-7.14."""

from fourdface.experiments.run import run_experiment4
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
run_experiment4(
    i.psych_smiles,
    i.convo_smiles,
    i.interactions,
    i.psych_bvectors,
    i.convo_bvectors,
    snakemake.params.exp4,
    snakemake.params.exp3["imputation"],
    o.similarity,
    o.curves_csv,
    o.curves_png,
)
