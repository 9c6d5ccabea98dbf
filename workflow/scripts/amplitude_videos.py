"""Rule amplitude_videos: a sequence's registered smile and its amplitude-modified smiles
(experiment 2's stimuli) as MP4, and the peak frame of every level (Fig. 6.12)."""

from fourdface.render.video import amplitude_videos
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
exp2 = snakemake.params.exp2
written = amplitude_videos(
    snakemake.input.model,
    snakemake.input.bvectors,
    snakemake.input.registered,
    snakemake.output.registered,
    list(snakemake.output.levels),
    snakemake.output.stills,
    levels=exp2["amplitudes"],
    degree=exp2["degree"],
    n_pcs=exp2["n_pcs"],
    fps=snakemake.params.fps,
)
log.info("frames per level: %s", written)
