"""Rule import_annotation: a data root's annotation, checked and in mm (issue #33)."""

from fourdface.stages.track import import_annotation
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
import_annotation(
    snakemake.input[0],
    snakemake.params.frame,
    snakemake.output[0],
    mm_per_unit=snakemake.params.mm_per_unit,
)
