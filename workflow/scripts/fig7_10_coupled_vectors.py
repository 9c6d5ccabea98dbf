"""Rule fig7_10_coupled_vectors: the coupled model's feature vectors with one block removed."""

from fourdface.stages.figures_ch7 import fig7_10_coupled_vectors
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
table = fig7_10_coupled_vectors(
    i.convo_smiles, i.interactions, i.convo_bvectors, snakemake.params.exp3, o.png, o.csv
)
log.info("%d columns of %d rows", table["column"].nunique(), table["row"].nunique())
