"""Rule track_eval: tracking error against the synthetic ground truth (thesis 5.7.1)."""

from fourdface.stages.track import track_eval
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
p = snakemake.params
track_eval(
    p.sequences,
    snakemake.input.tracks,
    snakemake.input.truth,
    p.annotated,
    p.psych,
    p.fps,
    snakemake.output.errors,
    snakemake.output.summary,
)
