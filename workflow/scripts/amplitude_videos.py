"""Rule amplitude_videos: a sequence's registered smile and its amplitude-modified smiles
(experiment 2's stimuli) as MP4, and the peak frame of every level (Fig. 6.12)."""

from fourdface.stages.model import amplitude_videos
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
i, o = snakemake.input, snakemake.output
written = amplitude_videos(
    i.model,
    i.bvectors,
    i.registered,
    o.registered,
    list(o.levels),
    o.stills,
    exp2=snakemake.params.exp2,
    fps=snakemake.params.fps,
)
log.info("frames per level: %s", written)
