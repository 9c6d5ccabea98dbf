"""Rule track_flow: the 2D optical-flow baseline's track of a sequence (thesis 5.5)."""

from fourdface.stages.track import track_flow
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
track_flow(snakemake.input.qc, snakemake.input.annotation, snakemake.output[0])
