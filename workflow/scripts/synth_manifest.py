"""Rule synth_manifest: the synthetic data root's manifest and psych labels."""

from fourdface.stages.synth import synth_manifest
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
synth_manifest(snakemake.params.synth, snakemake.output.manifest, snakemake.output.labels)
