"""Rule track_eval: tracking error against the synthetic ground truth (thesis 5.7.1)."""

from pathlib import Path

from fourdface.track.evaluate import evaluate_tracks, tracking_summary
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
names = snakemake.params.sequences
errors = evaluate_tracks(
    dict(zip(names, snakemake.input.tracks, strict=True)),
    {n: Path(t) / "landmarks.csv" for n, t in zip(names, snakemake.input.truth, strict=True)},
    dict(zip(names, snakemake.params.annotated, strict=True)),
)
errors.to_csv(snakemake.output.errors, index=False)
summary = tracking_summary(errors, snakemake.params.psych, snakemake.params.fps)
summary.to_csv(snakemake.output.summary, index=False)
