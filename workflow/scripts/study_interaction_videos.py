"""Rule interaction_videos: experiment 2's convo stimuli, the frontchannel beside each
amplitude-modified backchannel (7.5)."""

from fourdface.stages.stimuli import interaction_videos
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
i, p = snakemake.input, snakemake.params
written = interaction_videos(
    i.smiles,
    i.interactions,
    dict(zip(p.sequences, i.models, strict=True)),
    dict(zip(p.sequences, i.bvectors, strict=True)),
    snakemake.output[0],
    levels=list(p.exp2.amplitudes),
    degree=p.exp2.degree,
    n_pcs=p.exp2.n_pcs,
    fps=p.fps,
)
log.info("%d interaction videos", len(written))
