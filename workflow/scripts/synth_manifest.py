"""Rule synth_manifest: the synthetic data root's manifest and psych labels."""

from fourdface.io.manifest import write_manifest
from fourdface.synth.annotate import write_labels
from fourdface.synth.plan import plan_manifest
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
config = snakemake.params.synth
write_manifest(plan_manifest(config), snakemake.output.manifest)
write_labels(config, snakemake.output.labels)
log.info("wrote %s and %s", snakemake.output.manifest, snakemake.output.labels)
