"""Rule smile_table: one data set's smiles from psych/labels.csv or the ELAN files."""

from fourdface.stages.experiments import smile_table
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
smile_table(
    snakemake.params.dataset,
    snakemake.input.manifest,
    list(snakemake.input.annotations),
    snakemake.output[0],
    validated_only=snakemake.params.interactions.validated_only,
)
