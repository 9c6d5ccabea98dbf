"""Rule fig5_17_tracked_smile: tracked smile frames and error over time (thesis Fig. 5.17)."""

from fourdface.stages.figures_ch5 import fig5_17_tracked_smile
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
inp, out = snakemake.input, snakemake.output
fig5_17_tracked_smile(
    inp.smile_qc,
    inp.smile_tracks,
    inp.convo_tracks,
    inp.convo_truth,
    inp.convo_flow,
    snakemake.params.fps,
    out.png,
    out.csv,
)
