"""Rule figure_script, Fig. 3.12: atlas and apex renders of a synthetic subject's smiles."""

from fourdface.stages.figures import fig3_12_synthetic_smiles
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
p = snakemake.params.named
table = fig3_12_synthetic_smiles(
    p["data_root"], p["subject"], snakemake.output.png, snakemake.output.csv
)
log.info("figure of %s", ", ".join(table["sequence"]))
