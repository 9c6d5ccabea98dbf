"""Rule predicted_videos: experiment 4's stimuli, each original beside its prediction (7.8)."""

from fourdface.stages.stimuli import predicted_videos
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
i, p = snakemake.input, snakemake.params
written = predicted_videos(
    snakemake.params.dataset,
    i.smiles,
    i.model,
    i.bvectors,
    snakemake.output[0],
    exp4=p.exp4,
    imputation=p.imputation,
    fps=p.fps,
    interactions_csv=i.get("interactions"),
)
log.info("%d predicted videos", len(written))
